// FakeOmloxHub (tests only): an HTTP/1.1 server on 127.0.0.1 that records every request and answers
// with a settable status, standing in for an external omlox hub (PUT /v2/providers/locations, as
// the omlox hub API v2 specifies it: a JSON array of Location objects). Written from the spec, not
// from daemon/omlox. With a certificate and key it speaks HTTPS only. Its own thread; the accessors
// are thread-safe.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace uwb::testing {

struct HubRequest {
  std::string method, target, authorization, content_type, body;
};

class FakeOmloxHub {
 public:
  // `port` 0: any free port. `cert_file` / `key_file` (PEM): HTTPS.
  explicit FakeOmloxHub(uint16_t port = 0, const std::string& cert_file = "", const std::string& key_file = "")
      : acceptor_(io_) {
    namespace net = boost::asio;
    if (!cert_file.empty()) {
      tls_ = std::make_unique<net::ssl::context>(net::ssl::context::tls_server);
      tls_->use_certificate_chain_file(cert_file);
      tls_->use_private_key_file(key_file, net::ssl::context::pem);
    }
    const net::ip::tcp::endpoint ep(net::ip::make_address("127.0.0.1"), port);
    acceptor_.open(ep.protocol());
    acceptor_.set_option(net::socket_base::reuse_address(true));
    acceptor_.bind(ep);
    acceptor_.listen();
    port_ = acceptor_.local_endpoint().port();
    Accept();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~FakeOmloxHub() {
    io_.stop();
    thread_.join();
  }
  FakeOmloxHub(const FakeOmloxHub&) = delete;
  FakeOmloxHub& operator=(const FakeOmloxHub&) = delete;

  uint16_t port() const { return port_; }
  void set_status(unsigned status) { status_ = status; }
  // true: "Connection: close" after every answer (the client must reconnect).
  void set_close_after_each(bool close) { close_ = close; }

  std::vector<HubRequest> requests() const {
    std::lock_guard<std::mutex> lock(mu_);
    return requests_;
  }
  size_t request_count() const {
    std::lock_guard<std::mutex> lock(mu_);
    return requests_.size();
  }
  size_t connections() const { return connections_.load(); }

 private:
  template <typename Stream>
  struct Conn {
    template <typename... Args>
    explicit Conn(Args&&... args) : stream(std::forward<Args>(args)...) {}
    Stream stream;
    boost::beast::flat_buffer buffer;
    boost::beast::http::request<boost::beast::http::string_body> req;
    boost::beast::http::response<boost::beast::http::string_body> res;
  };
  using PlainConn = Conn<boost::asio::ip::tcp::socket>;
  using TlsConn = Conn<boost::beast::ssl_stream<boost::asio::ip::tcp::socket>>;

  void Accept() {
    acceptor_.async_accept([this](boost::system::error_code ec, boost::asio::ip::tcp::socket s) {
      if (ec) return;
      ++connections_;
      if (tls_) {
        auto c = std::make_shared<TlsConn>(std::move(s), *tls_);
        c->stream.async_handshake(boost::asio::ssl::stream_base::server, [this, c](boost::system::error_code hec) {
          if (!hec) Read(c);
        });
      } else {
        Read(std::make_shared<PlainConn>(std::move(s)));
      }
      Accept();
    });
  }
  template <typename C>
  void Read(std::shared_ptr<C> c) {
    c->req = {};
    boost::beast::http::async_read(c->stream, c->buffer, c->req, [this, c](boost::system::error_code ec, size_t) {
      if (ec) return;
      namespace http = boost::beast::http;
      {
        std::lock_guard<std::mutex> lock(mu_);
        requests_.push_back({std::string(c->req.method_string()), std::string(c->req.target()),
                             std::string(c->req[http::field::authorization]),
                             std::string(c->req[http::field::content_type]), c->req.body()});
      }
      c->res = {};
      c->res.version(11);
      c->res.result(status_.load());
      c->res.keep_alive(!close_.load() && c->req.keep_alive());
      if (c->res.result_int() >= 300) {
        c->res.set(http::field::content_type, "application/json");
        c->res.body() = R"({"type":"unauthorized","code":)" + std::to_string(c->res.result_int()) + "}";
      }
      c->res.prepare_payload();
      http::async_write(c->stream, c->res, [this, c](boost::system::error_code wec, size_t) {
        if (wec) return;
        if (!c->res.keep_alive()) {
          boost::system::error_code ignored;
          boost::beast::get_lowest_layer(c->stream).shutdown(boost::asio::ip::tcp::socket::shutdown_both, ignored);
          return;
        }
        Read(c);
      });
    });
  }

  std::unique_ptr<boost::asio::ssl::context> tls_;  // before io_: outlives the connections io_ frees
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  uint16_t port_ = 0;
  std::thread thread_;
  std::atomic<unsigned> status_{204};
  std::atomic<bool> close_{false};
  std::atomic<size_t> connections_{0};
  mutable std::mutex mu_;
  std::vector<HubRequest> requests_;
};

}  // namespace uwb::testing
