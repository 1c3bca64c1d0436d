// A firmware rollout end to end over real processes (issue 14): a real `uwbd` (auto enrolment, the
// scenario's survey, a release key it trusts), a real `uwbsim` site (five anchors and a tag) whose
// boards trust the same key, images made by the real `uwbctl firmware keygen` / `sign`, uploaded as
// a streamed POST /v1/firmware, and a rollout made with POST /v1/rollouts. The boards download over
// their sessions, verify, reboot on OTA_APPLY into the trial image, pass (or fail) their health
// check and report; the test reads the outcome back from GET /v1/rollouts/{id} and /v1/devices.
// Bounded: each case waits at most 45 s for its rollout; measured 1.4 s and 3.8 s on 2 cores
// (uwbsim health check 3 s, 4 KiB payloads).
#include <sys/wait.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "tests/gateway/uwbd_live.h"
#include "tests/support/process_util.h"

namespace uwb::testing {
namespace {

namespace fs = std::filesystem;
namespace http = boost::beast::http;
using nlohmann::json;

const std::string kScenario = std::string(UWB_GATEWAY_TEST_DIR) + "/paper-room-static.toml";
constexpr int kBoards = 6;  // paper-room-static: five anchors and a tag

int RunUwbctl(const std::string& args, std::string* out) { return RunCapture(UWBCTL_BIN, args, out); }

std::string ReadBinary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// POST /v1/firmware with the file as application/octet-stream.
std::pair<int, json> Upload(uint16_t port, const std::string& bytes, const std::string& token) {
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  s.connect({boost::asio::ip::make_address("127.0.0.1"), port});
  http::request<http::string_body> req(http::verb::post, "/v1/firmware", 11);
  req.set(http::field::host, "localhost");
  req.set(http::field::authorization, "Bearer " + token);
  req.set(http::field::content_type, "application/octet-stream");
  req.body() = bytes;
  req.prepare_payload();
  http::write(s, req);
  boost::beast::flat_buffer buf;
  http::response<http::string_body> res;
  http::read(s, buf, res);
  return {int(res.result_int()), json::parse(res.body(), nullptr, false)};
}

int64_t MinAcked(const json& devices) {
  if (!devices.is_object() || !devices.contains("devices") || devices["devices"].empty()) return 0;
  int64_t m = INT64_MAX;
  for (const auto& d : devices["devices"]) m = std::min<int64_t>(m, d.contains("acked_revision") ? Int(d["acked_revision"]) : 0);
  return m;
}

// The newest position time (t_ns) of any source in /v1/positions/latest, 0 when none.
int64_t LatestPositionNs(uint16_t port, const std::string& token) {
  const json j = GetJson(port, "/v1/positions/latest", token);
  int64_t t = 0;
  if (!j.is_object() || !j.contains("positions")) return 0;
  for (const auto& p : j["positions"]) {
    if (p.contains("t_ns")) t = std::max(t, Int(p["t_ns"]));
  }
  return t;
}

// One site: release key, uwbd with the survey, uwbsim trusting the key, every board approved and
// configured.
class Site {
 public:
  explicit Site(const std::string& dir) : dir_(dir) {}
  ~Site() {
    Terminate(&sim_);
    Terminate(&uwbd_.proc);
  }

