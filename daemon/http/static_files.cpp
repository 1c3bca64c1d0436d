#include "daemon/http/static_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <optional>

namespace uwb {
namespace {

namespace http = boost::beast::http;
namespace fs = std::filesystem;

struct MimeEntry {
  std::string_view ext;
  std::string_view type;
};

constexpr MimeEntry kMimeTypes[] = {
    {"html", "text/html; charset=utf-8"},
    {"htm", "text/html; charset=utf-8"},
    {"js", "text/javascript; charset=utf-8"},
    {"mjs", "text/javascript; charset=utf-8"},
    {"css", "text/css; charset=utf-8"},
    {"json", "application/json"},
    {"map", "application/json"},
    {"webmanifest", "application/manifest+json"},
    {"txt", "text/plain; charset=utf-8"},
    {"csv", "text/csv; charset=utf-8"},
    {"svg", "image/svg+xml"},
    {"png", "image/png"},
    {"jpg", "image/jpeg"},
    {"jpeg", "image/jpeg"},
    {"gif", "image/gif"},
    {"webp", "image/webp"},
    {"ico", "image/x-icon"},
    {"woff", "font/woff"},
    {"woff2", "font/woff2"},
    {"ttf", "font/ttf"},
    {"otf", "font/otf"},
    {"wasm", "application/wasm"},
    {"pdf", "application/pdf"},
};

bool IsReserved(std::string_view path, const std::vector<std::string>& prefixes) {
  for (const auto& p : prefixes) {
    if (path.size() >= p.size() && path.compare(0, p.size(), p) == 0 &&
        (path.size() == p.size() || path[p.size()] == '/')) {
      return true;
    }
  }
  return false;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string HttpDate(time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  static constexpr const char* kDays[] = {"Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"};
  static constexpr const char* kMonths[] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                            "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%s, %02d %s %04d %02d:%02d:%02d GMT", kDays[tm.tm_wday % 7], tm.tm_mday,
                kMonths[tm.tm_mon % 12], tm.tm_year + 1900, tm.tm_hour, tm.tm_min, tm.tm_sec);
  return buf;
}

// Parses an IMF-fixdate ("Sun, 06 Nov 1994 08:49:37 GMT"); nullopt for anything else.
std::optional<time_t> ParseHttpDate(std::string_view text) {
  static constexpr std::string_view kMonths = "JanFebMarAprMayJunJulAugSepOctNovDec";
  char wday[4] = {}, mon[4] = {};
  int day = 0, year = 0, hh = 0, mm = 0, ss = 0;
  const std::string s(text);
  int consumed = 0;
  if (std::sscanf(s.c_str(), "%3s, %2d %3s %4d %2d:%2d:%2d GMT%n", wday, &day, mon, &year, &hh, &mm, &ss,
                  &consumed) != 7 ||
      consumed != static_cast<int>(s.size())) {
    return std::nullopt;
  }
  const size_t m = kMonths.find(std::string_view(mon, 3));
  if (m == std::string_view::npos || m % 3 != 0) return std::nullopt;
  std::tm tm{};
  tm.tm_year = year - 1900;
  tm.tm_mon = static_cast<int>(m / 3);
  tm.tm_mday = day;
  tm.tm_hour = hh;
  tm.tm_min = mm;
  tm.tm_sec = ss;
  return timegm(&tm);
}

// True when an If-None-Match list ("a", W/"b", *) names `etag` (weak comparison).
bool EtagListMatches(std::string_view list, std::string_view etag) {
  size_t i = 0;
  while (i < list.size()) {
    while (i < list.size() && (list[i] == ' ' || list[i] == ',' || list[i] == '\t')) ++i;
    if (i >= list.size()) break;
    if (list[i] == '*') return true;
    if (list.compare(i, 2, "W/") == 0) i += 2;
    if (i >= list.size() || list[i] != '"') return false;
    const size_t end = list.find('"', i + 1);
    if (end == std::string_view::npos) return false;
    if (list.substr(i, end - i + 1) == etag) return true;
    i = end + 1;
  }
  return false;
}

// `rel` (decoded segments joined by '/') percent-encoded for a Location header: unreserved
// characters and '/' stay, everything else (including '\\', '%', '?', '#') becomes %XX.
std::string EncodePath(std::string_view rel) {
  std::string out;
  for (unsigned char c : rel) {
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '.' ||
        c == '_' || c == '~' || c == '/') {
      out += static_cast<char>(c);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

HttpResponse Redirect(const HttpRequest& req, std::string location) {
  HttpResponse res(HttpStatus::moved_permanently, req.version());
  res.set(http::field::location, location);
  res.set(http::field::content_type, "text/plain; charset=utf-8");
  res.keep_alive(req.keep_alive());
  res.body() = "moved to " + location + "\n";
  res.prepare_payload();
  return res;
}

}  // namespace

std::string_view ContentTypeForFile(std::string_view name) {
  const size_t slash = name.rfind('/');
  if (slash != std::string_view::npos) name.remove_prefix(slash + 1);
  const size_t dot = name.rfind('.');
  if (dot == std::string_view::npos || dot + 1 == name.size()) return "application/octet-stream";
  std::string ext(name.substr(dot + 1));
  for (char& c : ext) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  for (const auto& e : kMimeTypes) {
    if (e.ext == ext) return e.type;
  }
  return "application/octet-stream";
}

bool PercentDecodePath(std::string_view in, std::string* out) {
  out->clear();
  out->reserve(in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out->push_back(in[i]);
      continue;
    }
    if (i + 2 >= in.size()) return false;
    const int hi = HexValue(in[i + 1]);
    const int lo = HexValue(in[i + 2]);
    if (hi < 0 || lo < 0) return false;
    const char c = static_cast<char>(hi * 16 + lo);
    if (c == '\0') return false;
    out->push_back(c);
    i += 2;
  }
  return true;
}

Result<std::unique_ptr<StaticFiles>> StaticFiles::Open(StaticFilesOptions options, std::string* warning) {
  std::error_code ec;
  const fs::path canonical = fs::canonical(options.root, ec);
  if (ec) return Status(StatusCode::kNotFound, "web root '" + options.root + "': " + ec.message());
  if (!fs::is_directory(canonical, ec)) {
    return Status(StatusCode::kFailedPrecondition, "web root '" + options.root + "' is not a directory");
  }
  if (::access(canonical.c_str(), R_OK | X_OK) != 0) {
    return Status(StatusCode::kUnavailable, "web root '" + options.root + "': " + std::strerror(errno));
  }
  if (!fs::is_regular_file(canonical / "index.html", ec)) {
    *warning = "web root '" + options.root + "' has no index.html: '/' will answer 404";
  }
  return std::unique_ptr<StaticFiles>(new StaticFiles(std::move(options), canonical.string()));
}

HttpResponse StaticFiles::Serve(const HttpRequest& req) const {
  const std::string_view target(req.target().data(), req.target().size());
  const std::string_view raw_path = target.substr(0, target.find_first_of("?#"));
  const std::string_view query = raw_path.size() < target.size() ? target.substr(raw_path.size()) : "";
  std::string path;
  if (IsReserved(raw_path, options_.reserved_prefixes)) {
    return JsonError(req, HttpStatus::not_found, "no such resource");
  }
  if (!PercentDecodePath(raw_path, &path)) {
    return JsonError(req, HttpStatus::bad_request, "bad percent-encoding in path");
  }
  if (path.empty() || path.front() != '/') {
    return JsonError(req, HttpStatus::bad_request, "path must start with '/'");
  }
  if (IsReserved(path, options_.reserved_prefixes)) {
    return JsonError(req, HttpStatus::not_found, "no such resource");
  }
  const bool head = req.method() == http::verb::head;
  if (req.method() != http::verb::get && !head) {
    HttpResponse res = JsonError(req, HttpStatus::method_not_allowed, "method not allowed");
    res.set(http::field::allow, "GET, HEAD");
    return res;
  }

  // Relative path from the decoded segments; refuse dot segments, skip hidden names.
  std::string rel;
  size_t i = 1;
  while (i <= path.size()) {
    size_t j = path.find('/', i);
    if (j == std::string::npos) j = path.size();
    const std::string_view seg(path.data() + i, j - i);
    if (seg == "." || seg == "..") {
      return JsonError(req, HttpStatus::bad_request, "path has a '.' or '..' segment");
    }
    if (!seg.empty() && seg.front() == '.') return JsonError(req, HttpStatus::not_found, "no such file");
    if (!seg.empty()) {
      if (!rel.empty()) rel += '/';
      rel += seg;
    }
    i = j + 1;
  }
  const bool wants_dir = path.back() == '/';
  fs::path file = fs::path(root_) / rel;
  if (wants_dir) file /= "index.html";

  std::error_code ec;
  const fs::path real = fs::canonical(file, ec);
  if (ec) return JsonError(req, HttpStatus::not_found, "no such file");
  const std::string real_s = real.string();
  if (real_s != root_ && (real_s.size() <= root_.size() || real_s.compare(0, root_.size(), root_) != 0 ||
                          real_s[root_.size()] != '/')) {
    return JsonError(req, HttpStatus::not_found, "no such file");  // a symlink out of the root
  }
  struct stat st {};
  if (::stat(real.c_str(), &st) != 0) return JsonError(req, HttpStatus::not_found, "no such file");
  if (S_ISDIR(st.st_mode)) {
    // To the canonical form of the path, re-encoded from its segments: never "//host" or "/\\host",
    // which a browser would read as another site (GET //evil.example gave Location: //evil.example/).
    if (!wants_dir) return Redirect(req, "/" + EncodePath(rel) + "/" + std::string(query));
    return JsonError(req, HttpStatus::not_found, "no such file");
  }
  if (!S_ISREG(st.st_mode)) return JsonError(req, HttpStatus::not_found, "no such file");

  const int fd = ::open(real.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    return JsonError(req, errno == EACCES ? HttpStatus::forbidden : HttpStatus::not_found, "cannot open file");
  }
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return JsonError(req, HttpStatus::not_found, "no such file");
  }
  const auto size = static_cast<size_t>(st.st_size);
  if (size > options_.max_file_bytes) {
    ::close(fd);
    return JsonError(req, HttpStatus::internal_server_error, "file too large to serve");
  }

