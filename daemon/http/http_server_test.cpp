#include "daemon/http/http_server.h"

#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/ssl.hpp>
#include <future>
#include <poll.h>
#include <mutex>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "daemon/http/http_test_client.h"
#include "tests/support/process_util.h"
#include "tests/support/status_util.h"
#include "tests/support/tls_cert.h"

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
    // Parks the responder; the test answers later from its own thread.
    router_.AddAsync(HttpVerb::get, "/slow", [this](const HttpRequest& req, const RouteParams&, HttpResponder r) {
      std::lock_guard lock(slow_mu_);
      slow_version_ = req.version();
      slow_.push_back(std::move(r));
    });
    router_.AddAsync(HttpVerb::get, "/async-boom", [](const HttpRequest&, const RouteParams&, HttpResponder) {
      throw std::runtime_error("async kaboom");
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
    ASSERT_TRUE(testing::OkOr(server_->Start(), &error)) << error;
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
  size_t parked() {
    std::lock_guard lock(slow_mu_);
    return slow_.size();
  }
  HttpResponder TakeParked() {
    std::lock_guard lock(slow_mu_);
    HttpResponder r = std::move(slow_.front());
    slow_.erase(slow_.begin());
    return r;
  }

  HttpRouter router_;
  std::unique_ptr<HttpServer> server_;
  std::thread thread_;
  std::mutex slow_mu_;
  std::vector<HttpResponder> slow_;
  unsigned slow_version_ = 11;
};

TEST_F(HttpServerTest, AsyncRouteAnswersLaterWhileOtherConnectionsAreServed) {
  StartServer({});
  TestHttpConnection slow("127.0.0.1", port());
  auto pending = std::async(std::launch::async, [&] { return slow.Request(http::verb::get, "/slow"); });
  ASSERT_TRUE(testing::WaitUntil([&] { return parked() == 1; }, std::chrono::seconds(30)));
  // The one io thread serves another connection while /slow waits.
  TestHttpConnection other("127.0.0.1", port());
  EXPECT_EQ(other.Request(http::verb::get, "/healthz").result(), HttpStatus::ok);
  EXPECT_EQ(pending.wait_for(std::chrono::milliseconds(0)), std::future_status::timeout);
  // Answer from this (non-io) thread; a second answer to the same request is ignored.
  HttpResponder respond = TakeParked();
  HttpRequest head;
  head.version(slow_version_);
  respond(JsonResponse(head, HttpStatus::accepted, "{\"late\":true}"));
  respond(JsonResponse(head, HttpStatus::ok, "{\"twice\":true}"));
  auto res = pending.get();
  EXPECT_EQ(res.result(), HttpStatus::accepted);
  EXPECT_EQ(res.body(), "{\"late\":true}");
  // The connection goes on with its next request.
  EXPECT_EQ(slow.Request(http::verb::get, "/healthz").result(), HttpStatus::ok);
  auto boom = slow.Request(http::verb::get, "/async-boom");
  EXPECT_EQ(boom.result(), HttpStatus::internal_server_error);
  EXPECT_NE(boom.body().find("async kaboom"), std::string::npos);
}

TEST_F(HttpServerTest, HttpsServesKeepAliveAndDropsPlainHttp) {
  testing::TempDir dir("uwb_https");
  HttpServerOptions o;
  ASSERT_TRUE(testing::MakeSelfSignedCert(dir.path(), &o.tls_cert_file, &o.tls_key_file));
  o.idle_timeout = std::chrono::milliseconds(2000);
  StartServer(o);
  EXPECT_TRUE(server_->tls());
  boost::asio::io_context io;
  boost::asio::ssl::context ctx(boost::asio::ssl::context::tls_client);
  ctx.load_verify_file(o.tls_cert_file);
  ctx.set_verify_mode(boost::asio::ssl::verify_peer);
  boost::beast::ssl_stream<boost::asio::ip::tcp::socket> s(io, ctx);
  s.set_verify_callback(boost::asio::ssl::host_name_verification("localhost"));
  boost::beast::get_lowest_layer(s).connect({boost::asio::ip::make_address("127.0.0.1"), port()});
  s.handshake(boost::asio::ssl::stream_base::client);
  for (int i = 0; i < 2; ++i) {
    HttpRequest req(http::verb::post, "/echo", 11);
    req.set(http::field::host, "localhost");
    req.body() = "tls " + std::to_string(i);
    req.prepare_payload();
    http::write(s, req);
    boost::beast::flat_buffer buf;
    HttpResponse res;
    http::read(s, buf, res);
    EXPECT_EQ(res.body(), "tls " + std::to_string(i));
  }
  EXPECT_EQ(server_->connection_count(), 1u);
  // Plain HTTP on the HTTPS port: no HTTP answer, the connection is closed.
  TestHttpConnection plain("127.0.0.1", port());
  plain.WriteRaw("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  std::string got;
  char c;
  boost::beast::error_code ec;
  while (!ec) {
    if (plain.socket().read_some(boost::asio::buffer(&c, 1), ec) == 1) got += c;
  }
  EXPECT_EQ(got.rfind("HTTP/", 0), std::string::npos) << got;
}

TEST(HttpServerTls, UnusableFilesFailStartWithTheFileAndReason) {
  testing::TempDir dir("uwb_https_bad");
  std::string cert, key;
  ASSERT_TRUE(testing::MakeSelfSignedCert(dir.path(), &cert, &key));
  boost::asio::io_context io;
  HttpRouter router;
  auto start = [&](std::string c, std::string k) {
    HttpServerOptions o;
    o.port = 0;
    o.tls_cert_file = std::move(c);
    o.tls_key_file = std::move(k);
    HttpServer server(io, &router, o);
    std::string error;
    EXPECT_FALSE(testing::OkOr(server.Start(), &error));
    return error;
  };
  EXPECT_NE(start(cert, "").find("both a certificate and a key file"), std::string::npos);
  EXPECT_NE(start(dir.path() + "/none.pem", key).find("cannot load certificate chain " + dir.path() + "/none.pem"),
            std::string::npos);
  EXPECT_NE(start(cert, cert).find("cannot load private key " + cert), std::string::npos);
}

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
  EXPECT_EQ(c.Request(http::verb::get, "/healthz").result(), HttpStatus::ok);
  EXPECT_TRUE(c.ServerClosed());  // waits until the server gives up on the silent kept-alive client
}

// True when the server closes `c` (EOF or reset) within `limit` (a failure bound).
bool ClosedWithin(TestHttpConnection& c, std::chrono::milliseconds limit) {
  pollfd p{c.socket().native_handle(), POLLIN, 0};
  return ::poll(&p, 1, static_cast<int>(limit.count())) > 0 && c.ServerClosed();
}

TEST_F(HttpServerTest, HeaderTimeoutClosesASilentNewConnection) {
  HttpServerOptions o;
  o.header_timeout = std::chrono::milliseconds(100);
  o.idle_timeout = std::chrono::seconds(60);  // not what ends it
  StartServer(o);
  TestHttpConnection c("127.0.0.1", port());
  EXPECT_TRUE(ClosedWithin(c, std::chrono::seconds(10)));
}

// A connection to the server from `source` (another loopback address, as another client host).
std::unique_ptr<TestHttpConnection> ConnectFrom(const std::string& source, uint16_t port) {
  return std::make_unique<TestHttpConnection>("127.0.0.1", port, source);
}

// Issue 9 item 7: a client trickling its header a byte at a time kept the connection for as long
// as it liked. The header deadline is fixed: the server closes it mid-header.
TEST_F(HttpServerTest, TrickledHeaderDoesNotExtendTheHeaderDeadline) {
  HttpServerOptions o;
  o.header_timeout = std::chrono::milliseconds(300);
  o.idle_timeout = std::chrono::seconds(60);
  StartServer(o);
  TestHttpConnection c("127.0.0.1", port());
  const std::string header = "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: " + std::string(500, 'a');
  bool closed = false;
  for (size_t i = 0; i < header.size() && !closed; ++i) {  // ~540 bytes x 20 ms (> 10 s) bounds a failure
    boost::beast::error_code ec;
    boost::asio::write(c.socket(), boost::asio::buffer(&header[i], 1), ec);
    closed = ec.failed();
    if (!closed) {
      pollfd p{c.socket().native_handle(), POLLIN, 0};
      closed = ::poll(&p, 1, 20) > 0;  // readable: EOF (or an error answer) from the server
    }
  }
  EXPECT_TRUE(closed);
  EXPECT_TRUE(c.ServerClosed());
}

// Issue 9 item 7: 512 half-open connections locked every other client out (closed at accept).
TEST_F(HttpServerTest, ConnectionFloodFromOneAddressIsCappedPerSource) {
  HttpServerOptions o;
  o.max_connections = 64;
  o.max_connections_per_source = 4;
  StartServer(o);
  std::vector<std::unique_ptr<TestHttpConnection>> flood;
  for (int i = 0; i < 6; ++i) flood.push_back(ConnectFrom("127.0.0.2", port()));
  ASSERT_TRUE(testing::WaitUntil([&] { return server_->connection_count() == 4; }, std::chrono::seconds(10)))
      << server_->connection_count();
  EXPECT_TRUE(flood[4]->ServerClosed());
  EXPECT_TRUE(flood[5]->ServerClosed());
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port(), "/healthz").result(), HttpStatus::ok);  // another source
  EXPECT_EQ(flood[0]->Request(http::verb::get, "/healthz").result(), HttpStatus::ok);   // the admitted ones work
  flood.clear();  // closing them frees the address's slots
  ASSERT_TRUE(testing::WaitUntil([&] { return server_->connection_count() == 0; }, std::chrono::seconds(10)));
  EXPECT_EQ(ConnectFrom("127.0.0.2", port())->Request(http::verb::get, "/healthz").result(), HttpStatus::ok);
}

