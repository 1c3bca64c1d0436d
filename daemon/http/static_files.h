// StaticFiles: serves the files of one directory (uwbd's web UI, setting `web_root`) over HTTP.
//
// Installed as the HttpRouter fallback, so every API route (/v1/..., /healthz, /metrics,
// /openapi.json) keeps priority; paths under the reserved prefixes are never looked up on disk
// (404 JSON as from the router), even if the directory holds such a file.
// - GET and HEAD only (405 with `Allow: GET, HEAD` otherwise).
// - `/` and any path ending in `/` serve that directory's index.html; a directory named without the
//   trailing slash is redirected (301) to it.
// - Content-Type from the file name extension (text types with charset=utf-8; unknown:
//   application/octet-stream) and `X-Content-Type-Options: nosniff`.
// - Caching: `ETag` (size and modification time), `Last-Modified`, `Cache-Control: no-cache` (the
//   browser revalidates every time, so a rebuilt UI is picked up at once); If-None-Match /
//   If-Modified-Since answer 304 without a body.
// - Confinement: the path is percent-decoded once, then `.` and `..` segments are refused (400),
//   hidden names (a segment starting with '.') are not served (404), and the resolved real path must
//   lie inside the real path of the root, so a symlink that points out of the root gives 404.
//   Symlinks that stay inside the root are followed. Only regular files are served.
// Files are read from disk on every request (no cache), at most `max_file_bytes` each (bigger: 500).
// Threads: Serve() is const and reentrant; it reads the file on the calling thread (the HTTP
// server's io thread), which is fine for a local directory of small files.
// Ownership: plain value; the directory is not held open.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/status.h"
#include "daemon/http/http_router.h"

namespace uwb {

struct StaticFilesOptions {
  std::string root;  // directory to serve
  // Path prefixes that belong to the API: "/v1" covers "/v1" and "/v1/...".
  std::vector<std::string> reserved_prefixes = {"/v1", "/healthz", "/metrics", "/openapi.json"};
  size_t max_file_bytes = 64u << 20;
};

class StaticFiles {
 public:
  // Resolves and checks the root: it must be an existing, readable directory. On failure returns
  // kNotFound / kFailedPrecondition / kUnavailable with a message naming the directory and the
  // reason. A root without index.html is served (with a warning in *warning), since `/` then gives 404.
  static Result<std::unique_ptr<StaticFiles>> Open(StaticFilesOptions options, std::string* warning);

  // The response to one request (any method; see the header comment).
  HttpResponse Serve(const HttpRequest& req) const;

  // The canonical path of the root.
  const std::string& root() const { return root_; }

 private:
  explicit StaticFiles(StaticFilesOptions options, std::string root)
      : options_(std::move(options)), root_(std::move(root)) {}
  StaticFilesOptions options_;
  std::string root_;
};

// The Content-Type for a file name by its extension, e.g. "text/javascript; charset=utf-8" for
// "index-abc.js"; "application/octet-stream" when unknown.
std::string_view ContentTypeForFile(std::string_view name);

// Decodes %XX escapes of a URL path into *out ('+' stays '+'). False for a malformed escape or an
// encoded NUL byte.
bool PercentDecodePath(std::string_view in, std::string* out);

}  // namespace uwb
