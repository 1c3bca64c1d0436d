#include "daemon/mqtt/mqtt_payload.h"

#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

namespace uwb {
namespace {

using Json = nlohmann::json;

PositionUpdate SampleUpdate() {
  PositionUpdate u;
  u.tag_device_id = 0x00112233aabbccddULL;
  u.t_ns = 1798080000123456789LL;  // 2026-12-24T...: checked below through IsoUtcMs
  u.server.valid = true;
  u.server.position_m = Vector3(1.2345, -2.5, 0.75);
  u.server.covariance_m2 = Matrix3::Zero();
  u.server.covariance_m2.diagonal() << 0.01, 0.04, 0.09;
  return u;
}

TEST(MqttPayload, IsoUtcMsRoundsDownToTheMillisecond) {
  EXPECT_EQ(IsoUtcMs(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(IsoUtcMs(1999999), "1970-01-01T00:00:00.001Z");
  EXPECT_EQ(IsoUtcMs(86400LL * 1000000000 + 999000000), "1970-01-02T00:00:00.999Z");
  EXPECT_EQ(IsoUtcMs(-1), "1969-12-31T23:59:59.999Z");
}

TEST(MqttPayload, AccuracyIsThe95PercentCircleOfTheLargerHorizontalAxis) {
  Matrix3 p = Matrix3::Zero();
  p.diagonal() << 0.01, 0.04, 100.0;  // z does not count
  EXPECT_NEAR(Accuracy95m(p), std::sqrt(5.991 * 0.04), 1e-6);
  // Rotated: eigenvalues 0.05 and 0.01 of [[0.03,0.02],[0.02,0.03]].
  p << 0.03, 0.02, 0, 0.02, 0.03, 0, 0, 0, 1;
  EXPECT_NEAR(Accuracy95m(p), std::sqrt(5.991 * 0.05), 1e-6);
  EXPECT_EQ(PositionQuality(0.0), 100);
  EXPECT_EQ(PositionQuality(1.0), 50);
  EXPECT_EQ(PositionQuality(5.0), 0);
  EXPECT_EQ(PositionQuality(std::nan("")), 0);
}

TEST(MqttPayload, TopicsOfBothLayouts) {
  EXPECT_EQ(NativePositionTopic("uwb/hall-1", 0xabcULL), "uwb/hall-1/tags/0x0000000000000abc/position");
  EXPECT_EQ(NativeRangesTopic("uwb/a", 1), "uwb/a/tags/0x0000000000000001/ranges");
  EXPECT_EQ(EventsTopic("uwb/a"), "uwb/a/events");
  EXPECT_EQ(GatewayStatusTopic("uwb/a"), "uwb/a/gateway/status");
  EXPECT_EQ(PansLocationTopic(0xabcULL), "dwm/node/0000000000000abc/uplink/location");
}

TEST(MqttPayload, NativePositionCarriesServerEstimateAndTagEstimateWhenPresent) {
  PositionUpdate u = SampleUpdate();
  Json j = Json::parse(NativePositionJson(u, "hall-1"));
  EXPECT_EQ(j["site"], "hall-1");
  EXPECT_EQ(j["tag_id"], "0x00112233aabbccdd");
  EXPECT_EQ(j["source"], "server");
  EXPECT_EQ(j["time"], IsoUtcMs(u.t_ns));
  EXPECT_EQ(j["t_ns"], std::to_string(u.t_ns));
  EXPECT_NEAR(j["position"]["x"].get<double>(), 1.235, 1e-9);  // rounded to mm (1.2345 -> 1.235 or 1.234)
  EXPECT_DOUBLE_EQ(j["position"]["y"].get<double>(), -2.5);
  EXPECT_NEAR(j["covariance_m2"][1][1].get<double>(), 0.04, 1e-6);
  EXPECT_NEAR(j["accuracy_m"].get<double>(), std::sqrt(5.991 * 0.04), 1e-3);
  EXPECT_TRUE(j.contains("server"));
  EXPECT_FALSE(j.contains("tag"));
  EXPECT_FALSE(j.contains("discrepancy_m"));
  u.tag.valid = true;
  u.tag.position_m = Vector3(1.3, -2.4, 0.7);
  u.tag.covariance_m2 = Matrix3::Identity() * 0.02;
  u.discrepancy_m = 0.15;
  u.cross_check = CrossCheckState::kAgree;
  j = Json::parse(NativePositionJson(u, "hall-1"));
  ASSERT_TRUE(j.contains("tag"));
  EXPECT_DOUBLE_EQ(j["tag"]["position"]["x"].get<double>(), 1.3);
  EXPECT_EQ(j["cross_check"], "agree");
  EXPECT_DOUBLE_EQ(j["discrepancy_m"].get<double>(), 0.15);
  // Only the tag's estimate: source "tag", top-level position is the tag's.
  u.server.valid = false;
  j = Json::parse(NativePositionJson(u, "hall-1"));
  EXPECT_EQ(j["source"], "tag");
  EXPECT_DOUBLE_EQ(j["position"]["x"].get<double>(), 1.3);
  EXPECT_FALSE(j.contains("server"));
  u.tag.valid = false;
  EXPECT_FALSE(HasPosition(u));
}

// The documented position payload built as a Json object (what NativePositionJson produced before
// it wrote the members itself): the reference for byte equality.
double Mm(double v) { return std::round(v * 1000.0) / 1000.0; }
Json ReferenceEstimate(const PositionEstimate& e) {
  const double acc = Accuracy95m(e.covariance_m2);
  Json cov = Json::array();
  for (int r = 0; r < 3; ++r) {
    Json row = Json::array();
    for (int c = 0; c < 3; ++c) row.push_back(std::round(static_cast<double>(e.covariance_m2(r, c)) * 1e8) / 1e8);
    cov.push_back(std::move(row));
  }
  return Json{{"position", {{"x", Mm(e.position_m.x())}, {"y", Mm(e.position_m.y())}, {"z", Mm(e.position_m.z())}}},
              {"covariance_m2", std::move(cov)},
              {"accuracy_m", Mm(acc)},
              {"quality", PositionQuality(acc)}};
}
std::string ReferencePositionJson(const PositionUpdate& u, const std::string& site) {
  Json j = ReferenceEstimate(u.server.valid ? u.server : u.tag);
  j["site"] = site;
  j["tag_id"] = MqttBoardId(u.tag_device_id);
  j["time"] = IsoUtcMs(u.t_ns);
  j["t_ns"] = std::to_string(u.t_ns);
  j["source"] = u.server.valid ? "server" : "tag";
  if (u.server.valid) j["server"] = ReferenceEstimate(u.server);
  if (u.tag.valid) j["tag"] = ReferenceEstimate(u.tag);
  j["cross_check"] = CrossCheckStateName(u.cross_check);
  if (u.server.valid && u.tag.valid) j["discrepancy_m"] = Mm(u.discrepancy_m);
  j["achieved_rate_hz"] = std::round(u.achieved_rate_hz * 10.0) / 10.0;
  return j.dump();
}

TEST(MqttPayload, NativePositionHasTheBytesOfTheJsonObjectDump) {
  PositionUpdate u = SampleUpdate();
  EXPECT_EQ(NativePositionJson(u, "hall-1"), ReferencePositionJson(u, "hall-1"));
  // Both estimates, awkward numbers (exponents, negatives, whole numbers), rate and discrepancy.
  u.tag.valid = true;
  u.tag.position_m = Vector3(-0.0004, 12345.678, 3.0);
  u.tag.covariance_m2 << 2.5e-7, -1e-5, 0, -1e-5, 0.123456789, 1e-9, 0, 1e-9, 7.0;
  u.discrepancy_m = 0.0001;
  u.achieved_rate_hz = 9.96;
  u.cross_check = CrossCheckState::kDiverged;
  u.t_ns = -1;
  EXPECT_EQ(NativePositionJson(u, "a.b_c-d"), ReferencePositionJson(u, "a.b_c-d"));
  // Only the tag's; then a covariance that is not a number (null in JSON).
  u.server.valid = false;
  EXPECT_EQ(NativePositionJson(u, "s"), ReferencePositionJson(u, "s"));
  u.tag.covariance_m2(0, 0) = std::nan("");
  EXPECT_EQ(NativePositionJson(u, "s"), ReferencePositionJson(u, "s"));
  // A site name that needs escaping (settings forbid it; the payload stays valid JSON anyway).
  EXPECT_EQ(NativePositionJson(u, "q\"\\"), ReferencePositionJson(u, "q\"\\"));
}

TEST(MqttPayload, PansLocationHasExactlyThePansFields) {
  const PositionUpdate u = SampleUpdate();
  const Json j = Json::parse(PansLocationJson(u));
  ASSERT_EQ(j.size(), 2u) << j.dump();
  ASSERT_EQ(j["position"].size(), 4u) << j.dump();
  EXPECT_DOUBLE_EQ(j["position"]["z"].get<double>(), 0.75);
  EXPECT_EQ(j["position"]["quality"], PositionQuality(Accuracy95m(u.server.covariance_m2)));
  EXPECT_EQ(j["superFrameNumber"], (u.t_ns / 100000000) % 65536);
}

TEST(MqttPayload, RangesListEveryRecordWithDiagnostics) {
  PositionUpdate u = SampleUpdate();
  AnchorMeasurementStatus m;
  m.anchor_device_id = 0x42;
  m.status.result = MeasurementResult::kFused;
  m.status.observation_m = 3.25;
  m.status.innovation_m = 0.05;
  m.status.nlos_suspected = true;
  u.AddMeasurement(m);
  u.AddMeasurement(m);
  const Json j = Json::parse(NativeRangesJson(u, "s"));
  ASSERT_EQ(j["ranges"].size(), 2u);
  EXPECT_EQ(j["ranges"][0]["anchor_id"], "0x0000000000000042");
  EXPECT_EQ(j["ranges"][0]["result"], MeasurementResultName(MeasurementResult::kFused));
  EXPECT_DOUBLE_EQ(j["ranges"][0]["range_m"].get<double>(), 3.25);
  EXPECT_EQ(j["ranges"][0]["nlos_suspected"], true);
}

TEST(MqttPayload, GatewayStatusAndEvents) {
  Json j = Json::parse(GatewayStatusJson("a", false, "1.2.3", 0));
  EXPECT_EQ(j["state"], "offline");
  EXPECT_FALSE(j.contains("time"));
  j = Json::parse(GatewayStatusJson("a", true, "1.2.3", 1000000));
  EXPECT_EQ(j["state"], "online");
  EXPECT_EQ(j["site"], "a");
  PositionUpdate u = SampleUpdate();
  u.cross_check = CrossCheckState::kDiverged;
  j = Json::parse(CrossCheckEventJson(u, CrossCheckState::kAgree, "a"));
  EXPECT_EQ(j["type"], "cross_check");
  EXPECT_EQ(j["from"], "agree");
  EXPECT_EQ(j["to"], "diverged");
  // A hub event keeps its own fields under the common three; a non-object is not published.
  j = Json::parse(HubEventJson(HubEvent{"rollout", R"({"rollout_id":4,"state":"halted","site":"x"})"}, "a",
                               1000000));
  EXPECT_EQ(j["type"], "rollout");
  EXPECT_EQ(j["site"], "a");  // the gateway's site, not the event's field
  EXPECT_EQ(j["rollout_id"], 4);
  EXPECT_EQ(j["state"], "halted");
  EXPECT_EQ(j["time"], "1970-01-01T00:00:00.001Z");
  EXPECT_EQ(HubEventJson(HubEvent{"rollout", "[1]"}, "a", 0), "");
  EXPECT_EQ(HubEventJson(HubEvent{"rollout", "not json"}, "a", 0), "");
}

}  // namespace
}  // namespace uwb
