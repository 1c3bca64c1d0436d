#include "daemon/omlox/omlox_hub_client.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <charconv>
#include <optional>

namespace uwb {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

Result<OmloxHubUrl> ParseOmloxHubUrl(std::string_view url) {
  OmloxHubUrl u;
  std::string_view rest;
  if (url.rfind("http://", 0) == 0) {
    rest = url.substr(7);
  } else if (url.rfind("https://", 0) == 0) {
    u.tls = true;
    rest = url.substr(8);
  } else {
    return Status(StatusCode::kInvalidArgument, "must start with http:// or https://, got '" + std::string(url) + "'");
  }
  const size_t slash = rest.find('/');
  std::string_view authority = rest.substr(0, slash);
  std::string_view path = slash == std::string_view::npos ? std::string_view() : rest.substr(slash);
  if (path.find_first_of("?#") != std::string_view::npos) {
    return Status(StatusCode::kInvalidArgument, "no query or fragment allowed, got '" + std::string(url) + "'");
  }
  while (!path.empty() && path.back() == '/') path.remove_suffix(1);
  u.base_path = std::string(path);
  if (authority.find('@') != std::string_view::npos) {
    return Status(StatusCode::kInvalidArgument, "no user:password@ in the URL (use omlox_hub_token_file)");
  }
  std::string_view port_text;
  if (!authority.empty() && authority.front() == '[') {
    const size_t close = authority.find(']');
    if (close == std::string_view::npos) return Status(StatusCode::kInvalidArgument, "unclosed '[' in the host");
    u.host = std::string(authority.substr(1, close - 1));
    std::string_view after = authority.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':') return Status(StatusCode::kInvalidArgument, "junk after ']' in the host");
      port_text = after.substr(1);
    }
  } else {
    const size_t colon = authority.rfind(':');
    u.host = std::string(authority.substr(0, colon));
    if (colon != std::string_view::npos) port_text = authority.substr(colon + 1);
  }
  if (u.host.empty()) return Status(StatusCode::kInvalidArgument, "no host in '" + std::string(url) + "'");
  u.port = u.tls ? 443 : 80;
  if (!port_text.empty()) {
    unsigned port = 0;
    const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
    if (ec != std::errc() || end != port_text.data() + port_text.size() || port == 0 || port > 65535) {
      return Status(StatusCode::kInvalidArgument, "port '" + std::string(port_text) + "' is not 1..65535");
    }
    u.port = static_cast<uint16_t>(port);
  }
  return u;
}

struct OmloxHubClient::Connection {
  net::io_context ioc;
  std::optional<net::ssl::context> ssl_ctx;  // before `secure`: outlives it
  std::optional<beast::tcp_stream> plain;
  std::optional<beast::ssl_stream<beast::tcp_stream>> secure;
  beast::flat_buffer buffer;

  beast::tcp_stream& tcp_layer() { return secure ? beast::get_lowest_layer(*secure) : *plain; }

  // Runs the io_context until the started operation has completed (its handler set `*ec`).
  void Run() {
    ioc.restart();
    ioc.run();
  }
};

namespace {

std::string Describe(const char* what, const beast::error_code& ec) {
  return std::string(what) + ": " + (ec == beast::error::timeout ? std::string("timed out") : ec.message());
}

}  // namespace

OmloxHubClient::OmloxHubClient(OmloxHubClientOptions options) : options_(std::move(options)) {}
OmloxHubClient::~OmloxHubClient() = default;

