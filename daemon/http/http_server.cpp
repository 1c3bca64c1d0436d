#include "daemon/http/http_server.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <atomic>
#include <exception>
#include <limits>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <type_traits>
#include <vector>

#include <spdlog/spdlog.h>

#include "daemon/http/log_rate_limiter.h"

namespace uwb {

namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace net = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = net::ip::tcp;

namespace {
class SessionBase {
 public:
  virtual ~SessionBase() = default;
  virtual void Close() = 0;  // from any thread
  // Waiting for or reading a request header: may be closed to make room for a new connection.
  std::atomic<bool> evictable{true};
};

// `s` with control and non-ASCII bytes as \xNN, cut at `max` bytes: safe to put in a log line.
std::string Printable(std::string_view s, size_t max) {
  std::string out;
  for (size_t i = 0; i < s.size() && out.size() < max; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c >= 0x7f || c == '\\') {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (out.size() >= max) out += "...";
  return out;
}
}  // namespace

struct HttpServer::State {
  State(net::io_context& io_in, const HttpRouter* router_in, HttpServerOptions options_in)
      : io(io_in), router(router_in), options(std::move(options_in)), acceptor(net::make_strand(io_in)) {}
  net::io_context& io;
  const HttpRouter* router;
  HttpServerOptions options;
  tcp::acceptor acceptor;
  std::optional<ssl::context> tls;  // set when serving HTTPS
  uint16_t port = 0;
  bool stopped = false;
  std::mutex mu;                                    // guards sessions and per_source
  std::list<std::weak_ptr<SessionBase>> sessions;   // open connections, oldest first
  std::map<net::ip::address, size_t> per_source;    // open connections per client address
  LogRateLimiter client_errors{10, std::chrono::seconds(10)};
  LogRateLimiter refusals{10, std::chrono::seconds(10)};
};

namespace {
// A rate-limited warning (see HttpServerOptions): `what` names the problem.
void LogLimited(LogRateLimiter& limiter, const char* kind, const std::string& what) {
  const LogRateLimiter::Decision d = limiter.Admit(LogRateLimiter::Clock::now());
  if (d.announce) spdlog::warn("http: {} suppressed for up to 10 s (more than 10 in 10 s)", kind);
  if (!d.log) return;
  if (d.dropped_before > 0) {
    spdlog::warn("http: {} ({} more {} suppressed before this one)", what, d.dropped_before, kind);
  } else {
    spdlog::warn("http: {}", what);
  }
}
}  // namespace

namespace {

constexpr bool kIsTls(const HttpPlainStream*) { return false; }
constexpr bool kIsTls(const HttpTlsStream*) { return true; }

// One connection; Stream is HttpPlainStream or HttpTlsStream.
template <typename Stream>
class Session : public SessionBase, public std::enable_shared_from_this<Session<Stream>> {
  static constexpr bool kTls = kIsTls(static_cast<const Stream*>(nullptr));

 public:
  template <typename... Args>
  Session(std::shared_ptr<HttpServer::State> state, net::ip::address source, Args&&... stream_args)
      : stream_(std::forward<Args>(stream_args)...),
        ex_(stream_.get_executor()),
        state_(std::move(state)),
        source_(std::move(source)) {
    beast::error_code ec;
    const tcp::endpoint peer = lowest().socket().remote_endpoint(ec);
    if (ec) {
      peer_ = "?";
    } else {
      const std::string a = peer.address().to_string();
      peer_ = (peer.address().is_v6() ? "[" + a + "]" : a) + ":" + std::to_string(peer.port());
    }
  }

  void Run(std::list<std::weak_ptr<SessionBase>>::iterator self_it) {
    self_it_ = self_it;
    net::dispatch(ex_, [self = this->shared_from_this()] {
      // One deadline from the accept for the TLS handshake and the first request's header.
      self->lowest().expires_after(self->state_->options.header_timeout);
      if constexpr (kTls) {
        self->stream_.async_handshake(ssl::stream_base::server, [self](beast::error_code ec) {
          if (ec) return self->CloseSocket();  // not TLS, bad certificate, timeout: no HTTP answer
          self->DoRead();
        });
      } else {
        self->DoRead();
      }
    });
  }

  void Close() override {
    net::post(ex_, [self = this->shared_from_this()] {
      if (!self->upgraded_) self->CloseSocket();
    });
  }

  ~Session() override {
    std::lock_guard lock(state_->mu);
    state_->sessions.erase(self_it_);
    auto it = state_->per_source.find(source_);
    if (it != state_->per_source.end() && --it->second == 0) state_->per_source.erase(it);
  }

