// ConfigAssembly (multi-part ConfigPush, docs/protocol.md "Multi-part ConfigPush"): parts in any
// order, retransmissions, a newer revision mid-assembly, and every refusal.
#include "firmware/app/config_assembly.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace uwb {
namespace {

// A 50-anchor table (ids 100..149) of revision `rev`, in its 3 parts (ConfigToPart).
std::vector<uwb_v1_ConfigPush> PartsOf(uint32_t rev, size_t anchors = 50) {
  BoardConfig c;
  c.revision = rev;
  c.anchor_count = static_cast<uint8_t>(anchors);
  for (size_t i = 0; i < anchors; ++i) c.anchors[i] = AnchorEntry{uint16_t(100 + i), float(i), 2, 3, 16385, 0};
  std::vector<uwb_v1_ConfigPush> parts(ConfigPartCount(c));
  for (size_t p = 0; p < parts.size(); ++p) ConfigToPart(c, p, &parts[p]);
  return parts;
}

TEST(ConfigAssembly, PartsOutOfOrderCompleteOnTheLastAndGiveTheWholeTable) {
  const auto parts = PartsOf(9);
  ASSERT_EQ(parts.size(), 3u);
  ConfigAssembly a;
  bool complete = true;
  ASSERT_TRUE(a.Add(parts[2], &complete).ok());
  EXPECT_FALSE(complete);
  ASSERT_TRUE(a.Add(parts[0], &complete).ok());
  EXPECT_FALSE(complete);
  ASSERT_TRUE(a.Add(parts[1], &complete).ok());
  ASSERT_TRUE(complete);
  ASSERT_EQ(a.anchors().size(), 50u);
  for (size_t i = 0; i < 50; ++i) EXPECT_EQ(a.anchors()[i].id, 100 + i) << i;
  BoardConfig c;
  ASSERT_TRUE(ConfigFromParts(a.head(), a.anchors(), BoardConfig{}, &c).ok());
  EXPECT_EQ(c.revision, 9u);
  EXPECT_EQ(c.anchor_count, 50u);
  EXPECT_EQ(c.anchors[49].id, 149u);
  EXPECT_TRUE(ConfigFromPush(parts[0], BoardConfig{}, &c).code() == StatusCode::kInvalidArgument)
      << "a part alone is not a single push";
}

TEST(ConfigAssembly, ALostPartThenItsRetransmissionCompletes) {
  const auto parts = PartsOf(4);
  ConfigAssembly a;
  bool complete = false;
  ASSERT_TRUE(a.Add(parts[0], &complete).ok());
  ASSERT_TRUE(a.Add(parts[2], &complete).ok());  // part 1 lost
  EXPECT_FALSE(complete);
  EXPECT_EQ(a.parts_held(), 2u);
  // The gateway resends every part: the held ones are ignored, the missing one completes.
  ASSERT_TRUE(a.Add(parts[0], &complete).ok());
  EXPECT_FALSE(complete);
  ASSERT_TRUE(a.Add(parts[1], &complete).ok());
  EXPECT_TRUE(complete);
  EXPECT_EQ(a.anchors().size(), 50u);
}

TEST(ConfigAssembly, ANewerRevisionDropsTheIncompleteOlderOneAndOlderPartsAreIgnored) {
  const auto old_parts = PartsOf(5);
  const auto new_parts = PartsOf(6, 30);
  ConfigAssembly a;
  bool complete = false;
  ASSERT_TRUE(a.Add(old_parts[0], &complete).ok());
  ASSERT_TRUE(a.Add(old_parts[1], &complete).ok());
  ASSERT_TRUE(a.Add(new_parts[1], &complete).ok());
  EXPECT_EQ(a.revision(), 6u);
  EXPECT_EQ(a.parts_held(), 1u);
  ASSERT_TRUE(a.Add(old_parts[2], &complete).ok());  // older: ignored
  EXPECT_FALSE(complete);
  EXPECT_EQ(a.revision(), 6u);
  ASSERT_TRUE(a.Add(new_parts[0], &complete).ok());
  ASSERT_TRUE(complete);
  EXPECT_EQ(a.head().revision, 6u);
  EXPECT_EQ(a.anchors().size(), 30u);
}

TEST(ConfigAssembly, ASinglePushCompletesAtOnce) {
  const auto parts = PartsOf(3, 10);
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_EQ(parts[0].part_count, 0u) << "a single part encodes as before multi-part pushes";
  ConfigAssembly a;
  bool complete = false;
  ASSERT_TRUE(a.Add(parts[0], &complete).ok());
  EXPECT_TRUE(complete);
  EXPECT_EQ(a.anchors().size(), 10u);
}

TEST(ConfigAssembly, BadPartsAreRefusedNamingTheField) {
  auto refused = [](const uwb_v1_ConfigPush& p) {
    ConfigAssembly a;
    bool complete = false;
    const Status s = a.Add(p, &complete);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_FALSE(complete);
    return std::string(s.message());
  };
  const auto parts = PartsOf(7, 64);
  uwb_v1_ConfigPush p = parts[2];
  p.anchors_offset = 60;  // 60 + 16 > 64
  EXPECT_EQ(refused(p), "anchors_offset: anchors beyond the 64 of a table");
  p = parts[1];
  p.part = 3;
  EXPECT_EQ(refused(p), "part: must be < part_count");
  p.part_count = 9;
  EXPECT_EQ(refused(p), "part_count: more than 8");
  p = parts[0];
  p.anchors_offset = 1;
  EXPECT_EQ(refused(p), "anchors_offset: must be 0 in part 0");
  p = parts[1];
  p.has_phy = true;
  EXPECT_EQ(refused(p), "part: only part 0 carries schedule, phy, filter, bounds and calibration");
  p = parts[1];
  p.revision = 0;
  EXPECT_EQ(refused(p), "revision: must be > 0");
}

TEST(ConfigAssembly, InconsistentPartCountOrSlicesAreRefusedAndTheRevisionStartsOver) {
  const auto parts = PartsOf(8);
  ASSERT_EQ(parts.size(), 3u);
  ConfigAssembly a;
  bool complete = false;
  ASSERT_TRUE(a.Add(parts[0], &complete).ok());
  uwb_v1_ConfigPush other = parts[1];
  other.part_count = 4;
  Status s = a.Add(other, &complete);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_STREQ(s.message(), "part_count: differs between parts of the revision");
  EXPECT_EQ(a.revision(), 0u) << "dropped";
  // A gap: part 2 claims to start one anchor late.
  ASSERT_TRUE(a.Add(parts[0], &complete).ok());
  ASSERT_TRUE(a.Add(parts[1], &complete).ok());
  uwb_v1_ConfigPush late = parts[2];
  late.anchors_offset += 1;
  s = a.Add(late, &complete);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_STREQ(s.message(), "anchors_offset: the parts' slices leave a gap or overlap");
  EXPECT_FALSE(complete);
  // The retransmitted parts assemble from scratch.
  for (const auto& p : parts) ASSERT_TRUE(a.Add(p, &complete).ok());
  EXPECT_TRUE(complete);
  EXPECT_EQ(a.anchors().size(), 50u);
}

}  // namespace
}  // namespace uwb
