#include "daemon/core/drop_counters.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

// Every FrameOpener rejection maps to the drop reason of the same name (an explicit mapping: an
// enum reordered on either side fails here, not silently in /metrics).
TEST(DropCounters, EveryRejectReasonMapsToTheDropReasonOfTheSameName) {
  for (size_t i = 0; i < size_t(RejectReason::kCount); ++i) {
    const auto r = static_cast<RejectReason>(i);
    EXPECT_STREQ(DropReasonName(DropReasonOf(r)), RejectReasonName(r)) << i;
  }
}

TEST(DropCounters, NamesAreDistinctAndCountedSeparately) {
  MetricsRegistry m;
  DropCounters d(m);
  std::set<std::string> names;
  for (size_t i = 0; i < size_t(DropReason::kCount); ++i) names.insert(DropReasonName(static_cast<DropReason>(i)));
  EXPECT_EQ(names.size(), size_t(DropReason::kCount));
  EXPECT_EQ(names.count("unknown"), 0u);
  d.Count(DropReason::kBadProof);
  d.Count(DropReason::kBadProof);
  d.Count(DropReason::kReplayed);
  EXPECT_EQ(d.value(DropReason::kBadProof), 2u);
  EXPECT_EQ(d.value(DropReason::kReplayed), 1u);
  EXPECT_EQ(d.value(DropReason::kAuthFailed), 0u);
}

}  // namespace
}  // namespace uwb
