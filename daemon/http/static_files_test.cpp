// StaticFiles over real HTTP on loopback: a temporary web root, an HttpServer with one API route and
// the static files as the router fallback.
#include "daemon/http/static_files.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#include "daemon/http/http_server.h"
#include "daemon/http/http_test_client.h"

#include "tests/support/status_util.h"

namespace uwb {
namespace {

namespace fs = std::filesystem;
namespace http = boost::beast::http;
using testing::TestHttpConnection;
using testing::TestResponse;

void WriteFile(const fs::path& p, const std::string& content) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << content;
}

class StaticFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() / ("uwbd-static-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(base_);
    root_ = base_ / "web";
    WriteFile(root_ / "index.html", kIndex);
    WriteFile(root_ / "assets" / "app-1234abcd.js", "console.log('hi');\n");
    WriteFile(root_ / "assets" / "app.css", "body{margin:0}\n");
    WriteFile(root_ / "img" / "plan.png", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
    WriteFile(root_ / ".hidden", "not for the web\n");
    WriteFile(root_ / "v1" / "anchors", "a file shadowing the API\n");
    WriteFile(root_ / "openapi.json", "{\"shadow\":true}\n");
    WriteFile(base_ / "secret.txt", "outside the root\n");
    fs::create_directories(base_ / "outside-dir");
    WriteFile(base_ / "outside-dir" / "x.txt", "outside dir\n");
    fs::create_symlink(base_ / "secret.txt", root_ / "leak.txt");
    fs::create_symlink(base_ / "outside-dir", root_ / "leakdir");
    fs::create_symlink(root_ / "assets" / "app.css", root_ / "alias.css");

    router_.Add(HttpVerb::get, "/healthz", [](const HttpRequest& req, const RouteParams&) {
      return JsonResponse(req, HttpStatus::ok, "{\"status\":\"ok\"}");
    });
    StaticFilesOptions options;
    options.root = root_.string();
    std::string error, warning;
    Result<std::unique_ptr<StaticFiles>> opened = StaticFiles::Open(options, &warning);
    ASSERT_TRUE(opened.ok()) << opened.status().ToString();
    files_ = std::move(opened).value();
    EXPECT_EQ(warning, "");
    router_.SetFallback([this](const HttpRequest& req, const RouteParams&) { return files_->Serve(req); });
    HttpServerOptions http_options;
    http_options.port = 0;
    server_ = std::make_unique<HttpServer>(io_, &router_, http_options);
    ASSERT_TRUE(testing::OkOr(server_->Start(), &error)) << error;
    thread_ = std::thread([this] { io_.run(); });
  }

  void TearDown() override {
    if (server_) {
      std::promise<void> done;
      boost::asio::post(io_, [&] {
        server_->Stop();
        done.set_value();
      });
      done.get_future().wait();
    }
    work_.reset();
    if (thread_.joinable()) thread_.join();
    server_.reset();
    fs::remove_all(base_);
  }

  TestResponse Get(const std::string& target, std::vector<std::pair<http::field, std::string>> headers = {}) {
    TestHttpConnection c("127.0.0.1", server_->port());
    http::request<http::string_body> req(http::verb::get, target, 11);
    req.set(http::field::host, "localhost");
    for (auto& [f, v] : headers) req.set(f, v);
    req.keep_alive(false);
    http::write(c.socket(), req);
    return c.Read();
  }

  TestResponse Send(http::verb method, const std::string& target) {
    TestHttpConnection c("127.0.0.1", server_->port());
    return c.Request(method, target, "", false);
  }

  static constexpr const char* kIndex = "<!doctype html><title>uwb</title><div id=app></div>\n";
  fs::path base_, root_;
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work_ =
      boost::asio::make_work_guard(io_);
  HttpRouter router_;
  std::unique_ptr<StaticFiles> files_;
  std::unique_ptr<HttpServer> server_;
  std::thread thread_;
};

TEST_F(StaticFilesTest, RootServesIndexHtml) {
  const TestResponse r = Get("/");
  EXPECT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(r.body(), kIndex);
  EXPECT_EQ(r[http::field::content_type], "text/html; charset=utf-8");
  EXPECT_EQ(r["X-Content-Type-Options"], "nosniff");
  EXPECT_EQ(Get("/index.html").body(), kIndex);
  EXPECT_EQ(Get("/index.html?x=1#frag").body(), kIndex);
}

TEST_F(StaticFilesTest, MimeTypesAndBinaryContent) {
  TestResponse js = Get("/assets/app-1234abcd.js");
  EXPECT_EQ(js.result(), http::status::ok);
  EXPECT_EQ(js[http::field::content_type], "text/javascript; charset=utf-8");
  EXPECT_EQ(js.body(), "console.log('hi');\n");
  EXPECT_EQ(Get("/assets/app.css")[http::field::content_type], "text/css; charset=utf-8");
  TestResponse png = Get("/img/plan.png");
  EXPECT_EQ(png[http::field::content_type], "image/png");
  EXPECT_EQ(png.body(), std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
  EXPECT_EQ(Get("/assets/app%2Ecss").body(), "body{margin:0}\n");  // decoded once: app.css
}

TEST_F(StaticFilesTest, MissingFilesAre404) {
  EXPECT_EQ(Get("/nope.js").result(), http::status::not_found);
  EXPECT_EQ(Get("/assets/nope/").result(), http::status::not_found);
  EXPECT_EQ(Get("/img/").result(), http::status::not_found);  // a directory without index.html
}

TEST_F(StaticFilesTest, ApiRoutesKeepPriority) {
  EXPECT_EQ(Get("/healthz").body(), "{\"status\":\"ok\"}");
  // Files under the reserved prefixes are never served, even when present in the root.
  TestResponse v1 = Get("/v1/anchors");
  EXPECT_EQ(v1.result(), http::status::not_found);
  EXPECT_EQ(v1[http::field::content_type], "application/json");
  EXPECT_EQ(Get("/%761/anchors").result(), http::status::not_found);  // %76 = 'v'
  EXPECT_EQ(Get("/openapi.json").result(), http::status::not_found);
  EXPECT_EQ(Send(http::verb::post, "/v1/nothing").result(), http::status::not_found);
  // A reserved path with another method keeps the router's 405.
  EXPECT_EQ(Send(http::verb::post, "/healthz").result(), http::status::method_not_allowed);
}

TEST_F(StaticFilesTest, OnlyGetAndHead) {
  for (http::verb v : {http::verb::post, http::verb::put, http::verb::delete_, http::verb::patch}) {
    TestResponse r = Send(v, "/index.html");
    EXPECT_EQ(r.result(), http::status::method_not_allowed) << http::to_string(v);
    EXPECT_EQ(r[http::field::allow], "GET, HEAD");
  }
}

TEST_F(StaticFilesTest, HeadHasHeadersAndNoBody) {
  TestHttpConnection c("127.0.0.1", server_->port());
  http::request<http::string_body> req(http::verb::head, "/index.html", 11);
  req.set(http::field::host, "localhost");
  http::write(c.socket(), req);
  boost::beast::flat_buffer buf;
  http::response_parser<http::string_body> parser;
  parser.skip(true);  // a HEAD response has no body whatever its Content-Length says
  http::read(c.socket(), buf, parser);
  const auto& r = parser.get();
  EXPECT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(r[http::field::content_type], "text/html; charset=utf-8");
  EXPECT_EQ(r[http::field::content_length], std::to_string(std::string(kIndex).size()));
  EXPECT_FALSE(r[http::field::etag].empty());
  // The connection is kept alive and the next response starts right after the header (no body bytes
  // were sent): a GET on the same connection reads cleanly.
  TestResponse next = c.Request(http::verb::get, "/assets/app.css", "", false);
  EXPECT_EQ(next.body(), "body{margin:0}\n");
}

TEST_F(StaticFilesTest, TraversalIsRefused) {
  for (const char* t : {"/../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E/secret.txt", "/assets/../../secret.txt",
                        "/assets/%2e%2e/%2e%2e/secret.txt", "/..%2fsecret.txt", "/assets/..%2F..%2Fsecret.txt",
                        "/./index.html", "/%2e/index.html"}) {
    TestResponse r = Get(t);
    EXPECT_EQ(r.result(), http::status::bad_request) << t;
    EXPECT_EQ(r.body().find("outside"), std::string::npos) << t;
  }
}

TEST_F(StaticFilesTest, SymlinksOutOfTheRootAre404) {
  EXPECT_EQ(Get("/leak.txt").result(), http::status::not_found);
  EXPECT_EQ(Get("/leakdir/x.txt").result(), http::status::not_found);
  EXPECT_EQ(Get("/leakdir/").result(), http::status::not_found);
  // A symlink that stays inside the root is served.
  TestResponse alias = Get("/alias.css");
  EXPECT_EQ(alias.result(), http::status::ok);
  EXPECT_EQ(alias.body(), "body{margin:0}\n");
}

TEST_F(StaticFilesTest, HiddenAndMalformedPaths) {
  EXPECT_EQ(Get("/.hidden").result(), http::status::not_found);
  EXPECT_EQ(Get("/%2ehidden").result(), http::status::not_found);
  EXPECT_EQ(Get("/index%zz.html").result(), http::status::bad_request);
  EXPECT_EQ(Get("/index.html%00.png").result(), http::status::bad_request);
  EXPECT_EQ(Get("/index.html%2").result(), http::status::bad_request);
}

TEST_F(StaticFilesTest, DirectoryWithoutSlashRedirects) {
  WriteFile(root_ / "docs" / "index.html", "docs\n");
  TestResponse r = Get("/docs?a=b");
  EXPECT_EQ(r.result(), http::status::moved_permanently);
  EXPECT_EQ(r[http::field::location], "/docs/?a=b");
  EXPECT_EQ(Get("/docs/").body(), "docs\n");
}

// Issue 9: `GET //assets` answered `Location: //assets/`, which a browser follows to host "assets".
TEST_F(StaticFilesTest, RedirectsNeverGoToAProtocolRelativePath) {
  fs::create_directories(root_ / "we ird");
  WriteFile(root_ / "we ird" / "index.html", "w\n");
  for (const char* t : {"//assets", "///assets", "/%2F%2Fassets", "/%2fassets", "//assets?x=1"}) {
    TestResponse r = Get(t);
    EXPECT_EQ(r.result(), http::status::moved_permanently) << t;
    const std::string location(r[http::field::location]);
    EXPECT_EQ(location.rfind("/assets/", 0), 0u) << t << " -> " << location;
  }
  EXPECT_EQ(Get("//assets?x=1")[http::field::location], "/assets/?x=1");
  EXPECT_EQ(Get("//we%20ird")[http::field::location], "/we%20ird/");
}

TEST_F(StaticFilesTest, ConditionalRequests) {
  TestResponse first = Get("/assets/app.css");
  const std::string etag(first[http::field::etag]);
  const std::string modified(first[http::field::last_modified]);
  ASSERT_FALSE(etag.empty());
  ASSERT_FALSE(modified.empty());
  EXPECT_EQ(modified.substr(modified.size() - 4), " GMT");
  EXPECT_EQ(first[http::field::cache_control], "no-cache");

  TestResponse same = Get("/assets/app.css", {{http::field::if_none_match, etag}});
  EXPECT_EQ(same.result(), http::status::not_modified);
  EXPECT_EQ(same.body(), "");
  EXPECT_EQ(same[http::field::etag], etag);
  EXPECT_EQ(Get("/assets/app.css", {{http::field::if_none_match, "\"other\", W/" + etag}}).result(),
            http::status::not_modified);
  EXPECT_EQ(Get("/assets/app.css", {{http::field::if_none_match, "\"other\""}}).result(), http::status::ok);
  EXPECT_EQ(Get("/assets/app.css", {{http::field::if_modified_since, modified}}).result(),
            http::status::not_modified);
  EXPECT_EQ(Get("/assets/app.css", {{http::field::if_modified_since, "Thu, 01 Jan 1970 00:00:00 GMT"}}).result(),
            http::status::ok);
  EXPECT_EQ(Get("/assets/app.css", {{http::field::if_modified_since, "yesterday"}}).result(), http::status::ok);

  // A rebuilt file gets a new validator and is sent again.
  WriteFile(root_ / "assets" / "app.css", "body{margin:1px}\n");
  TestResponse changed = Get("/assets/app.css", {{http::field::if_none_match, etag}});
  EXPECT_EQ(changed.result(), http::status::ok);
  EXPECT_EQ(changed.body(), "body{margin:1px}\n");
  EXPECT_NE(changed[http::field::etag], etag);
}

TEST(StaticFilesOpen, BadRootsAreErrors) {
  std::string error, warning;
  StaticFilesOptions o;
  o.root = "/nonexistent/uwbd-web";
  EXPECT_FALSE(testing::OkOr(StaticFiles::Open(o, &warning), &error));
  EXPECT_NE(error.find("/nonexistent/uwbd-web"), std::string::npos) << error;

  const fs::path file = fs::temp_directory_path() / ("uwbd-static-file-" + std::to_string(::getpid()));
  WriteFile(file, "x");
  o.root = file.string();
  error.clear();
  EXPECT_FALSE(testing::OkOr(StaticFiles::Open(o, &warning), &error));
  EXPECT_NE(error.find("not a directory"), std::string::npos) << error;
  fs::remove(file);

  const fs::path empty = fs::temp_directory_path() / ("uwbd-static-empty-" + std::to_string(::getpid()));
  fs::create_directories(empty);
  o.root = empty.string();
  error.clear();
  EXPECT_TRUE(testing::OkOr(StaticFiles::Open(o, &warning), &error)) << error;
  EXPECT_NE(warning.find("no index.html"), std::string::npos) << warning;
  fs::remove_all(empty);
}

TEST(StaticFilesHelpers, ContentTypes) {
  EXPECT_EQ(ContentTypeForFile("a/b/index.HTML"), "text/html; charset=utf-8");
  EXPECT_EQ(ContentTypeForFile("x.mjs"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentTypeForFile("x.js.map"), "application/json");
  EXPECT_EQ(ContentTypeForFile("icons.svg"), "image/svg+xml");
  EXPECT_EQ(ContentTypeForFile("font.woff2"), "font/woff2");
  EXPECT_EQ(ContentTypeForFile("blob"), "application/octet-stream");
  EXPECT_EQ(ContentTypeForFile("dir.d/blob"), "application/octet-stream");
  EXPECT_EQ(ContentTypeForFile("trailing."), "application/octet-stream");
}

TEST(StaticFilesHelpers, PercentDecode) {
  std::string out;
  EXPECT_TRUE(PercentDecodePath("/a%20b/%2E%2e+", &out));
  EXPECT_EQ(out, "/a b/..+");
  EXPECT_FALSE(PercentDecodePath("/%", &out));
  EXPECT_FALSE(PercentDecodePath("/%4", &out));
  EXPECT_FALSE(PercentDecodePath("/%g0", &out));
  EXPECT_FALSE(PercentDecodePath("/%00", &out));
}

}  // namespace
}  // namespace uwb