TEST_F(HttpServerTest, AtTheTotalLimitTheOldestIdleConnectionMakesRoom) {
  HttpServerOptions o;
  o.max_connections = 8;
  StartServer(o);
  std::vector<std::unique_ptr<TestHttpConnection>> idle;
  for (int s = 2; s <= 5; ++s) {
    for (int i = 0; i < 2; ++i) idle.push_back(ConnectFrom("127.0.0." + std::to_string(s), port()));
  }
  ASSERT_TRUE(testing::WaitUntil([&] { return server_->connection_count() == 8; }, std::chrono::seconds(10)));
  // Full of connections that never sent a request: a new client still gets its answer...
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(testing::HttpGet("127.0.0.1", port(), "/healthz").result(), HttpStatus::ok) << i;
  }
  // ... because the oldest idle ones were closed to make room.
  EXPECT_TRUE(idle[0]->ServerClosed());
  EXPECT_TRUE(idle[1]->ServerClosed());
  EXPECT_TRUE(idle[2]->ServerClosed());
  EXPECT_LE(server_->connection_count(), 8u);
}

TEST_F(HttpServerTest, Ipv6Loopback) {
  HttpServerOptions o;
  o.bind_address = "::1";
  o.port = 0;
  server_ = std::make_unique<HttpServer>(io_, &router_, o);
  std::string error;
  if (!testing::OkOr(server_->Start(), &error)) GTEST_SKIP() << "no IPv6 loopback here: " << error;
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
  ASSERT_TRUE(testing::OkOr(first.Start(), &error)) << error;
  o.port = first.port();
  HttpServer second(io, &router, o);
  EXPECT_FALSE(testing::OkOr(second.Start(), &error));
  EXPECT_NE(error.find("bind 127.0.0.1:" + std::to_string(o.port)), std::string::npos) << error;
  o.bind_address = "not-an-address";
  HttpServer third(io, &router, o);
  EXPECT_FALSE(testing::OkOr(third.Start(), &error));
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

namespace uwb {
namespace {

namespace http = boost::beast::http;
using testing::TestHttpConnection;

// Streamed-body routes (HttpRouter::AddStreamed): the body reaches the sink in pieces, beyond the
// route's own limit (not max_body_bytes) it is 413, a refusal at the header closes the connection.
class CountingSink final : public HttpBodySink {
 public:
  CountingSink(std::shared_ptr<std::atomic<size_t>> destroyed, size_t refuse_after)
      : destroyed_(std::move(destroyed)), refuse_after_(refuse_after) {}
  ~CountingSink() override { ++*destroyed_; }
  bool Write(std::span<const uint8_t> bytes) override {
    ++pieces_;
    body_.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return body_.size() <= refuse_after_;
  }
  HttpResponse Refusal() override {
    HttpResponse r(HttpStatus::bad_request, 11);
    r.body() = "refused at " + std::to_string(body_.size());
    return r;
  }

 private:
  void Complete(std::unique_ptr<HttpBodySink> self, HttpResponder respond) override {
    // Answer from another thread, as a handler that does slow work elsewhere.
    std::thread([self = std::move(self), respond = std::move(respond), this] {
      HttpResponse r(HttpStatus::created, 11);
      r.body() = std::to_string(body_.size()) + " bytes, " + std::to_string(pieces_ > 1 ? 2 : pieces_) + "+ pieces, sum " +
                 std::to_string(std::accumulate(body_.begin(), body_.end(), 0u,
                                                [](unsigned a, char c) { return a + uint8_t(c); }));
      respond(std::move(r));
    }).detach();
  }
  std::shared_ptr<std::atomic<size_t>> destroyed_;
  size_t refuse_after_;
  size_t pieces_ = 0;
  std::string body_;
};

TEST_F(HttpServerTest, StreamedRouteTakesBodiesBeyondTheBufferedLimitInPieces) {
  auto destroyed = std::make_shared<std::atomic<size_t>>(0);
  router_.AddStreamed(HttpVerb::post, "/upload", 600 * 1024,
                      [destroyed](const HttpRequest& req, const RouteParams&, HttpResponse* refusal)
                          -> std::unique_ptr<HttpBodySink> {
                        if (req[http::field::authorization] != "Bearer ok") {
                          *refusal = JsonError(req, HttpStatus::unauthorized, "no");
                          return nullptr;
                        }
                        const bool all = req.count("X-Take-All") != 0;
                        return std::make_unique<CountingSink>(destroyed, all ? SIZE_MAX : 250 * 1024);
                      });
  HttpServerOptions o;
  o.max_body_bytes = 1000;  // buffered routes: 1000 bytes; the streamed route has its own limit
  StartServer(o);

  std::string body(200 * 1024, '\0');
  unsigned sum = 0;
  for (size_t i = 0; i < body.size(); ++i) {
    body[i] = char(i * 13);
    sum += uint8_t(body[i]);
  }
  TestHttpConnection c("127.0.0.1", port());
  c.WriteRaw("POST /upload HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ok\r\nContent-Length: " +
             std::to_string(body.size()) + "\r\n\r\n" + body);
  auto res = c.Read();
  EXPECT_EQ(res.result(), HttpStatus::created);
  EXPECT_EQ(res.body(), "204800 bytes, 2+ pieces, sum " + std::to_string(sum));
  // Kept alive: the next request on the same connection is served.
  EXPECT_EQ(c.Request(http::verb::get, "/healthz").result(), HttpStatus::ok);

  // Expect: 100-continue: the interim answer comes once the header is accepted, then the body.
  c.WriteRaw("POST /upload HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ok\r\nExpect: 100-continue\r\n"
             "Content-Length: 5\r\n\r\n");
  std::string interim(25, '\0');
  boost::asio::read(c.socket(), boost::asio::buffer(interim));
  EXPECT_EQ(interim, "HTTP/1.1 100 Continue\r\n\r\n");
  c.WriteRaw("abcde");
  auto after_continue = c.Read();
  EXPECT_EQ(after_continue.result(), HttpStatus::created);
  EXPECT_EQ(after_continue.body().substr(0, 7), "5 bytes");

  // The two finished sinks go when their answering threads end.
  for (int i = 0; i < 200 && destroyed->load() < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(destroyed->load(), 2u);
  const size_t before = 2;

  // Chunked, growing past the sink's own cap: its refusal, closed, the sink dropped.
  TestHttpConnection big("127.0.0.1", port());
  big.WriteRaw("POST /upload HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ok\r\nTransfer-Encoding: chunked\r\n\r\n");
  const std::string piece(64 * 1024, 'z');
  std::ostringstream hex;
  hex << std::hex << piece.size();
  boost::beast::error_code ec;
  for (int i = 0; i < 5 && !ec; ++i) {
    boost::asio::write(big.socket(), boost::asio::buffer(hex.str() + "\r\n" + piece + "\r\n"), ec);
  }
  // The sink refuses past 250 KiB (its Refusal), before the route's 600 KiB limit.
  auto refused = big.Read();
  EXPECT_EQ(refused.result(), HttpStatus::bad_request);
  EXPECT_NE(refused.body().find("refused at"), std::string::npos) << refused.body();
  EXPECT_TRUE(big.ServerClosed());

  TestHttpConnection over("127.0.0.1", port());
  over.WriteRaw("POST /upload HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ok\r\nContent-Length: 700000\r\n\r\n");
  auto too_large = over.Read();
  EXPECT_EQ(too_large.result(), HttpStatus::payload_too_large);
  EXPECT_TRUE(over.ServerClosed());

  TestHttpConnection denied("127.0.0.1", port());
  denied.WriteRaw("POST /upload HTTP/1.1\r\nHost: x\r\nContent-Length: 10\r\n\r\n");
  EXPECT_EQ(denied.Read().result(), HttpStatus::unauthorized);
  EXPECT_TRUE(denied.ServerClosed());
  EXPECT_EQ(destroyed->load(), before + 1);  // the refused sink (the oversize one never had one)

  // A chunked body past the route's limit with a sink that takes everything: 413.
  TestHttpConnection chunked("127.0.0.1", port());
  chunked.WriteRaw("POST /upload HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ok\r\nX-Take-All: 1\r\n"
                   "Transfer-Encoding: chunked\r\n\r\n");
  for (int i = 0; i < 10 && !ec; ++i) {
    boost::asio::write(chunked.socket(), boost::asio::buffer(hex.str() + "\r\n" + piece + "\r\n"), ec);
  }
  EXPECT_EQ(chunked.Read().result(), HttpStatus::payload_too_large);
  for (int i = 0; i < 100 && destroyed->load() < before + 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(destroyed->load(), before + 2);
}

}  // namespace
}  // namespace uwb
