// HttpServer: a small asynchronous HTTP/1.1 server (Boost.Beast) for uwbd's /healthz, /metrics and
// the later REST API and WebSocket streams.
//
// Keep-alive connections, one request at a time per connection, an idle/read timeout, limits on
// header and body size (431 / 413 with a JSON error, then the connection is closed), malformed
// requests get 400, and at most `max_connections` open connections (more are closed at accept).
// Binds one IPv4 or IPv6 literal address. With `tls_cert_file` and `tls_key_file` (PEM) the port
// serves HTTPS only (TLS 1.2+): a client that does not complete the TLS handshake within
// idle_timeout is dropped without an HTTP answer; upgrade handlers get the TLS stream (wss).
// Async routes (HttpRouter::AddAsync) keep their connection waiting for the responder while the
// server serves other connections.
// Ownership: the io_context and the router are borrowed and must outlive the server; the server must
// outlive the run of the io_context or be Stop()ped first.
// Thread-safety: Start/Stop from the thread that runs the io_context (or before it runs); sessions
// run on per-connection strands, so the io_context may be run by several threads.
#pragma once

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "daemon/http/http_router.h"

namespace uwb {

struct HttpServerOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal
  uint16_t port = 8080;                    // 0: any free port (see HttpServer::port())
  size_t max_header_bytes = 16 * 1024;     // request line + headers
  size_t max_body_bytes = 1024 * 1024;     // request body
  std::chrono::milliseconds idle_timeout{30000};  // for reading a request / writing a response
  size_t max_connections = 512;
  std::string tls_cert_file;  // PEM certificate chain; with tls_key_file: HTTPS only; "": plain HTTP
  std::string tls_key_file;   // PEM private key of tls_cert_file
};

class HttpServer {
 public:
  HttpServer(boost::asio::io_context& io, const HttpRouter* router, HttpServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Loads the TLS files (if any), opens, binds and listens, then accepts asynchronously. On failure
  // returns false and sets *error (e.g. "bind 127.0.0.1:8080: Address already in use",
  // "tls: cannot load certificate chain /etc/uwb/cert.pem: ...").
  bool Start(std::string* error);
  // Stops accepting and closes every open connection (those handed to an upgrade handler excepted).
  void Stop();

  // The bound port (useful with port 0); 0 before Start().
  uint16_t port() const;
  bool tls() const;  // serving HTTPS (after Start())
  size_t connection_count() const;

  struct State;  // shared with the connections

 private:
  std::shared_ptr<State> state_;
};

}  // namespace uwb
