#include "daemon/omlox/omlox_location.h"

#include <gtest/gtest.h>

#include "daemon/mqtt/mqtt_payload.h"

namespace uwb {
namespace {

TEST(OmloxLocation, ProviderIdIsUpperCaseColonSeparatedEui64) {
  EXPECT_EQ(OmloxProviderId(0xdeca000000000001ULL), "DE:CA:00:00:00:00:00:01");
  EXPECT_EQ(ParseOmloxProviderId("DE:CA:00:00:00:00:00:01"), 0xdeca000000000001ULL);
  EXPECT_EQ(ParseOmloxProviderId("de:ca:00:00:00:00:00:01"), 0xdeca000000000001ULL);
  for (const char* bad : {"", "DE:CA", "DECA000000000001", "DE-CA-00-00-00-00-00-01", "DE:CA:00:00:00:00:00:0G",
                          "DE:CA:00:00:00:00:00:011"}) {
    EXPECT_FALSE(ParseOmloxProviderId(bad).has_value()) << bad;
  }
}

TEST(OmloxLocation, HasExactlyTheListedFields) {
  PositionUpdate u;
  u.tag_device_id = 0xdeca000000000001ULL;
  u.t_ns = 1797908058742234621LL;
  u.server.valid = true;
  u.server.position_m = Vector3(2.303, 1.996, 0.975);
  u.server.covariance_m2 = Matrix3::Identity() * 0.005;
  ASSERT_TRUE(HasOmloxLocation(u));
  const nlohmann::json j = OmloxLocation(u, "hall-a");
  EXPECT_EQ(j.size(), 7u) << j.dump();
  EXPECT_EQ(j["position"]["type"], "Point");
  ASSERT_EQ(j["position"]["coordinates"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["position"]["coordinates"][0].get<double>(), 2.303);
  EXPECT_EQ(j["source"], "hall-a");
  EXPECT_EQ(j["provider_type"], "uwb");
  EXPECT_EQ(j["provider_id"], "DE:CA:00:00:00:00:00:01");
  EXPECT_EQ(j["timestamp_generated"], "2026-12-22T02:54:18.742Z");
  EXPECT_EQ(j["crs"], "local");
  EXPECT_NEAR(j["accuracy"].get<double>(), std::sqrt(5.991 * 0.005), 1e-3);
  u.server.valid = false;
  EXPECT_FALSE(HasOmloxLocation(u));
}

TEST(OmloxLocation, ErrorMessages) {
  const auto j = nlohmann::json::parse(OmloxErrorMessage(OmloxError::kUnknownTopic, "x", "foo", 3));
  EXPECT_EQ(j["event"], "error");
  EXPECT_EQ(j["code"], 10001);
  EXPECT_EQ(j["topic"], "foo");
  EXPECT_EQ(j["subscription_id"], 3);
}

}  // namespace
}  // namespace uwb