 private:
  beast::tcp_stream& lowest() { return beast::get_lowest_layer(stream_); }

  // The next request: on a kept-alive connection, wait (idle_timeout) for its first byte; then the
  // header within header_timeout (a fixed deadline), then the body within idle_timeout.
  void DoRead() {
    evictable = true;
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(state_->options.max_header_bytes));
    // No limit while the header is parsed (Beast would refuse a Content-Length above it there): the
    // route decides in OnHeader (max_body_bytes, or a streamed route's own limit). (Not boost::none:
    // Beast 1.74 compares a Content-Length with the optional, and anything is above none.)
    parser_->body_limit(std::numeric_limits<std::uint64_t>::max());
    if (!first_request_ && buffer_.size() == 0) {
      lowest().expires_after(state_->options.idle_timeout);
      stream_.async_read_some(buffer_.prepare(4096),
                              [self = this->shared_from_this()](beast::error_code ec, std::size_t n) {
                                if (ec) return self->OnRead(ec);
                                self->buffer_.commit(n);
                                self->ReadHeader();
                              });
      return;
    }
    if (!first_request_) return ReadHeader();
    first_request_ = false;  // its deadline counts from the accept (or the TLS handshake)
    http::async_read_header(stream_, buffer_, *parser_, [self = this->shared_from_this()](beast::error_code ec,
                                                                                         std::size_t) {
      self->OnHeader(ec);
    });
  }

  void ReadHeader() {
    lowest().expires_after(state_->options.header_timeout);
    http::async_read_header(stream_, buffer_, *parser_, [self = this->shared_from_this()](beast::error_code ec,
                                                                                         std::size_t) {
      self->OnHeader(ec);
    });
  }

  void OnHeader(beast::error_code ec) {
    if (ec) return OnRead(ec);
    evictable = false;
    {
      const auto& h = parser_->get();
      HttpRouter::Match m = state_->router->Find(h.method(), std::string_view(h.target().data(), h.target().size()));
      if (m.kind == HttpRouter::MatchKind::kFound && m.stream != nullptr) return StartStream(m);
    }
    if (const auto length = parser_->content_length(); length && *length > state_->options.max_body_bytes) {
      return OnRead(http::error::body_limit);
    }
    parser_->body_limit(state_->options.max_body_bytes);  // also bounds a chunked body
    if (parser_->is_done()) return OnRead(ec);
    lowest().expires_after(state_->options.idle_timeout);
    http::async_read(stream_, buffer_, *parser_,
                     [self = this->shared_from_this()](beast::error_code e, std::size_t) { self->OnRead(e); });
  }

  void LogClientError(unsigned code, const std::string& what, const std::string& body) {
    LogLimited(state_->client_errors, "client errors",
               std::to_string(code) + " from " + peer_ + ": " + Printable(what, 200) +
                   (body.empty() ? "" : ": " + Printable(body, 200)));
  }

  void OnRead(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == net::error::operation_aborted ||
        ec == net::error::connection_reset || ec == net::error::bad_descriptor || ec == net::error::eof ||
        ec == ssl::error::stream_truncated) {
      return DoClose();
    }
    if (ec) {
      HttpRequest stub;  // answer with HTTP/1.1 and close
      stub.version(11);
      stub.keep_alive(false);
      evictable = false;
      LogClientError(ec == http::error::body_limit ? 413 : ec == http::error::header_limit ? 431 : 400,
                     "malformed request: " + ec.message(), "");
      if (ec == http::error::body_limit) {
        return Send(JsonError(stub, HttpStatus::payload_too_large, "request body too large"), true);
      }
      if (ec == http::error::header_limit) {
        return Send(JsonError(stub, HttpStatus::request_header_fields_too_large, "request header too large"),
                    true);
      }
      return Send(JsonError(stub, HttpStatus::bad_request, "malformed request: " + ec.message()), true);
    }
    req_ = parser_->release();
    awaiting_ = true;
    HttpRouter::Match m = state_->router->Find(req_.method(), std::string_view(req_.target().data(), req_.target().size()));
    switch (m.kind) {
      case HttpRouter::MatchKind::kNotFound:
        return Send(JsonError(req_, HttpStatus::not_found, "no such resource"), !req_.keep_alive());
      case HttpRouter::MatchKind::kMethodNotAllowed: {
        HttpResponse res = JsonError(req_, HttpStatus::method_not_allowed, "method not allowed");
        res.set(http::field::allow, m.allow);
        return Respond(std::move(res));
      }
      case HttpRouter::MatchKind::kFound:
        break;
    }
    if (m.upgrade != nullptr) {
      lowest().expires_never();
      upgraded_ = true;
      (*m.upgrade)(HttpUpgradeStream(std::in_place_type<Stream>, std::move(stream_)), std::move(req_), m.params);
      return;  // the handler owns the connection now
    }
    if (m.async != nullptr) {
      lowest().expires_never();  // the responder has its own deadline; reading resumes after it
      auto self = this->shared_from_this();
      HttpResponder respond = [self](HttpResponse res) {
        auto shared = std::make_shared<HttpResponse>(std::move(res));
        net::post(self->ex_, [self, shared] { self->Respond(std::move(*shared)); });
      };
      try {
        (*m.async)(req_, m.params, std::move(respond));
      } catch (const std::exception& e) {
        // The handler may not have called the responder; answer now (a later call is ignored).
        Respond(JsonError(req_, HttpStatus::internal_server_error, e.what()));
      }
      return;
    }
    HttpResponse res;
    try {
      res = (*m.handler)(req_, m.params);
    } catch (const std::exception& e) {
      res = JsonError(req_, HttpStatus::internal_server_error, e.what());
    }
    Respond(std::move(res));
  }

