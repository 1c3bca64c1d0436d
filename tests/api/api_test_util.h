// Helpers of the API tests: a real uwbd process on free loopback ports with a temporary state dir
// (optionally with uwbsim boards), REST requests with a bearer token, and a WebSocket client.
// Test-only; every call blocks.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace uwb::testing {

namespace http = boost::beast::http;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

inline uint16_t FreePort(int type) {
  const int fd = ::socket(AF_INET, type, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// A child process with stdout+stderr captured.
class Child {
 public:
  Child(const std::string& bin, const std::vector<std::string>& args) {
    int fds[2];
    EXPECT_EQ(::pipe2(fds, O_CLOEXEC), 0);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[1], 1);
      ::dup2(fds[1], 2);
      ::unsetenv("NOTIFY_SOCKET");
      ::unsetenv("WATCHDOG_USEC");
      std::vector<std::string> copy = args;
      std::string b = bin;
      std::vector<char*> argv{b.data()};
      for (auto& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(b.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    fd_ = fds[0];
  }
  ~Child() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::close(fd_);
  }
  bool WaitForOutput(const std::string& needle, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (out_.find(needle) == std::string::npos) {
      if (Clock::now() >= deadline || eof_) return out_.find(needle) != std::string::npos;
      ReadSome(50);
    }
    return true;
  }
  int Stop(int sig = SIGTERM) {
    ::kill(pid_, sig);
    for (int i = 0; i < 1000; ++i) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        while (ReadSome(0)) {
        }
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      ReadSome(10);
    }
    return -1;
  }
  const std::string& output() {
    while (ReadSome(0)) {
    }
    return out_;
  }

 private:
  bool ReadSome(int wait_ms) {
    if (eof_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(wait_ms));
      return false;
    }
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, wait_ms) <= 0) return false;
    char buf[4096];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n <= 0) {
      eof_ = true;
      return false;
    }
    out_.append(buf, static_cast<size_t>(n));
    return true;
  }
  pid_t pid_ = -1;
  int fd_ = -1;
  bool exited_ = false, eof_ = false;
  std::string out_;
};

struct Reply {
  unsigned status = 0;
  std::string body;
  Json json;  // parsed body (null if not JSON)
};

// One uwbd with a temporary state dir on free ports; Start() may be called again after Stop().
class UwbdSite {
 public:
  explicit UwbdSite(std::string extra_config = "") : extra_(std::move(extra_config)) {
    char tmpl[] = "/tmp/uwb_api_test_XXXXXX";
    dir_ = ::mkdtemp(tmpl);
    http_port_ = FreePort(SOCK_STREAM);
    grpc_port_ = FreePort(SOCK_STREAM);
    udp_port_ = FreePort(SOCK_DGRAM);
  }
  ~UwbdSite() {
    uwbd_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  void Start() {
    std::ofstream(dir_ + "/uwbd.toml") << "state_dir = \"" << dir_ << "/state\"\nhttp_port = " << http_port_
                                       << "\ngrpc_port = " << grpc_port_ << "\nudp_port = " << udp_port_
                                       << "\nlog_level = \"info\"\n"
                                       << extra_;
    uwbd_ = std::make_unique<Child>(UWBD_BINARY, std::vector<std::string>{"--config", dir_ + "/uwbd.toml"});
    ASSERT_TRUE(uwbd_->WaitForOutput("ready in", std::chrono::seconds(30))) << uwbd_->output();
    std::ifstream in(dir_ + "/state/admin.token");
    std::getline(in, admin_token_);
    ASSERT_FALSE(admin_token_.empty());
  }
  int Stop(int sig = SIGTERM) { return uwbd_ ? uwbd_->Stop(sig) : -1; }

  Reply Http(http::verb verb, const std::string& target, const std::string& body = "",
             const std::string& token = "") const {
    boost::asio::io_context io;
    boost::asio::ip::tcp::socket s(io);
    s.connect({boost::asio::ip::make_address("127.0.0.1"), http_port_});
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
    Reply r;
    r.status = res.result_int();
    r.body = res.body();
    r.json = Json::parse(r.body, nullptr, false);
    if (r.json.is_discarded()) r.json = nullptr;
    return r;
  }
  Reply Get(const std::string& t, const std::string& token) const { return Http(http::verb::get, t, "", token); }
  Reply Admin(http::verb v, const std::string& t, const std::string& body = "") const {
    return Http(v, t, body, admin_token_);
  }
  // A token of `role` ("TOKEN_ROLE_VIEWER", ...) made with the admin token.
  std::string MakeToken(const std::string& role) const {
    Reply r = Admin(http::verb::post, "/v1/tokens", R"({"name":"test","role":")" + role + "\"}");
    EXPECT_EQ(r.status, 200u) << r.body;
    return r.json.is_object() ? r.json.value("secret", "") : "";
  }

