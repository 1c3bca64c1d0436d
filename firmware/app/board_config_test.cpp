// The board's ConfigPush check against the shared anchor limits (core/geometry/anchor_limits.h):
// every anchor the gateway's check accepts, the board applies; what it refuses, the board refuses.
#include "firmware/app/board_config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "core/geometry/anchor_limits.h"
#include "core/protocol/frame_seal.h"
#include "firmware/app/board.h"
#include "firmware/app/record_store.h"

namespace uwb {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

uwb_v1_ConfigPush PushWith(const uwb_v1_AnchorConfig& anchor) {
  uwb_v1_ConfigPush p = uwb_v1_ConfigPush_init_zero;
  p.revision = 1;
  p.anchors_count = 2;
  p.anchors[0] = uwb_v1_AnchorConfig{1, 0, 0, 0, 16385, 0};
  p.anchors[1] = anchor;
  return p;
}

Status Apply(const uwb_v1_AnchorConfig& anchor) {
  BoardConfig out;
  return ConfigFromPush(PushWith(anchor), BoardConfig{}, &out);
}

TEST(BoardConfigAnchors, ValuesExactlyAtTheLimitsAreApplied) {
  const float c = static_cast<float>(kMaxAnchorCoordinateM);
  const float b = static_cast<float>(kMaxAnchorRangeBiasM);
  for (const uwb_v1_AnchorConfig& a :
       {uwb_v1_AnchorConfig{2, c, -c, c, kMaxAntennaDelayTicks, b},
        uwb_v1_AnchorConfig{2, -c, c, -c, 0, -b}, uwb_v1_AnchorConfig{0xFFFE, 0, 0, 0, 1, 0}}) {
    ASSERT_TRUE(CheckAnchorValues({a.x_m, a.y_m, a.z_m, a.antenna_delay_ticks, a.range_bias_m}).ok());
    BoardConfig out;
    const Status v = ConfigFromPush(PushWith(a), BoardConfig{}, &out);
    ASSERT_TRUE(v.ok()) << v.message();
    EXPECT_EQ(out.anchors[1].x_m, a.x_m);
    EXPECT_EQ(out.anchors[1].range_bias_m, a.range_bias_m);
  }
}

TEST(BoardConfigAnchors, BoardAndSharedCheckAgreeOnEveryCandidate) {
  const float c = static_cast<float>(kMaxAnchorCoordinateM);
  const float reals[] = {0.f, -0.f, 1.5f, 9.99f, 10.f, std::nextafter(10.f, 11.f), -10.5f, c,
                         std::nextafter(c, kInf), -std::nextafter(c, kInf), 1e30f, kInf, -kInf,
                         std::nanf(""), std::numeric_limits<float>::denorm_min()};
  const uint32_t delays[] = {0, 1, 16385, 65535, 65536, 0xFFFFFFFFu};
  int refused = 0;
  for (int field = 0; field < 5; ++field) {
    const size_t n = field == 3 ? std::size(delays) : std::size(reals);
    for (size_t i = 0; i < n; ++i) {
      uwb_v1_AnchorConfig a{2, 1, 2, 3, 16385, 0};
      switch (field) {
        case 0: a.x_m = reals[i]; break;
        case 1: a.y_m = reals[i]; break;
        case 2: a.z_m = reals[i]; break;
        case 3: a.antenna_delay_ticks = delays[i]; break;
        case 4: a.range_bias_m = reals[i]; break;
      }
      const AnchorVerdict shared = CheckAnchorValues({a.x_m, a.y_m, a.z_m, a.antenna_delay_ticks, a.range_bias_m});
      const Status board = Apply(a);
      EXPECT_EQ(shared.ok(), board.ok()) << "field " << field << " value " << i << ": " << board.message();
      if (!board.ok()) {
        ++refused;
        EXPECT_EQ(ConfigResultOf(board), uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
        EXPECT_EQ(std::string(board.message()).rfind(AnchorFieldName(shared.field), 0), 0u) << board.message();
      }
    }
  }
  EXPECT_GT(refused, 10);
}

// The ConfigAck result travels with the Status a board's check returns; every code has one.
TEST(BoardConfigVerdict, ResultOfEachStatus) {
  EXPECT_EQ(ConfigResultOf(Status::Ok()), uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_EQ(ConfigResultOf(Status(StatusCode::kInvalidArgument, "x")), uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_EQ(ConfigResultOf(Status(StatusCode::kFailedPrecondition, "x")), uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_EQ(ConfigResultOf(Status(StatusCode::kUnavailable, "x")), uwb_v1_ConfigResult_CONFIG_RESULT_UNSUPPORTED);
  uwb_v1_ConfigPush bad = uwb_v1_ConfigPush_init_zero;  // revision 0
  BoardConfig out;
  const Status v = ConfigFromPush(bad, BoardConfig{}, &out);
  EXPECT_EQ(ConfigResultOf(v), uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_STREQ(v.message(), "revision: must be > 0");
}

// ---- site bounds (ConfigPush.bounds) ----

// A regular 16-gon of radius 5 m around (3, 4), heights 0..2.5 m.
uwb_v1_SiteBoundsConfig Polygon16() {
  uwb_v1_SiteBoundsConfig b = uwb_v1_SiteBoundsConfig_init_zero;
  b.floor_count = 16;
  for (int i = 0; i < 16; ++i) {
    const double a = 2 * 3.14159265358979 * i / 16;
    b.floor[i] = uwb_v1_FloorVertex{float(3 + 5 * std::cos(a)), float(4 + 5 * std::sin(a))};
  }
  b.has_z_min_m = b.has_z_max_m = true;
  b.z_min_m = 0;
  b.z_max_m = 2.5f;
  return b;
}

TEST(BoardConfigBounds, SixteenVerticesAndHeightAreAppliedAndSurviveTheStoredForm) {
  uwb_v1_ConfigPush p = PushWith(uwb_v1_AnchorConfig{2, 1, 1, 1, 0, 0});
  p.has_bounds = true;
  p.bounds = Polygon16();
  BoardConfig c;
  const Status v = ConfigFromPush(p, BoardConfig{}, &c);
  ASSERT_TRUE(v.ok()) << v.message();
  ASSERT_EQ(c.bounds.vertex_count, 16u);
  EXPECT_TRUE(c.bounds.has_height);
  EXPECT_FLOAT_EQ(float(c.bounds.z_max_m), 2.5f);
  EXPECT_TRUE(c.bounds.Contains(Vector3(3, 4, 1)));
  EXPECT_FALSE(c.bounds.Contains(Vector3(3, 9.5, 1)));   // beyond the floor
  EXPECT_FALSE(c.bounds.Contains(Vector3(3, 4, 3)));     // above the height range

  // The stored record (ConfigToPart + encode) decodes back to the same bounds.
  uwb_v1_ConfigPush stored;
  ConfigToPart(c, 0, &stored);
  std::array<uint8_t, kMaxConfigPushBytes> buf{};
  const Result<size_t> n = EncodeConfigPush(stored, buf);
  ASSERT_TRUE(n.ok());
  uwb_v1_ConfigPush decoded;
  ASSERT_TRUE(DecodeConfigPush(std::span<const uint8_t>(buf.data(), n.value()), &decoded).ok());
  BoardConfig again;
  ASSERT_TRUE(ConfigFromPush(decoded, BoardConfig{}, &again).ok());
  ASSERT_EQ(again.bounds.vertex_count, 16u);
  for (size_t i = 0; i < 16; ++i) EXPECT_EQ(again.bounds.vertices[i], c.bounds.vertices[i]) << i;
  EXPECT_EQ(again.bounds.z_min_m, c.bounds.z_min_m);
  EXPECT_EQ(again.bounds.z_max_m, c.bounds.z_max_m);
}

TEST(BoardConfigBounds, APushWithoutBoundsClearsThem) {
  uwb_v1_ConfigPush p = PushWith(uwb_v1_AnchorConfig{2, 1, 1, 1, 0, 0});
  p.has_bounds = true;
  p.bounds = Polygon16();
  BoardConfig with;
  ASSERT_TRUE(ConfigFromPush(p, BoardConfig{}, &with).ok());
  ASSERT_FALSE(with.bounds.empty());
  p.has_bounds = false;
  p.revision = 2;
  BoardConfig without;
  ASSERT_TRUE(ConfigFromPush(p, with, &without).ok());
  EXPECT_TRUE(without.bounds.empty());
}

TEST(BoardConfigBounds, BadBoundsAreRefusedNamingTheFieldAndTheOldConfigStays) {
  struct Case {
    const char* name;
    void (*mutate)(uwb_v1_SiteBoundsConfig*);
    const char* detail;
  };
  const Case cases[] = {
      {"bow tie", [](uwb_v1_SiteBoundsConfig* b) {
         b->floor_count = 4;
         b->floor[0] = {0, 0}; b->floor[1] = {6, 4}; b->floor[2] = {6, 0}; b->floor[3] = {0, 5};
       }, "cross"},
      {"two vertices", [](uwb_v1_SiteBoundsConfig* b) { b->floor_count = 2; }, "at least 3"},
      {"flat", [](uwb_v1_SiteBoundsConfig* b) {
         b->floor_count = 3;
         b->floor[0] = {0, 0}; b->floor[1] = {1, 1}; b->floor[2] = {2, 2};
       }, "no area"},
      {"nan vertex", [](uwb_v1_SiteBoundsConfig* b) { b->floor[3].x_m = std::nanf(""); }, "bounds.floor"},
      {"far vertex", [](uwb_v1_SiteBoundsConfig* b) { b->floor[3].y_m = 2e4f; }, "10 km"},
      {"only z_min", [](uwb_v1_SiteBoundsConfig* b) { b->has_z_max_m = false; }, "go together"},
      {"z_min > z_max", [](uwb_v1_SiteBoundsConfig* b) { b->z_min_m = 3; }, "z_min_m <= z_max_m"},
      {"infinite z", [](uwb_v1_SiteBoundsConfig* b) { b->z_max_m = kInf; }, "z_min_m/z_max_m"},
  };
  BoardConfig base;
  base.revision = 7;
  base.bounds = SiteBounds::Box(0, 0, 1, 1);
  for (const Case& k : cases) {
    uwb_v1_ConfigPush p = PushWith(uwb_v1_AnchorConfig{2, 1, 1, 1, 0, 0});
    p.has_bounds = true;
    p.bounds = Polygon16();
    k.mutate(&p.bounds);
    BoardConfig out = base;
    const Status v = ConfigFromPush(p, base, &out);
    ASSERT_FALSE(v.ok()) << k.name;
    EXPECT_EQ(ConfigResultOf(v), uwb_v1_ConfigResult_CONFIG_RESULT_INVALID) << k.name;
    EXPECT_EQ(std::string(v.message()).rfind("bounds", 0), 0u) << k.name << ": " << v.message();
    EXPECT_NE(std::string(v.message()).find(k.detail), std::string::npos) << k.name << ": " << v.message();
    EXPECT_EQ(out.revision, 7u) << k.name;
    EXPECT_EQ(out.bounds.vertex_count, 4u) << k.name;
  }
}

// The largest ConfigPush a gateway sends: part 0 of a 64-anchor table (kAnchorsPerPart anchors, 16
// bounds vertices, a calibration plan naming all 64 in initiator_bits, every field at its widest)
// fits nanopb's bound and, as one DownlinkMessage (tag + 2-byte length) in a Downlink (tag + 2-byte
// length), one sealed datagram; so does every other part (measured: nanopb's bound, which counts
// every varint at 5 bytes, would not).
TEST(BoardConfigBounds, TheLargestConfigPushPartFitsOneDatagram) {
  BoardConfig c;
  c.revision = 0xFFFFFFFFu;
  c.anchor_count = kMaxSiteAnchors;
  for (size_t i = 0; i < kMaxSiteAnchors; ++i) {
    c.anchors[i] = AnchorEntry{uint16_t(0xFFF0 - i), -9999.5f, -9999.25f, -9999.125f, 65535, -9.5f};
  }
  c.schedule = TdmaSchedule{10'000'000, 0xFFFFFFFFu, 0xFFFFFFFFu, 0xFFFFFFFFu, 999.5f, 100, 99};
  c.bounds.vertex_count = kMaxBoundsVertices;
  for (size_t i = 0; i < kMaxBoundsVertices; ++i) c.bounds.vertices[i] = Vector2(-9999.5, -9999.5 + double(i));
  c.bounds.has_height = true;
  c.bounds.z_min_m = -9999.5;
  c.bounds.z_max_m = 9999.5;
  c.calibration = CalibrationConfig{0xFFFFFFFFu, kMaxCalibrationRounds, 0xFFFFFFFFu, 0xFFFFFFFFu, ~uint64_t{0}};
  ASSERT_EQ(ConfigPartCount(c), 3u);
  constexpr size_t kEnvelope = 3 + 3;  // DownlinkMessage + Downlink headers
  std::array<uint8_t, kMaxConfigPushBytes> buf{};
  size_t largest = 0;
  for (size_t part = 0; part < ConfigPartCount(c); ++part) {
    uwb_v1_ConfigPush p;
    ConfigToPart(c, part, &p);
    EXPECT_EQ(p.part, part);
    EXPECT_EQ(p.part_count, 3u);
    EXPECT_EQ(p.anchors_offset, part * kAnchorsPerPart);
    const Result<size_t> n = EncodeConfigPush(p, buf);
    ASSERT_TRUE(n.ok()) << part;
    EXPECT_LE(n.value() + kEnvelope, kMaxSealedPayloadBytes) << "part " << part;
    largest = std::max(largest, n.value());
    if (part == 0) {
      EXPECT_EQ(p.calibration.initiator_bits.size, 8u);
      EXPECT_EQ(p.anchors_count, kAnchorsPerPart);
      EXPECT_EQ(n.value(), 1100u) << "update kAnchorsPerPart's comment and docs/protocol.md";
    }
  }
  RecordProperty("max_config_push_part_bytes", int(largest));
  // A single-part push of 24 anchors (an older gateway's) still decodes: nanopb's bound holds it.
  static_assert(kMaxPartAnchors == sizeof(uwb_v1_ConfigPush{}.anchors) / sizeof(uwb_v1_AnchorConfig));
  static_assert(kMaxConfigPushBytes + kRecordHeaderBytes <= kConfigSlotBytes);
}

// Adaptive rates: frame_divider 0..100 (0 = absent = every superframe, as every push before it had),
// frame_offset below the divider; both travel through the stored form.
TEST(BoardConfigSchedule, FrameDividerAndOffsetAreCheckedAndSurviveTheStoredForm) {
  auto with = [](uint32_t divider, uint32_t offset) {
    uwb_v1_ConfigPush p = PushWith(uwb_v1_AnchorConfig{2, 1, 1, 1, 16385, 0});
    p.has_schedule = true;
    p.schedule = uwb_v1_RangingSchedule{uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR,
                                        100000, 1, 4, 5000, 0, divider, offset};
    return p;
  };
  BoardConfig out;
  EXPECT_TRUE(ConfigFromPush(with(0, 0), BoardConfig{}, &out).ok());
  EXPECT_TRUE(ConfigFromPush(with(1, 0), BoardConfig{}, &out).ok());
  const Status big = ConfigFromPush(with(101, 0), BoardConfig{}, &out);
  EXPECT_EQ(big.code(), StatusCode::kInvalidArgument);
  EXPECT_STREQ(big.message(), "schedule.frame_divider: outside 0 .. 100");
  for (const auto& [d, o] : {std::pair{10u, 10u}, std::pair{10u, 11u}, std::pair{1u, 1u}, std::pair{0u, 1u}}) {
    const Status s = ConfigFromPush(with(d, o), BoardConfig{}, &out);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << d << " " << o;
    EXPECT_STREQ(s.message(), "schedule.frame_offset: must be < frame_divider") << d << " " << o;
  }
  ASSERT_TRUE(ConfigFromPush(with(100, 99), BoardConfig{}, &out).ok());
  EXPECT_EQ(out.schedule.frame_divider, 100u);
  EXPECT_EQ(out.schedule.frame_offset, 99u);
  uwb_v1_ConfigPush back;
  ConfigToPart(out, 0, &back);
  std::array<uint8_t, kMaxConfigPushBytes> buf{};
  const Result<size_t> n = EncodeConfigPush(back, buf);
  ASSERT_TRUE(n.ok());
  uwb_v1_ConfigPush decoded;
  ASSERT_TRUE(DecodeConfigPush(std::span<const uint8_t>(buf.data(), n.value()), &decoded).ok());
  BoardConfig stored;
  ASSERT_TRUE(ConfigFromPush(decoded, BoardConfig{}, &stored).ok());
  EXPECT_EQ(stored.schedule, out.schedule);
}

}  // namespace
}  // namespace uwb

namespace uwb {
namespace {

// Issue 13: a calibration plan is checked against the push's anchors and superframe and survives
// the stored form; each bad field is refused naming it.
TEST(BoardConfigCalibration, PlanIsCheckedAgainstTheTableAndSuperframeAndSurvivesTheStoredForm) {
  uwb_v1_ConfigPush p = uwb_v1_ConfigPush_init_zero;
  p.revision = 4;
  p.anchors_count = 3;
  for (uint32_t i = 0; i < 3; ++i) p.anchors[i] = uwb_v1_AnchorConfig{10 + i, float(i), 1, 2, 16385, 0};
  p.has_schedule = true;
  p.schedule = uwb_v1_RangingSchedule{uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR, 100000, 0, 1, 3000, 0, 0, 0};
  p.has_calibration = true;
  p.calibration = uwb_v1_CalibrationPlan{7, 5, 3000, 3300, 0b101, {}};
  BoardConfig c;
  ASSERT_TRUE(ConfigFromPush(p, BoardConfig{}, &c).ok());
  EXPECT_EQ(c.calibration, (CalibrationConfig{7, 5, 3000, 3300, 0b101}));
  EXPECT_EQ(CalibrationSlotOf(c, 10), 0);
  EXPECT_EQ(CalibrationSlotOf(c, 11), -1) << "not in the mask";
  EXPECT_EQ(CalibrationSlotOf(c, 12), 1);
  uwb_v1_ConfigPush back;
  ConfigToPart(c, 0, &back);
  std::array<uint8_t, kMaxConfigPushBytes> buf{};
  const Result<size_t> n = EncodeConfigPush(back, buf);
  ASSERT_TRUE(n.ok());
  uwb_v1_ConfigPush decoded;
  ASSERT_TRUE(DecodeConfigPush(std::span<const uint8_t>(buf.data(), n.value()), &decoded).ok());
  BoardConfig again;
  ASSERT_TRUE(ConfigFromPush(decoded, BoardConfig{}, &again).ok());
  EXPECT_EQ(again.calibration, c.calibration);

  auto refused = [&](uwb_v1_CalibrationPlan plan) {
    uwb_v1_ConfigPush q = p;
    q.calibration = plan;
    BoardConfig out;
    const Status s = ConfigFromPush(q, BoardConfig{}, &out);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    return std::string(s.message());
  };
  EXPECT_EQ(refused({0, 5, 3000, 3300, 1, {}}), "calibration.run_id: must be > 0");
  EXPECT_EQ(refused({7, 0, 3000, 3300, 1, {}}), "calibration.rounds: outside 1 .. 1000");
  EXPECT_EQ(refused({7, 1001, 3000, 3300, 1, {}}), "calibration.rounds: outside 1 .. 1000");
  EXPECT_EQ(refused({7, 5, 3000, 1599, 1, {}}), "calibration.slot_length_us: below one DS-TWR exchange");
  EXPECT_EQ(refused({7, 5, 3000, 3300, 0, {}}), "calibration.initiator_mask: names no anchor");
  EXPECT_EQ(refused({7, 5, 3000, 3300, 0b1000, {}}), "calibration.initiator_mask: names an anchor beyond the table");
  EXPECT_EQ(refused({7, 5, 95000, 3300, 0b11, {}}), "calibration: slots exceed the superframe");
  // initiator_bits (tables of more than 24 anchors) wins over initiator_mask.
  uwb_v1_CalibrationPlan bits = uwb_v1_CalibrationPlan_init_zero;
  bits.run_id = 7;
  bits.rounds = 5;
  bits.first_slot_start_us = 3000;
  bits.slot_length_us = 3300;
  bits.initiator_mask = 0b111;
  bits.initiator_bits.size = 1;
  bits.initiator_bits.bytes[0] = 0b010;
  {
    uwb_v1_ConfigPush q = p;
    q.calibration = bits;
    BoardConfig out;
    ASSERT_TRUE(ConfigFromPush(q, BoardConfig{}, &out).ok());
    EXPECT_EQ(out.calibration.initiators, 0b010u);
    EXPECT_EQ(CalibrationSlotOf(out, 11), 0);
    EXPECT_EQ(CalibrationSlotOf(out, 10), -1);
  }
  bits.initiator_bits.bytes[0] = 0;
  EXPECT_EQ(refused(bits), "calibration.initiator_bits: names no anchor");
  bits.initiator_bits.size = 2;
  bits.initiator_bits.bytes[1] = 0x01;  // anchors[8]
  EXPECT_EQ(refused(bits), "calibration.initiator_bits: names an anchor beyond the table");
  // Without a plan: no run.
  p.has_calibration = false;
  ASSERT_TRUE(ConfigFromPush(p, BoardConfig{}, &c).ok());
  EXPECT_FALSE(c.calibration.active());
}

}  // namespace
}  // namespace uwb
