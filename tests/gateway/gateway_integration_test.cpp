// Integration tests of uwbd with real processes over loopback UDP: a real `uwbd` (temp state dir,
// free ports, real SQLite file) with real `uwbsim` boards or a TestBoard built on core/protocol.
// Admin actions go through the public REST API (docs/api.md) with the admin token uwbd writes to
// <state-dir>/admin.token on first start.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "core/common/scalar.h"
#include "tests/gateway/test_board.h"
#include "tests/gateway/uwbd_live.h"
#include "tests/support/process_util.h"

namespace uwb::testing {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

const std::string kScenario = std::string(UWB_GATEWAY_TEST_DIR) + "/paper-room-static.toml";
const Vector3 kTruth(3.0, 4.0, 1.0);

int64_t MinAcked(const json& devices) {
  if (!devices.is_object() || !devices.contains("devices") || devices["devices"].empty()) return 0;
  int64_t m = INT64_MAX;
  for (const auto& d : devices["devices"]) m = std::min<int64_t>(m, Int(d["acked_revision"]));
  return m;
}

int64_t LatestRevision(uint16_t port, const std::string& token) {
  const json j = GetJson(port, "/v1/config/status", token);
  return j.is_object() ? Int(j["latest_revision"]) : -1;
}

// The latest server and tag positions of the one tag from GET /v1/positions/latest.
struct Latest {
  std::optional<Vector3> server, tag;
};
Latest LatestPositions(uint16_t port, const std::string& token) {
  Latest l;
  const json j = GetJson(port, "/v1/positions/latest", token);
  if (!j.is_object() || !j.contains("positions")) return l;
  for (const auto& p : j["positions"]) {
    const Vector3 v(p["position"]["x_m"].get<double>(), p["position"]["y_m"].get<double>(),
                    p["position"]["z_m"].get<double>());
    if (p["source"] == "POSITION_SOURCE_SERVER") l.server = v;
    if (p["source"] == "POSITION_SOURCE_TAG") l.tag = v;
  }
  return l;
}

// Auto enrolment, positions within 10 cm (latest and history through the API), identify through
// REST reaching the uwbsim tag, a survey edit acked by every board within 2 s, and a restart that
// keeps survey, devices and keys (the boards keep working).
TEST(GatewayIntegration, PaperRoomEnrolPositionSurveyEditRestart) {
  const testing::TempDir temp("uwbd-gwtest");  // removed at the end of the test
  const std::string& dir = temp.path();
  Spawn({UWBSIM_BIN, "--scenario", kScenario, "--write-survey", dir + "/survey.csv", "--calibrated"},
        dir + "/sim-survey.log");
  ASSERT_TRUE(WaitFor([&] { return fs::exists(dir + "/survey.csv") && fs::file_size(dir + "/survey.csv") > 100; }, 5000));
  ::wait(nullptr);
  Uwbd d = StartUwbd(dir, {"--enroll", "auto", "--survey", dir + "/survey.csv"});
  ASSERT_NE(d.udp, 0);
  const std::string token = AdminToken(dir);
  ASSERT_FALSE(token.empty());
  const std::string pub_before = ReadFile(dir + "/state/gateway.pub");
  Proc sim = Spawn({UWBSIM_BIN, "--scenario", kScenario, "--gateway", "127.0.0.1:" + std::to_string(d.udp),
                    "--gateway-key", dir + "/state/gateway.pub", "--calibrated", "--quiet"},
                   dir + "/sim.log");
  // Six boards enrolled and configured.
  ASSERT_TRUE(WaitFor([&] {
    const json j = GetJson(d.http, "/v1/devices", token);
    if (!j.is_object() || j["devices"].size() != 6) return false;
    for (const auto& dv : j["devices"]) {
      if (dv["state"] != "DEVICE_STATE_APPROVED") return false;
    }
    const int64_t rev = LatestRevision(d.http, token);
    return rev > 0 && MinAcked(j) == rev;
  }, 15000)) << GetJson(d.http, "/v1/devices", token).dump();
  std::string tag_id;
  const json enrolled = GetJson(d.http, "/v1/devices", token);
  for (const auto& dv : enrolled["devices"]) {
    if (dv["role"] == "ROLE_TAG") tag_id = dv["id"].get<std::string>();
  }
  ASSERT_FALSE(tag_id.empty()) << enrolled.dump();
  // Positions: let the track settle, then average a few snapshots of the latest positions.
  std::this_thread::sleep_for(std::chrono::seconds(3));
  Vector3 server_sum = Vector3::Zero(), tag_sum = Vector3::Zero();
  int n = 0;
  for (int i = 0; i < 10; ++i) {
    const Latest l = LatestPositions(d.http, token);
    ASSERT_TRUE(l.server.has_value()) << GetJson(d.http, "/v1/positions/latest", token).dump();
    ASSERT_TRUE(l.tag.has_value()) << GetJson(d.http, "/v1/positions/latest", token).dump();
    EXPECT_LT((*l.server - kTruth).norm(), 0.10) << l.server->transpose();
    EXPECT_LT((*l.tag - kTruth).norm(), 0.10) << l.tag->transpose();
    server_sum += *l.server;
    tag_sum += *l.tag;
    ++n;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_LT((server_sum / n - kTruth).norm(), 0.10);
  EXPECT_LT((tag_sum / n - kTruth).norm(), 0.10);
  EXPECT_GT(Metric(d.http, "uwbd_range_measurements_total"), 100);
  EXPECT_EQ(Metric(d.http, "uwbd_config_lagging_devices"), 0);

  // Position history of the tag: both sources, in time order.
  {
    const json h = GetJson(d.http, "/v1/positions?tag_id=" + tag_id + "&limit=100000", token);
    ASSERT_TRUE(h.is_object() && h.contains("positions")) << h.dump();
    int server = 0, tag = 0;
    int64_t last_t = 0;
    for (const auto& p : h["positions"]) {
      const int64_t t = Int(p["t_ns"]);
      EXPECT_GE(t, last_t);
      last_t = t;
      if (p["source"] == "POSITION_SOURCE_SERVER") ++server;
      if (p["source"] == "POSITION_SOURCE_TAG") ++tag;
    }
    // 10 Hz for more than 3 s.
    EXPECT_GT(server, 20);
    EXPECT_GT(tag, 20);
    std::printf("position history of tag %s: %d server and %d tag samples\n", tag_id.c_str(), server, tag);
  }

  // Identify through REST: the simulated tag lights its LED and acks.
  {
    auto [code, body] = Http(d.http, boost::beast::http::verb::post, "/v1/devices/" + tag_id + ":identify",
                             R"({"duration_ms":1500})", token);
    ASSERT_EQ(code, 200) << body;
    EXPECT_EQ(json::parse(body, nullptr, false)["sent"], true) << body;
    // The API's board id is the form the logs use (0x + 16 hex digits).
    EXPECT_TRUE(WaitFor([&] { return ReadFile(dir + "/sim.log").find("board " + tag_id + ": LED 0 on") !=
                                     std::string::npos; }, 2000))
        << ReadFile(dir + "/sim.log");
    EXPECT_TRUE(WaitFor([&] { return Metric(d.http, "uwbd_command_acks_total{result=\"done\"}") == 1; }, 2000));
    // Unknown device: 404.
    std::tie(code, body) = Http(d.http, boost::beast::http::verb::post, "/v1/devices/4242:identify", "{}", token);
    EXPECT_EQ(code, 404) << body;
  }

  // Survey edit -> new revision acked by all six boards within 2 s.
  const auto t0 = Clock::now();
  auto [code, body] = Http(d.http, boost::beast::http::verb::patch, "/v1/anchors/0x02", R"({"z_m":3.02})", token);
  ASSERT_EQ(code, 200) << body;
  const int64_t rev = Int(json::parse(body)["config_revision"]);
  ASSERT_GT(rev, 0) << body;
  ASSERT_TRUE(WaitFor([&] { return MinAcked(GetJson(d.http, "/v1/devices", token)) >= rev; }, 2000));
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  EXPECT_LT(ms, 2000.0);
  std::printf("survey edit -> revision %lld acked by every board in %.0f ms\n", static_cast<long long>(rev), ms);

  // Restart on the same UDP port: survey, devices and key kept; the boards re-establish their
  // sessions and keep working.
  ASSERT_EQ(Terminate(&d.proc), 0);
  const int64_t restart_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::system_clock::now().time_since_epoch()).count();
  Uwbd d2 = StartUwbd(dir, {"--enroll", "manual"}, d.udp);
  EXPECT_EQ(ReadFile(dir + "/state/gateway.pub"), pub_before);
  EXPECT_EQ(AdminToken(dir), token);
  const json devices = GetJson(d2.http, "/v1/devices", token);
  ASSERT_EQ(devices["devices"].size(), 6u) << devices.dump();
  for (const auto& dv : devices["devices"]) EXPECT_EQ(dv["state"], "DEVICE_STATE_APPROVED");
  const json anchors = GetJson(d2.http, "/v1/anchors", token);
  ASSERT_EQ(anchors["anchors"].size(), 5u);
  EXPECT_EQ(anchors["anchors"][0]["id"], "0x02");
  EXPECT_NEAR(anchors["anchors"][0]["z_m"].get<double>(), 3.02, 1e-9);
  EXPECT_TRUE(WaitFor([&] { return Metric(d2.http, "uwbd_range_measurements_total") > 50; }, 5000));
  EXPECT_TRUE(WaitFor([&] {
    const json p = GetJson(d2.http, "/v1/positions/latest", token);
    if (!p.is_object()) return false;
    for (const auto& s : p["positions"]) {
      if (s["source"] != "POSITION_SOURCE_SERVER" || Int(s["t_ns"]) < restart_ns) continue;
      const Vector3 v(s["position"]["x_m"].get<double>(), s["position"]["y_m"].get<double>(),
                      s["position"]["z_m"].get<double>());
      return (v - kTruth).norm() < 0.10;
    }
    return false;
  }, 5000));
  // Sessions do not survive a restart (fresh keys every session): every board was asked for a
  // Hello and proved a new session.
  EXPECT_GE(Metric(d2.http, "uwbd_sessions_established_total"), 6);
  EXPECT_GE(Metric(d2.http, "uwbd_handshake_hello_requests_total"), 1);
  Terminate(&sim, SIGINT);
  EXPECT_EQ(Terminate(&d2.proc), 0);
}

// Manual enrolment with a TestBoard (a pending board is told so), then tampered, replayed,
// garbage, wrong-key, unknown-device and truncated datagrams are rejected and counted, a Hello
// with another key leaves the approved board as it is, and a good frame still gets through.
TEST(GatewayIntegration, ManualEnrolmentAndBadDatagramsAreCounted) {
  const testing::TempDir temp("uwbd-gwtest");  // removed at the end of the test
  const std::string& dir = temp.path();
  Uwbd d = StartUwbd(dir, {"--enroll", "manual"});
  const std::string token = AdminToken(dir);
  ASSERT_FALSE(token.empty());
  PublicKey gw{};
  ASSERT_TRUE(ReadGatewayPublicKey(dir + "/state/gateway.pub", &gw));
  TestBoard board(0x1234, 7, gw, d.udp);
  const std::string id = "0x0000000000001234";  // the API's one board-id form
  // Hello -> Challenge -> proof (TestBoard answers inside Receive) -> the board is stored as pending
  // and told so in its new session.
  ASSERT_TRUE(board.Send(board.HelloFrame()));
  v1::DownlinkMessage m;
  ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 2000));
  EXPECT_EQ(m.welcome().result(), v1::ENROLLMENT_RESULT_PENDING);
  EXPECT_EQ(board.challenges(), 1u);
  ASSERT_TRUE(WaitFor([&] { return GetJson(d.http, "/v1/devices", token)["devices"].size() == 1; }, 2000));
  json dev = GetJson(d.http, "/v1/devices", token)["devices"][0];
  EXPECT_EQ(dev["id"], id);
  EXPECT_EQ(dev["state"], "DEVICE_STATE_PENDING");
  EXPECT_EQ(dev["key_fingerprint"], std::string(FingerprintOf(board.key().public_key).data()));
  // Data in a pending device's session is not accepted.
  ASSERT_TRUE(board.Send(board.SealedFrame(TestBoard::RangeUplink(1, 1, {{1, 2.0f}}))));
  ASSERT_TRUE(WaitFor([&] { return Metric(d.http, "uwbd_datagrams_dropped_total{reason=\"not_approved\"}") == 1; }, 2000));
  // Commands need an approved board.
  auto [code, body] = Http(d.http, boost::beast::http::verb::post, "/v1/devices/" + id + ":identify", "{}", token);
  EXPECT_EQ(code, 412) << body;
  // Approve -> Welcome ACCEPTED with a short address, then the config.
  std::tie(code, body) = Http(d.http, boost::beast::http::verb::post, "/v1/devices/" + id + ":approve",
                              R"({"role":"ROLE_TAG"})", token);
  ASSERT_EQ(code, 200) << body;
  ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 2000));
  EXPECT_EQ(m.welcome().result(), v1::ENROLLMENT_RESULT_ACCEPTED);
  EXPECT_NE(m.welcome().short_address(), 0u);
  ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kConfigPush, &m, 2000));
  const uint32_t rev = m.config_push().revision();
  EXPECT_GT(rev, 0u);
  // Not acked yet: retransmitted (500 ms), with a new counter each time.
  ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kConfigPush, &m, 1500));
  EXPECT_EQ(m.config_push().revision(), rev);
  v1::Uplink ack;
  ack.add_items()->mutable_config_ack()->set_revision(rev);
  ack.mutable_items(0)->mutable_config_ack()->set_result(v1::CONFIG_RESULT_APPLIED);
  ASSERT_TRUE(board.Send(board.SealedFrame(ack)));
  ASSERT_TRUE(WaitFor([&] {
    const json j = GetJson(d.http, "/v1/devices/" + id, token);
    return j.is_object() && Int(j["acked_revision"]) == rev;
  }, 2000));
  // Reboot: the board gets a sealed Command.
  std::tie(code, body) = Http(d.http, boost::beast::http::verb::post, "/v1/devices/" + id + ":reboot",
                              R"({"delay_ms":250})", token);
  ASSERT_EQ(code, 200) << body;
  ASSERT_TRUE(board.ReceiveItem(v1::DownlinkMessage::kCommand, &m, 2000));
  EXPECT_EQ(m.command().type(), v1::COMMAND_TYPE_REBOOT);
  EXPECT_EQ(m.command().duration_ms(), 250u);

  auto dropped = [&](const char* reason) {
    return Metric(d.http, std::string("uwbd_datagrams_dropped_total{reason=\"") + reason + "\"}");
  };
  const std::vector<uint8_t> good = board.SealedFrame(TestBoard::RangeUplink(2, 2, {{1, 2.0f}}));
  ASSERT_TRUE(board.Send(good));
  ASSERT_TRUE(board.Send(good));  // replayed
  std::vector<uint8_t> tampered = board.SealedFrame(TestBoard::RangeUplink(3, 3, {{1, 2.0f}}));
  tampered[tampered.size() / 2] ^= 0x40;
  ASSERT_TRUE(board.Send(tampered));
  ASSERT_TRUE(board.Send({0xde, 0xad, 0xbe, 0xef, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18}));
  ASSERT_TRUE(board.Send({0x55, 0x57, 1}));  // truncated
  TestBoard impostor(0x1234, 99, gw, d.udp);  // same id, other key
  ASSERT_TRUE(impostor.Send(impostor.SealedFrame(TestBoard::RangeUplink(1, 1, {{1, 2.0f}}))));
  ASSERT_TRUE(impostor.Send(impostor.HelloFrame()));  // re-enrolment with another key
  TestBoard stranger(0x9999, 5, gw, d.udp);
  ASSERT_TRUE(stranger.Send(stranger.SealedFrame(TestBoard::RangeUplink(1, 1, {{1, 2.0f}}))));
  // An "unsealed" frame that carries something other than Hello.
  {
    std::vector<uint8_t> hello = board.HelloFrame();
    v1::Uplink not_hello = TestBoard::RangeUplink(1, 1, {{1, 1.0f}});
    const std::string p = not_hello.SerializeAsString();
    hello.resize(kFrameHeaderBytes);
    hello.insert(hello.end(), p.begin(), p.end());
    ASSERT_TRUE(board.Send(hello));
  }
  ASSERT_TRUE(WaitFor([&] {
    return dropped("replayed") == 1 && dropped("auth_failed") == 2 && dropped("bad_magic") == 1 &&
           dropped("truncated") == 1 && dropped("unknown_device") == 1 && dropped("unsealed_not_hello") == 1 &&
           dropped("key_mismatch") == 1;
  }, 2000)) << Http(d.http, boost::beast::http::verb::get, "/metrics").second;
  dev = GetJson(d.http, "/v1/devices/" + id, token);
  EXPECT_EQ(dev["state"], "DEVICE_STATE_APPROVED") << dev.dump();
  EXPECT_EQ(dev["key_fingerprint"], std::string(FingerprintOf(board.key().public_key).data()));
  // Still working: a fresh frame is accepted.
  const double before = Metric(d.http, "uwbd_range_measurements_total");
  ASSERT_TRUE(board.Send(board.SealedFrame(TestBoard::RangeUplink(4, 4, {{1, 2.0f}}))));
  EXPECT_TRUE(WaitFor([&] { return Metric(d.http, "uwbd_range_measurements_total") == before + 1; }, 2000));
  // Reject: further frames of the board are counted as rejected_device.
  std::tie(code, body) = Http(d.http, boost::beast::http::verb::post, "/v1/devices/" + id + ":reject", "{}", token);
  ASSERT_EQ(code, 200) << body;
  ASSERT_TRUE(board.Send(board.HelloFrame()));
  EXPECT_TRUE(WaitFor([&] { return dropped("rejected_device") == 1; }, 2000));
  EXPECT_EQ(Terminate(&d.proc), 0);
}