Status OmloxHubClient::Put(const std::string& path, const std::string& json_body) {
  const OmloxHubUrl& u = options_.url;
  const std::string where = std::string(u.tls ? "https://" : "http://") + u.host + ":" + std::to_string(u.port);
  for (int attempt = 0; attempt < 2; ++attempt) {
    const bool reused = conn_ != nullptr;
    if (!conn_) {
      auto c = std::make_unique<Connection>();
      beast::error_code ec;
      tcp::resolver resolver(c->ioc);
      net::steady_timer timer(c->ioc, options_.timeout);
      tcp::resolver::results_type endpoints;
      resolver.async_resolve(u.host, std::to_string(u.port), [&](beast::error_code e, tcp::resolver::results_type r) {
        ec = e;
        endpoints = std::move(r);
        timer.cancel();
      });
      bool timed_out = false;
      timer.async_wait([&](beast::error_code e) {
        if (e) return;
        timed_out = true;
        resolver.cancel();
      });
      c->Run();
      if (timed_out) ec = beast::error::timeout;
      if (ec) return Status(StatusCode::kUnavailable, where + ": " + Describe("resolve", ec));
      if (u.tls) {
        c->ssl_ctx.emplace(net::ssl::context::tls_client);
        c->ssl_ctx->set_options(net::ssl::context::no_sslv2 | net::ssl::context::no_sslv3 |
                                net::ssl::context::no_tlsv1 | net::ssl::context::no_tlsv1_1);
        c->ssl_ctx->set_verify_mode(net::ssl::verify_peer);
        if (options_.ca_file.empty()) {
          c->ssl_ctx->set_default_verify_paths(ec);
        } else {
          c->ssl_ctx->load_verify_file(options_.ca_file, ec);
        }
        if (ec) return Status(StatusCode::kFailedPrecondition, "CA file '" + options_.ca_file + "': " + ec.message());
        c->secure.emplace(c->ioc, *c->ssl_ctx);
        if (!SSL_set_tlsext_host_name(c->secure->native_handle(), u.host.c_str())) {
          return Status(StatusCode::kInternal, "TLS: cannot set the server name");
        }
        c->secure->set_verify_callback(net::ssl::host_name_verification(u.host));
      } else {
        c->plain.emplace(c->ioc);
      }
      c->tcp_layer().expires_after(options_.timeout);
      c->tcp_layer().async_connect(endpoints, [&](beast::error_code e, const tcp::endpoint&) { ec = e; });
      c->Run();
      if (ec) return Status(StatusCode::kUnavailable, where + ": " + Describe("connect", ec));
      if (c->secure) {
        c->tcp_layer().expires_after(options_.timeout);
        c->secure->async_handshake(net::ssl::stream_base::client, [&](beast::error_code e) { ec = e; });
        c->Run();
        if (ec) return Status(StatusCode::kUnavailable, where + ": " + Describe("TLS handshake", ec));
      }
      conn_ = std::move(c);
    }
    Connection& c = *conn_;
    http::request<http::string_body> req(http::verb::put, u.base_path + path, 11);
    req.set(http::field::host, u.host);
    req.set(http::field::user_agent, "uwbd");
    req.set(http::field::content_type, "application/json");
    if (!options_.token.empty()) req.set(http::field::authorization, "Bearer " + options_.token);
    req.keep_alive(true);
    req.body() = json_body;
    req.prepare_payload();
    http::response_parser<http::string_body> parser;
    parser.body_limit(64 * 1024);
    beast::error_code ec;
    c.tcp_layer().expires_after(options_.timeout);
    auto on_done = [&](beast::error_code e, size_t) { ec = e; };
    if (c.secure) {
      http::async_write(*c.secure, req, on_done);
      c.Run();
      if (!ec) http::async_read(*c.secure, c.buffer, parser, on_done), c.Run();
    } else {
      http::async_write(*c.plain, req, on_done);
      c.Run();
      if (!ec) http::async_read(*c.plain, c.buffer, parser, on_done), c.Run();
    }
    if (ec) {
      conn_.reset();
      // A keep-alive connection the hub closed while idle: once more on a new one (PUT is idempotent).
      if (reused && ec != beast::error::timeout) continue;
      return Status(StatusCode::kUnavailable, where + ": " + Describe("request", ec));
    }
    const auto& res = parser.get();
    if (!res.keep_alive()) conn_.reset();
    const unsigned code = res.result_int();
    if (code >= 200 && code < 300) return Status::Ok();
    std::string body = res.body().substr(0, 200);
    for (char& ch : body) {
      if (ch == '\n' || ch == '\r') ch = ' ';
    }
    return Status(StatusCode::kFailedPrecondition, where + u.base_path + path + ": HTTP " + std::to_string(code) +
                                                       (body.empty() ? std::string() : " " + body));
  }
  return Status(StatusCode::kUnavailable, where + ": the connection closed twice");
}

}  // namespace uwb
