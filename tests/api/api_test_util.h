// Helpers of the API tests: a real uwbd process on free loopback ports with a temporary state dir
// (optionally HTTPS + gRPC TLS with a self-signed certificate), REST requests with a bearer token,
// a WebSocket client (ws or wss). Test-only; every call blocks.
#pragma once

#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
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

#include "tests/support/process_util.h"
#include "tests/support/tls_cert.h"

namespace uwb::testing {

namespace http = boost::beast::http;
namespace ssl = boost::asio::ssl;
using Json = nlohmann::json;

// A client TLS context trusting only `ca_file` and checking the name "localhost".
inline std::unique_ptr<boost::asio::ssl::context> ClientTls(const std::string& ca_file) {
  auto ctx = std::make_unique<boost::asio::ssl::context>(boost::asio::ssl::context::tls_client);
  ctx->load_verify_file(ca_file);
  ctx->set_verify_mode(boost::asio::ssl::verify_peer);
  return ctx;
}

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
  // Appends TOML lines to the config (call before Start()).
  void AddConfig(const std::string& toml) { extra_ += toml; }
  // Serves HTTPS and gRPC TLS with a fresh self-signed certificate (call before Start()).
  void EnableTls() {
    ASSERT_TRUE(MakeSelfSignedCert(dir_, &cert_, &key_)) << "openssl failed; see " << dir_ << "/openssl.log";
    extra_ += "http_tls_cert = \"" + cert_ + "\"\nhttp_tls_key = \"" + key_ + "\"\napi_tls_cert = \"" + cert_ +
              "\"\napi_tls_key = \"" + key_ + "\"\n";
  }
  // A free port found by FreePort() can be taken by another process (another test's connection)
  // before uwbd binds it: then uwbd exits with "Address already in use" and Start() tries again on
  // new ports (up to 5 times). Any other start-up failure fails the test at once.
  void Start() {
    for (int attempt = 0;; ++attempt) {
      std::ofstream(dir_ + "/uwbd.toml") << "state_dir = \"" << dir_ << "/state\"\nhttp_port = " << http_port_
                                         << "\ngrpc_port = " << grpc_port_ << "\nudp_port = " << udp_port_
                                         << "\nlog_level = \"info\"\n"
                                         << extra_;
      uwbd_ = std::make_unique<ChildProcess>(UWBD_BINARY, std::vector<std::string>{"--config", dir_ + "/uwbd.toml"});
      if (uwbd_->WaitForOutput("ready in", std::chrono::seconds(30))) break;
      if (attempt < 4 && uwbd_->output().find("Address already in use") != std::string::npos) {
        uwbd_->WaitExit(std::chrono::seconds(5));
        http_port_ = FreePort(SOCK_STREAM);
        grpc_port_ = FreePort(SOCK_STREAM);
        udp_port_ = FreePort(SOCK_DGRAM);
        continue;
      }
      FAIL() << uwbd_->output();
    }
    std::ifstream in(dir_ + "/state/admin.token");
    std::getline(in, admin_token_);
    ASSERT_FALSE(admin_token_.empty());
  }
  int Stop(int sig = SIGTERM) { return uwbd_ ? uwbd_->Stop(sig, std::chrono::seconds(10)) : -1; }

