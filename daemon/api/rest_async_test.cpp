// The REST mapping does not hold the HTTP thread while a call waits for the store: with the store
// thread parked (an injected gate in ApiBackend::post_to_store), a REST call stays pending while
// other requests on the same single-threaded HTTP server complete; once the store runs again the
// parked call completes normally. Real SQLite file, real sockets on loopback, one io thread.
#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <future>
#include <mutex>
#include <thread>

#include "daemon/api/api_component.h"
#include "daemon/api/api_test_server.h"
#include "daemon/app/component.h"
#include "daemon/http/http_server.h"
#include "daemon/http/http_test_client.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "tests/support/process_util.h"

namespace uwb {
namespace {

namespace http = boost::beast::http;

// Store work runs on an OwnedStoreRunner unless the gate is closed; then it waits in `parked`.
class GatedStore {
 public:
  explicit GatedStore(const std::string& path) {
    Result<std::unique_ptr<OwnedStoreRunner>> opened = OwnedStoreRunner::Open(path);
    EXPECT_TRUE(opened.ok()) << opened.status().ToString();
    if (opened.ok()) runner_ = std::move(opened).value();
  }
  void Post(std::function<void(Store&)> work) {
    std::lock_guard lock(mu_);
    if (closed_) {
      parked_.push_back(std::move(work));
      cv_.notify_all();
      return;
    }
    runner_->Post(std::move(work));
  }
  void Close() {
    std::lock_guard lock(mu_);
    closed_ = true;
  }
  void Open() {
    std::lock_guard lock(mu_);
    closed_ = false;
    for (auto& w : parked_) runner_->Post(std::move(w));
    parked_.clear();
  }
  size_t parked() {
    std::lock_guard lock(mu_);
    return parked_.size();
  }
  bool WaitParked(size_t n, std::chrono::seconds limit) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, limit, [&] { return parked_.size() >= n; });
  }

 private:
  std::unique_ptr<OwnedStoreRunner> runner_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool closed_ = false;
  std::deque<std::function<void(Store&)>> parked_;
};

class RestAsyncTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tmp_.path();
    store_ = std::make_unique<GatedStore>(dir_ + "/uwbd.db");
    server_ = std::make_unique<testing::ApiTestServer>(dir_, metrics_, hub_, key_);
    server_->routes().Add(HttpVerb::get, "/healthz", [](const HttpRequest& req, const RouteParams&) {
      return JsonResponse(req, HttpStatus::ok, "{\"status\":\"ok\"}");
    });
    ApiBackend backend;
    backend.post_to_store = [this](std::function<void(Store&)> work) { store_->Post(std::move(work)); };
    const Status started = server_->Start(std::move(backend));  // one io thread serves all HTTP
    ASSERT_TRUE(started.ok()) << started.ToString();
  }
  void TearDown() override {
    store_->Open();
    server_.reset();
    store_.reset();
  }

  // Sends a request on its own connection and returns a future of the response.
  std::future<testing::TestResponse> Send(http::verb verb, const std::string& target, std::string body = "") {
    auto conn = std::make_shared<testing::TestHttpConnection>("127.0.0.1", server_->port());
    return std::async(std::launch::async, [conn, verb, target, body, token = server_->token()] {
      http::request<http::string_body> req(verb, target, 11);
      req.set(http::field::host, "localhost");
      req.set(http::field::authorization, "Bearer " + token);
      req.body() = body;
      req.prepare_payload();
      http::write(conn->socket(), req);
      return conn->Read();
    });
  }

  testing::TempDir tmp_{"uwb_rest_async"};
  std::string dir_;
  MetricsRegistry metrics_;
  PositionHub hub_{&metrics_};
  KeyPair key_;
  std::unique_ptr<GatedStore> store_;
  std::unique_ptr<testing::ApiTestServer> server_;
};

TEST_F(RestAsyncTest, ParkedStoreCallDoesNotHoldUpOtherRequests) {
  // Sanity: with the store running the call completes.
  auto created = Send(http::verb::post, "/v1/anchors", R"({"id":"A1","x_m":1,"y_m":2,"z_m":3})");
  ASSERT_EQ(created.get().result_int(), 200u);

  store_->Close();
  auto slow = Send(http::verb::get, "/v1/anchors");
  ASSERT_TRUE(store_->WaitParked(1, std::chrono::seconds(30)));  // the call reached the store and waits

  // While it waits: /healthz, /openapi.json and a REST call that needs no store all complete on the
  // one HTTP thread (the last is refused by binding, before any store work).
  auto health = Send(http::verb::get, "/healthz");
  ASSERT_EQ(health.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  EXPECT_EQ(health.get().result_int(), 200u);
  auto openapi = Send(http::verb::get, "/openapi.json");
  ASSERT_EQ(openapi.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  EXPECT_EQ(openapi.get().result_int(), 200u);
  auto bad = Send(http::verb::post, "/v1/anchors", "{not json");
  ASSERT_EQ(bad.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  EXPECT_EQ(bad.get().result_int(), 400u);
  // A second store call parks too, independently of the first.
  auto slow2 = Send(http::verb::get, "/v1/anchors/A1");
  ASSERT_TRUE(store_->WaitParked(2, std::chrono::seconds(30)));

  // The parked calls are still pending: nothing ran their store work.
  EXPECT_EQ(store_->parked(), 2u);
  EXPECT_EQ(slow.wait_for(std::chrono::milliseconds(0)), std::future_status::timeout);

  store_->Open();
  const auto res = slow.get();
  EXPECT_EQ(res.result_int(), 200u) << res.body();
  EXPECT_NE(res.body().find("\"A1\""), std::string::npos) << res.body();
  const auto res2 = slow2.get();
  EXPECT_EQ(res2.result_int(), 200u) << res2.body();
}

TEST_F(RestAsyncTest, StoreThatNeverAnswersGives503AndKeepsTheConnectionUsable) {
  store_->Close();
  testing::TestHttpConnection conn("127.0.0.1", server_->port());
  http::request<http::string_body> req(http::verb::get, "/v1/anchors", 11);
  req.set(http::field::host, "localhost");
  req.set(http::field::authorization, "Bearer " + server_->token());
  req.prepare_payload();
  http::write(conn.socket(), req);
  const auto res = conn.Read();  // the store deadline (5 s) passes
  EXPECT_EQ(res.result_int(), 503u) << res.body();
  EXPECT_NE(res.body().find("UNAVAILABLE"), std::string::npos) << res.body();
  // Same connection, next request.
  EXPECT_EQ(conn.Request(http::verb::get, "/healthz").result_int(), 200u);
}

}  // namespace
}  // namespace uwb