  // ---- streamed-body routes (HttpRouter::AddStreamed) ----
  void StartStream(const HttpRouter::Match& m) {
    if (const auto length = parser_->content_length(); length && *length > m.stream_max_body) {
      return OnRead(http::error::body_limit);
    }
    req_ = parser_->get();  // the header; the body stays empty
    awaiting_ = true;
    HttpResponse refusal;
    std::unique_ptr<HttpBodySink> sink;
    try {
      sink = (*m.stream)(req_, m.params, &refusal);
    } catch (const std::exception& e) {
      refusal = JsonError(req_, HttpStatus::internal_server_error, e.what());
    }
    if (!sink) {
      refusal.keep_alive(false);  // the body was not read
      return Respond(std::move(refusal));
    }
    sink_ = std::move(sink);
    stream_parser_.emplace(std::move(*parser_));
    parser_.reset();
    stream_parser_->body_limit(m.stream_max_body);
    piece_.resize(64 * 1024);
    // A client that waits for "100 Continue" (curl does for large bodies) gets it only now, after
    // the header passed the route's checks; a refused one got its answer without sending the body.
    if (beast::iequals(req_[http::field::expect], "100-continue")) {
      static const std::string kContinue = "HTTP/1.1 100 Continue\r\n\r\n";
      lowest().expires_after(state_->options.idle_timeout);
      return net::async_write(stream_, net::buffer(kContinue),
                              [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                                if (ec) {
                                  self->sink_.reset();
                                  self->stream_parser_.reset();
                                  self->awaiting_ = false;
                                  return self->DoClose();
                                }
                                self->ReadBodyPiece();
                              });
    }
    ReadBodyPiece();
  }

  void ReadBodyPiece() {
    if (stream_parser_->is_done()) return FinishStream();
    auto& body = stream_parser_->get().body();
    body.data = piece_.data();
    body.size = piece_.size();
    lowest().expires_after(state_->options.idle_timeout);
    http::async_read(stream_, buffer_, *stream_parser_,
                     [self = this->shared_from_this()](beast::error_code ec, std::size_t) { self->OnBodyPiece(ec); });
  }

  void OnBodyPiece(beast::error_code ec) {
    if (ec == http::error::need_buffer) ec = {};
    if (ec) {
      sink_.reset();
      stream_parser_.reset();
      awaiting_ = false;
      return OnRead(ec);  // 413 beyond the limit, 400 malformed, or a quiet close
    }
    const size_t n = piece_.size() - stream_parser_->get().body().size;
    if (n > 0 && !sink_->Write(std::span<const uint8_t>(piece_.data(), n))) {
      HttpResponse refusal = sink_->Refusal();
      sink_.reset();
      stream_parser_.reset();
      refusal.keep_alive(false);
      return Respond(std::move(refusal));
    }
    ReadBodyPiece();
  }

  void FinishStream() {
    lowest().expires_never();  // as for async routes: the responder has its own deadline
    stream_parser_.reset();
    std::vector<uint8_t>().swap(piece_);
    auto self = this->shared_from_this();
    HttpResponder respond = [self](HttpResponse res) {
      auto shared = std::make_shared<HttpResponse>(std::move(res));
      net::post(self->ex_, [self, shared] { self->Respond(std::move(*shared)); });
    };
    HttpBodySink::Finish(std::move(sink_), std::move(respond));
  }

