// The simulated site of the firmware rollout process tests (issue 14; ota_rollout_*_test.cpp): a
// real `uwbd` (auto enrolment, the scenario's survey, a release key it trusts), a real `uwbsim`
// site (paper-room-static: five anchors and a tag) whose boards trust the same key, images made by
// the real `uwbctl firmware keygen` / `sign` and uploaded as a streamed POST /v1/firmware, rollouts
// made and driven over REST (/v1/rollouts...). uwbd can be stopped (SIGTERM) or killed (SIGKILL)
// and started again on the same state directory and UDP port.
// Needs UWBD_BIN, UWBSIM_BIN, UWBCTL_BIN and UWB_GATEWAY_TEST_DIR defined.
// Test-only; every call blocks the calling thread. Not thread-safe.
#pragma once

#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "tests/gateway/uwbd_live.h"
#include "tests/support/process_util.h"

namespace uwb::testing {

inline const std::string kOtaScenario = std::string(UWB_GATEWAY_TEST_DIR) + "/paper-room-static.toml";
inline constexpr int kOtaBoards = 6;  // paper-room-static: five anchors and a tag

inline int RunUwbctl(const std::string& args, std::string* out) { return RunCapture(UWBCTL_BIN, args, out); }

inline std::string ReadBinary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// POST /v1/firmware with the file as application/octet-stream.
inline std::pair<int, nlohmann::json> UploadImage(uint16_t port, const std::string& bytes, const std::string& token) {
  namespace http = boost::beast::http;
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
  return {int(res.result_int()), nlohmann::json::parse(res.body(), nullptr, false)};
}

inline int64_t MinAcked(const nlohmann::json& devices) {
  if (!devices.is_object() || !devices.contains("devices") || devices["devices"].empty()) return 0;
  int64_t m = INT64_MAX;
  for (const auto& d : devices["devices"]) m = std::min<int64_t>(m, d.contains("acked_revision") ? Int(d["acked_revision"]) : 0);
  return m;
}

// The newest position time (t_ns) of any source in /v1/positions/latest, 0 when none.
inline int64_t LatestPositionNs(uint16_t port, const std::string& token) {
  const nlohmann::json j = GetJson(port, "/v1/positions/latest", token);
  int64_t t = 0;
  if (!j.is_object() || !j.contains("positions")) return 0;
  for (const auto& p : j["positions"]) {
    if (p.contains("t_ns")) t = std::max(t, Int(p["t_ns"]));
  }
  return t;
}

// A payload of `size` bytes starting with `prefix` (uwbsim reads conventions such as
// "UWBSIM:NO-RADIO" from the payload's start).
inline std::string OtaPayload(const std::string& prefix, size_t size) {
  std::string p = prefix;
  for (size_t i = p.size(); i < size; ++i) p.push_back(char('a' + i % 26));
  return p;
}

struct OtaSiteOptions {
  std::vector<std::string> uwbd_args;  // added to every uwbd start (e.g. --ota-board-rate-bytes-per-s)
  int flash_slot_kib = 16;
  int health_check_s = 3;              // uwbsim's trial health check
};

// One site: release key, uwbd with the survey, uwbsim trusting the key, every board approved and
// configured.
class OtaSite {
 public:
  explicit OtaSite(const std::string& dir, OtaSiteOptions options = {}) : dir_(dir), options_(std::move(options)) {}
  ~OtaSite() {
    Terminate(&sim_);
    Terminate(&uwbd_.proc);
    Terminate(&sub_);
    Terminate(&broker_);
  }

