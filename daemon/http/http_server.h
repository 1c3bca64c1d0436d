// HttpServer: a small asynchronous HTTP/1.1 server (Boost.Beast) for uwbd's /healthz, /metrics and
// the later REST API and WebSocket streams.
//
// Keep-alive connections, one request at a time per connection, limits on header and body size
// (431 / 413 with a JSON error, then the connection is closed), malformed requests get 400.
// Slow and half-open clients (issue 9): a request's header must be complete within
// `header_timeout` of the connection's accept (first request) or of its first byte (later
// requests); the deadline is fixed, so trickled bytes do not extend it. For TLS the first deadline
// covers the handshake too. At most `max_connections_per_source` open connections per client address (more
// are closed at accept) and `max_connections` in total: when the total is reached, the oldest
// connection that is still waiting for (or reading) a request header is closed to make room, and
// only when there is none is the new one closed. So a flood of idle connections cannot lock out
// /healthz, /metrics or the API. Connections handed to an upgrade handler are no longer counted.
// Client errors (400, 405, 413, 431 answers) are logged as warnings with the peer and the request
// line, at most 10 lines per 10 s (then one "client errors suppressed" line).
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

#include "core/common/status.h"
#include "daemon/http/http_router.h"

namespace uwb {

struct HttpServerOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal
  uint16_t port = 8080;                    // 0: any free port (see HttpServer::port())
  size_t max_header_bytes = 16 * 1024;     // request line + headers
  size_t max_body_bytes = 1024 * 1024;     // request body
  std::chrono::milliseconds idle_timeout{30000};  // keep-alive wait, request body, writing a response
  std::chrono::milliseconds header_timeout{10000};  // TLS handshake + request header (see above)
  size_t max_connections = 512;           // open connections in total
  size_t max_connections_per_source = 32; // open connections per client IP address
  std::string tls_cert_file;  // PEM certificate chain; with tls_key_file: HTTPS only; "": plain HTTP
  std::string tls_key_file;   // PEM private key of tls_cert_file
};

class HttpServer {
 public:
  HttpServer(boost::asio::io_context& io, const HttpRouter* router, HttpServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Loads the TLS files (if any), opens, binds and listens, then accepts asynchronously. Errors:
  // kInvalidArgument (TLS files, bind address), kUnavailable (socket calls), each with a message
  // such as "bind 127.0.0.1:8080: Address already in use" or
  // "tls: cannot load certificate chain /etc/uwb/cert.pem: ...".
  Status Start();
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