  // One request on a fresh connection (HTTPS after EnableTls()).
  Reply Http(http::verb verb, const std::string& target, const std::string& body = "",
             const std::string& token = "") const {
    boost::asio::io_context io;
    if (!cert_.empty()) {
      auto tls = ClientTls(cert_);
      boost::beast::ssl_stream<boost::asio::ip::tcp::socket> s(io, *tls);
      s.set_verify_callback(ssl::host_name_verification("localhost"));
      SSL_set_tlsext_host_name(s.native_handle(), "localhost");
      boost::beast::get_lowest_layer(s).connect({boost::asio::ip::make_address("127.0.0.1"), http_port_});
      s.handshake(ssl::stream_base::client);
      return Exchange(s, verb, target, body, token);
    }
    boost::asio::ip::tcp::socket s(io);
    s.connect({boost::asio::ip::make_address("127.0.0.1"), http_port_});
    return Exchange(s, verb, target, body, token);
  }
  template <typename Stream>
  static Reply Exchange(Stream& s, http::verb verb, const std::string& target, const std::string& body,
                        const std::string& token) {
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
  const std::string& cert_file() const { return cert_; }  // "" without TLS
  ChildProcess& process() { return *uwbd_; }

 private:
  std::string cert_, key_;
  std::string extra_;
  std::string dir_;
  uint16_t http_port_ = 0, grpc_port_ = 0, udp_port_ = 0;
  std::string admin_token_;
  std::unique_ptr<ChildProcess> uwbd_;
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

// A blocking WebSocket client of uwbd's HTTP port; wss when `ca_file` is given (trusted root).
class WsClient {
 public:
  // Handshake on `target`; *status gets the HTTP status of the handshake response (101 on success).
  WsClient(uint16_t port, const std::string& target, const std::string& token, unsigned* status,
           const std::string& ca_file = "") {
    const boost::asio::ip::tcp::endpoint ep(boost::asio::ip::make_address("127.0.0.1"), port);
    auto decorate = [token] {
      return boost::beast::websocket::stream_base::decorator([token](boost::beast::websocket::request_type& r) {
        if (!token.empty()) r.set(http::field::authorization, "Bearer " + token);
      });
    };
    boost::beast::websocket::response_type res;
    boost::beast::error_code ec;
    if (!ca_file.empty()) {
      tls_ctx_ = ClientTls(ca_file);
      wss_ = std::make_unique<Wss>(io_, *tls_ctx_);
      wss_->next_layer().set_verify_callback(ssl::host_name_verification("localhost"));
      SSL_set_tlsext_host_name(wss_->next_layer().native_handle(), "localhost");
      boost::beast::get_lowest_layer(*wss_).connect(ep);
      wss_->next_layer().handshake(ssl::stream_base::client, ec);
      if (!ec) {
        wss_->set_option(decorate());
        wss_->handshake(res, "localhost", target, ec);
      }
    } else {
      ws_ = std::make_unique<Ws>(io_);
      ws_->next_layer().connect(ep);
      ws_->set_option(decorate());
      ws_->handshake(res, "localhost", target, ec);
    }
    *status = res.result_int();
    ok_ = !ec;
  }
  bool ok() const { return ok_; }
  // The next text message, or "" on close/error or when nothing came within `limit` (a bound on
  // a broken stream, not a speed check; the connection is dropped then). Blocks.
  std::string Read(std::chrono::milliseconds limit = std::chrono::seconds(60)) {
    boost::beast::flat_buffer buf;
    boost::beast::error_code ec = boost::asio::error::would_block;
    auto done = [&](boost::beast::error_code e, size_t) { ec = e; };
    if (ws_) ws_->async_read(buf, done);
    else wss_->async_read(buf, done);
    io_.restart();
    io_.run_for(limit);
    if (ec == boost::asio::error::would_block) {
      Abort();
      io_.restart();
      io_.run();  // completes the read with an error
      closed_reason_ = "read timed out";
      return "";
    }
    if (ec) {
      closed_reason_ = std::string(ws_ ? ws_->reason().reason.c_str() : wss_->reason().reason.c_str());
      return "";
    }
    return boost::beast::buffers_to_string(buf.data());
  }
  void Close() {
    boost::beast::error_code ec;
    if (ws_) ws_->close(boost::beast::websocket::close_code::normal, ec);
    else wss_->close(boost::beast::websocket::close_code::normal, ec);
  }
  // Drops the TCP connection without a close frame.
  void Abort() {
    boost::beast::error_code ec;
    if (ws_) boost::beast::get_lowest_layer(*ws_).close(ec);
    else boost::beast::get_lowest_layer(*wss_).close(ec);
  }
  const std::string& closed_reason() const { return closed_reason_; }

 private:
  using Ws = boost::beast::websocket::stream<boost::asio::ip::tcp::socket>;
  using Wss = boost::beast::websocket::stream<boost::beast::ssl_stream<boost::asio::ip::tcp::socket>>;
  boost::asio::io_context io_;
  std::unique_ptr<ssl::context> tls_ctx_;
  std::unique_ptr<Ws> ws_;
  std::unique_ptr<Wss> wss_;
  bool ok_ = false;
  std::string closed_reason_;
};

// Open file descriptors of process `pid` (entries of /proc/<pid>/fd).
inline size_t FdCount(pid_t pid) {
  DIR* d = ::opendir(("/proc/" + std::to_string(pid) + "/fd").c_str());
  if (d == nullptr) return 0;
  size_t n = 0;
  while (const dirent* e = ::readdir(d)) {
    if (e->d_name[0] != '.') ++n;
  }
  ::closedir(d);
  return n;
}

// The number of a "Name:   1234 kB" line of /proc/<pid>/status (VmRSS in kB, Threads), or -1.
inline long ProcStatus(pid_t pid, const std::string& name) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(name + ":", 0) == 0) return std::atol(line.c_str() + name.size() + 1);
  }
  return -1;
}

// The value of an unlabelled metric in the site's /metrics, or -1.
inline double Metric(const UwbdSite& site, const std::string& name) {
  const Reply r = site.Get("/metrics", "");
  std::istringstream in(r.body);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(name + " ", 0) == 0) return std::atof(line.c_str() + name.size() + 1);
  }
  return -1;
}

// One WebSocket client session on /v1/positions:watch ending in one of four ways (kind % 4):
// close frame, TCP connection dropped, token in the query and the socket dropped unread, and the
// upgrade request sent but the connection dropped before the answer. `read_one`: read one message
// first (cases 0 and 1). False when the handshake failed.
inline bool WatchSessionCycle(const UwbdSite& site, int kind, bool read_one = false) {
  unsigned status = 0;
  switch (kind % 4) {
    case 0:
    case 1: {
      WsClient ws(site.http_port(), "/v1/positions:watch", site.admin_token(), &status);
      if (!ws.ok()) return false;
      if (read_one && ws.Read(std::chrono::seconds(30)).empty()) return false;
      if (kind % 4 == 0) ws.Close();
      else ws.Abort();
      return true;
    }
    case 2: {
      WsClient ws(site.http_port(), "/v1/positions:watch?access_token=" + site.admin_token(), "", &status);
      return ws.ok();  // the destructor drops the socket
    }
    default: {
      boost::asio::io_context io;
      boost::asio::ip::tcp::socket s(io);
      s.connect({boost::asio::ip::make_address("127.0.0.1"), site.http_port()});
      const std::string req = "GET /v1/positions:watch HTTP/1.1\r\nHost: localhost\r\nConnection: Upgrade\r\n"
                              "Upgrade: websocket\r\nSec-WebSocket-Version: 13\r\n"
                              "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nAuthorization: Bearer " +
                              site.admin_token() + "\r\n\r\n";
      boost::asio::write(s, boost::asio::buffer(req));
      s.close();
      return true;
    }
  }
}

}  // namespace uwb::testing
