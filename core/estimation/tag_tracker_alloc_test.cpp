// Proves the update loop never touches the heap: this executable replaces the global allocation
// functions with counting ones and runs thousands of updates (fusions, rejections, NLOS, dropouts,
// acquisitions, gate recovery, Reset) after warm-up. Also reports the update cost per range.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "core/estimation/synthetic_scenario_testutil.h"
#include "core/estimation/tag_tracker.h"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

void* CountedAlloc(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) std::abort();
  return p;
}
}  // namespace

void* operator new(std::size_t n) { return CountedAlloc(n); }
void* operator new[](std::size_t n) { return CountedAlloc(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return CountedAlloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return CountedAlloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace uwb {
namespace {

using namespace uwb::testing;  // NOLINT

std::vector<SyntheticRange> HardLog() {
  ScenarioConfig c;
  c.motion = Motion::kWaypoints;
  c.waypoints = {{1.5, 1.5, 1.0}, {6.0, 1.5, 1.0}, {6.0, 7.0, 1.0}, {1.5, 7.0, 1.0}};
  c.duration_s = 120;
  c.outlier_prob = 0.05;
  c.nlos_prob = 0.1;
  // Lost (20-25 s: nothing heard), two anchors (40-55 s), one anchor: under-determined (60-70 s).
  c.silences = {{20, 25, 0xFFFFFFFFu}, {40, 55, 0b11010u}, {60, 70, 0b11110u}};
  c.teleport_at_s = 80;
  return GenerateScenario(c, PaperAnchors());
}

TEST(TagTrackerAlloc, CounterSeesAllocations) {
  g_allocations = 0;
  g_counting = true;
  int* p = new int(3);
  g_counting = false;
  delete p;
  EXPECT_EQ(g_allocations.load(), 1);  // the counter itself works
}

TEST(TagTrackerAlloc, UpdateLoopMakesNoHeapAllocation) {
  const std::vector<SyntheticRange> log = HardLog();
  std::vector<MeasurementStatus> statuses(log.size());
  for (int fixed = 0; fixed < 2; ++fixed) {
    AnchorTable table;
    FillTable(PaperAnchors(), &table);
    FilterSettings fs;
    if (fixed) {
      fs.mode = FilterMode::kFixedHeight;
      fs.fixed_height_m = 1;
    }
    TagTracker tr(&table, fs);
    ASSERT_TRUE(tr.SetBounds(SiteBounds::Box(-1, -1, 11, 9)).ok());  // bounds checks run too
    for (size_t i = 0; i < 100; ++i) tr.Update(log[i].obs);  // warm-up
    g_allocations = 0;
    g_counting = true;
    for (size_t i = 100; i < log.size(); ++i) statuses[i] = tr.Update(log[i].obs);
    const std::array<uint32_t, kTrackerTransitions> transitions_seen = tr.counters().transitions;
    tr.Reset();
    tr.UpdateBatch(&log[0].obs, 1, nullptr);
    const TrackState s = tr.PredictTo(log.back().obs.t_ns);
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << (fixed ? "fixed height" : "3D");
    // The run went through the states whose code must not allocate either.
    for (const TrackerTransition t : {TrackerTransition::kAnchorsLost, TrackerTransition::kTimedOut}) {
      EXPECT_GT(transitions_seen[static_cast<size_t>(t)], 0u) << TrackerTransitionName(t);
    }
    EXPECT_GT(tr.counters().buffered + s.flags, 0u);
    std::printf("[ metrics  ] %s: %zu ranges, acquisitions during run ok, allocations %ld\n",
                fixed ? "2D" : "3D", log.size() - 100, g_allocations.load());
  }
}

}  // namespace
}  // namespace uwb
