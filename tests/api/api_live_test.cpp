// Live streams with real data: uwbd (--enroll auto, survey from `uwbsim --write-survey`) and uwbsim
// boards in real time over loopback UDP, as deploy/run-demo.sh runs them. The WebSocket and gRPC
// WatchPositions streams must carry the boards' PositionUpdates; a client that leaves mid-stream
// does not disturb the others; WebSocket sessions are released on every close path while data flows;
// an SDK watch survives a uwbd restart.
#include <gtest/gtest.h>

#include <mutex>

#include "tests/api/api_test_util.h"
#include "uwb_client/client.h"

namespace uwb::testing {
namespace {

namespace api = ::uwb::v1::api;
const std::string kScenario = std::string(UWB_SCENARIO_DIR) + "/paper-room.toml";
constexpr auto kFirstUpdate = std::chrono::seconds(90);  // failure bound: enrol + config + first fix

// uwbd with auto enrolment and the scenario's survey, then the scenario's boards in real time.
class LiveSite {
 public:
  LiveSite() {
    ChildProcess survey(UWBSIM_BINARY, {"--scenario", kScenario, "--write-survey", site_.dir() + "/survey.csv",
                                        "--calibrated"});
    EXPECT_EQ(survey.WaitExit(std::chrono::seconds(30)), 0) << survey.output();
    site_.AddConfig("enroll = \"auto\"\nsurvey = \"" + site_.dir() + "/survey.csv\"\n");
  }
  ~LiveSite() {
    if (sim_) sim_->Stop(SIGINT);
  }
  void Start() {
    site_.Start();
    if (!sim_) {
      sim_ = std::make_unique<ChildProcess>(
          UWBSIM_BINARY, std::vector<std::string>{"--scenario", kScenario, "--gateway",
                                                  "127.0.0.1:" + std::to_string(site_.udp_port()), "--gateway-key",
                                                  site_.state_dir() + "/gateway.pub", "--calibrated", "--quiet"});
    }
  }
  UwbdSite& site() { return site_; }
  ChildProcess& sim() { return *sim_; }

 private:
  UwbdSite site_;
  std::unique_ptr<ChildProcess> sim_;
};

// The device id of the scenario's one tag board, as enrolled ("" if not (yet) enrolled).
std::string TagDeviceId(const UwbdSite& site) {
  const Reply r = site.Admin(http::verb::get, "/v1/devices");
  if (!r.json.is_object()) return "";
  for (const auto& d : r.json["devices"]) {
    if (d.value("role", "") == "ROLE_TAG") return d.value("id", "");
  }
  return "";
}

// A board id as REST and the WebSocket show it (issue 10): "0x" + 16 lower-case hex digits.
std::string HexId(uint64_t id) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(id));
  return buf;
}

// A streamed PositionUpdate of the tag board `tag` with a server estimate.
void ExpectTagUpdate(const std::string& frame, const std::string& tag) {
  const Json j = Json::parse(frame, nullptr, false);
  ASSERT_TRUE(j.is_object()) << frame;
  EXPECT_EQ(j.value("tag_id", ""), tag) << frame;
  EXPECT_EQ(tag.size(), 18u) << tag;  // the hex form, as REST lists the board
  EXPECT_EQ(tag.rfind("0x", 0), 0u) << tag;
  for (const auto& m : j["measurements"]) {
    EXPECT_EQ(m.value("anchor_device_id", "").rfind("0x", 0), 0u) << frame;
  }
  EXPECT_NE(j.value("t_ns", "0"), "0") << frame;
  ASSERT_TRUE(j.contains("server") && j["server"].contains("position")) << frame;
  EXPECT_TRUE(j["measurements"].is_array()) << frame;
}