  // The answer to req_; only the first per request counts.
  void Respond(HttpResponse res) {
    if (!awaiting_) return;
    awaiting_ = false;
    if (const unsigned code = res.result_int(); code == 400 || code == 405 || code == 413 || code == 431) {
      LogClientError(code, std::string(req_.method_string()) + " " + std::string(req_.target()), res.body());
    }
    const bool close = !req_.keep_alive() || !res.keep_alive();
    res.keep_alive(!close);
    if (req_.method() == http::verb::head) {
      // A HEAD answer carries the Content-Length a GET would (the handler's, else the body's) and no body.
      if (res.find(http::field::content_length) == res.end()) res.prepare_payload();
      res.body().clear();
    } else if (res.result() != HttpStatus::not_modified) {
      res.prepare_payload();  // (a 304 has no body and no Content-Length)
    }
    Send(std::move(res), close);
  }

  void Send(HttpResponse res, bool close) {
    res.keep_alive(!close);
    res_.emplace(std::move(res));
    close_after_write_ = close;
    lowest().expires_after(state_->options.idle_timeout);
    http::async_write(stream_, *res_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
      self->res_.reset();
      if (ec || self->close_after_write_) return self->DoClose();
      self->DoRead();
    });
  }

  // Orderly end: TLS close_notify (bounded by the idle timeout), then the socket.
  void DoClose() {
    if constexpr (kTls) {
      if (!shutting_down_ && lowest().socket().is_open()) {
        shutting_down_ = true;
        lowest().expires_after(state_->options.idle_timeout);
        stream_.async_shutdown([self = this->shared_from_this()](beast::error_code) { self->CloseSocket(); });
        return;
      }
    }
    CloseSocket();
  }

  void CloseSocket() {
    beast::error_code ec;
    lowest().socket().shutdown(tcp::socket::shutdown_both, ec);
    lowest().close();
  }

  Stream stream_;
  typename Stream::executor_type ex_;
  std::shared_ptr<HttpServer::State> state_;
  std::list<std::weak_ptr<SessionBase>>::iterator self_it_;
  net::ip::address source_;
  std::string peer_;  // "address:port" for logs
  bool first_request_ = true;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::optional<http::request_parser<http::buffer_body>> stream_parser_;  // a streamed-body route's
  std::unique_ptr<HttpBodySink> sink_;
  std::vector<uint8_t> piece_;  // 64 KiB while a streamed body is read
  HttpRequest req_;  // the request being answered (valid until its response is sent)
  bool awaiting_ = false;  // req_ has no answer yet
  bool upgraded_ = false;  // stream_ was handed to an upgrade handler
  std::optional<HttpResponse> res_;
  bool close_after_write_ = false;
  bool shutting_down_ = false;
};

template <typename S>
void Launch(const std::shared_ptr<HttpServer::State>& state, const std::shared_ptr<S>& session) {
  std::unique_lock lock(state->mu);
  auto it = state->sessions.insert(state->sessions.end(), session);
  lock.unlock();
  session->Run(it);
}

// Admission of a new connection from `source` (see HttpServerOptions). True: take it (counted in
// per_source); *evict is set when an older connection has to make room. kResourceExhausted naming
// the limit otherwise.
Status Admit(HttpServer::State& state, const net::ip::address& source, std::shared_ptr<SessionBase>* evict) {
  std::lock_guard lock(state.mu);
  auto it = state.per_source.find(source);
  if (it != state.per_source.end() && it->second >= state.options.max_connections_per_source) {
    return Status(StatusCode::kResourceExhausted,
                  std::to_string(it->second) + " connections open from this address (http_max_connections_per_source)");
  }
  if (state.sessions.size() >= state.options.max_connections) {
    for (auto& w : state.sessions) {
      if (auto s = w.lock(); s && s->evictable.exchange(false)) {
        *evict = std::move(s);
        break;
      }
    }
    if (!*evict) {
      return Status(StatusCode::kResourceExhausted,
                    std::to_string(state.sessions.size()) + " connections busy (http_max_connections)");
    }
  }
  ++state.per_source[source];
  return Status::Ok();
}

