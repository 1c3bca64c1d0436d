// Each board's OTA status through the Devices API (issues 14, 16): an in-process Gateway over real
// loopback UDP and a real SQLite file, with a real firmware repository holding one signed image, and
// uwbd's ApiComponent on top of it (REST/JSON on a real HTTP server). An enrolled board sends sealed
// OtaStatus uplinks; GET /v1/devices/{id} and GET /v1/devices show them as Device.ota (state, image,
// bytes, the image's size from the repository, error names), and the table's listener (the MQTT
// publisher's feed) sees every status in order.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <chrono>
#include <fstream>
#include <future>
#include <mutex>
#include <thread>

#include "core/ota/firmware_image.h"
#include "daemon/api/api_component.h"
#include "daemon/api/api_test_server.h"
#include "daemon/api/board_id.h"
#include "daemon/app/component.h"
#include "daemon/firmware/image_signing.h"
#include "daemon/http/http_server.h"
#include "daemon/http/http_test_client.h"
#include "tests/gateway/gateway_rig.h"
#include "tests/gateway/test_board.h"

namespace uwb::testing {
namespace {

namespace http = boost::beast::http;
using nlohmann::json;

constexpr uint64_t kTag = 0xDECA0000000000C3ull;

int64_t WallMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

template <typename T>
T OnStore(Gateway& g, std::function<T(Store&)> f) {
  auto p = std::make_shared<std::promise<T>>();
  auto fut = p->get_future();
  g.RunOnStore([p, f = std::move(f)](Store& s) { p->set_value(f(s)); });
  EXPECT_EQ(fut.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  return fut.get();
}

v1::Uplink OtaUplink(v1::OtaState state, uint32_t image, uint32_t bytes, v1::OtaError error = v1::OTA_ERROR_NONE,
                     const std::string& detail = "") {
  v1::Uplink up;
  v1::OtaStatus* s = up.add_items()->mutable_ota_status();
  s->set_state(state);
  s->set_image_id(image);
  s->set_image_version("0.2.0");
  s->set_bytes_received(bytes);
  s->set_error(error);
  s->set_error_detail(detail);
  s->set_running_version("0.1.0");
  return up;
}

class GatewayDeviceOtaTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ota::GenerateReleaseKey(&release_pub_, &release_secret_).ok());
    rig_.options.firmware.trusted_keys = {release_pub_};
    gateway_ = std::make_unique<Gateway>(rig_.options, rig_.key, &rig_.metrics, &rig_.hub);
    const Status started = gateway_->Start();
    ASSERT_TRUE(started.ok()) << started.ToString();
    // One signed 10 KiB image in the repository.
    std::vector<uint8_t> payload(10 * 1024);
    for (size_t i = 0; i < payload.size(); ++i) payload[i] = uint8_t(i * 7);
    auto file = SignImage(payload, ImageSigningParams{{0, 2, 0}, 1, 1}, release_secret_);
    ASSERT_TRUE(file.ok()) << file.status().ToString();
    image_size_ = uint32_t(file->size());
    FirmwareRepository* repo = gateway_->firmware();
    const std::vector<uint8_t> bytes = *file;
    image_id_ = OnStore<uint32_t>(*gateway_, [repo, bytes](Store& s) -> uint32_t {
      auto up = repo->StartUpload();
      if (!up.ok() || !up->Append(bytes).ok() || !up->Finish().ok()) return 0;
      auto added = repo->Add(s, std::move(up).value(), "test");
      return added.ok() ? uint32_t(added->id) : 0;
    });
    ASSERT_GT(image_id_, 0u);
    // The listener the MQTT publisher uses: every status, in order, on the store thread.
    DeviceOtaTable* table = gateway_->device_ota();
    OnStore<int>(*gateway_, [this, table](Store&) {
      table->set_listener([this](uint64_t id, const DeviceOtaStatus& s) {
        std::lock_guard<std::mutex> lock(mu_);
        heard_.emplace_back(id, s);
      });
      return 0;
    });