TEST(LiveStreams, WebSocketCarriesBoardUpdatesAndSurvivesAClientThatLeaves) {
  LiveSite live;
  live.Start();
  UwbdSite& site = live.site();
  unsigned status = 0;
  WsClient a(site.http_port(), "/v1/positions:watch", site.admin_token(), &status);
  ASSERT_TRUE(a.ok());
  const std::string first_a = a.Read(kFirstUpdate);
  ASSERT_FALSE(first_a.empty()) << a.closed_reason() << "\n" << site.process().output();
  const std::string tag = TagDeviceId(site);
  ASSERT_FALSE(tag.empty());
  ExpectTagUpdate(first_a, tag);
  // A second client filtering on the tag.
  WsClient b(site.http_port(), "/v1/positions:watch?tag_ids=" + tag, site.admin_token(), &status);
  ASSERT_TRUE(b.ok());
  ExpectTagUpdate(b.Read(kFirstUpdate), tag);
  ExpectTagUpdate(a.Read(), tag);
  a.Abort();  // leaves mid-stream without a close frame
  int64_t last_t = 0;
  for (int i = 0; i < 10; ++i) {
    const std::string f = b.Read();
    ASSERT_FALSE(f.empty()) << b.closed_reason();
    ExpectTagUpdate(f, tag);
    const int64_t t = std::stoll(Json::parse(f)["t_ns"].get<std::string>());
    EXPECT_GE(t, last_t);
    last_t = t;
  }
  // A client that connects after the abort still gets updates.
  WsClient c(site.http_port(), "/v1/positions:watch", site.admin_token(), &status);
  ASSERT_TRUE(c.ok());
  ExpectTagUpdate(c.Read(kFirstUpdate), tag);
  c.Close();
  EXPECT_FALSE(b.Read().empty());
  EXPECT_EQ(site.Get("/healthz", "").status, 200u);
  b.Close();
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

// Issue 12: every streamed update carries the tag's asked and achieved rate; the achieved rate (the
// gateway's count of valid server estimates over its last 5 s) agrees with what the client itself
// counts over 6 s of the stream.
TEST(LiveStreams, UpdatesCarryTheAchievedRateTheClientSees) {
  LiveSite live;
  live.Start();
  UwbdSite& site = live.site();
  unsigned status = 0;
  WsClient ws(site.http_port(), "/v1/positions:watch", site.admin_token(), &status);
  ASSERT_TRUE(ws.ok());
  ASSERT_FALSE(ws.Read(kFirstUpdate).empty()) << ws.closed_reason() << "\n" << site.process().output();
  // Past the first window (the gateway's rate is exact from the tag's first estimate on anyway).
  const auto t0 = std::chrono::steady_clock::now();
  const auto run = std::chrono::seconds(6);
  int valid = 0;
  Json last;
  while (std::chrono::steady_clock::now() - t0 < run) {
    const std::string f = ws.Read(std::chrono::seconds(5));
    ASSERT_FALSE(f.empty()) << ws.closed_reason();
    const Json j = Json::parse(f, nullptr, false);
    ASSERT_TRUE(j.is_object()) << f;
    ASSERT_TRUE(j.contains("achieved_rate_hz") && j.contains("asked_rate_hz")) << f;
    EXPECT_GE(j["asked_rate_hz"].get<double>(), 0.0) << f;
    if (j.contains("server") && j["server"].value("valid", false)) {
      ++valid;
      last = j;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double client_hz = valid / seconds;
  ASSERT_TRUE(last.is_object());
  const double achieved = last["achieved_rate_hz"].get<double>();
  std::printf("client counted %.2f Hz of valid server estimates over %.1f s; the gateway says %.2f Hz\n", client_hz,
              seconds, achieved);
  EXPECT_GT(client_hz, 1.0);
  EXPECT_NEAR(achieved, client_hz, 0.2 * client_hz + 0.5);
  ws.Close();
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

// Issue 9 item 6: with updates flowing, WebSocket sessions stayed registered after their client had
// closed (with or without a close frame): 400 open/close cycles left 538 hub subscribers, 559 fds
// and 271 MB RSS. Here: 1 000 cycles over every close path, then subscribers, fds and threads are
// back at the baseline and RSS within 32 MB of it (a leak grows with the cycles; arenas do not).
TEST(LiveStreams, WebSocketSessionsAreReleasedOnEveryClosePathWhileDataFlows) {
  LiveSite live;
  live.Start();
  UwbdSite& site = live.site();
  const pid_t pid = site.process().pid();
  auto subscribers = [&] { return Metric(site, "uwbd_hub_subscribers"); };
  const double subscribers0 = subscribers();  // before any stream (internal subscribers, if any)
  {
    unsigned status = 0;
    WsClient first(site.http_port(), "/v1/positions:watch", site.admin_token(), &status);
    ASSERT_TRUE(first.ok());
    ASSERT_FALSE(first.Read(kFirstUpdate).empty()) << first.closed_reason() << "\n" << site.process().output();
    first.Close();
  }
  ASSERT_TRUE(WaitUntil([&] { return subscribers() == subscribers0; }, std::chrono::seconds(20))) << subscribers();
  const size_t fds0 = FdCount(pid);
  const long threads0 = ProcStatus(pid, "Threads");
  // Warm-up at the same pace (allocator arenas reach their size), then the RSS baseline.
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(WatchSessionCycle(site, i, i % 40 == 0)) << i;
  WaitUntil([&] { return subscribers() == subscribers0; }, std::chrono::seconds(20));
  const long rss0 = ProcStatus(pid, "VmRSS");
  const auto t0 = Clock::now();
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(WatchSessionCycle(site, i, i % 40 == 0)) << i;
  std::printf("after 1000 ws cycles (%.1f s): subscribers %.0f, fds %zu, threads %ld, rss %ld kB\n",
              std::chrono::duration<double>(Clock::now() - t0).count(), subscribers(), FdCount(pid),
              ProcStatus(pid, "Threads"), ProcStatus(pid, "VmRSS"));
  // A closed session is released at once; 5 s bounds a failure (the old code still held sessions
  // of the 200 warm-up cycles after 20 s).
  EXPECT_TRUE(WaitUntil([&] { return subscribers() == subscribers0; }, std::chrono::seconds(5))) << subscribers();
  EXPECT_TRUE(WaitUntil([&] { return FdCount(pid) <= fds0 + 8; }, std::chrono::seconds(5))) << FdCount(pid);
  EXPECT_TRUE(WaitUntil([&] { return ProcStatus(pid, "Threads") <= threads0 + 4; }, std::chrono::seconds(5)))
      << ProcStatus(pid, "Threads");
  const long rss1 = ProcStatus(pid, "VmRSS");
  std::printf("settled: subscribers %.0f, fds %zu -> %zu, threads %ld -> %ld, rss %ld -> %ld kB\n", subscribers(),
              fds0, FdCount(pid), threads0, ProcStatus(pid, "Threads"), rss0, rss1);
  EXPECT_LE(rss1, rss0 + 32 * 1024) << "RSS grew from " << rss0 << " kB to " << rss1 << " kB";
  // The streams of other clients and the rest of the API are unaffected.
  EXPECT_TRUE(WatchSessionCycle(site, 0, true));
  EXPECT_EQ(site.Get("/healthz", "").status, 200u);
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

TEST(LiveStreams, GrpcWatchGetsBoardUpdatesAcrossAUwbdRestart) {
  LiveSite live;
  live.Start();
  UwbdSite& site = live.site();
  client::ConnectOptions o;
  o.target = "127.0.0.1:" + std::to_string(site.grpc_port());
  o.token = site.admin_token();
  auto c = client::Client::Connect(o);
  ASSERT_NE(c, nullptr);
  std::mutex mu;
  std::vector<api::PositionUpdate> got;
  client::WatchOptions wo;
  wo.min_backoff = std::chrono::milliseconds(100);
  wo.max_backoff = std::chrono::milliseconds(500);
  client::PositionWatch watch(*c, wo, [&](const api::PositionUpdate& u) {
    std::lock_guard lock(mu);
    got.push_back(u);
  });
  // A second stream that the client cancels mid-stream.
  {
    auto ctx = c->NewContext(true);
    api::WatchPositionsRequest req;
    auto reader = c->positions().WatchPositions(ctx.get(), req);
    api::PositionUpdate u;
    ASSERT_TRUE(reader->Read(&u)) << site.process().output();
    EXPECT_EQ(HexId(u.tag_id()), TagDeviceId(site));
    ctx->TryCancel();
    while (reader->Read(&u)) {
    }
    EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
  }
  auto count = [&] {
    std::lock_guard lock(mu);
    return got.size();
  };
  ASSERT_TRUE(WaitUntil([&] { return count() >= 5; }, kFirstUpdate)) << site.process().output();
  {
    const std::string tag = TagDeviceId(site);
    std::lock_guard lock(mu);
    for (const auto& u : got) {
      EXPECT_EQ(HexId(u.tag_id()), tag);
      EXPECT_GT(u.t_ns(), 0);
    }
    EXPECT_TRUE(got.back().server().valid()) << got.back().DebugString();
  }
  EXPECT_EQ(watch.connects(), 1u);

  // uwbd restarts (same ports and state); the boards keep running, the watch reconnects by itself.
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
  ASSERT_TRUE(WaitUntil([&] { return !watch.connected(); }, std::chrono::seconds(10)));
  const size_t before = count();
  site.Start();
  ASSERT_TRUE(WaitUntil([&] { return watch.connects() == 2 && count() >= before + 5; }, kFirstUpdate))
      << "connects " << watch.connects() << ", updates " << count() << " (" << before << " before the restart)\n"
      << site.process().output();
  EXPECT_TRUE(watch.running());
  watch.Stop();
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

}  // namespace
}  // namespace uwb::testing
