#include "daemon/http/http_router.h"

#include <cstdint>
#include <cstdio>
#include <stdexcept>

namespace uwb {
namespace {

std::vector<std::string> SplitPath(std::string_view path) {
  std::vector<std::string> out;
  size_t i = 1;  // skip the leading '/'
  while (i <= path.size()) {
    size_t j = path.find('/', i);
    if (j == std::string_view::npos) j = path.size();
    out.emplace_back(path.substr(i, j - i));
    i = j + 1;
  }
  return out;
}

bool IsParam(const std::string& seg) { return seg.size() > 2 && seg.front() == '{' && seg.back() == '}'; }

bool Matches(const std::vector<std::string>& pattern, const std::vector<std::string>& path,
             RouteParams* params) {
  if (pattern.size() != path.size()) return false;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (IsParam(pattern[i])) {
      if (path[i].empty()) return false;
    } else if (pattern[i] != path[i]) {
      return false;
    }
  }
  if (params != nullptr) {
    for (size_t i = 0; i < pattern.size(); ++i) {
      if (IsParam(pattern[i])) params->Add(pattern[i].substr(1, pattern[i].size() - 2), path[i]);
    }
  }
  return true;
}

}  // namespace

std::string_view RouteParams::Get(std::string_view name) const {
  for (const auto& [k, v] : items_) {
    if (k == name) return v;
  }
  return {};
}

void HttpRouter::Insert(Route route, const std::string& pattern) {
  if (pattern.empty() || pattern.front() != '/') {
    throw std::invalid_argument("route pattern must start with '/': " + pattern);
  }
  for (const auto& r : routes_) {
    if (r.method == route.method && r.segments == route.segments) {
      throw std::invalid_argument("duplicate route: " + pattern);
    }
  }
  routes_.push_back(std::move(route));
}

void HttpRouter::Add(HttpVerb method, std::string pattern, HttpHandler handler) {
  Insert(Route{method, SplitPath(pattern), std::move(handler), {}, {}}, pattern);
}

void HttpRouter::AddAsync(HttpVerb method, std::string pattern, HttpAsyncHandler handler) {
  Insert(Route{method, SplitPath(pattern), {}, {}, std::move(handler)}, pattern);
}

void HttpRouter::AddStreamed(HttpVerb method, std::string pattern, uint64_t max_body_bytes, HttpStreamHandler handler) {
  Route r{method, SplitPath(pattern), {}, {}, {}};
  r.stream = std::move(handler);
  r.stream_max_body = max_body_bytes;
  Insert(std::move(r), pattern);
}

void HttpRouter::AddUpgrade(std::string pattern, HttpUpgradeHandler handler) {
  Insert(Route{HttpVerb::get, SplitPath(pattern), {}, std::move(handler), {}}, pattern);
}

HttpRouter::Match HttpRouter::Find(HttpVerb method, std::string_view target) const {
  Match m;
  const std::string_view path = target.substr(0, target.find('?'));
  if (path.empty() || path.front() != '/') return m;
  const std::vector<std::string> segments = SplitPath(path);
  for (const auto& r : routes_) {
    if (!Matches(r.segments, segments, nullptr)) continue;
    if (r.method == method) {
      m.kind = MatchKind::kFound;
      m.handler = r.handler ? &r.handler : nullptr;
      m.upgrade = r.upgrade ? &r.upgrade : nullptr;
      m.async = r.async ? &r.async : nullptr;
      m.stream = r.stream ? &r.stream : nullptr;
      m.stream_max_body = r.stream_max_body;
      m.params = RouteParams();
      Matches(r.segments, segments, &m.params);
      m.allow.clear();
      return m;
    }
    m.kind = MatchKind::kMethodNotAllowed;
    const std::string name(boost::beast::http::to_string(r.method));
    if (m.allow.find(name) == std::string::npos) m.allow += m.allow.empty() ? name : ", " + name;
  }
  if (m.kind == MatchKind::kNotFound && fallback_) {
    m.kind = MatchKind::kFound;
    m.handler = &fallback_;
  }
  return m;
}

namespace {

// Length of the well-formed UTF-8 sequence at the start of `s`, or 0 when it is not one.
size_t Utf8SequenceLength(std::string_view s) {
  const auto b = [&](size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char c = b(0);
  if (c < 0x80) return 1;
  size_t n = 0;
  uint32_t cp = 0;
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
    cp = c & 0x1Fu;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    cp = c & 0x0Fu;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    cp = c & 0x07u;
  } else {
    return 0;
  }
  if (s.size() < n) return 0;
  for (size_t i = 1; i < n; ++i) {
    if ((b(i) & 0xC0u) != 0x80u) return 0;
    cp = (cp << 6) | (b(i) & 0x3Fu);
  }
  if ((n == 3 && cp < 0x800) || (n == 4 && cp < 0x10000) || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
    return 0;
  }
  return n;
}

}  // namespace

bool IsValidUtf8(std::string_view s) {
  while (!s.empty()) {
    const size_t n = Utf8SequenceLength(s);
    if (n == 0) return false;
    s.remove_prefix(n);
  }
  return true;
}

std::string JsonQuote(std::string_view s) {
  std::string out = "\"";
  while (!s.empty()) {
    const size_t n = Utf8SequenceLength(s);
    if (n == 0) {
      out += "\\ufffd";  // not UTF-8: the replacement character
      s.remove_prefix(1);
      continue;
    }
    if (n > 1) {
      out.append(s.data(), n);
      s.remove_prefix(n);
      continue;
    }
    const auto c = static_cast<unsigned char>(s.front());
    s.remove_prefix(1);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
  return out;
}

HttpResponse JsonResponse(const HttpRequest& req, HttpStatus status, std::string json) {
  HttpResponse res(status, req.version());
  res.set(boost::beast::http::field::content_type, "application/json");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(json);
  res.prepare_payload();
  return res;
}

HttpResponse JsonError(const HttpRequest& req, HttpStatus status, std::string_view message) {
  return JsonResponse(req, status,
                      "{\"error\":{\"code\":" + std::to_string(static_cast<unsigned>(status)) +
                          ",\"message\":" + JsonQuote(message) + "}}");
}

}  // namespace uwb