    // uwbd's API on the gateway, as main.cpp wires it.
    ApiBackend backend;
    Gateway* g = gateway_.get();
    backend.post_to_store = [g](std::function<void(Store&)> work) { g->RunOnStore(std::move(work)); };
    backend.gateway = [g]() -> GatewayControl* { return g; };
    backend.device_ota = [g]() -> const DeviceOtaTable* { return g->device_ota(); };
    server_ = std::make_unique<ApiTestServer>(rig_.dir.path(), rig_.metrics, rig_.hub, rig_.key);
    const Status api_started = server_->Start(std::move(backend));
    ASSERT_TRUE(api_started.ok()) << api_started.ToString();
  }

  void TearDown() override {
    server_.reset();
    if (gateway_) gateway_->Stop();
    gateway_.reset();
  }

  json Get(const std::string& target) {
    const TestResponse res = server_->Rest(http::verb::get, target);
    EXPECT_EQ(res.result_int(), 200u) << target << ": " << res.body();
    return json::parse(res.body(), nullptr, false);
  }
  json Device() { return Get("/v1/devices/" + BoardIdText(kTag)); }
  // Polls GET /v1/devices/{id} until its ota.state is `state` (the uplink is handled on the gateway
  // thread, then the store thread).
  json WaitOtaState(const std::string& state) {
    json d;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (std::chrono::steady_clock::now() < deadline) {
      d = Device();
      if (d.is_object() && d.contains("ota") && d["ota"]["state"] == state) return d;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "no ota.state " << state << ": " << d.dump(1);
    return d;
  }

  // Hello -> Challenge -> proof -> Welcome ACCEPTED (enroll auto) -> ConfigPush, acked.
  void Enroll(TestBoard& tag) {
    ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
    v1::DownlinkMessage m;
    ASSERT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 3000));
    ASSERT_EQ(m.welcome().result(), v1::ENROLLMENT_RESULT_ACCEPTED);
    ASSERT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kConfigPush, &m, 3000));
    v1::Uplink ack;
    ack.add_items()->mutable_config_ack()->set_revision(m.config_push().revision());
    ack.mutable_items(0)->mutable_config_ack()->set_result(v1::CONFIG_RESULT_APPLIED);
    ASSERT_TRUE(tag.Send(tag.SealedFrame(ack)));
  }

  GatewayRig rig_{"uwbd-devota"};
  ota::ReleasePublicKey release_pub_{};
  ota::ReleaseSecretKey release_secret_{};
  std::unique_ptr<Gateway> gateway_;
  uint32_t image_id_ = 0;
  uint32_t image_size_ = 0;
  std::mutex mu_;
  std::vector<std::pair<uint64_t, DeviceOtaStatus>> heard_;
  std::unique_ptr<ApiTestServer> server_;
};

