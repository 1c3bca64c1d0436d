// Issue 14: the RolloutService through uwbd's ApiComponent: REST/JSON on a real HTTP server and gRPC
// on its port, a real rollout engine on the store thread over a real SQLite file, fake boards.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <fstream>
#include <future>
#include <thread>

#include "daemon/api/api_component.h"
#include "daemon/api/api_test_server.h"
#include "daemon/api/api_services.h"
#include "daemon/api/rollout_convert.h"
#include "daemon/app/component.h"
#include "daemon/http/http_server.h"
#include "daemon/http/http_test_client.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/ota/rollout_test_util.h"
#include "daemon/ota/store_fleet.h"
#include "tests/support/process_util.h"

namespace uwb {
namespace {

namespace http = boost::beast::http;
using ota_test::Command;
using ota_test::OtaStat;

class RolloutServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tmp_.path();
    auto opened = OwnedStoreRunner::Open(dir_ + "/uwbd.db");
    ASSERT_TRUE(opened.ok()) << opened.status().ToString();
    store_ = std::move(opened).value();
    // Three approved tags, then the engine, on the store thread (where it runs in uwbd).
    auto made = OnStore<Status>([this](Store& s) -> Status {
      for (uint64_t d = 1; d <= 3; ++d) {
        DeviceHello h;
        h.device_id = d;
        h.public_key[0] = static_cast<uint8_t>(d);
        h.firmware_version = "1.0.0";
        h.hardware_revision = "B1";
        if (auto u = s.UpsertDevicePending(h); !u.ok()) return u.status();
        if (auto a = s.ApproveDevice(d, static_cast<uint16_t>(d), DeviceRole::kTag); !a.ok()) return a.status();
      }
      RolloutEngineDeps deps;
      deps.store = &s;
      deps.control = &boards_;
      deps.clock = &clock_;
      deps.fleet = [&s] { return FleetFromStore(s); };
      deps.image = [](uint32_t id) -> std::optional<ImageInfo> {
        if (id != 7) return std::nullopt;
        return ImageInfo{7, "2.0.0", "B1"};
      };
      deps.on_event = [this](const RolloutEventRecord& e) { PublishRolloutEvent(hub_, e); };
      auto e = RolloutEngine::Open(deps);
      if (!e.ok()) return e.status();
      engine_ = std::move(*e);
      return Status::Ok();
    });
    ASSERT_TRUE(made.ok()) << made.ToString();
    ApiBackend backend;
    backend.post_to_store = [this](std::function<void(Store&)> work) { store_->Post(std::move(work)); };
    backend.rollouts = [this] { return engine_.get(); };
    server_ = std::make_unique<testing::ApiTestServer>(dir_, metrics_, hub_, key_);
    const Status api_started = server_->Start(std::move(backend));
    ASSERT_TRUE(api_started.ok()) << api_started.ToString();
  }
  void TearDown() override {
    server_.reset();
    OnStore<int>([this](Store&) {
      engine_.reset();
      return 0;
    });
    store_.reset();
  }
  template <typename T, typename F>
  T OnStore(F f) {
    auto r = RunOnStore<T>(*store_, std::chrono::seconds(30), std::move(f));
    EXPECT_TRUE(r.has_value());
    return r ? std::move(*r) : T{};
  }
  // A board's report, delivered as the daemon would: on the store thread.
  void Report(uint64_t d, v1::OtaState s, const std::string& running = "1.0.0") {
    OnStore<int>([this, d, s, running](Store&) {
      engine_->OnOtaStatus(d, OtaStat(s, 7, running));
      return 0;
    });
  }
  size_t Commands(Command::Kind k, uint64_t d) {
    return OnStore<size_t>([this, k, d](Store&) { return boards_.Count(k, d); });
  }
  testing::TestResponse Rest(http::verb verb, const std::string& target, const std::string& body = "",
                             bool auth = true) {
    return server_->Rest(verb, target, body, auth);
  }

