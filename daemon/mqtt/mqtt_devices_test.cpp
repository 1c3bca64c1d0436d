#include "daemon/mqtt/mqtt_devices.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace uwb {
namespace {

using Json = nlohmann::json;

DeviceRecord Anchor() {
  DeviceRecord d;
  d.device_id = 0xdeca000000000002ULL;
  d.role = DeviceRole::kAnchor;
  d.state = DeviceState::kApproved;
  d.firmware_version = "0.1.0";
  d.last_seen_ms = 1000000;
  d.acked_revision = 6;
  d.last_result_revision = 6;
  d.last_config_result = ConfigOutcome::kAccepted;
  return d;
}

TEST(MqttDevices, StatusSaysOnlineWithinTheWindow) {
  const DeviceRecord d = Anchor();
  EXPECT_EQ(DeviceStatusTopic("uwb/a", d.device_id), "uwb/a/devices/0xdeca000000000002/status");
  Json j = Json::parse(DeviceStatusJson(d, 1000000 + kMqttOnlineWindowMs, "a"));
  EXPECT_EQ(j["online"], true);
  EXPECT_EQ(j["state"], "approved");
  EXPECT_EQ(j["role"], "anchor");
  EXPECT_EQ(j["firmware"], "0.1.0");
  EXPECT_EQ(j["config_revision"], 6);
  EXPECT_EQ(j["config_result"], "accepted");
  EXPECT_EQ(j["site"], "a");
  j = Json::parse(DeviceStatusJson(d, 1000001 + kMqttOnlineWindowMs, "a"));
  EXPECT_EQ(j["online"], false);
  DeviceRecord never;
  never.device_id = 1;
  j = Json::parse(DeviceStatusJson(never, 5, "a"));
  EXPECT_EQ(j["online"], false);
  EXPECT_EQ(j["state"], "pending");
  EXPECT_FALSE(j.contains("role"));
}

TEST(MqttDevices, EventsForApprovalAndConfigAck) {
  DeviceRecord before = Anchor();
  before.state = DeviceState::kPending;
  before.last_result_revision = 5;
  DeviceRecord after = Anchor();
  after.last_config_result = ConfigOutcome::kRefused;
  after.last_config_error = "slot plan too long";
  const auto events = DeviceEvents(before, after, 2000, "a");
  ASSERT_EQ(events.size(), 2u);
  const Json a = Json::parse(events[0]);
  EXPECT_EQ(a["type"], "device_approved");
  EXPECT_EQ(a["from"], "pending");
  const Json c = Json::parse(events[1]);
  EXPECT_EQ(c["type"], "config_ack");
  EXPECT_EQ(c["revision"], 6);
  EXPECT_EQ(c["result"], "refused");
  EXPECT_EQ(c["error"], "slot plan too long");
  EXPECT_TRUE(DeviceEvents(after, after, 3000, "a").empty());
}

}  // namespace
}  // namespace uwb