  // A real mosquitto on a free port and a mosquitto_sub on every device status topic, for uwbd to
  // publish to (call before Start).
  void WithMqtt() {
    mqtt_port_ = FreePort(SOCK_STREAM);
    std::ofstream conf(dir_ + "/mosquitto.conf");
    conf << "persistence false\nlog_dest stderr\nallow_anonymous true\nlistener " << mqtt_port_ << " 127.0.0.1\n";
    if (::geteuid() == 0) conf << "user root\n";
    conf.close();
    broker_ = Spawn({"/usr/sbin/mosquitto", "-c", dir_ + "/mosquitto.conf"}, dir_ + "/mosquitto.log");
    ASSERT_TRUE(WaitFor([&] { return ReadFile(dir_ + "/mosquitto.log").find("running") != std::string::npos; }, 10000))
        << ReadFile(dir_ + "/mosquitto.log");
    sub_ = Spawn({"/usr/bin/mosquitto_sub", "-h", "127.0.0.1", "-p", std::to_string(mqtt_port_), "-t",
                  "uwb/+/devices/+/status", "-F", "%t|%p"},
                 dir_ + "/status.txt");
  }
  // Every device status message received so far, in order: (topic, payload JSON).
  std::vector<std::pair<std::string, nlohmann::json>> StatusMessages() {
    std::vector<std::pair<std::string, nlohmann::json>> out;
    std::istringstream in(ReadFile(dir_ + "/status.txt"));
    std::string line;
    while (std::getline(in, line)) {
      const size_t bar = line.find('|');
      if (bar == std::string::npos) continue;
      nlohmann::json j = nlohmann::json::parse(line.substr(bar + 1), nullptr, false);
      if (j.is_object()) out.emplace_back(line.substr(0, bar), std::move(j));
    }
    return out;
  }
  std::string MqttLogs() {
    std::string out, line;
    std::istringstream in(ReadFile(dir_ + "/uwbd.log"));
    while (std::getline(in, line)) {
      if (line.find("mqtt") != std::string::npos) out += line + "\n";
    }
    return "uwbd mqtt:\n" + out + "status.txt:\n" + ReadFile(dir_ + "/status.txt").substr(0, 3000) +
           "\nmosquitto:\n" + ReadFile(dir_ + "/mosquitto.log").substr(0, 3000);
  }

  void Start() {
    std::string out;
    ASSERT_EQ(RunUwbctl("firmware keygen --out " + dir_ + "/release", &out), 0) << out;
    Proc survey = Spawn({UWBSIM_BIN, "--scenario", kOtaScenario, "--write-survey", dir_ + "/survey.csv", "--calibrated"},
                        dir_ + "/sim-survey.log");
    int status = 0;
    ::waitpid(survey.pid, &status, 0);
    ASSERT_TRUE(std::filesystem::exists(dir_ + "/survey.csv"));
    std::vector<std::string> args{"--enroll", "auto", "--survey", dir_ + "/survey.csv"};
    uwbd_ = StartUwbd(dir_, UwbdArgs(args));
    ASSERT_NE(uwbd_.udp, 0) << ReadFile(dir_ + "/uwbd.log");
    token_ = AdminToken(dir_);
    sim_ = Spawn({UWBSIM_BIN, "--scenario", kOtaScenario, "--gateway", "127.0.0.1:" + std::to_string(uwbd_.udp),
                  "--gateway-key", dir_ + "/state/gateway.pub", "--calibrated", "--quiet", "--release-key",
                  dir_ + "/release.pub", "--flash-slot-kib", std::to_string(options_.flash_slot_kib),
                  "--ota-health-check-s", std::to_string(options_.health_check_s)},
                 dir_ + "/sim.log");
    ASSERT_TRUE(WaitFor([&] {
      const nlohmann::json j = Devices();
      if (!j.is_object() || j["devices"].size() != size_t(kOtaBoards)) return false;
      for (const auto& dv : j["devices"]) {
        if (dv["state"] != "DEVICE_STATE_APPROVED" || dv["firmware_version"] != "0.1.0") return false;
      }
      const nlohmann::json c = GetJson(uwbd_.http, "/v1/config/status", token_);
      return c.is_object() && Int(c["latest_revision"]) > 0 && MinAcked(j) == Int(c["latest_revision"]);
    }, 15000)) << Devices().dump() << ReadFile(dir_ + "/sim.log");
  }

  // Signs `payload` as `version` and uploads it; returns the image id (0 on failure).
  int64_t AddImage(const std::string& name, const std::string& payload, const std::string& version) {
    std::ofstream(dir_ + "/" + name + ".bin", std::ios::binary) << payload;
    std::string out;
    EXPECT_EQ(RunUwbctl("firmware sign --key " + dir_ + "/release --version " + version + " --hardware-revision 1 " +
                            dir_ + "/" + name + ".bin " + dir_ + "/" + name + ".uwbi",
                        &out),
              0)
        << out;
    auto [code, j] = UploadImage(uwbd_.http, ReadBinary(dir_ + "/" + name + ".uwbi"), token_);
    EXPECT_EQ(code, 201) << j.dump();
    return j.is_object() && j.contains("id") ? Int(j["id"]) : 0;
  }