  void Start() {
    std::string out;
    ASSERT_EQ(RunUwbctl("firmware keygen --out " + dir_ + "/release", &out), 0) << out;
    Proc survey = Spawn({UWBSIM_BIN, "--scenario", kScenario, "--write-survey", dir_ + "/survey.csv", "--calibrated"},
                        dir_ + "/sim-survey.log");
    int status = 0;
    ::waitpid(survey.pid, &status, 0);
    ASSERT_TRUE(fs::exists(dir_ + "/survey.csv"));
    uwbd_ = StartUwbd(dir_, {"--enroll", "auto", "--survey", dir_ + "/survey.csv", "--ota-release-keys",
                             dir_ + "/release.pub", "--grpc-port", "0"});
    ASSERT_NE(uwbd_.udp, 0) << ReadFile(dir_ + "/uwbd.log");
    token_ = AdminToken(dir_);
    // Short health check and small slots: a trial is decided within 3 s of the reboot.
    sim_ = Spawn({UWBSIM_BIN, "--scenario", kScenario, "--gateway", "127.0.0.1:" + std::to_string(uwbd_.udp),
                  "--gateway-key", dir_ + "/state/gateway.pub", "--calibrated", "--quiet", "--release-key",
                  dir_ + "/release.pub", "--flash-slot-kib", "16", "--ota-health-check-s", "3"},
                 dir_ + "/sim.log");
    ASSERT_TRUE(WaitFor([&] {
      const json j = GetJson(uwbd_.http, "/v1/devices", token_);
      if (!j.is_object() || j["devices"].size() != size_t(kBoards)) return false;
      for (const auto& dv : j["devices"]) {
        if (dv["state"] != "DEVICE_STATE_APPROVED" || dv["firmware_version"] != "0.1.0") return false;
      }
      const json c = GetJson(uwbd_.http, "/v1/config/status", token_);
      return c.is_object() && Int(c["latest_revision"]) > 0 && MinAcked(j) == Int(c["latest_revision"]);
    }, 15000)) << GetJson(uwbd_.http, "/v1/devices", token_).dump() << ReadFile(dir_ + "/sim.log");
  }

  // Signs `payload` as `version` and uploads it; returns the image id.
  int64_t AddImage(const std::string& name, const std::string& payload, const std::string& version) {
    std::ofstream(dir_ + "/" + name + ".bin", std::ios::binary) << payload;
    std::string out;
    EXPECT_EQ(RunUwbctl("firmware sign --key " + dir_ + "/release --version " + version + " --hardware-revision 1 " +
                            dir_ + "/" + name + ".bin " + dir_ + "/" + name + ".uwbi",
                        &out),
              0)
        << out;
    auto [code, j] = Upload(uwbd_.http, ReadBinary(dir_ + "/" + name + ".uwbi"), token_);
    EXPECT_EQ(code, 201) << j.dump();
    return j.is_object() && j.contains("id") ? Int(j["id"]) : 0;
  }

  // POST /v1/rollouts for every board (hardware revision 1); returns the rollout id.
  int64_t CreateRollout(int64_t image_id, double max_failure_ratio) {
    const json body = {{"image_id", image_id},
                       {"target", {{"hardware_revision", "1"}}},
                       {"waves", "1,100%"},
                       {"max_failure_ratio", max_failure_ratio},
                       {"max_anchors_down", 2},
                       {"download_timeout_s", 30},
                       {"apply_timeout_s", 20}};
    auto [code, text] = Http(uwbd_.http, http::verb::post, "/v1/rollouts", body.dump(), token_);
    EXPECT_EQ(code, 200) << text;
    const json j = json::parse(text, nullptr, false);
    return j.is_object() && j.contains("id") ? Int(j["id"]) : 0;
  }

  // Stops uwbd (SIGTERM) and starts it again on the same state directory and ports.
  void RestartUwbd() {
    const uint16_t udp = uwbd_.udp;
    Terminate(&uwbd_.proc);
    uwbd_ = StartUwbd(dir_, {"--enroll", "auto", "--ota-release-keys", dir_ + "/release.pub", "--grpc-port", "0"}, udp);
    ASSERT_NE(uwbd_.http, 0) << ReadFile(dir_ + "/uwbd.log");
  }

  json Rollout(int64_t id) { return GetJson(uwbd_.http, "/v1/rollouts/" + std::to_string(id), token_); }
  json Devices() { return GetJson(uwbd_.http, "/v1/devices", token_); }
  std::string Logs() { return "uwbd:\n" + ReadFile(dir_ + "/uwbd.log").substr(0, 20000) + "\nsim:\n" + ReadFile(dir_ + "/sim.log"); }
  uint16_t http_port() const { return uwbd_.http; }
  // The gRPC port of the running uwbd (--grpc-port 0), from its log.
  uint16_t grpc_port() const {
    const std::string text = ReadFile(dir_ + "/uwbd.log");
    uint16_t port = 0;
    const std::regex re("grpc listening on [^\\s]*:(\\d+)");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it) {
      port = uint16_t(std::stoi((*it)[1]));  // the last start's
    }
    return port;
  }
  const std::string& token() const { return token_; }

