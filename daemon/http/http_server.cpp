#include "daemon/http/http_server.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <exception>
#include <list>
#include <mutex>
#include <optional>

namespace uwb {

namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {
class Session;
}  // namespace

struct HttpServer::State {
  State(net::io_context& io_in, const HttpRouter* router_in, HttpServerOptions options_in)
      : io(io_in), router(router_in), options(std::move(options_in)), acceptor(net::make_strand(io_in)) {}
  net::io_context& io;
  const HttpRouter* router;
  HttpServerOptions options;
  tcp::acceptor acceptor;
  uint16_t port = 0;
  bool stopped = false;
  std::mutex mu;                                // guards sessions
  std::list<std::weak_ptr<Session>> sessions;   // open connections
};

namespace {

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, std::shared_ptr<HttpServer::State> state)
      : stream_(std::move(socket)), state_(std::move(state)) {}

  void Run(std::list<std::weak_ptr<Session>>::iterator self_it) {
    self_it_ = self_it;
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->DoRead(); });
  }

  // Closes the connection from any thread.
  void Close() {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      beast::error_code ec;
      self->stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
      self->stream_.close();
    });
  }

  ~Session() {
    std::lock_guard lock(state_->mu);
    state_->sessions.erase(self_it_);
  }

 private:
  void DoRead() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(state_->options.max_header_bytes));
    parser_->body_limit(state_->options.max_body_bytes);
    stream_.expires_after(state_->options.idle_timeout);
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->OnRead(ec); });
  }

  void OnRead(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == net::error::operation_aborted ||
        ec == net::error::connection_reset || ec == net::error::bad_descriptor) {
      return DoClose();
    }
    if (ec) {
      HttpRequest stub;  // answer with HTTP/1.1 and close
      stub.version(11);
      stub.keep_alive(false);
      if (ec == http::error::body_limit) {
        return Send(JsonError(stub, HttpStatus::payload_too_large, "request body too large"), true);
      }
      if (ec == http::error::header_limit) {
        return Send(JsonError(stub, HttpStatus::request_header_fields_too_large, "request header too large"),
                    true);
      }
      return Send(JsonError(stub, HttpStatus::bad_request, "malformed request: " + ec.message()), true);
    }
    HttpRequest req = parser_->release();
    HttpRouter::Match m = state_->router->Find(req.method(), std::string_view(req.target().data(), req.target().size()));
    switch (m.kind) {
      case HttpRouter::MatchKind::kNotFound:
        return Send(JsonError(req, HttpStatus::not_found, "no such resource"), !req.keep_alive());
      case HttpRouter::MatchKind::kMethodNotAllowed: {
        HttpResponse res = JsonError(req, HttpStatus::method_not_allowed, "method not allowed");
        res.set(http::field::allow, m.allow);
        return Send(std::move(res), !req.keep_alive());
      }
      case HttpRouter::MatchKind::kFound:
        break;
    }
    if (m.upgrade != nullptr) {
      stream_.expires_never();
      (*m.upgrade)(std::move(stream_), std::move(req), m.params);
      return;  // the handler owns the connection now
    }
    HttpResponse res;
    try {
      res = (*m.handler)(req, m.params);
    } catch (const std::exception& e) {
      res = JsonError(req, HttpStatus::internal_server_error, e.what());
    }
    const bool close = !req.keep_alive() || !res.keep_alive();
    res.keep_alive(!close);
    if (req.method() == http::verb::head) {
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
    stream_.expires_after(state_->options.idle_timeout);
    http::async_write(stream_, *res_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->res_.reset();
      if (ec || self->close_after_write_) return self->DoClose();
      self->DoRead();
    });
  }

  void DoClose() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.close();
  }

  beast::tcp_stream stream_;
  std::shared_ptr<HttpServer::State> state_;
  std::list<std::weak_ptr<Session>>::iterator self_it_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::optional<HttpResponse> res_;
  bool close_after_write_ = false;
};

void DoAccept(const std::shared_ptr<HttpServer::State>& state) {
  state->acceptor.async_accept(
      net::make_strand(state->io), [state](beast::error_code ec, tcp::socket socket) {
        if (state->stopped || ec == net::error::operation_aborted) return;
        if (!ec) {
          std::unique_lock lock(state->mu);
          if (state->sessions.size() >= state->options.max_connections) {
            lock.unlock();
            beast::error_code ignored;
            socket.close(ignored);
          } else {
            auto session = std::make_shared<Session>(std::move(socket), state);
            auto it = state->sessions.insert(state->sessions.end(), session);
            lock.unlock();
            session->Run(it);
          }
        }
        DoAccept(state);
      });
}

}  // namespace

HttpServer::HttpServer(net::io_context& io, const HttpRouter* router, HttpServerOptions options)
    : state_(std::make_shared<State>(io, router, std::move(options))) {}

HttpServer::~HttpServer() { Stop(); }

bool HttpServer::Start(std::string* error) {
  beast::error_code ec;
  const net::ip::address address = net::ip::make_address(state_->options.bind_address, ec);
  if (ec) {
    *error = "bad bind address '" + state_->options.bind_address + "': " + ec.message();
    return false;
  }
  const tcp::endpoint endpoint(address, state_->options.port);
  const std::string where = (address.is_v6() ? "[" + address.to_string() + "]" : address.to_string()) + ":" +
                            std::to_string(state_->options.port);
  auto& acc = state_->acceptor;
  if (acc.open(endpoint.protocol(), ec); ec) {
    *error = "open " + where + ": " + ec.message();
    return false;
  }
  acc.set_option(net::socket_base::reuse_address(true), ec);
  if (acc.bind(endpoint, ec); ec) {
    *error = "bind " + where + ": " + ec.message();
    acc.close(ec);
    return false;
  }
  if (acc.listen(net::socket_base::max_listen_connections, ec); ec) {
    *error = "listen " + where + ": " + ec.message();
    acc.close(ec);
    return false;
  }
  state_->port = acc.local_endpoint(ec).port();
  state_->stopped = false;
  DoAccept(state_);
  return true;
}

void HttpServer::Stop() {
  if (state_->stopped) return;
  state_->stopped = true;
  beast::error_code ec;
  state_->acceptor.close(ec);
  std::vector<std::shared_ptr<Session>> open;
  {
    std::lock_guard lock(state_->mu);
    for (auto& w : state_->sessions) {
      if (auto s = w.lock()) open.push_back(std::move(s));
    }
  }
  for (auto& s : open) s->Close();
}

uint16_t HttpServer::port() const { return state_->port; }

size_t HttpServer::connection_count() const {
  std::lock_guard lock(state_->mu);
  return state_->sessions.size();
}

}  // namespace uwb