void DoAccept(const std::shared_ptr<HttpServer::State>& state) {
  state->acceptor.async_accept(
      net::make_strand(state->io), [state](beast::error_code ec, tcp::socket socket) {
        if (state->stopped || ec == net::error::operation_aborted) return;
        if (!ec) {
          beast::error_code pec;
          const tcp::endpoint peer = socket.remote_endpoint(pec);
          std::shared_ptr<SessionBase> evict;
          Status admitted;
          if (pec) {
            socket.close(pec);  // already gone
          } else if (admitted = Admit(*state, peer.address(), &evict); !admitted.ok()) {
            LogLimited(state->refusals, "refused connections",
                       "connection from " + peer.address().to_string() + " refused: " + admitted.message());
            beast::error_code ignored;
            socket.close(ignored);
          } else {
            if (evict) evict->Close();  // the oldest idle one makes room
            if (state->tls) {
              Launch(state, std::make_shared<Session<HttpTlsStream>>(state, peer.address(), std::move(socket),
                                                                     *state->tls));
            } else {
              Launch(state, std::make_shared<Session<HttpPlainStream>>(state, peer.address(), std::move(socket)));
            }
          }
        }
        DoAccept(state);
      });
}

Status LoadTls(const HttpServerOptions& o, std::optional<ssl::context>* out) {
  if (o.tls_cert_file.empty() && o.tls_key_file.empty()) return Status::Ok();
  if (o.tls_cert_file.empty() || o.tls_key_file.empty()) {
    return Status(StatusCode::kInvalidArgument, "tls: both a certificate and a key file are needed (got only the " +
                                                    std::string(o.tls_cert_file.empty() ? "key" : "certificate") + ")");
  }
  ssl::context ctx(ssl::context::tls_server);
  ctx.set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                  ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
  beast::error_code ec;
  if (ctx.use_certificate_chain_file(o.tls_cert_file, ec); ec) {
    return Status(StatusCode::kInvalidArgument,
                  "tls: cannot load certificate chain " + o.tls_cert_file + ": " + ec.message());
  }
  if (ctx.use_private_key_file(o.tls_key_file, ssl::context::pem, ec); ec) {
    return Status(StatusCode::kInvalidArgument, "tls: cannot load private key " + o.tls_key_file + ": " + ec.message());
  }
  if (::SSL_CTX_check_private_key(ctx.native_handle()) != 1) {
    return Status(StatusCode::kInvalidArgument,
                  "tls: private key " + o.tls_key_file + " does not match certificate " + o.tls_cert_file);
  }
  out->emplace(std::move(ctx));
  return Status::Ok();
}

}  // namespace

HttpServer::HttpServer(net::io_context& io, const HttpRouter* router, HttpServerOptions options)
    : state_(std::make_shared<State>(io, router, std::move(options))) {}

HttpServer::~HttpServer() { Stop(); }

Status HttpServer::Start() {
  if (Status tls = LoadTls(state_->options, &state_->tls); !tls.ok()) return tls;
  beast::error_code ec;
  const net::ip::address address = net::ip::make_address(state_->options.bind_address, ec);
  if (ec) {
    return Status(StatusCode::kInvalidArgument,
                  "bad bind address '" + state_->options.bind_address + "': " + ec.message());
  }
  const tcp::endpoint endpoint(address, state_->options.port);
  const std::string where = (address.is_v6() ? "[" + address.to_string() + "]" : address.to_string()) + ":" +
                            std::to_string(state_->options.port);
  auto& acc = state_->acceptor;
  if (acc.open(endpoint.protocol(), ec); ec) return Status(StatusCode::kUnavailable, "open " + where + ": " + ec.message());
  acc.set_option(net::socket_base::reuse_address(true), ec);
  if (acc.bind(endpoint, ec); ec) {
    Status failed(StatusCode::kUnavailable, "bind " + where + ": " + ec.message());
    acc.close(ec);
    return failed;
  }
  if (acc.listen(net::socket_base::max_listen_connections, ec); ec) {
    Status failed(StatusCode::kUnavailable, "listen " + where + ": " + ec.message());
    acc.close(ec);
    return failed;
  }
  state_->port = acc.local_endpoint(ec).port();
  state_->stopped = false;
  DoAccept(state_);
  return Status::Ok();
}

void HttpServer::Stop() {
  if (state_->stopped) return;
  state_->stopped = true;
  beast::error_code ec;
  state_->acceptor.close(ec);
  std::vector<std::shared_ptr<SessionBase>> open;
  {
    std::lock_guard lock(state_->mu);
    for (auto& w : state_->sessions) {
      if (auto s = w.lock()) open.push_back(std::move(s));
    }
  }
  for (auto& s : open) s->Close();
}

uint16_t HttpServer::port() const { return state_->port; }

bool HttpServer::tls() const { return state_->tls.has_value(); }

size_t HttpServer::connection_count() const {
  std::lock_guard lock(state_->mu);
  return state_->sessions.size();
}

}  // namespace uwb
