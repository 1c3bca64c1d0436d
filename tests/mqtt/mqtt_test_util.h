// Helpers of the MQTT process tests: a real mosquitto broker on free loopback ports with its config
// in a temporary directory (optionally a TLS listener with a CA and server certificate made by the
// openssl CLI, optionally a password file made by mosquitto_passwd), a consumer that is the
// mosquitto_sub CLI (not our code), and uwbd + uwbsim as tests/api/api_live_test.cpp runs them.
// Test-only; every call blocks.
#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "tests/api/api_test_util.h"

namespace uwb::testing {

const std::string kMqttScenario = std::string(UWB_SCENARIO_DIR) + "/paper-room.toml";
constexpr auto kMqttFirstMessage = std::chrono::seconds(90);  // failure bound: enrol + config + first fix

inline bool Run(const std::string& cmd) { return std::system(cmd.c_str()) == 0; }

// mosquitto on 127.0.0.1:port() (anonymous unless a password file is set) and, with EnableTls(),
// a TLS listener on tls_port() with a server certificate for "localhost" signed by ca_file().
class Broker {
 public:
  Broker() : port_(FreePort(SOCK_STREAM)) {}
  ~Broker() { Kill(); }
  void EnableTls() {
    tls_port_ = FreePort(SOCK_STREAM);
    const std::string d = dir_.path();
    const std::string log = " >>" + d + "/openssl.log 2>&1";
    ASSERT_TRUE(Run("openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2 -subj "
                    "/CN=uwb-test-ca -keyout " + d + "/ca.key -out " + d + "/ca.pem" + log));
    ASSERT_TRUE(Run("openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj /CN=localhost "
                    "-keyout " + d + "/server.key -out " + d + "/server.csr" + log));
    std::ofstream(d + "/san.ext") << "subjectAltName=DNS:localhost,IP:127.0.0.1\n";
    ASSERT_TRUE(Run("openssl x509 -req -in " + d + "/server.csr -CA " + d + "/ca.pem -CAkey " + d +
                    "/ca.key -CAcreateserial -days 2 -extfile " + d + "/san.ext -out " + d + "/server.pem" + log))
        << d;
  }
  // Only user/password may connect (mosquitto_passwd -b).
  void RequirePassword(const std::string& user, const std::string& password) {
    ASSERT_TRUE(Run("mosquitto_passwd -c -b " + dir_.path() + "/passwd " + user + " " + password + " >" +
                    dir_.path() + "/passwd.log 2>&1"));
    ::chmod((dir_.path() + "/passwd").c_str(), 0600);
    password_ = true;
  }
  void Start() {
    std::ofstream conf(dir_.path() + "/mosquitto.conf");
    conf << "persistence false\nlog_dest stderr\nlog_type error\nlog_type warning\nlog_type notice\n"
         << "log_type information\nper_listener_settings false\n";
    // As root, mosquitto would drop to the "mosquitto" user, which cannot read this 0700 directory.
    if (::geteuid() == 0) conf << "user root\n";
    conf << (password_ ? "allow_anonymous false\npassword_file " + dir_.path() + "/passwd\n" : "allow_anonymous true\n");
    conf << "listener " << port_ << " 127.0.0.1\n";
    if (tls_port_ != 0) {
      conf << "listener " << tls_port_ << " 127.0.0.1\ncafile " << ca_file() << "\ncertfile " << dir_.path()
           << "/server.pem\nkeyfile " << dir_.path() << "/server.key\n";
    }
    conf.close();
    proc_ = std::make_unique<ChildProcess>("/usr/sbin/mosquitto", std::vector<std::string>{"-c", dir_.path() + "/mosquitto.conf"});
    ASSERT_TRUE(proc_->WaitForOutput("running", std::chrono::seconds(10))) << proc_->output();
  }
  void Kill() {
    if (proc_ && !proc_->exited()) proc_->Stop(SIGKILL, std::chrono::seconds(5));
  }
  uint16_t port() const { return port_; }
  uint16_t tls_port() const { return tls_port_; }
  std::string ca_file() const { return dir_.path() + "/ca.pem"; }
  std::string url() const { return "mqtt://127.0.0.1:" + std::to_string(port_); }
  const std::string& dir() const { return dir_.path(); }
  std::string output() { return proc_ ? proc_->output() : ""; }

