// HttpRouter: the route table of uwbd's HTTP server: (method, path pattern) -> handler.
//
// Patterns are absolute paths whose segments are literals or `{name}` (matches one non-empty
// segment, value available in RouteParams). The query string is ignored when matching. A path that
// matches with another method gives 405 (with an Allow header), no match gives 404; both with a JSON
// error body (JsonError).
// Upgrade routes (WebSocket) take over the connection: the handler receives the TCP stream and the
// request, and the server forgets the connection.
// An optional fallback handler (e.g. the web UI's static files) answers every request whose path
// matches no route, whatever its method; a path that some route matches never reaches it.
// Thread-safety: add every route before the server starts; afterwards the table is read-only and
// Find() may run on any thread. Handlers run on the server's io_context threads and must not block
// (post slow work elsewhere); an exception from a handler becomes a 500.
#pragma once

#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace uwb {

using HttpRequest = boost::beast::http::request<boost::beast::http::string_body>;
using HttpResponse = boost::beast::http::response<boost::beast::http::string_body>;
using HttpVerb = boost::beast::http::verb;
using HttpStatus = boost::beast::http::status;

// Values of `{name}` segments of the matched pattern, in pattern order.
class RouteParams {
 public:
  void Add(std::string name, std::string value) { items_.emplace_back(std::move(name), std::move(value)); }
  // The value of `name`, or "" if the pattern has no such segment.
  std::string_view Get(std::string_view name) const;
  size_t size() const { return items_.size(); }

 private:
  std::vector<std::pair<std::string, std::string>> items_;
};

using HttpHandler = std::function<HttpResponse(const HttpRequest&, const RouteParams&)>;
// Sends the response of an async route; call exactly once, from any thread (it only posts).
using HttpResponder = std::function<void(HttpResponse)>;
// `request` stays valid until the responder has been called.
using HttpAsyncHandler = std::function<void(const HttpRequest& request, const RouteParams&, HttpResponder)>;
using HttpPlainStream = boost::beast::tcp_stream;
using HttpTlsStream = boost::beast::ssl_stream<boost::beast::tcp_stream>;  // handshake done
// The connection an upgrade handler takes over.
using HttpUpgradeStream = std::variant<HttpPlainStream, HttpTlsStream>;
using HttpUpgradeHandler = std::function<void(HttpUpgradeStream stream, HttpRequest request, const RouteParams&)>;

// The receiver of a streamed request body (HttpRouter::AddStreamed): the server reads the body in
// pieces of at most 64 KiB and hands each to Write, in order, on the connection's strand (keep
// Write short: it delays that connection only). Destroyed without Finish when the client goes
// away, the body exceeds the route's limit (the server answers 413) or Write refuses.
class HttpBodySink {
 public:
  virtual ~HttpBodySink() = default;
  // False stops reading: the server sends Refusal() and closes the connection.
  virtual bool Write(std::span<const uint8_t> bytes) = 0;
  virtual HttpResponse Refusal() = 0;
  // The whole body arrived. Answer through `respond` exactly once, from any thread; do slow work
  // elsewhere (the sink may move itself there: it is handed over as a unique_ptr).
  static void Finish(std::unique_ptr<HttpBodySink> sink, HttpResponder respond) {
    HttpBodySink* raw = sink.get();
    raw->Complete(std::move(sink), std::move(respond));
  }

 private:
  virtual void Complete(std::unique_ptr<HttpBodySink> self, HttpResponder respond) = 0;
};
// Sees the request header (empty body) before the body is read; returns a sink for the body, or
// null with *refusal set (e.g. 401, 415): then the body is not read and the connection closes.
using HttpStreamHandler =
    std::function<std::unique_ptr<HttpBodySink>(const HttpRequest& header, const RouteParams&, HttpResponse* refusal)>;

class HttpRouter {
 public:
  // Throws std::invalid_argument for a pattern that does not start with '/' or an exact duplicate.
  void Add(HttpVerb method, std::string pattern, HttpHandler handler);
  // A route answered through an HttpResponder (for handlers that wait on other threads).
  void AddAsync(HttpVerb method, std::string pattern, HttpAsyncHandler handler);
  // A route whose body is streamed to a sink instead of buffered (large uploads), with its own body
  // limit (beyond it: 413).
  void AddStreamed(HttpVerb method, std::string pattern, uint64_t max_body_bytes, HttpStreamHandler handler);
  // A GET route whose handler takes over the connection (e.g. for a WebSocket upgrade).
  void AddUpgrade(std::string pattern, HttpUpgradeHandler handler);
  // The handler for requests whose path matches no route (instead of the 404). Replaces any earlier one.
  void SetFallback(HttpHandler handler) { fallback_ = std::move(handler); }

  enum class MatchKind { kFound, kMethodNotAllowed, kNotFound };
  struct Match {
    MatchKind kind = MatchKind::kNotFound;
    const HttpHandler* handler = nullptr;          // set for a normal route
    const HttpAsyncHandler* async = nullptr;       // set for an async route
    const HttpUpgradeHandler* upgrade = nullptr;   // set for an upgrade route
    const HttpStreamHandler* stream = nullptr;     // set for a streamed-body route
    uint64_t stream_max_body = 0;
    RouteParams params;
    std::string allow;                             // for kMethodNotAllowed: "GET, POST"
  };
  // `target` is the request target (path and optional query).
  Match Find(HttpVerb method, std::string_view target) const;

 private:
  struct Route {
    HttpVerb method;
    std::vector<std::string> segments;
    HttpHandler handler;
    HttpUpgradeHandler upgrade;
    HttpAsyncHandler async;
    HttpStreamHandler stream = {};
    uint64_t stream_max_body = 0;
  };
  void Insert(Route route, const std::string& pattern);
  std::vector<Route> routes_;
  HttpHandler fallback_;
};

// A response with a JSON body, the request's version and keep-alive, and Content-Type
// application/json. `json` must already be valid JSON.
HttpResponse JsonResponse(const HttpRequest& req, HttpStatus status, std::string json);
// {"error":{"code":<status>,"message":"<escaped message>"}}
HttpResponse JsonError(const HttpRequest& req, HttpStatus status, std::string_view message);
// `s` as a JSON string literal, quotes included. Bytes that are not valid UTF-8 become U+FFFD, so the
// result is always valid JSON whatever a client sent.
std::string JsonQuote(std::string_view s);
// True when `s` is well-formed UTF-8 (no overlong forms, surrogates or code points above U+10FFFF).
bool IsValidUtf8(std::string_view s);

}  // namespace uwb