 private:
  std::string dir_;
  Uwbd uwbd_;
  Proc sim_;
  std::string token_;
};

std::string Payload(const std::string& prefix, size_t size) {
  std::string p = prefix;
  for (size_t i = p.size(); i < size; ++i) p.push_back(char('a' + i % 26));
  return p;
}

// Every board downloads, reboots into 0.2.0, passes its health check; the rollout completes and
// the tag goes on producing positions.
TEST(OtaRolloutE2e, EveryBoardUpdatesAndTheSiteKeepsPositioning) {
  const TempDir temp("uwbd-ota-e2e");
  Site site(temp.path());
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const int64_t image = site.AddImage("v020", Payload("uwb-rtls 0.2.0 ", 4096), "0.2.0");
  ASSERT_GT(image, 0);
  const int64_t id = site.CreateRollout(image, 0.0);
  ASSERT_GT(id, 0);

  const bool done = WaitFor([&] { return site.Rollout(id)["state"] == "ROLLOUT_STATE_COMPLETED"; }, 45000);
  const json r = site.Rollout(id);
  ASSERT_TRUE(done) << r.dump(1) << site.Logs();
  if (std::getenv("OTA_E2E_DUMP")) std::fprintf(stderr, "%s\n%s\n", r.dump(1).c_str(), site.Logs().c_str());
  ASSERT_EQ(r["boards"].size(), size_t(kBoards)) << r.dump(1);
  for (const auto& b : r["boards"]) {
    EXPECT_EQ(b["state"], "BOARD_ROLLOUT_STATE_SUCCEEDED") << b.dump();
    EXPECT_EQ(b["from_version"], "0.1.0") << b.dump();
  }
  // The devices' versions come from their Hellos after the reboot (recorded with the last-seen batch).
  EXPECT_TRUE(WaitFor([&] {
    const json j = site.Devices();
    if (!j.is_object() || j["devices"].size() != size_t(kBoards)) return false;
    for (const auto& dv : j["devices"]) {
      if (dv["firmware_version"] != "0.2.0") return false;
    }
    return true;
  }, 5000)) << site.Devices().dump(1);
  // Each board's last OtaStatus (Device.ota, in memory): APPLIED 0.2.0 (a board that applied holds
  // no download any more: bytes_received 0), with the image's size from the repository.
  const json devices = site.Devices();
  ASSERT_EQ(devices["devices"].size(), size_t(kBoards)) << devices.dump(1);
  if (std::getenv("OTA_E2E_DUMP")) std::fprintf(stderr, "%s\n", devices["devices"][0].dump(1).c_str());
  for (const auto& dv : devices["devices"]) {
    ASSERT_TRUE(dv.contains("ota")) << dv.dump(1);
    const json& o = dv["ota"];
    EXPECT_EQ(o["state"], "DEVICE_OTA_STATE_APPLIED") << dv.dump(1);
    EXPECT_EQ(Int(o["image_id"]), image) << dv.dump(1);
    EXPECT_EQ(o["image_version"], "0.2.0") << dv.dump(1);
    EXPECT_EQ(o["running_version"], "0.2.0") << dv.dump(1);
    EXPECT_EQ(o["error"], "") << dv.dump(1);
    EXPECT_GT(Int(o["image_size_bytes"]), 4096) << dv.dump(1);  // header + payload
    EXPECT_EQ(Int(o["bytes_received"]), 0) << dv.dump(1);
    EXPECT_GT(Int(o["updated_ms"]), 0) << dv.dump(1);
  }
  // uwbctl shows the version and the OTA state of each board.
  std::string listed;
  ASSERT_EQ(RunUwbctl("devices list --server 127.0.0.1:" + std::to_string(site.grpc_port()) + " --token " + site.token(),
                      &listed),
            0)
      << listed;
  EXPECT_NE(listed.find("OTA"), std::string::npos) << listed;
  size_t applied = 0;
  for (size_t at = listed.find("applied"); at != std::string::npos; at = listed.find("applied", at + 1)) ++applied;
  EXPECT_EQ(applied, size_t(kBoards)) << listed;
  // The rollout is durable: a restarted uwbd has it as it was.
  ASSERT_NO_FATAL_FAILURE(site.RestartUwbd());
  const json again = site.Rollout(id);
  EXPECT_EQ(again["state"], "ROLLOUT_STATE_COMPLETED") << again.dump(1);
  EXPECT_EQ(again["boards"], r["boards"]);
  // Positions go on after the rollout (and the restart).
  const int64_t after = LatestPositionNs(site.http_port(), site.token());
  EXPECT_TRUE(WaitFor([&] { return LatestPositionNs(site.http_port(), site.token()) > after; }, 5000))
      << GetJson(site.http_port(), "/v1/positions/latest", site.token()).dump();
}

// One image whose radio does not come up (uwbsim's UWBSIM:NO-RADIO convention): the first wave's
// board fails its health check and rolls back; with max_failure_ratio 0 the rollout halts itself
// and no other board is touched.
TEST(OtaRolloutE2e, AFailedHealthCheckRollsBackAndHaltsTheRollout) {
  const TempDir temp("uwbd-ota-e2e");
  Site site(temp.path());
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const int64_t image = site.AddImage("bad", Payload("UWBSIM:NO-RADIO ", 4096), "0.3.0");
  ASSERT_GT(image, 0);
  const int64_t id = site.CreateRollout(image, 0.0);
  ASSERT_GT(id, 0);

  const bool halted = WaitFor([&] { return site.Rollout(id)["state"] == "ROLLOUT_STATE_HALTED"; }, 45000);
  const json r = site.Rollout(id);
  ASSERT_TRUE(halted) << r.dump(1) << site.Logs();
  int rolled_back = 0, untouched = 0;
  for (const auto& b : r["boards"]) {
    if (b["state"] == "BOARD_ROLLOUT_STATE_ROLLED_BACK") {
      ++rolled_back;
      EXPECT_NE(b["reason"].get<std::string>().find("health"), std::string::npos) << b.dump();
    }
    if (b["state"] == "BOARD_ROLLOUT_STATE_QUEUED") ++untouched;
  }
  EXPECT_EQ(rolled_back, 1) << r.dump(1);
  EXPECT_EQ(untouched, kBoards - 1) << r.dump(1);
  EXPECT_NE(r["reason"].get<std::string>().find("maximum failure ratio"), std::string::npos) << r.dump(1);
  // The rolled-back board's OTA status names the reason; the untouched ones sent none.
  const json devices = site.Devices();
  int ota_rolled_back = 0, without_ota = 0;
  for (const auto& dv : devices["devices"]) {
    if (!dv.contains("ota")) {
      ++without_ota;
      continue;
    }
    if (dv["ota"]["state"] == "DEVICE_OTA_STATE_ROLLED_BACK") {
      ++ota_rolled_back;
      EXPECT_EQ(dv["ota"]["error"], "HEALTH_CHECK") << dv.dump(1);
      EXPECT_EQ(dv["ota"]["running_version"], "0.1.0") << dv.dump(1);
    }
  }
  EXPECT_EQ(ota_rolled_back, 1) << devices.dump(1);
  EXPECT_EQ(without_ota, kBoards - 1) << devices.dump(1);
  // The rolled-back board is back on the factory image.
  EXPECT_TRUE(WaitFor([&] {
    const json j = site.Devices();
    if (!j.is_object()) return false;
    for (const auto& dv : j["devices"]) {
      if (dv["firmware_version"] != "0.1.0") return false;
    }
    return true;
  }, 5000)) << site.Devices().dump(1);
}

}  // namespace
}  // namespace uwb::testing
