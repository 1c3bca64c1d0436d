// Fuzz target: the web UI's static-file path resolution (daemon/http/static_files.*), StaticFiles::
// Serve, over a temporary web root made at start-up (removed at exit) that holds files, a directory,
// a hidden file, a file shadowing an API path, and symlinks pointing out of the root and inside it;
// a secret file lies next to the root.
//
// Input: byte 0 picks the method (GET, HEAD, or another), then up to three lines: the request target,
// an If-None-Match value, an If-Modified-Since value. Targets with bytes the HTTP parser refuses
// (controls, space, DEL) are skipped: Serve never sees them.
// Invariants (the confinement rules of static_files.h): a 200 answer is GET/HEAD and its body is one
// of the files inside the root, never the secret outside it nor the file under a reserved API
// prefix; a 301 redirect goes to the canonical directory path plus "/", never protocol-relative.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <string_view>

#include "daemon/http/static_files.h"
#include "fuzz/fuzz_util.h"

namespace {

using namespace uwb;
namespace fs = std::filesystem;
namespace http = boost::beast::http;

const char kSecret[] = "outside the root: must never be served\n";

struct Site {
  fs::path base;
  std::unique_ptr<StaticFiles> files;
  std::map<std::string, std::string> servable;  // body -> name, of every file inside the root
  ~Site() {
    std::error_code ec;
    fs::remove_all(base, ec);
  }
};

void Write(Site* s, const fs::path& rel, const std::string& body, bool servable) {
  const fs::path p = s->base / rel;
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << body;
  if (servable) s->servable[body] = rel.string();
}

Site* Setup() {
  static Site site;
  Site* s = &site;
  s->base = fs::temp_directory_path() / ("uwb-fuzz-static-" + std::to_string(::getpid()));
  fs::remove_all(s->base);
  const fs::path web = "web";
  Write(s, web / "index.html", "<!doctype html><title>uwb</title>\n", true);
  Write(s, web / "assets" / "app-1234abcd.js", "console.log('hi');\n", true);
  Write(s, web / "assets" / "app.css", "body{margin:0}\n", true);
  Write(s, web / "assets" / "index.html", "<p>assets</p>\n", true);
  Write(s, web / "img" / "plan.png", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16), true);
  Write(s, web / "a b%.txt", "odd name\n", true);
  Write(s, web / ".hidden", "hidden: not for the web\n", false);
  Write(s, web / "v1" / "anchors", "a file shadowing the API\n", false);
  Write(s, "secret.txt", kSecret, false);
  fs::create_directories(s->base / "outside-dir");
  Write(s, fs::path("outside-dir") / "x.txt", kSecret + std::string("(dir)\n"), false);
  fs::create_symlink(s->base / "secret.txt", s->base / web / "leak.txt");
  fs::create_symlink(s->base / "outside-dir", s->base / web / "leakdir");
  fs::create_symlink("../secret.txt", s->base / web / "rel-leak.txt");
  fs::create_symlink(s->base / web / "assets" / "app.css", s->base / web / "alias.css");
  StaticFilesOptions options;
  options.root = (s->base / web).string();
  std::string warning;
  Result<std::unique_ptr<StaticFiles>> opened = StaticFiles::Open(options, &warning);
  FUZZ_CHECK(opened.ok(), opened.status().message());
  s->files = std::move(opened).value();
  return s;
}

std::string_view Line(std::string_view* rest) {
  const size_t nl = rest->find('\n');
  const std::string_view line = rest->substr(0, nl);
  *rest = nl == std::string_view::npos ? std::string_view() : rest->substr(nl + 1);
  return line;
}

bool HeaderValueOk(std::string_view v) {
  for (unsigned char c : v) {
    if ((c < 0x20 && c != '\t') || c == 0x7f) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Site* s = Setup();
  if (size == 0 || size > 4096) return -1;
  static constexpr http::verb kVerbs[] = {http::verb::get, http::verb::head, http::verb::post, http::verb::put};
  const http::verb verb = kVerbs[data[0] & 3];
  std::string_view rest(reinterpret_cast<const char*>(data + 1), size - 1);
  const std::string_view target = Line(&rest);
  const std::string_view inm = Line(&rest);
  const std::string_view ims = Line(&rest);
  if (target.empty()) return 0;
  for (unsigned char c : target) {
    if (c <= 0x20 || c == 0x7f) return 0;  // not a request-target the parser accepts
  }
  if (!HeaderValueOk(inm) || !HeaderValueOk(ims)) return 0;

  HttpRequest req(verb, std::string(target), 11);
  if (!inm.empty()) req.set(http::field::if_none_match, std::string(inm));
  if (!ims.empty()) req.set(http::field::if_modified_since, std::string(ims));
  const HttpResponse res = s->files->Serve(req);

  const unsigned status = res.result_int();
  FUZZ_CHECK(status == 200 || status == 301 || status == 304 || status == 400 || status == 404 || status == 405,
             "status is one the header documents");
  if (status == 200 || status == 304) {
    FUZZ_CHECK(verb == http::verb::get || verb == http::verb::head, "only GET and HEAD are served");
  }
  if (status == 200 && verb == http::verb::get) {
    FUZZ_CHECK(res.body().find("outside the root") == std::string::npos, "nothing outside the root is served");
    FUZZ_CHECK(s->servable.count(res.body()) == 1, "the body is a servable file inside the root");
  }
  if (status == 301) {
    const auto loc = res.find(http::field::location);
    FUZZ_CHECK(loc != res.end(), "a redirect has a Location");
    const std::string_view l(loc->value().data(), loc->value().size());
    // To the directory's canonical path plus '/', re-encoded: never protocol-relative ("//host",
    // "/\\host"), which a browser would read as another site.
    FUZZ_CHECK(!l.empty() && l[0] == '/', "a redirect is to an absolute path");
    FUZZ_CHECK(l.size() == 1 || (l[1] != '/' && l[1] != '\\'), "a redirect is never protocol-relative");
    const std::string_view lpath = l.substr(0, l.find_first_of("?#"));
    FUZZ_CHECK(!lpath.empty() && lpath.back() == '/', "a directory redirect ends with '/'");
  }
  return 0;
}