  testing::TempDir tmp_{"uwb_rollout_api"};
  std::string dir_;
  MetricsRegistry metrics_;
  PositionHub hub_{&metrics_};
  KeyPair key_;
  ota_test::ManualClock clock_;
  ota_test::FakeBoards boards_;
  std::unique_ptr<OwnedStoreRunner> store_;
  std::unique_ptr<RolloutEngine> engine_;
  std::unique_ptr<testing::ApiTestServer> server_;
};

TEST_F(RolloutServiceTest, RestCreateShowPauseResumeAndErrors) {
  EXPECT_EQ(Rest(http::verb::post, "/v1/rollouts", R"({"image_id":7,"target":{"role":"tag"}})", false).result_int(), 401u);
  auto bad = Rest(http::verb::post, "/v1/rollouts", R"({"image_id":7,"target":{"role":"tag"},"waves":"1,0"})");
  EXPECT_EQ(bad.result_int(), 400u);
  EXPECT_NE(bad.body().find("waves[1]"), std::string::npos) << bad.body();
  auto missing = Rest(http::verb::post, "/v1/rollouts", R"({"image_id":8,"target":{"role":"tag"}})");
  EXPECT_EQ(missing.result_int(), 404u) << missing.body();
  auto no_target = Rest(http::verb::post, "/v1/rollouts", R"({"image_id":7})");
  EXPECT_EQ(no_target.result_int(), 400u) << no_target.body();

  auto created = Rest(http::verb::post, "/v1/rollouts",
                      R"({"image_id":7,"target":{"role":"tag"},"waves":"1,100%","max_failure_ratio":0.5})");
  ASSERT_EQ(created.result_int(), 200u) << created.body();
  EXPECT_NE(created.body().find("ROLLOUT_STATE_RUNNING"), std::string::npos) << created.body();
  EXPECT_NE(created.body().find("\"0x0000000000000001\""), std::string::npos) << "board ids as hex: " << created.body();
  EXPECT_EQ(Commands(Command::kOffer, 1), 1u);
  EXPECT_EQ(Commands(Command::kOffer, 2), 0u);

  Report(1, v1::OTA_STATE_DOWNLOADING);
  Report(1, v1::OTA_STATE_READY);
  EXPECT_EQ(Commands(Command::kApply, 1), 1u);
  Report(1, v1::OTA_STATE_APPLIED, "2.0.0");
  auto shown = Rest(http::verb::get, "/v1/rollouts/1");
  ASSERT_EQ(shown.result_int(), 200u) << shown.body();
  EXPECT_NE(shown.body().find("BOARD_ROLLOUT_STATE_SUCCEEDED"), std::string::npos) << shown.body();
  EXPECT_NE(shown.body().find("BOARD_ROLLOUT_STATE_OFFERED"), std::string::npos) << shown.body();
  EXPECT_NE(shown.body().find("\"current_wave\":2"), std::string::npos) << shown.body();

  auto paused = Rest(http::verb::post, "/v1/rollouts/1:pause", "{}");
  ASSERT_EQ(paused.result_int(), 200u) << paused.body();
  EXPECT_NE(paused.body().find("ROLLOUT_STATE_PAUSED"), std::string::npos);
  Report(2, v1::OTA_STATE_READY);
  EXPECT_EQ(Commands(Command::kApply, 2), 0u) << "paused";
  auto resumed = Rest(http::verb::post, "/v1/rollouts/1:resume", "{}");
  ASSERT_EQ(resumed.result_int(), 200u) << resumed.body();
  EXPECT_EQ(Commands(Command::kApply, 2), 1u);

  auto list = Rest(http::verb::get, "/v1/rollouts");
  ASSERT_EQ(list.result_int(), 200u);
  EXPECT_NE(list.body().find("\"wave_progress\""), std::string::npos) << list.body();
  EXPECT_EQ(Rest(http::verb::get, "/v1/rollouts/99").result_int(), 404u);
  auto events = Rest(http::verb::get, "/v1/rollouts/1/events");
  ASSERT_EQ(events.result_int(), 200u);
  EXPECT_NE(events.body().find("resumed by token:"), std::string::npos) << events.body();
  auto again = Rest(http::verb::post, "/v1/rollouts", R"({"image_id":7,"target":{"role":"tag"}})");
  EXPECT_EQ(again.result_int(), 412u) << "boards 2 and 3 are busy in rollout 1: " << again.body();
  EXPECT_NE(again.body().find("in rollout 1"), std::string::npos) << again.body();
}

