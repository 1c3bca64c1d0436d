// uwbd's API served as main.cpp wires it, for tests: an ApiComponent over a test's ApiBackend, on a
// real HTTP server on a free loopback port, with one io thread serving both (REST/JSON and the
// WebSocket routes), gRPC on a free port too. Tests only: Start() and Stop() block.
//
// Ownership: the metrics, hub and key belong to the test and must outlive this object. Thread
// safety: call Start/Stop/Rest from one test thread; the io thread runs the server.
#pragma once

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <fstream>
#include <future>
#include <memory>
#include <string>
#include <thread>

#include "daemon/api/api_component.h"
#include "daemon/app/component.h"
#include "daemon/http/http_server.h"
#include "daemon/http/http_test_client.h"

namespace uwb::testing {

class ApiTestServer {
 public:
  // state_dir: where the ApiComponent writes admin.token (the test's temporary directory).
  ApiTestServer(std::string state_dir, MetricsRegistry& metrics, PositionHub& hub, const KeyPair& key) {
    settings_.state_dir = std::move(state_dir);
    settings_.grpc_port = 0;
    ctx_ = std::make_unique<DaemonContext>(DaemonContext{io_, settings_, metrics, hub, routes_, key,
                                                         [](std::string, std::function<void()>) {},
                                                         [](std::string, std::function<std::string()>) {}});
  }
  ApiTestServer(const ApiTestServer&) = delete;
  ApiTestServer& operator=(const ApiTestServer&) = delete;
  ~ApiTestServer() { Stop(); }

  // Routes a test adds besides the API's (e.g. /healthz); before Start() only.
  HttpRouter& routes() { return routes_; }

  // Starts the API component over `backend`, reads the admin token it wrote, starts the HTTP server
  // and the io thread. An error says which part failed.
  Status Start(ApiBackend backend) {
    api_ = std::make_unique<ApiComponent>(std::move(backend));
    if (Status s = api_->Start(*ctx_); !s.ok()) return s;
    std::ifstream in(settings_.state_dir + "/admin.token");
    std::getline(in, token_);
    if (token_.empty()) return Status(StatusCode::kNotFound, "no admin token in " + settings_.state_dir + "/admin.token");
    HttpServerOptions o;
    o.port = 0;
    http_ = std::make_unique<HttpServer>(io_, &routes_, o);
    if (Status s = http_->Start(); !s.ok()) return s;
    io_thread_ = std::thread([this] { io_.run(); });
    return Status::Ok();
  }

  // Stops the HTTP server (on its thread), the API component and the io thread. Idempotent.
  void Stop() {
    if (io_thread_.joinable()) {
      std::promise<void> stopped;
      boost::asio::post(io_, [&] {
        if (http_) http_->Stop();
        stopped.set_value();
      });
      stopped.get_future().wait();
    }
    if (api_) api_->Stop();
    work_.reset();
    io_.stop();
    if (io_thread_.joinable()) io_thread_.join();
    http_.reset();
    api_.reset();
  }

  uint16_t port() const { return http_ ? http_->port() : 0; }
  uint16_t grpc_port() const { return api_ ? api_->grpc_port() : 0; }
  const std::string& token() const { return token_; }

  // One request on its own connection, with the admin token unless auth is false.
  TestResponse Rest(boost::beast::http::verb verb, const std::string& target, const std::string& body = "",
                    bool auth = true) const {
    TestHttpConnection conn("127.0.0.1", port());
    boost::beast::http::request<boost::beast::http::string_body> req(verb, target, 11);
    req.set(boost::beast::http::field::host, "localhost");
    if (auth) req.set(boost::beast::http::field::authorization, "Bearer " + token_);
    req.body() = body;
    req.prepare_payload();
    boost::beast::http::write(conn.socket(), req);
    return conn.Read();
  }

 private:
  Settings settings_;
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work_ = boost::asio::make_work_guard(io_);
  HttpRouter routes_;
  std::unique_ptr<DaemonContext> ctx_;
  std::unique_ptr<ApiComponent> api_;
  std::unique_ptr<HttpServer> http_;
  std::thread io_thread_;
  std::string token_;
};

}  // namespace uwb::testing