  const std::string& dir() const { return dir_; }
  std::string state_dir() const { return dir_ + "/state"; }
  uint16_t http_port() const { return http_port_; }
  uint16_t grpc_port() const { return grpc_port_; }
  uint16_t udp_port() const { return udp_port_; }
  const std::string& admin_token() const { return admin_token_; }
  Child& process() { return *uwbd_; }

 private:
  std::string extra_;
  std::string dir_;
  uint16_t http_port_ = 0, grpc_port_ = 0, udp_port_ = 0;
  std::string admin_token_;
  std::unique_ptr<Child> uwbd_;
};

// Status of a WebSocket upgrade request answered with a plain HTTP response (a refused upgrade),
// and its body in *body.
inline unsigned RefusedUpgradeStatus(uint16_t port, const std::string& target, const std::string& token,
                                     std::string* body) {
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  s.connect({boost::asio::ip::make_address("127.0.0.1"), port});
  http::request<http::string_body> req(http::verb::get, target, 11);
  req.set(http::field::host, "localhost");
  req.set(http::field::connection, "Upgrade");
  req.set(http::field::upgrade, "websocket");
  req.set(http::field::sec_websocket_version, "13");
  req.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
  if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  http::write(s, req);
  boost::beast::flat_buffer buf;
  http::response<http::string_body> res;
  boost::beast::error_code ec;
  http::read(s, buf, res, ec);
  if (ec) return 0;
  *body = res.body();
  return res.result_int();
}

// A blocking WebSocket client of uwbd's HTTP port.
class WsClient {
 public:
  // Handshake on `target`; *status gets the HTTP status of the handshake response (101 on success).
  WsClient(uint16_t port, const std::string& target, const std::string& token, unsigned* status) : ws_(io_) {
    ws_.next_layer().connect({boost::asio::ip::make_address("127.0.0.1"), port});
    ws_.set_option(boost::beast::websocket::stream_base::decorator([token](boost::beast::websocket::request_type& r) {
      if (!token.empty()) r.set(http::field::authorization, "Bearer " + token);
    }));
    boost::beast::websocket::response_type res;
    boost::beast::error_code ec;
    ws_.handshake(res, "localhost", target, ec);
    *status = res.result_int();
    ok_ = !ec;
  }
  bool ok() const { return ok_; }
  // The next text message, or "" on close/error. Blocks.
  std::string Read() {
    boost::beast::flat_buffer buf;
    boost::beast::error_code ec;
    ws_.read(buf, ec);
    if (ec) {
      closed_reason_ = std::string(ws_.reason().reason.c_str());
      return "";
    }
    return boost::beast::buffers_to_string(buf.data());
  }
  void Close() {
    boost::beast::error_code ec;
    ws_.close(boost::beast::websocket::close_code::normal, ec);
  }
  // Drops the TCP connection without a close frame.
  void Abort() {
    boost::beast::error_code ec;
    ws_.next_layer().close(ec);
  }
  const std::string& closed_reason() const { return closed_reason_; }

 private:
  boost::asio::io_context io_;
  boost::beast::websocket::stream<boost::asio::ip::tcp::socket> ws_;
  bool ok_ = false;
  std::string closed_reason_;
};

}  // namespace uwb::testing