  char etag_buf[64];
  std::snprintf(etag_buf, sizeof(etag_buf), "\"%zx-%llx\"", size,
                static_cast<unsigned long long>(st.st_mtim.tv_sec) * 1000000000ull +
                    static_cast<unsigned long long>(st.st_mtim.tv_nsec));
  const std::string etag = etag_buf;

  HttpResponse res(HttpStatus::ok, req.version());
  res.keep_alive(req.keep_alive());
  res.set(http::field::etag, etag);
  res.set(http::field::last_modified, HttpDate(st.st_mtim.tv_sec));
  res.set(http::field::cache_control, "no-cache");

  bool not_modified = false;
  if (auto inm = req.find(http::field::if_none_match); inm != req.end()) {
    not_modified = EtagListMatches(std::string_view(inm->value().data(), inm->value().size()), etag);
  } else if (auto ims = req.find(http::field::if_modified_since); ims != req.end()) {
    const auto since = ParseHttpDate(std::string_view(ims->value().data(), ims->value().size()));
    not_modified = since.has_value() && st.st_mtim.tv_sec <= *since;
  }
  if (not_modified) {
    ::close(fd);
    res.result(HttpStatus::not_modified);
    return res;
  }

  res.set(http::field::content_type, std::string(ContentTypeForFile(real_s)));
  res.set("X-Content-Type-Options", "nosniff");
  if (head) {
    ::close(fd);
    res.content_length(size);
    return res;
  }
  std::string body(size, '\0');
  size_t got = 0;
  while (got < size) {
    const ssize_t n = ::read(fd, body.data() + got, size - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  ::close(fd);
  if (got != size) return JsonError(req, HttpStatus::internal_server_error, "file changed while being read");
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

}  // namespace uwb