  // POST /v1/rollouts for every board (hardware revision 1), `overrides` replacing the defaults
  // (waves "1,100%", max_anchors_down 2, timeouts 30 s / 20 s); returns the rollout id (0 on failure).
  int64_t CreateRollout(int64_t image_id, double max_failure_ratio, const nlohmann::json& overrides = nlohmann::json::object()) {
    nlohmann::json body = {{"image_id", image_id},
                           {"target", {{"hardware_revision", "1"}}},
                           {"waves", "1,100%"},
                           {"max_failure_ratio", max_failure_ratio},
                           {"max_anchors_down", 2},
                           {"download_timeout_s", 30},
                           {"apply_timeout_s", 20}};
    for (auto it = overrides.begin(); it != overrides.end(); ++it) body[it.key()] = it.value();
    auto [code, text] = Http(uwbd_.http, boost::beast::http::verb::post, "/v1/rollouts", body.dump(), token_);
    EXPECT_EQ(code, 200) << text;
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    return j.is_object() && j.contains("id") ? Int(j["id"]) : 0;
  }

  // POST /v1/rollouts/{id}:pause|resume|abort; the HTTP status and the answer.
  std::pair<int, nlohmann::json> Act(int64_t id, const std::string& action) {
    auto [code, text] = Http(uwbd_.http, boost::beast::http::verb::post,
                             "/v1/rollouts/" + std::to_string(id) + ":" + action, "{}", token_);
    return {code, nlohmann::json::parse(text, nullptr, false)};
  }

  // Stops uwbd with `sig` (SIGTERM: a clean stop; SIGKILL: no shutdown of any kind) and starts it
  // again on the same state directory and UDP port.
  void RestartUwbd(int sig = SIGTERM) {
    const uint16_t udp = uwbd_.udp;
    Terminate(&uwbd_.proc, sig);
    uwbd_ = StartUwbd(dir_, UwbdArgs({"--enroll", "auto"}), udp);
    ASSERT_NE(uwbd_.http, 0) << ReadFile(dir_ + "/uwbd.log");
  }

  nlohmann::json Rollout(int64_t id) { return GetJson(uwbd_.http, "/v1/rollouts/" + std::to_string(id), token_); }
  nlohmann::json Events(int64_t id) {
    return GetJson(uwbd_.http, "/v1/rollouts/" + std::to_string(id) + "/events?limit=5000", token_);
  }
  nlohmann::json Devices() { return GetJson(uwbd_.http, "/v1/devices", token_); }
  // The number of the rollout's boards in `state` (e.g. "BOARD_ROLLOUT_STATE_TRIAL").
  int CountBoards(const nlohmann::json& rollout, const std::string& state) {
    int n = 0;
    if (rollout.is_object() && rollout.contains("boards")) {
      for (const auto& b : rollout["boards"]) n += b["state"] == state;
    }
    return n;
  }
  // Every device reports `version` (its Hello).
  bool AllOnVersion(const std::string& version) {
    const nlohmann::json j = Devices();
    if (!j.is_object() || j["devices"].size() != size_t(kOtaBoards)) return false;
    for (const auto& dv : j["devices"]) {
      if (dv["firmware_version"] != version) return false;
    }
    return true;
  }
  double Metric(const std::string& series) { return uwb::testing::Metric(uwbd_.http, series); }
  std::string Logs() {
    const std::string u = ReadFile(dir_ + "/uwbd.log");
    return "uwbd:\n" + (u.size() > 30000 ? u.substr(u.size() - 30000) : u) + "\nsim:\n" + ReadFile(dir_ + "/sim.log");
  }
  uint16_t http_port() const { return uwbd_.http; }
  // uwbctl's --server and --token for this uwbd.
  std::string UwbctlServer() const { return "--server 127.0.0.1:" + std::to_string(grpc_) + " --token " + token_; }
  const std::string& token() const { return token_; }
  const std::string& dir() const { return dir_; }

 private:
  std::vector<std::string> UwbdArgs(std::vector<std::string> args) {
    if (grpc_ == 0) grpc_ = FreePort(SOCK_STREAM);
    args.push_back("--grpc-port");
    args.push_back(std::to_string(grpc_));
    args.push_back("--ota-release-keys");
    args.push_back(dir_ + "/release.pub");
    if (mqtt_port_ != 0) {
      args.push_back("--mqtt-url");
      args.push_back("mqtt://127.0.0.1:" + std::to_string(mqtt_port_));
    }
    args.insert(args.end(), options_.uwbd_args.begin(), options_.uwbd_args.end());
    return args;
  }

  std::string dir_;
  OtaSiteOptions options_;
  Uwbd uwbd_;
  uint16_t grpc_ = 0;  // kept across restarts
  Proc sim_;
  Proc broker_;
  Proc sub_;
  uint16_t mqtt_port_ = 0;
  std::string token_;
};

}  // namespace uwb::testing
