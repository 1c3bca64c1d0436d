// The "ota" object of the MQTT device status and its publication throttle (issues 14, 16).
#include "daemon/mqtt/mqtt_device_ota.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "daemon/mqtt/mqtt_devices.h"

namespace uwb {
namespace {

using Json = nlohmann::json;

constexpr uint64_t kBoard = 0xdeca000000000007ULL;

v1::OtaStatus Status(v1::OtaState state, uint32_t bytes, v1::OtaError error = v1::OTA_ERROR_NONE) {
  v1::OtaStatus s;
  s.set_state(state);
  s.set_image_id(3);
  s.set_image_version("0.2.0");
  s.set_bytes_received(bytes);
  s.set_error(error);
  if (error != v1::OTA_ERROR_NONE) s.set_error_detail("payload hash differs");
  s.set_running_version("0.1.0");
  return s;
}

DeviceOtaStatus Entry(v1::OtaState state, uint32_t bytes, int64_t at_ms, v1::OtaError error = v1::OTA_ERROR_NONE) {
  DeviceOtaTable t;
  return t.Apply(kBoard, Status(state, bytes, error), 10000, at_ms);
}

TEST(MqttDeviceOta, StatusCarriesTheOtaObjectWithProtoFieldNames) {
  DeviceRecord d;
  d.device_id = kBoard;
  d.state = DeviceState::kApproved;
  d.firmware_version = "0.1.0";
  const DeviceOtaStatus ota = Entry(v1::OTA_STATE_DOWNLOADING, 3700, 1797929710147);
  const Json j = Json::parse(DeviceStatusJson(d, 5, "a", &ota));
  ASSERT_TRUE(j.contains("ota")) << j.dump();
  const Json& o = j["ota"];
  EXPECT_EQ(o["state"], "downloading");
  EXPECT_EQ(o["image_id"], 3);
  EXPECT_EQ(o["image_version"], "0.2.0");
  EXPECT_EQ(o["bytes_received"], 3700);
  EXPECT_EQ(o["image_size_bytes"], 10000);
  EXPECT_EQ(o["error"], "");
  EXPECT_EQ(o["error_detail"], "");
  EXPECT_EQ(o["running_version"], "0.1.0");
  EXPECT_EQ(o["updated_ms"], 1797929710147);
  EXPECT_EQ(o.size(), 9u) << o.dump();
  EXPECT_EQ(OtaProgressPercent(ota), 37);
  // No OTA status: no object.
  EXPECT_FALSE(Json::parse(DeviceStatusJson(d, 5, "a")).contains("ota"));
  // Errors by their short names, states in lower case.
  const DeviceOtaStatus failed = Entry(v1::OTA_STATE_FAILED, 10000, 1, v1::OTA_ERROR_HASH_MISMATCH);
  const Json f = DeviceOtaJson(failed);
  EXPECT_EQ(f["state"], "failed");
  EXPECT_EQ(f["error"], "HASH_MISMATCH");
  EXPECT_EQ(f["error_detail"], "payload hash differs");
  EXPECT_EQ(DeviceOtaJson(Entry(v1::OTA_STATE_ROLLED_BACK, 0, 1, v1::OTA_ERROR_RESET_IN_TRIAL))["error"],
            "RESET_IN_TRIAL");
  EXPECT_EQ(DeviceOtaJson(Entry(v1::OTA_STATE_ROLLED_BACK, 0, 1))["state"], "rolled_back");
  EXPECT_EQ(OtaErrorShortName(static_cast<v1::OtaError>(99)), "99");
}

TEST(MqttDeviceOta, ProgressAtMostOnceASecondStateChangesAlways) {
  const DeviceOtaStatus a = Entry(v1::OTA_STATE_DOWNLOADING, 1000, 100);
  const DeviceOtaStatus b = Entry(v1::OTA_STATE_DOWNLOADING, 2000, 400);
  const DeviceOtaStatus same_bytes_later = Entry(v1::OTA_STATE_DOWNLOADING, 1000, 5000);
  const DeviceOtaStatus verifying = Entry(v1::OTA_STATE_VERIFYING, 2000, 450);
  EXPECT_TRUE(MqttOtaPublishDue(nullptr, 0, a, 0));
  EXPECT_FALSE(MqttOtaPublishDue(&a, 100, a, 100000));
  EXPECT_FALSE(MqttOtaPublishDue(&a, 100, b, 400));      // progress 300 ms later: held back
  EXPECT_FALSE(MqttOtaPublishDue(&a, 100, b, 1099));
  EXPECT_TRUE(MqttOtaPublishDue(&a, 100, b, 1100));      // a second after the last one
  EXPECT_TRUE(MqttOtaPublishDue(&a, 100, verifying, 450));  // a state change: at once
  EXPECT_FALSE(MqttOtaPublishDue(&a, 100, same_bytes_later, 100000));  // only the time moved
  const DeviceOtaStatus error = Entry(v1::OTA_STATE_DOWNLOADING, 1000, 200, v1::OTA_ERROR_FLASH);
  EXPECT_TRUE(MqttOtaPublishDue(&a, 100, error, 200));
  // What the publisher's queue merges: progress only, never a state or error change.
  EXPECT_TRUE(MqttOtaProgressOnly(a, b));
  EXPECT_FALSE(MqttOtaProgressOnly(a, verifying));
  EXPECT_FALSE(MqttOtaProgressOnly(a, error));
}

TEST(MqttDeviceOta, ThrottleHoldsProgressBackAndReleasesItOnceDue) {
  MqttOtaThrottle t;
  EXPECT_EQ(t.Choose(kBoard, 0), nullptr);
  // First status: published at once.
  t.Offer(kBoard, Entry(v1::OTA_STATE_DOWNLOADING, 1000, 0));
  const DeviceOtaStatus* c = t.Choose(kBoard, 0);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->bytes_received, 1000u);
  t.Published(kBoard, c, 0);
  EXPECT_TRUE(t.Due(0).empty());
  // Progress 200 ms later: the message still carries the published one; not due yet.
  t.Offer(kBoard, Entry(v1::OTA_STATE_DOWNLOADING, 3000, 200));
  c = t.Choose(kBoard, 200);
  EXPECT_EQ(c->bytes_received, 1000u);
  t.Published(kBoard, c, 200);
  EXPECT_TRUE(t.Due(500).empty());
  // A second after the first publication the held-back progress is due and goes out.
  ASSERT_EQ(t.Due(1000), std::vector<uint64_t>{kBoard});
  c = t.Choose(kBoard, 1000);
  EXPECT_EQ(c->bytes_received, 3000u);
  t.Published(kBoard, c, 1000);
  EXPECT_TRUE(t.Due(5000).empty());
  // State changes right after one another are each chosen at once.
  t.Offer(kBoard, Entry(v1::OTA_STATE_VERIFYING, 10000, 1010));
  c = t.Choose(kBoard, 1010);
  EXPECT_EQ(c->state, v1::OTA_STATE_VERIFYING);
  t.Published(kBoard, c, 1010);
  t.Offer(kBoard, Entry(v1::OTA_STATE_READY, 10000, 1020));
  c = t.Choose(kBoard, 1020);
  EXPECT_EQ(c->state, v1::OTA_STATE_READY);
  t.Published(kBoard, c, 1020);
  // After a reconnect everything is published again.
  t.ClearPublished();
  EXPECT_EQ(t.Due(1030), std::vector<uint64_t>{kBoard});
}

}  // namespace
}  // namespace uwb
