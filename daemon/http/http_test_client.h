// Blocking HTTP/1.1 client helpers for tests (uwbd's own tests and later API tests). Not for
// production code: every call blocks the calling thread.
#pragma once

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cstdint>
#include <string>

namespace uwb::testing {

using TestResponse = boost::beast::http::response<boost::beast::http::string_body>;

// One connection to host:port (a literal address), for several requests (keep-alive).
class TestHttpConnection {
 public:
  // `source`: the local address to connect from (e.g. "127.0.0.2", another loopback client); "": any.
  TestHttpConnection(const std::string& host, uint16_t port, const std::string& source = "") : socket_(io_) {
    const auto address = boost::asio::ip::make_address(host);
    if (!source.empty()) {
      socket_.open(address.is_v6() ? boost::asio::ip::tcp::v6() : boost::asio::ip::tcp::v4());
      socket_.bind({boost::asio::ip::make_address(source), 0});
    }
    socket_.connect({address, port});
  }

  // Sends a request (with Host and Content-Length set) and reads the response.
  TestResponse Request(boost::beast::http::verb method, const std::string& target, std::string body = "",
                       bool keep_alive = true) {
    boost::beast::http::request<boost::beast::http::string_body> req(method, target, 11);
    req.set(boost::beast::http::field::host, "localhost");
    req.keep_alive(keep_alive);
    req.body() = std::move(body);
    req.prepare_payload();
    boost::beast::http::write(socket_, req);
    return Read();
  }

  // Writes raw bytes (for malformed or oversize requests).
  void WriteRaw(const std::string& bytes) { boost::asio::write(socket_, boost::asio::buffer(bytes)); }

  TestResponse Read() {
    TestResponse res;
    boost::beast::http::read(socket_, buffer_, res);
    return res;
  }

  // True when the server has closed the connection (reads EOF or reset).
  bool ServerClosed() {
    char c;
    boost::beast::error_code ec;
    socket_.read_some(boost::asio::buffer(&c, 1), ec);
    return ec == boost::asio::error::eof || ec == boost::asio::error::connection_reset;
  }

  boost::asio::ip::tcp::socket& socket() { return socket_; }

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket socket_;
  boost::beast::flat_buffer buffer_;
};

// One request on a fresh connection.
inline TestResponse HttpGet(const std::string& host, uint16_t port, const std::string& target) {
  TestHttpConnection c(host, port);
  return c.Request(boost::beast::http::verb::get, target, "", false);
}

}  // namespace uwb::testing
