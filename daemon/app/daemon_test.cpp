#include "daemon/app/daemon.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "daemon/http/http_test_client.h"

namespace uwb {
namespace {

struct Journal {
  std::mutex mu;
  std::vector<std::string> events;
  void Add(std::string e) {
    std::lock_guard lock(mu);
    events.push_back(std::move(e));
  }
};

class RecordingComponent : public Component {
 public:
  RecordingComponent(std::string name, Journal* journal, bool fail = false)
      : name_(std::move(name)), journal_(journal), fail_(fail) {}
  const char* name() const override { return name_.c_str(); }
  Status Start(DaemonContext& ctx) override {
    journal_->Add("start " + name_);
    if (fail_) return Status(StatusCode::kUnavailable, "refused");
    // Components extend the route table and the metrics, and register shutdown hooks.
    ctx.http_routes.Add(HttpVerb::get, "/" + name_, [this](const HttpRequest& req, const RouteParams&) {
      return JsonResponse(req, HttpStatus::ok, "{\"component\":" + JsonQuote(name_) + "}");
    });
    ctx.metrics.AddCounter("test_" + name_ + "_total", "Test.").Increment();
    ctx.add_shutdown_hook("hook " + name_, [this] { journal_->Add("hook " + name_); });
    return Status::Ok();
  }
  void Stop() override { journal_->Add("stop " + name_); }

 private:
  std::string name_;
  Journal* journal_;
  bool fail_;
};

class DaemonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/uwbd_daemon_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    root_ = tmpl;
    settings_.state_dir = root_ + "/state";
    settings_.http_port = 0;
  }
  void TearDown() override { std::filesystem::remove_all(root_); }
  std::string root_;
  Settings settings_;
  Journal journal_;
};

// Runs a Daemon on its own thread and waits (up to 10 s) until it is ready; Stop() returns its exit code.
class BackgroundRun {
 public:
  explicit BackgroundRun(Daemon& d) : d_(d), runner_([this] { rc_ = d_.Run(); }) {
    for (int i = 0; i < 2000 && !d_.ready(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ~BackgroundRun() { Stop(); }
  int Stop() {
    if (runner_.joinable()) {
      d_.RequestStop();
      runner_.join();
    }
    return rc_;
  }

 private:
  Daemon& d_;
  int rc_ = -1;
  std::thread runner_;
};

TEST_F(DaemonTest, StartsInOrderServesRoutesAndStopsInReverse) {
  Daemon d(CommandLine{}, settings_);
  d.AddComponent(std::make_unique<RecordingComponent>("a", &journal_));
  d.AddComponent(std::make_unique<RecordingComponent>("b", &journal_));
  BackgroundRun run(d);
  ASSERT_TRUE(d.ready());
  const uint16_t port = d.http_port();
  auto b = testing::HttpGet("127.0.0.1", port, "/b");
  EXPECT_EQ(b.body(), "{\"component\":\"b\"}");
  auto metrics = testing::HttpGet("127.0.0.1", port, "/metrics");
  EXPECT_NE(metrics.body().find("\ntest_a_total 1\n"), std::string::npos);
  EXPECT_NE(metrics.body().find("\nuwbd_ready 1\n"), std::string::npos);
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port, "/healthz").body(), "{\"status\":\"ok\"}");
  EXPECT_EQ(run.Stop(), 0);
  EXPECT_FALSE(d.ready());
  EXPECT_EQ(journal_.events,
            (std::vector<std::string>{"start a", "start b", "stop b", "stop a", "hook b", "hook a"}));
  EXPECT_TRUE(std::filesystem::exists(settings_.state_dir + "/gateway.pub"));
}

TEST_F(DaemonTest, FailedStartStopsWhatStartedAndReturns1) {
  Daemon d(CommandLine{}, settings_);
  d.AddComponent(std::make_unique<RecordingComponent>("a", &journal_));
  d.AddComponent(std::make_unique<RecordingComponent>("bad", &journal_, /*fail=*/true));
  d.AddComponent(std::make_unique<RecordingComponent>("never", &journal_));
  EXPECT_EQ(d.Run(), 1);
  EXPECT_EQ(journal_.events, (std::vector<std::string>{"start a", "start bad", "stop a", "hook a"}));
}

TEST_F(DaemonTest, UnusableStateDirFailsStartUp) {
  std::filesystem::create_directories(root_);
  { std::ofstream(root_ + "/file") << "x"; }
  settings_.state_dir = root_ + "/file";
  Daemon d(CommandLine{}, settings_);
  d.AddComponent(std::make_unique<RecordingComponent>("a", &journal_));
  EXPECT_EQ(d.Run(), 1);
  EXPECT_TRUE(journal_.events.empty());
}

TEST_F(DaemonTest, ServesTheWebRootBehindTheRoutes) {
  std::filesystem::create_directories(root_ + "/web/assets");
  { std::ofstream(root_ + "/web/index.html") << "<!doctype html><p>dashboard</p>\n"; }
  { std::ofstream(root_ + "/web/assets/a.js") << "export {};\n"; }
  settings_.web_root = root_ + "/web";
  Daemon d(CommandLine{}, settings_);
  d.AddComponent(std::make_unique<RecordingComponent>("a", &journal_));
  BackgroundRun run(d);
  ASSERT_TRUE(d.ready());
  const uint16_t port = d.http_port();
  auto index = testing::HttpGet("127.0.0.1", port, "/");
  EXPECT_EQ(index.result(), boost::beast::http::status::ok);
  EXPECT_EQ(index.body(), "<!doctype html><p>dashboard</p>\n");
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port, "/assets/a.js")[boost::beast::http::field::content_type],
            "text/javascript; charset=utf-8");
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port, "/a").body(), "{\"component\":\"a\"}");
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port, "/healthz").body(), "{\"status\":\"ok\"}");
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port, "/v1/nothing").result(), boost::beast::http::status::not_found);
  EXPECT_EQ(run.Stop(), 0);
}

TEST_F(DaemonTest, MissingWebRootDisablesOnlyTheUi) {
  settings_.web_root = root_ + "/no-such-web";
  Daemon d(CommandLine{}, settings_);
  d.AddComponent(std::make_unique<RecordingComponent>("a", &journal_));
  BackgroundRun run(d);
  ASSERT_TRUE(d.ready());
  const uint16_t port = d.http_port();
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port, "/").result(), boost::beast::http::status::not_found);
  EXPECT_EQ(testing::HttpGet("127.0.0.1", port, "/healthz").body(), "{\"status\":\"ok\"}");
  EXPECT_EQ(run.Stop(), 0);
}

}  // namespace
}  // namespace uwb
