// The MQTT publisher's OTA device status against a real mosquitto (issues 14, 16): an in-process
// MqttPublisher (uwbd's), a consumer that is mosquitto_sub. A board's OTA statuses are offered as
// the gateway's DeviceOtaTable listener offers them: a burst of download progress goes out at most
// once a second (the last one once the second has passed), every state change at once and in order.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/mqtt/mqtt_options.h"
#include "daemon/mqtt/mqtt_publisher.h"
#include "tests/mqtt/mqtt_test_util.h"

namespace uwb::testing {
namespace {

constexpr uint64_t kBoard = 0xdeca000000000042ULL;
const std::string kTopic = "uwb/ota-site/devices/0xdeca000000000042/status";

int64_t WallMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

DeviceOtaStatus Ota(v1::OtaState state, uint32_t bytes) {
  DeviceOtaStatus s;
  s.state = state;
  s.image_id = 4;
  s.image_version = "0.3.0";
  s.bytes_received = bytes;
  s.image_size_bytes = 100000;
  s.running_version = "0.2.0";
  s.updated_ms = WallMs();
  return s;
}

TEST(MqttDeviceOtaProcess, ProgressAtMostOnceASecondAndEveryStateChange) {
  Broker broker;
  ASSERT_NO_FATAL_FAILURE(broker.Start());
  Consumer consumer(broker, {"uwb/+/devices/+/status"});
  Settings settings;
  settings.site_id = "ota-site";
  settings.mqtt_url = broker.url();
  MqttOptions options;
  ASSERT_TRUE(MqttOptionsFromSettings(settings, "test", &options).ok());
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  MqttPublisher publisher(options, &hub, &metrics);
  ASSERT_TRUE(publisher.Start().ok());
  // A snapshot handled while not connected waits for the next one (uwbd offers one every 2 s).
  ASSERT_TRUE(WaitUntil([&] { return publisher.state() == MqttState::kConnected; }, std::chrono::seconds(10)));

  DeviceRecord d;
  d.device_id = kBoard;
  d.state = DeviceState::kApproved;
  d.role = DeviceRole::kTag;
  d.firmware_version = "0.2.0";
  d.last_seen_ms = WallMs();
  publisher.OfferDevices({d}, WallMs());
  ASSERT_TRUE(consumer.WaitFor(kTopic, std::chrono::seconds(10))) << consumer.output();
  EXPECT_TRUE(publisher.KnowsDevice(kBoard));

  // 2.5 s of progress every 50 ms (50 statuses), then verifying and ready right after.
  const size_t from = consumer.size();
  const auto start = std::chrono::steady_clock::now();
  for (uint32_t i = 1; i <= 50; ++i) {
    publisher.OfferDeviceOta(kBoard, Ota(v1::OTA_STATE_DOWNLOADING, i * 2000));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  publisher.OfferDeviceOta(kBoard, Ota(v1::OTA_STATE_VERIFYING, 100000));
  publisher.OfferDeviceOta(kBoard, Ota(v1::OTA_STATE_READY, 100000));
  const double burst_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(consumer.WaitFor(kTopic, std::chrono::seconds(5), nullptr,
                               [](const MqttMessage& m) { return m.json.is_object() && m.json.contains("ota") &&
                                                                 m.json["ota"]["state"] == "ready"; },
                               from))
      << consumer.output();
  std::vector<std::string> states;
  std::vector<int64_t> bytes;
  const auto msgs = consumer.Messages();
  for (size_t i = from; i < msgs.size(); ++i) {
    if (msgs[i].topic != kTopic || !msgs[i].json.contains("ota")) continue;
    states.push_back(msgs[i].json["ota"]["state"]);
    bytes.push_back(msgs[i].json["ota"]["bytes_received"].get<int64_t>());
  }
  std::string seen;
  for (size_t i = 0; i < states.size(); ++i) seen += states[i] + ":" + std::to_string(bytes[i]) + " ";
  // Every state change, in order, the last two at once.
  ASSERT_GE(states.size(), 3u) << seen;
  EXPECT_EQ(states[states.size() - 1], "ready") << seen;
  EXPECT_EQ(states[states.size() - 2], "verifying") << seen;
  EXPECT_EQ(states[0], "downloading") << seen;
  EXPECT_EQ(bytes[0], 2000) << seen;  // the first status at once
  // Progress: at most one message a second over the burst (plus the first), and growing.
  const size_t progress = states.size() - 2;
  EXPECT_LE(progress, size_t(burst_s) + 2) << seen << " in " << burst_s << " s";
  EXPECT_GE(progress, 2u) << seen;  // the held-back progress did go out
  for (size_t i = 1; i < progress; ++i) EXPECT_GT(bytes[i], bytes[i - 1]) << seen;
  std::fprintf(stderr, "published over %.2f s of 50 progress statuses: %s\n", burst_s, seen.c_str());
  publisher.Stop();
}

}  // namespace
}  // namespace uwb::testing
