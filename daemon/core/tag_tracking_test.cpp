// TagTracking's rates (issue 12): the asked rate and the achieved rate of valid server estimates
// travel with the updates it publishes; the clock is the test's (Now values given by hand).
#include "daemon/core/tag_tracking.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

class NoStore final : public StoreExecutor {
 public:
  void Submit(std::unique_ptr<StoreJob>) override {}
};

std::vector<EstimatorAnchor> Room() {
  return {{2, 102, Vector3(0.81, 3.63, 3.01), 0}, {3, 103, Vector3(0.81, 6.38, 3.01), 0},
          {4, 104, Vector3(6.31, 7.66, 2.83), 0}, {5, 105, Vector3(6.72, 3.65, 2.64), 0},
          {6, 106, Vector3(2.77, 0.07, 0.91), 0}};
}

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kWall0 = 1'700'000'000'000 * kMs;  // wall clock, far from the monotonic one

struct Fixture {
  MetricsRegistry metrics;
  PositionHub hub;
  NoStore store;
  HistoryBatcher history{HistoryOptions{}, store};
  TagTracking tracking{metrics, hub, history};
  std::shared_ptr<Subscription> sub = hub.Subscribe(SubscriptionOptions{4096, nullptr, "test"});
  int64_t mono_ns = 5'000 * kMs;

  Fixture() {
    tracking.SetAnchors(Room());
    tracking.Tick(Now{mono_ns, kWall0 + mono_ns});
  }

  v1::RangeReport Report(const Vector3& truth, int64_t board_ns) {
    v1::RangeReport r;
    r.set_board_timestamp_ns(uint64_t(board_ns));
    for (const EstimatorAnchor& a : Room()) {
      v1::RangeMeasurement* m = r.add_measurements();
      m->set_anchor_id(a.short_address);
      m->set_range_m(float((a.position_m - truth).norm()));
      m->set_status(v1::RANGE_STATUS_OK);
    }
    return r;
  }

  // `ms` of RangeReports of `tag` every `period_ms`, a Tick every 200 ms.
  void Run(uint64_t tag, int ms, int period_ms) {
    for (int i = 0; i < ms; ++i) {
      mono_ns += kMs;
      if (period_ms > 0 && (mono_ns / kMs) % period_ms == 0) {
        tracking.OnRangeReport(tag, Report(Vector3(3, 4, 1), mono_ns), kWall0 + mono_ns);
      }
      if (mono_ns % (200 * kMs) == 0) tracking.Tick(Now{mono_ns, kWall0 + mono_ns});
    }
  }

  PositionUpdate Last() {
    PositionUpdate u, last;
    bool any = false;
    while (sub->TryPop(&u)) {
      last = u;
      any = true;
    }
    EXPECT_TRUE(any) << "nothing published";
    return last;
  }
};

TEST(TagTracking, UpdatesCarryTheAskedAndTheAchievedRate) {
  Fixture f;
  f.tracking.SetAskedRate(0xA1, 10.0);
  f.Run(0xA1, 7000, 100);
  const PositionUpdate u = f.Last();
  ASSERT_TRUE(u.server.valid);
  EXPECT_EQ(u.tag_device_id, 0xA1u);
  EXPECT_EQ(u.asked_rate_hz, 10.0);
  EXPECT_NEAR(u.achieved_rate_hz, 10.0, 1e-9) << "every report gives a valid estimate once converged";
  EXPECT_NEAR(f.tracking.achieved_rate_hz(0xA1), 10.0, 1e-9);

  // The scheduler lowers the rate: the next update says so; the achieved rate follows the reports.
  f.tracking.SetAskedRate(0xA1, 2.0);
  f.Run(0xA1, 6000, 500);  // the published rate is as of the tick before the last report: 5 s of 2 Hz
  const PositionUpdate v = f.Last();
  EXPECT_EQ(v.asked_rate_hz, 2.0);
  EXPECT_NEAR(v.achieved_rate_hz, 2.0, 0.1);

  // A refused asked rate keeps the old one.
  f.tracking.SetAskedRate(0xA1, -3.0);
  EXPECT_EQ(f.tracking.asked_rate_hz(0xA1), 2.0);

  f.tracking.Forget(0xA1);
  EXPECT_EQ(f.tracking.asked_rate_hz(0xA1), 0.0);
  EXPECT_EQ(f.tracking.achieved_rate_hz(0xA1), 0.0);
}

// Only valid server estimates count: reports that give none (unknown anchors) achieve 0 Hz.
TEST(TagTracking, ReportsWithoutAValidEstimateDoNotCount) {
  Fixture f;
  for (int i = 0; i < 3000; ++i) {
    f.mono_ns += kMs;
    if ((f.mono_ns / kMs) % 100 == 0) {
      v1::RangeReport r;
      r.set_board_timestamp_ns(uint64_t(f.mono_ns));
      v1::RangeMeasurement* m = r.add_measurements();
      m->set_anchor_id(99);  // not in the anchor table
      m->set_range_m(3.0f);
      m->set_status(v1::RANGE_STATUS_OK);
      f.tracking.OnRangeReport(0xB2, r, kWall0 + f.mono_ns);
    }
    if (f.mono_ns % (200 * kMs) == 0) f.tracking.Tick(Now{f.mono_ns, kWall0 + f.mono_ns});
  }
  const PositionUpdate u = f.Last();
  EXPECT_FALSE(u.server.valid);
  EXPECT_EQ(u.achieved_rate_hz, 0.0);
  EXPECT_EQ(u.asked_rate_hz, 0.0);
}

}  // namespace
}  // namespace uwb