TEST_F(RolloutServiceTest, GrpcWatchSeesEventsAndAbortRollsBack) {
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->grpc_port()), grpc::InsecureChannelCredentials());
  auto stub = api::RolloutService::NewStub(channel);
  grpc::ClientContext wctx;
  wctx.AddMetadata("authorization", "Bearer " + server_->token());
  api::WatchRolloutEventsRequest wreq;
  auto reader = stub->WatchRolloutEvents(&wctx, wreq);
  reader->WaitForInitialMetadata();  // the stream is subscribed to the hub from here on

  grpc::ClientContext cctx;
  cctx.AddMetadata("authorization", "Bearer " + server_->token());
  api::CreateRolloutRequest creq;
  creq.set_image_id(7);
  creq.mutable_target()->mutable_boards()->add_board_ids(2);
  creq.mutable_target()->mutable_boards()->add_board_ids(3);
  creq.set_waves("100%");
  api::Rollout created;
  ASSERT_TRUE(stub->CreateRollout(&cctx, creq, &created).ok());
  EXPECT_EQ(created.boards_size(), 2);
  Report(2, v1::OTA_STATE_READY);
  Report(2, v1::OTA_STATE_TRIAL, "2.0.0");

  grpc::ClientContext actx;
  actx.AddMetadata("authorization", "Bearer " + server_->token());
  api::RolloutActionRequest areq;
  areq.set_id(created.id());
  api::Rollout aborted;
  ASSERT_TRUE(stub->AbortRollout(&actx, areq, &aborted).ok());
  EXPECT_EQ(aborted.state(), api::ROLLOUT_STATE_ABORTED);
  EXPECT_EQ(Commands(Command::kAbort, 2), 1u);
  EXPECT_EQ(Commands(Command::kAbort, 3), 1u);
  Report(2, v1::OTA_STATE_ROLLED_BACK);

  // The stream saw every change, in order: created, offers, ready, trial, aborted, rolled back.
  std::vector<std::string> seen;
  api::RolloutEvent e;
  while (reader->Read(&e)) {
    seen.push_back(std::to_string(e.board_id()) + ":" + e.state());
    if (e.board_id() == 2 && e.state() == "rolled_back") break;
  }
  wctx.TryCancel();
  const std::vector<std::string> want = {"0:running", "2:offered", "3:offered", "2:ready", "2:applying",
                                         "2:trial",   "3:failed",  "0:aborted", "2:rolled_back"};
  EXPECT_EQ(seen, want);

  grpc::ClientContext gctx;
  gctx.AddMetadata("authorization", "Bearer " + server_->token());
  api::GetRolloutRequest greq;
  greq.set_id(created.id());
  api::Rollout got;
  ASSERT_TRUE(stub->GetRollout(&gctx, greq, &got).ok());
  ASSERT_EQ(got.boards_size(), 2);
  EXPECT_EQ(got.boards(0).state(), api::BOARD_ROLLOUT_STATE_ROLLED_BACK);
  EXPECT_EQ(got.boards(1).state(), api::BOARD_ROLLOUT_STATE_FAILED);
  EXPECT_NE(got.boards(1).reason().find("aborted by token:"), std::string::npos) << got.boards(1).reason();
}

}  // namespace
}  // namespace uwb