// kill -9 during a burst of survey edits loses no acknowledged edit.
TEST(GatewayIntegration, KillDuringSurveyEditsLosesNoAcknowledgedEdit) {
  const testing::TempDir temp("uwbd-gwtest");  // removed at the end of the test
  const std::string& dir = temp.path();
  Uwbd d = StartUwbd(dir, {"--enroll", "manual"});
  const std::string token = AdminToken(dir);
  ASSERT_FALSE(token.empty());
  for (int k = 0; k < 3; ++k) {
    auto [code, body] = Http(d.http, boost::beast::http::verb::post, "/v1/anchors",
                             R"({"id":"A)" + std::to_string(k) + R"(","x_m":-1,"y_m":1,"z_m":2})", token);
    ASSERT_EQ(code, 200) << body;
  }
  std::atomic<int> last_acked{-1};
  std::atomic<bool> stop{false};
  std::thread editor([&] {
    for (int i = 0; i < 1000 && !stop; ++i) {
      auto [code, body] = Http(d.http, boost::beast::http::verb::patch, "/v1/anchors/A" + std::to_string(i % 3),
                               R"({"x_m":)" + std::to_string(i) + "}", token);
      if (code != 200) break;
      last_acked = i;
    }
  });
  ASSERT_TRUE(WaitFor([&] { return last_acked >= 20; }, 10000));
  ::kill(d.proc.pid, SIGKILL);
  ::waitpid(d.proc.pid, nullptr, 0);
  stop = true;
  editor.join();
  const int acked = last_acked;
  Uwbd d2 = StartUwbd(dir, {});
  const json anchors = GetJson(d2.http, "/v1/anchors", token);
  ASSERT_EQ(anchors["anchors"].size(), 3u) << anchors.dump();
  // Each anchor holds its last acknowledged x, or the one edit that may have been in flight.
  for (const auto& a : anchors["anchors"]) {
    const int k = std::stoi(a["id"].get<std::string>().substr(1));
    int expected = acked;
    while (expected % 3 != k) --expected;
    const int x = int(a["x_m"].get<double>());
    EXPECT_TRUE(x == expected || x == acked + 1) << a.dump() << " last acked " << acked;
  }
  std::printf("kill -9 after %d acknowledged edits: all present after restart\n", acked + 1);
  EXPECT_EQ(Terminate(&d2.proc), 0);
}

}  // namespace
}  // namespace uwb::testing
