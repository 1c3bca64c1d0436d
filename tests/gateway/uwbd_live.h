// The live-process harness of the uwbd integration tests (gateway_integration_test,
// provision_e2e_test): spawn uwbd / uwbsim with their output in a log file, wait for uwbd's
// "ready", talk REST to it with the admin token, poll for a condition. Needs UWBD_BIN defined.
// Test-only; every call blocks the calling thread. Not thread-safe.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace uwb::testing {

using nlohmann::json;

inline std::string ReadFile(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Proc {
  pid_t pid = -1;
  std::string log;
};

inline Proc Spawn(const std::vector<std::string>& args, const std::string& log) {
  Proc p;
  p.log = log;
  p.pid = ::fork();
  if (p.pid == 0) {
    FILE* f = std::fopen(log.c_str(), "a");
    ::dup2(fileno(f), 1);
    ::dup2(fileno(f), 2);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return p;
}

inline int Terminate(Proc* p, int sig = SIGTERM) {
  if (p->pid <= 0) return -1;
  ::kill(p->pid, sig);
  int status = 0;
  ::waitpid(p->pid, &status, 0);
  p->pid = -1;
  return status;
}

struct Uwbd {
  Proc proc;
  uint16_t udp = 0;
  uint16_t http = 0;
};

// Starts uwbd and waits for "ready"; ports from its log.
inline Uwbd StartUwbd(const std::string& dir, std::vector<std::string> extra, uint16_t udp_port = 0) {
  std::vector<std::string> args{UWBD_BIN, "--state-dir", dir + "/state", "--udp-port", std::to_string(udp_port),
                                "--http-port", "0"};
  args.insert(args.end(), extra.begin(), extra.end());
  Uwbd u;
  const std::string log = dir + "/uwbd.log";
  const size_t before = std::filesystem::exists(log) ? ReadFile(log).size() : 0;
  u.proc = Spawn(args, log);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    const std::string text = ReadFile(log).substr(before);
    std::smatch m;
    if (text.find("ready in") != std::string::npos) {
      if (std::regex_search(text, m, std::regex("udp listening on \\S+ port (\\d+)"))) u.udp = uint16_t(std::stoi(m[1]));
      if (std::regex_search(text, m, std::regex("http listening on [^:]+:(\\d+)"))) u.http = uint16_t(std::stoi(m[1]));
      return u;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ADD_FAILURE() << "uwbd did not become ready:\n" << ReadFile(log);
  return u;
}

// One request with `Authorization: Bearer <token>` (none when empty) on a fresh connection.
inline std::pair<int, std::string> Http(uint16_t port, boost::beast::http::verb verb, const std::string& target,
                                 const std::string& body = "", const std::string& token = "") {
  namespace http = boost::beast::http;
  try {
    boost::asio::io_context io;
    boost::asio::ip::tcp::socket s(io);
    s.connect({boost::asio::ip::make_address("127.0.0.1"), port});
    http::request<http::string_body> req(verb, target, 11);
    req.set(http::field::host, "localhost");
    if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
    if (!body.empty()) req.set(http::field::content_type, "application/json");
    req.body() = body;
    req.prepare_payload();
    http::write(s, req);
    boost::beast::flat_buffer buf;
    http::response<http::string_body> res;
    http::read(s, buf, res);
    return {int(res.result_int()), res.body()};
  } catch (const std::exception& e) {
    return {0, e.what()};
  }
}

// The admin token of the state dir `dir`/state.
inline std::string AdminToken(const std::string& dir) {
  std::string t = ReadFile(dir + "/state/admin.token");
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
  return t;
}

inline json GetJson(uint16_t port, const std::string& target, const std::string& token) {
  auto [code, body] = Http(port, boost::beast::http::verb::get, target, "", token);
  if (code != 200) return json();
  return json::parse(body, nullptr, false);
}

// int64/uint64 members are JSON strings in the proto JSON mapping.
inline int64_t Int(const json& v) { return v.is_string() ? std::stoll(v.get<std::string>()) : v.get<int64_t>(); }

inline double Metric(uint16_t port, const std::string& series) {
  auto [code, body] = Http(port, boost::beast::http::verb::get, "/metrics");
  std::istringstream in(body);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  }
  return -1;
}

template <typename F>
inline bool WaitFor(F&& cond, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return cond();
}

}  // namespace uwb::testing