 private:
  TempDir dir_{"uwb_mqtt_broker"};
  uint16_t port_;
  uint16_t tls_port_ = 0;
  bool password_ = false;
  std::unique_ptr<ChildProcess> proc_;
};

struct MqttMessage {
  bool retained = false;
  std::string topic;
  std::string payload;
  nlohmann::json json;  // null if the payload is not JSON
};

// mosquitto_sub on `topics`; every message as "<retain>|<topic>|<payload>" (one line each).
class Consumer {
 public:
  Consumer(const Broker& b, const std::vector<std::string>& topics, std::vector<std::string> extra = {}) {
    std::vector<std::string> args{"-h", "127.0.0.1", "-p", std::to_string(b.port()), "-F", "%r|%t|%p", "-i",
                                  "test-consumer-" + std::to_string(::getpid()) + "-" + std::to_string(++count_)};
    for (const auto& t : topics) {
      args.push_back("-t");
      args.push_back(t);
    }
    for (auto& e : extra) args.push_back(std::move(e));
    proc_ = std::make_unique<ChildProcess>("/usr/bin/mosquitto_sub", args);
  }
  // All complete lines received so far, parsed.
  std::vector<MqttMessage> Messages() {
    std::vector<MqttMessage> out;
    std::istringstream in(proc_->output());
    std::string line;
    const std::string& all = proc_->output();
    const bool complete_last = !all.empty() && all.back() == '\n';
    std::vector<std::string> lines;
    while (std::getline(in, line)) lines.push_back(line);
    if (!complete_last && !lines.empty()) lines.pop_back();
    for (const auto& l : lines) {
      const size_t a = l.find('|');
      const size_t b = a == std::string::npos ? a : l.find('|', a + 1);
      if (b == std::string::npos) continue;
      MqttMessage m;
      m.retained = l.substr(0, a) == "1";
      m.topic = l.substr(a + 1, b - a - 1);
      m.payload = l.substr(b + 1);
      m.json = nlohmann::json::parse(m.payload, nullptr, false);
      if (m.json.is_discarded()) m.json = nullptr;
      out.push_back(std::move(m));
    }
    return out;
  }
  // Waits for a message whose topic matches `topic_re` (and `pred`); false on timeout.
  bool WaitFor(const std::string& topic_re, std::chrono::milliseconds timeout, MqttMessage* found = nullptr,
               const std::function<bool(const MqttMessage&)>& pred = {}, size_t from = 0) {
    const std::regex re(topic_re);
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      const auto msgs = Messages();
      for (size_t i = from; i < msgs.size(); ++i) {
        if (std::regex_match(msgs[i].topic, re) && (!pred || pred(msgs[i]))) {
          if (found != nullptr) *found = msgs[i];
          return true;
        }
      }
      if (Clock::now() >= deadline || proc_->exited()) return false;
      proc_->WaitForOutput("\x01never", std::chrono::milliseconds(100));
    }
  }
  size_t size() { return Messages().size(); }
  std::string output() { return proc_->output(); }
  ChildProcess& process() { return *proc_; }

 private:
  static inline int count_ = 0;
  std::unique_ptr<ChildProcess> proc_;
};

// uwbd (enroll auto, the scenario's survey, `extra` config) and the scenario's boards in real time.
class MqttSite {
 public:
  explicit MqttSite(const std::string& extra) {
    ChildProcess survey(UWBSIM_BINARY, {"--scenario", kMqttScenario, "--write-survey", site_.dir() + "/survey.csv",
                                        "--calibrated"});
    EXPECT_EQ(survey.WaitExit(std::chrono::seconds(30)), 0) << survey.output();
    site_.AddConfig("enroll = \"auto\"\nsurvey = \"" + site_.dir() + "/survey.csv\"\n" + extra);
  }
  ~MqttSite() {
    if (sim_) sim_->Stop(SIGINT);
  }
  void Start() {
    site_.Start();
    sim_ = std::make_unique<ChildProcess>(
        UWBSIM_BINARY, std::vector<std::string>{"--scenario", kMqttScenario, "--gateway",
                                                "127.0.0.1:" + std::to_string(site_.udp_port()), "--gateway-key",
                                                site_.state_dir() + "/gateway.pub", "--calibrated", "--quiet"});
  }
  UwbdSite& site() { return site_; }
  // The mqtt section of /healthz (null if absent).
  nlohmann::json MqttHealth() {
    const Reply r = site_.Get("/healthz", "");
    return r.json.is_object() && r.json.contains("mqtt") ? r.json["mqtt"] : nlohmann::json();
  }
  // A metric's value summed over its label sets (-1 if absent).
  double Metric(const std::string& name, const std::string& labels = "") {
    const Reply r = site_.Get("/metrics", "");
    std::istringstream in(r.body);
    std::string line;
    double sum = -1;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (line.rfind(name, 0) != 0) continue;
      const std::string rest = line.substr(name.size());
      if (!rest.empty() && rest[0] != ' ' && rest[0] != '{') continue;
      if (!labels.empty() && rest.find(labels) == std::string::npos) continue;
      const double v = std::stod(rest.substr(rest.rfind(' ') + 1));
      sum = sum < 0 ? v : sum + v;
    }
    return sum;
  }

 private:
  UwbdSite site_;
  std::unique_ptr<ChildProcess> sim_;
};

inline bool WaitUntil(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (!pred()) {
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return true;
}

}  // namespace uwb::testing