TEST_F(GatewayDeviceOtaTest, OtaStatusUplinksShowInTheDevicesApi) {
  TestBoard tag(kTag, 9, rig_.key.public_key, gateway_->udp_port());
  ASSERT_NO_FATAL_FAILURE(Enroll(tag));
  // Enrolled, no OtaStatus yet: no ota object.
  json d = Device();
  ASSERT_TRUE(d.is_object()) << d;
  EXPECT_EQ(d["state"], "DEVICE_STATE_APPROVED") << d.dump(1);
  EXPECT_FALSE(d.contains("ota")) << d.dump(1);

  // Downloading: bytes and the image's size from the repository (progress = 3700 / size).
  const int64_t before = WallMs();
  ASSERT_TRUE(tag.Send(tag.SealedFrame(OtaUplink(v1::OTA_STATE_DOWNLOADING, image_id_, 3700))));
  d = WaitOtaState("DEVICE_OTA_STATE_DOWNLOADING");
  const json o = d["ota"];
  EXPECT_EQ(o["image_id"], image_id_);
  EXPECT_EQ(o["image_version"], "0.2.0");
  EXPECT_EQ(o["bytes_received"], 3700);
  EXPECT_EQ(o["image_size_bytes"], image_size_);
  EXPECT_EQ(o["error"], "");
  EXPECT_EQ(o["running_version"], "0.1.0");
  const int64_t updated = std::stoll(o["updated_ms"].get<std::string>());  // int64: a JSON string
  EXPECT_GE(updated, before);
  EXPECT_LE(updated, WallMs());

  // More progress, then a failure with its error name and detail.
  ASSERT_TRUE(tag.Send(tag.SealedFrame(OtaUplink(v1::OTA_STATE_DOWNLOADING, image_id_, 9000))));
  ASSERT_TRUE(tag.Send(tag.SealedFrame(OtaUplink(v1::OTA_STATE_FAILED, image_id_, image_size_,
                                                 v1::OTA_ERROR_HASH_MISMATCH, "payload SHA-256 differs"))));
  d = WaitOtaState("DEVICE_OTA_STATE_FAILED");
  EXPECT_EQ(d["ota"]["error"], "HASH_MISMATCH") << d.dump(1);
  EXPECT_EQ(d["ota"]["error_detail"], "payload SHA-256 differs") << d.dump(1);
  EXPECT_EQ(d["ota"]["bytes_received"], image_size_) << d.dump(1);
  // The list carries the same object.
  const json list = Get("/v1/devices");
  ASSERT_EQ(list["devices"].size(), 1u) << list.dump(1);
  EXPECT_EQ(list["devices"][0]["ota"], d["ota"]);

  // An image the repository does not have: size 0 (unknown).
  ASSERT_TRUE(tag.Send(tag.SealedFrame(OtaUplink(v1::OTA_STATE_ROLLED_BACK, 777, 0, v1::OTA_ERROR_RESET_IN_TRIAL))));
  d = WaitOtaState("DEVICE_OTA_STATE_ROLLED_BACK");
  EXPECT_EQ(d["ota"]["image_id"], 777) << d.dump(1);
  EXPECT_EQ(d["ota"]["image_size_bytes"], 0) << d.dump(1);
  EXPECT_EQ(d["ota"]["error"], "RESET_IN_TRIAL") << d.dump(1);

  // The listener (the MQTT feed) heard every status, in order.
  std::lock_guard<std::mutex> lock(mu_);
  ASSERT_EQ(heard_.size(), 4u);
  EXPECT_EQ(heard_[0].first, kTag);
  EXPECT_EQ(heard_[0].second.bytes_received, 3700u);
  EXPECT_EQ(heard_[1].second.bytes_received, 9000u);
  EXPECT_EQ(heard_[2].second.state, v1::OTA_STATE_FAILED);
  EXPECT_EQ(heard_[2].second.error, v1::OTA_ERROR_HASH_MISMATCH);
  EXPECT_EQ(heard_[3].second.state, v1::OTA_STATE_ROLLED_BACK);
}

// A board that is not approved is not listened to: its OtaStatus never reaches the table.
TEST_F(GatewayDeviceOtaTest, AnUnapprovedBoardsStatusIsIgnored) {
  TestBoard tag(kTag, 9, rig_.key.public_key, gateway_->udp_port());
  ASSERT_NO_FATAL_FAILURE(Enroll(tag));
  const Result<ControlReply> rejected = [&] {
    auto f = gateway_->RejectDevice(kTag);
    EXPECT_EQ(f.wait_for(std::chrono::seconds(5)), std::future_status::ready);
    return f.get();
  }();
  ASSERT_TRUE(rejected.ok()) << rejected.status().ToString();
  ASSERT_TRUE(tag.Send(tag.SealedFrame(OtaUplink(v1::OTA_STATE_DOWNLOADING, image_id_, 100))));
  // A later status from an approved board would have been handled by now; give it the same time.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const json d = Device();
  EXPECT_EQ(d["state"], "DEVICE_STATE_REJECTED") << d.dump(1);
  EXPECT_FALSE(d.contains("ota")) << d.dump(1);
  std::lock_guard<std::mutex> lock(mu_);
  EXPECT_TRUE(heard_.empty());
}

}  // namespace
}  // namespace uwb::testing
