// Bench support for the MQTT numbers (issue 16): a mosquitto broker on a free loopback port
// (/usr/sbin/mosquitto, config in a temp dir), and a libmosquitto consumer that records
// now - t_ns of each native position message (CLOCK_REALTIME, ms) and, per message, topic, t_ns and
// arrival time (for per-leg latency). Bench-only; not thread-safe
// except the consumer's counters.
#pragma once

#include <arpa/inet.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

extern char** environ;

namespace uwb::bench {

inline int64_t MqttRealtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

class BenchBroker {
 public:
  // False if mosquitto could not be started.
  bool Start() {
    char tmpl[] = "/tmp/uwb_mqtt_bench_XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) return false;
    dir_ = tmpl;
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    port_ = ntohs(a.sin_port);
    const std::string conf = dir_ + "/mosquitto.conf";
    std::ofstream(conf) << "persistence false\nlistener " << port_ << " 127.0.0.1\nallow_anonymous true\n"
                        << "max_queued_messages 100000\nset_tcp_nodelay true\nlog_dest none\n"
                        << (::geteuid() == 0 ? "user root\n" : "");
    const char* argv[] = {"/usr/sbin/mosquitto", "-c", conf.c_str(), nullptr};
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    return true;
  }
  ~BenchBroker() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
    if (!dir_.empty()) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
    }
  }
  uint16_t port() const { return port_; }
  pid_t pid() const { return pid_; }

 private:
  std::string dir_;
  uint16_t port_ = 0;
  pid_t pid_ = 0;
};

class BenchConsumer {
 public:
  // Subscribes to `topic` on 127.0.0.1:port; false if it cannot connect.
  bool Start(uint16_t port, const std::string& topic) {
    mosquitto_lib_init();
    mosq_ = mosquitto_new(nullptr, true, this);
    mosquitto_int_option(mosq_, MOSQ_OPT_TCP_NODELAY, 1);
    mosquitto_message_callback_set(mosq_, [](struct mosquitto*, void* obj, const struct mosquitto_message* m) {
      static_cast<BenchConsumer*>(obj)->OnMessage(m);
    });
    if (mosquitto_connect(mosq_, "127.0.0.1", port, 30) != MOSQ_ERR_SUCCESS) return false;
    mosquitto_subscribe(mosq_, nullptr, topic.c_str(), 0);
    return mosquitto_loop_start(mosq_) == MOSQ_ERR_SUCCESS;
  }
  ~BenchConsumer() {
    if (mosq_ != nullptr) {
      mosquitto_disconnect(mosq_);
      mosquitto_loop_stop(mosq_, true);
      mosquitto_destroy(mosq_);
    }
  }
  uint64_t received() const { return received_.load(); }
  void Record(bool on) { record_ = on; }
  std::vector<double> Latencies() {
    std::lock_guard<std::mutex> lock(mu_);
    return latencies_ms_;
  }
  // While recording: each message's topic, t_ns and CLOCK_REALTIME ns of its on_message.
  struct Seen {
    std::string topic;
    int64_t t_ns = 0;
    int64_t at_ns = 0;
  };
  std::vector<Seen> SeenMessages() {
    std::lock_guard<std::mutex> lock(mu_);
    return seen_;
  }
  void ClearLatencies() {
    std::lock_guard<std::mutex> lock(mu_);
    latencies_ms_.clear();
    seen_.clear();
  }

 private:
  void OnMessage(const struct mosquitto_message* m) {
    received_.fetch_add(1);
    if (!record_.load()) return;
    const int64_t now = MqttRealtimeNs();
    // Only "t_ns":"<digits>" is read (no full JSON parse): the consumer's own cost per message would
    // otherwise queue the messages behind it and count as delivery latency.
    const std::string_view payload(static_cast<const char*>(m->payload), static_cast<size_t>(m->payloadlen));
    constexpr std::string_view kKey = "\"t_ns\":\"";
    const size_t at = payload.find(kKey);
    if (at == std::string_view::npos) return;
    int64_t t = 0;
    for (size_t i = at + kKey.size(); i < payload.size() && payload[i] >= '0' && payload[i] <= '9'; ++i) {
      t = t * 10 + (payload[i] - '0');
    }
    std::lock_guard<std::mutex> lock(mu_);
    latencies_ms_.push_back(static_cast<double>(now - t) / 1e6);
    seen_.push_back({m->topic, t, now});
  }

  struct mosquitto* mosq_ = nullptr;
  std::atomic<uint64_t> received_{0};
  std::atomic<bool> record_{false};
  std::mutex mu_;
  std::vector<double> latencies_ms_;
  std::vector<Seen> seen_;
};

inline double MqttPct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

}  // namespace uwb::bench
