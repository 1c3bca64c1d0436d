#include "daemon/http/http_server.h"

#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <future>
#include <stdexcept>
#include <thread>

#include "daemon/http/http_test_client.h"

namespace uwb {
namespace {

namespace http = boost::beast::http;
using testing::TestHttpConnection;

class HttpServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    router_.Add(HttpVerb::get, "/healthz", [](const HttpRequest& req, const RouteParams&) {
      return JsonResponse(req, HttpStatus::ok, "{\"status\":\"ok\"}");
    });
    router_.Add(HttpVerb::post, "/echo", [](const HttpRequest& req, const RouteParams&) {
      HttpResponse res(HttpStatus::ok, req.version());
      res.body() = req.body();
      return res;
    });
    router_.Add(HttpVerb::get, "/devices/{id}/config/{rev}", [](const HttpRequest& req, const RouteParams& p) {
      return JsonResponse(req, HttpStatus::ok,
                          "{\"id\":" + JsonQuote(p.Get("id")) + ",\"rev\":" + JsonQuote(p.Get("rev")) + "}");
    });
    router_.Add(HttpVerb::put, "/devices/{id}/config/{rev}", [](const HttpRequest& req, const RouteParams&) {
      return JsonResponse(req, HttpStatus::no_content, "");
    });
    router_.Add(HttpVerb::get, "/boom", [](const HttpRequest&, const RouteParams&) -> HttpResponse {
      throw std::runtime_error("kaboom \"x\"");
    });
    router_.AddUpgrade("/stream", [](HttpUpgradeStream upgraded, HttpRequest, const RouteParams&) {
      auto& stream = std::get<HttpPlainStream>(upgraded);
      const std::string raw = "HTTP/1.1 101 Switching Protocols\r\nUpgrade: test\r\nConnection: Upgrade\r\n\r\nhello";
      boost::beast::error_code ec;
      boost::asio::write(stream.socket(), boost::asio::buffer(raw), ec);
      stream.socket().shutdown(boost::asio::ip::tcp::socket::shutdown_both, ec);
    });
  }

  void StartServer(HttpServerOptions options) {
    options.port = 0;
    server_ = std::make_unique<HttpServer>(io_, &router_, options);
    std::string error;
    ASSERT_TRUE(server_->Start(&error)) << error;
    thread_ = std::thread([this] { io_.run(); });
  }

  void StopServer() {
    if (!server_) return;
    std::promise<void> done;
    boost::asio::post(io_, [&] {
      server_->Stop();
      done.set_value();
    });
    done.get_future().wait();
  }

  void TearDown() override {
    StopServer();
    work_.reset();
    if (thread_.joinable()) thread_.join();
    server_.reset();
  }

  uint16_t port() const { return server_->port(); }

  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work_ =
      boost::asio::make_work_guard(io_);
  HttpRouter router_;
  std::unique_ptr<HttpServer> server_;
  std::thread thread_;
};

TEST_F(HttpServerTest, HealthzAndKeepAlive) {
  StartServer({});
  ASSERT_NE(port(), 0);
  TestHttpConnection c("127.0.0.1", port());
  for (int i = 0; i < 3; ++i) {
    auto res = c.Request(http::verb::get, "/healthz?verbose=1");
    EXPECT_EQ(res.result(), HttpStatus::ok);
    EXPECT_EQ(res.body(), "{\"status\":\"ok\"}");
    EXPECT_EQ(res[http::field::content_type], "application/json");
    EXPECT_TRUE(res.keep_alive());
  }
  EXPECT_EQ(server_->connection_count(), 1u);  // all three on one connection
  auto last = c.Request(http::verb::post, "/echo", "abc", /*keep_alive=*/false);
  EXPECT_EQ(last.body(), "abc");
  EXPECT_FALSE(last.keep_alive());
  EXPECT_TRUE(c.ServerClosed());
}

TEST_F(HttpServerTest, NotFoundAndMethodNotAllowedAreJson) {
  StartServer({});
  TestHttpConnection c("127.0.0.1", port());
  auto nf = c.Request(http::verb::get, "/nope");
  EXPECT_EQ(nf.result(), HttpStatus::not_found);
  EXPECT_EQ(nf.body(), "{\"error\":{\"code\":404,\"message\":\"no such resource\"}}");
  auto trailing = c.Request(http::verb::get, "/healthz/");
  EXPECT_EQ(trailing.result(), HttpStatus::not_found);
  auto mna = c.Request(http::verb::delete_, "/devices/9/config/2");
  EXPECT_EQ(mna.result(), HttpStatus::method_not_allowed);
  EXPECT_EQ(mna[http::field::allow], "GET, PUT");
  EXPECT_EQ(mna.body(), "{\"error\":{\"code\":405,\"message\":\"method not allowed\"}}");
  auto ok = c.Request(http::verb::get, "/devices/ab%20c/config/17");  // connection still usable
  EXPECT_EQ(ok.body(), "{\"id\":\"ab%20c\",\"rev\":\"17\"}");
}

TEST_F(HttpServerTest, OversizeBodyGets413AndClose) {
  HttpServerOptions o;
  o.max_body_bytes = 1000;
  StartServer(o);
  TestHttpConnection c("127.0.0.1", port());
  auto small = c.Request(http::verb::post, "/echo", std::string(1000, 'x'));
  EXPECT_EQ(small.result(), HttpStatus::ok);
  c.WriteRaw("POST /echo HTTP/1.1\r\nHost: x\r\nContent-Length: 1001\r\n\r\n");
  auto big = c.Read();
  EXPECT_EQ(big.result(), HttpStatus::payload_too_large);
  EXPECT_EQ(big.body(), "{\"error\":{\"code\":413,\"message\":\"request body too large\"}}");
  EXPECT_TRUE(c.ServerClosed());
}

TEST_F(HttpServerTest, OversizeHeaderGets431) {
  HttpServerOptions o;
  o.max_header_bytes = 512;
  StartServer(o);
  TestHttpConnection c("127.0.0.1", port());
  c.WriteRaw("GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(600, 'y') + "\r\n\r\n");
  auto res = c.Read();
  EXPECT_EQ(res.result(), HttpStatus::request_header_fields_too_large);
  EXPECT_TRUE(c.ServerClosed());
}

TEST_F(HttpServerTest, MalformedRequestGets400) {
  StartServer({});
  TestHttpConnection c("127.0.0.1", port());
  c.WriteRaw("THIS IS NOT HTTP\r\n\r\n");
  auto res = c.Read();
  EXPECT_EQ(res.result(), HttpStatus::bad_request);
  EXPECT_TRUE(c.ServerClosed());
}

TEST_F(HttpServerTest, HandlerExceptionGives500) {
  StartServer({});
  auto res = testing::HttpGet("127.0.0.1", port(), "/boom");
  EXPECT_EQ(res.result(), HttpStatus::internal_server_error);
  EXPECT_EQ(res.body(), "{\"error\":{\"code\":500,\"message\":\"kaboom \\\"x\\\"\"}}");
}

TEST_F(HttpServerTest, UpgradeHandlerTakesOverConnection) {
  StartServer({});
  TestHttpConnection c("127.0.0.1", port());
  c.WriteRaw("GET /stream HTTP/1.1\r\nHost: x\r\nUpgrade: test\r\nConnection: Upgrade\r\n\r\n");
  std::string got;
  boost::beast::error_code ec;
  char buf[256];
  while (!ec) {
    const size_t n = c.socket().read_some(boost::asio::buffer(buf), ec);
    got.append(buf, n);
  }
  EXPECT_NE(got.find("101 Switching Protocols"), std::string::npos);
  EXPECT_EQ(got.substr(got.size() - 5), "hello");
}

TEST_F(HttpServerTest, StopClosesIdleConnections) {
  StartServer({});
  TestHttpConnection c("127.0.0.1", port());
  EXPECT_EQ(c.Request(http::verb::get, "/healthz").result(), HttpStatus::ok);
  StopServer();
  EXPECT_TRUE(c.ServerClosed());
  EXPECT_THROW(TestHttpConnection("127.0.0.1", port()), boost::system::system_error);
}

TEST_F(HttpServerTest, IdleTimeoutClosesConnection) {
  HttpServerOptions o;
  o.idle_timeout = std::chrono::milliseconds(100);
  StartServer(o);
  TestHttpConnection c("127.0.0.1", port());
  EXPECT_TRUE(c.ServerClosed());  // waits until the server gives up on the silent client
}

TEST_F(HttpServerTest, Ipv6Loopback) {
  HttpServerOptions o;
  o.bind_address = "::1";
  o.port = 0;
  server_ = std::make_unique<HttpServer>(io_, &router_, o);
  std::string error;
  if (!server_->Start(&error)) GTEST_SKIP() << "no IPv6 loopback here: " << error;
  thread_ = std::thread([this] { io_.run(); });
  auto res = testing::HttpGet("::1", port(), "/healthz");
  EXPECT_EQ(res.result(), HttpStatus::ok);
}

TEST(HttpServer, BindErrorsAreReported) {
  boost::asio::io_context io;
  HttpRouter router;
  HttpServerOptions o;
  o.port = 0;
  HttpServer first(io, &router, o);
  std::string error;
  ASSERT_TRUE(first.Start(&error)) << error;
  o.port = first.port();
  HttpServer second(io, &router, o);
  EXPECT_FALSE(second.Start(&error));
  EXPECT_NE(error.find("bind 127.0.0.1:" + std::to_string(o.port)), std::string::npos) << error;
  o.bind_address = "not-an-address";
  HttpServer third(io, &router, o);
  EXPECT_FALSE(third.Start(&error));
  EXPECT_NE(error.find("bad bind address"), std::string::npos) << error;
}

TEST(HttpRouter, RejectsBadPatterns) {
  HttpRouter r;
  auto h = [](const HttpRequest& req, const RouteParams&) { return JsonResponse(req, HttpStatus::ok, "{}"); };
  r.Add(HttpVerb::get, "/a", h);
  EXPECT_THROW(r.Add(HttpVerb::get, "/a", h), std::invalid_argument);
  EXPECT_THROW(r.Add(HttpVerb::get, "a", h), std::invalid_argument);
  EXPECT_EQ(r.Find(HttpVerb::get, "/a").kind, HttpRouter::MatchKind::kFound);
  EXPECT_EQ(r.Find(HttpVerb::get, "*").kind, HttpRouter::MatchKind::kNotFound);
  EXPECT_EQ(JsonQuote("a\x01\tb"), "\"a\\u0001\\tb\"");
}

}  // namespace
}  // namespace uwb
