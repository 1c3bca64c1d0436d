// SlotPlanner: spatial reuse only where the link budget proves it, fair rates, dividers, stability.
#include "daemon/scheduling/slot_plan.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>

namespace uwb {
namespace {

// Anchors at 3 m, 4 m inside the corners of a room of `size` m with its origin at (x0, y0);
// ids from `id0`.
void RoomAnchors(double x0, double y0, double size, uint16_t id0, std::vector<PlannedAnchor>* out) {
  const double in = 4, z = 3;
  out->push_back({id0, {x0 + in, y0 + in, z}});
  out->push_back({uint16_t(id0 + 1), {x0 + size - in, y0 + in, z}});
  out->push_back({uint16_t(id0 + 2), {x0 + size - in, y0 + size - in, z}});
  out->push_back({uint16_t(id0 + 3), {x0 + in, y0 + size - in, z}});
}

// rows x cols rooms of 20 m separated by 4 m high concrete walls (40 dB).
struct Rooms {
  SiteRf rf;
  std::vector<PlannedAnchor> anchors;
};
Rooms RoomGrid(int rows, int cols, double wall_db = 40) {
  Rooms r;
  const double s = 20;
  std::vector<RfWall> walls;
  for (int c = 1; c < cols; ++c) walls.push_back({{c * s, 0}, {c * s, rows * s}, 4.0, wall_db});
  for (int w = 1; w < rows; ++w) walls.push_back({{0, w * s}, {cols * s, w * s}, 4.0, wall_db});
  for (int w = 0; w < rows; ++w)
    for (int c = 0; c < cols; ++c) RoomAnchors(c * s, w * s, s, uint16_t(100 + 4 * (w * cols + c)), &r.anchors);
  r.rf = SiteRf(RfModel{}, walls, {});
  return r;
}

TagDemand Tag(uint64_t id, Eigen::Vector3d p, std::vector<uint16_t> set, double asked = 10, double floor = 1) {
  TagDemand t;
  t.device_id = id;
  t.asked_hz = asked;
  t.floor_hz = floor;
  t.located = true;
  t.position = p;
  t.sigma_m = 0.1;
  t.anchors = std::move(set);
  return t;
}

// (slot, superframe-in-cycle) -> tags.
std::map<std::pair<uint32_t, uint32_t>, std::vector<uint64_t>> Cells(const SlotPlan& plan) {
  std::map<std::pair<uint32_t, uint32_t>, std::vector<uint64_t>> cells;
  for (const auto& [id, a] : plan.tags)
    for (uint32_t f = a.frame_offset; f < plan.cycle_frames; f += a.frame_divider)
      cells[{a.slot_index, f}].push_back(id);
  return cells;
}

SlotPlanSettings Slots(uint32_t n) {
  SlotPlanSettings s;
  s.slot_count = n;
  return s;
}

TEST(SlotPlanTest, SlotCountFromSettingsOrSuperframe) {
  SlotPlanSettings s;
  EXPECT_EQ(SlotPlanner(SiteRf{}, {}, s).SlotCount(), 20u);  // 100 ms / 5 ms
  s.slot_count = 7;
  EXPECT_EQ(SlotPlanner(SiteRf{}, {}, s).SlotCount(), 7u);
}

TEST(SlotPlanTest, TwoTagsInOneRoomInLineOfSightNeverShare) {
  std::vector<PlannedAnchor> anchors;
  RoomAnchors(0, 0, 20, 1, &anchors);
  RoomAnchors(0, 0, 12, 11, &anchors);  // a second group in the same room, disjoint ids
  for (bool capture : {false, true}) {
    RfModel m;
    m.capture = capture;
    const SlotPlanner planner(SiteRf(m, {}, {}), anchors, Slots(1));
    const TagDemand a = Tag(1, {17, 17, 1}, {1, 2, 3, 4});
    const TagDemand b = Tag(2, {3, 3, 1}, {11, 12, 13, 14});
    EXPECT_FALSE(planner.CanShare(a, b)) << "capture " << capture;
    const TagDemand both[] = {a, b};
    const SlotPlan plan = planner.Plan(both, nullptr);
    for (const auto& [cell, ids] : Cells(plan)) EXPECT_EQ(ids.size(), 1u);
    ASSERT_EQ(plan.tags.size(), 2u);
    EXPECT_DOUBLE_EQ(plan.tags.at(1).rate_hz + plan.tags.at(2).rate_hz, 10.0);  // 5 + 5: one slot, 10 cells
  }
}

TEST(SlotPlanTest, TwoTagsBehindAStrongWallFarApartShare) {
  const Rooms site = RoomGrid(1, 2);
  const SlotPlanner planner(site.rf, site.anchors, Slots(1));
  const TagDemand a = Tag(1, {10, 10, 1}, {100, 101, 102, 103});
  const TagDemand b = Tag(2, {30, 10, 1}, {104, 105, 106, 107});
  EXPECT_TRUE(planner.CanShare(a, b));
  const TagDemand both[] = {a, b};
  const SlotPlan plan = planner.Plan(both, nullptr);
  EXPECT_DOUBLE_EQ(plan.tags.at(1).rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(plan.tags.at(2).rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(plan.reuse_factor, 2.0);
  // Not when: the sets overlap, one is discovery, one is not located, reuse is off, the wall is weak.
  TagDemand c = b;
  c.anchors = {103, 104, 105, 106};
  EXPECT_FALSE(planner.CanShare(a, c));
  c = b;
  c.anchors.clear();
  EXPECT_FALSE(planner.CanShare(a, c));
  c = b;
  c.located = false;
  EXPECT_FALSE(planner.CanShare(a, c));
  SlotPlanSettings off = Slots(1);
  off.spatial_reuse = false;
  EXPECT_FALSE(SlotPlanner(site.rf, site.anchors, off).CanShare(a, b));
  const Rooms thin = RoomGrid(1, 2, 10);
  EXPECT_FALSE(SlotPlanner(thin.rf, thin.anchors, Slots(1)).CanShare(a, b));
  // A tag whose estimate is poor may be near the wall: 3 sigma + margin reaches the other room's
  // anchors' range.
  c = b;
  c.sigma_m = 3;
  EXPECT_FALSE(planner.CanShare(a, c));
}

TEST(SlotPlanTest, CaptureLetsFarTagsInLineOfSightShare) {
  // An open hall (no walls): a group of 4 anchors around x = 0 and another around x = d.
  for (double d : {60.0, 200.0}) {
    std::vector<PlannedAnchor> anchors;
    RoomAnchors(-6, -6, 12, 1, &anchors);     // (-2..2, -2..2) at 3 m
    RoomAnchors(d - 6, -6, 12, 11, &anchors);
    const TagDemand a = Tag(1, {0, 0, 1}, {1, 2, 3, 4});
    const TagDemand b = Tag(2, {d, 0, 1}, {11, 12, 13, 14});
    RfModel m;
    const SlotPlanner off(SiteRf(m, {}, {}), anchors, Slots(1));
    m.capture = true;
    const SlotPlanner on(SiteRf(m, {}, {}), anchors, Slots(1));
    SCOPED_TRACE(d);
    // 200 m LOS still disturbs (-109 dBm >= -110), but the wanted frames (<= 5 m: -77 dBm) capture.
    EXPECT_FALSE(off.CanShare(a, b));
    EXPECT_EQ(on.CanShare(a, b), d > 100);
  }
}

TEST(SlotPlanTest, InterferenceAddsUpInACell) {
  // Open space, capture off. Find the distance d* at which two groups (a tag and 4 anchors within
  // 2 m) may just share; at 1.15 d* each pair may, but a third group on the other side of the
  // middle one would push its load (about 2 x 1 / 1.15^2 = 1.5) over the limit.
  auto site = [](double d) {
    std::vector<PlannedAnchor> anchors;
    RoomAnchors(-6, -6, 12, 1, &anchors);
    RoomAnchors(d - 6, -6, 12, 11, &anchors);
    RoomAnchors(-d - 6, -6, 12, 21, &anchors);
    return anchors;
  };
  const TagDemand a = Tag(1, {0, 0, 1}, {1, 2, 3, 4});
  double lo = 50, hi = 1000;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    const double d = mid;
    const SlotPlanner p(SiteRf{}, site(d), Slots(1));
    (p.CanShare(a, Tag(2, {d, 0, 1}, {11, 12, 13, 14})) ? hi : lo) = mid;
  }
  const double d = 1.15 * hi;
  const SlotPlanner planner(SiteRf{}, site(d), Slots(1));
  const TagDemand b = Tag(2, {d, 0, 1}, {11, 12, 13, 14});
  const TagDemand c = Tag(3, {-d, 0, 1}, {21, 22, 23, 24});
  ASSERT_TRUE(planner.CanShare(a, b));
  ASSERT_TRUE(planner.CanShare(a, c));
  ASSERT_TRUE(planner.CanShare(b, c));
  const TagDemand three[] = {a, b, c};
  const SlotPlan plan = planner.Plan(three, nullptr);
  ASSERT_EQ(plan.tags.size(), 3u);
  for (const auto& [cell, ids] : Cells(plan)) EXPECT_LT(ids.size(), 3u);
  // One slot of 10 cells, at most two exchanges per cell: 20 exchanges/s for three tags (the fair
  // plan is 5 Hz each, or better for b and c), and nobody starved.
  EXPECT_TRUE(plan.starved.empty());
  EXPECT_GE(plan.total_rate_hz, 15.0);
}

// Independent check of a shared cell: sample each tag's disc on a 5 x 5 grid and evaluate every
// link with SiteRf::RxPowerDbm (not the planner's bounds).
bool SampledSafe(const SiteRf& rf, const std::vector<PlannedAnchor>& anchors, const TagDemand& a,
                 const TagDemand& b, double margin) {
  auto pos = [&](uint16_t id) {
    for (const auto& x : anchors)
      if (x.id == id) return x.position;
    return Eigen::Vector3d(NAN, NAN, NAN);
  };
  auto disc = [&](const TagDemand& t) {
    std::vector<Eigen::Vector3d> pts;
    const double r = 3 * t.sigma_m + margin;
    for (int i = -2; i <= 2; ++i)
      for (int j = -2; j <= 2; ++j) pts.push_back(t.position + Eigen::Vector3d(r * i / 2, r * j / 2, 0));
    return pts;
  };
  const auto da = disc(a), db = disc(b);
  for (const auto& pa : da)
    for (const auto& pb : db) {
      std::vector<Eigen::Vector3d> ta = {pa}, tb = {pb};
      for (uint16_t id : a.anchors) ta.push_back(pos(id));
      for (uint16_t id : b.anchors) tb.push_back(pos(id));
      for (const auto& x : ta)
        for (const auto& y : tb)
          if (rf.Disturbs(x, y) || rf.Disturbs(y, x)) return false;
    }
  return true;
}

TEST(SlotPlanTest, EverySharedCellIsSafeByIndependentSampling) {
  const Rooms site = RoomGrid(2, 3);
  SlotPlanSettings set = Slots(2);
  const SlotPlanner planner(site.rf, site.anchors, set);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<TagDemand> tags;
  for (uint64_t id = 1; id <= 48; ++id) {
    const int room = int(u(rng) * 6);
    const int row = room / 3, col = room % 3;
    const Eigen::Vector3d p(col * 20 + 5 + 10 * u(rng), row * 20 + 5 + 10 * u(rng), 1);
    const uint16_t a0 = uint16_t(100 + 4 * room);
    tags.push_back(Tag(id, p, {a0, uint16_t(a0 + 1), uint16_t(a0 + 2), uint16_t(a0 + 3)}));
    tags.back().sigma_m = 0.05 + 0.3 * u(rng);
  }
  const SlotPlan plan = planner.Plan(tags, nullptr);
  std::map<uint64_t, const TagDemand*> by_id;
  for (const auto& t : tags) by_id[t.device_id] = &t;
  size_t shared = 0;
  for (const auto& [cell, ids] : Cells(plan))
    for (size_t i = 0; i < ids.size(); ++i)
      for (size_t j = i + 1; j < ids.size(); ++j) {
        ++shared;
        EXPECT_TRUE(SampledSafe(site.rf, site.anchors, *by_id[ids[i]], *by_id[ids[j]], set.motion_margin_m))
            << ids[i] << " and " << ids[j];
      }
  EXPECT_GT(shared, 0u);
  EXPECT_GT(plan.reuse_factor, 1.5);
}

TEST(SlotPlanTest, FairDegradationWhenOverFull) {
  // One room, no reuse possible: 20 slots x 10 superframes = 200 cells per 1 s cycle.
  std::vector<PlannedAnchor> anchors;
  RoomAnchors(0, 0, 20, 1, &anchors);
  const SlotPlanner planner(SiteRf{}, anchors, Slots(20));
  for (int n : {60, 150, 200}) {
    std::vector<TagDemand> tags;
    for (int i = 0; i < n; ++i) tags.push_back(Tag(uint64_t(i + 1), {10, 10, 1}, {1, 2, 3, 4}));
    const SlotPlan plan = planner.Plan(tags, nullptr);
    SCOPED_TRACE(n);
    EXPECT_TRUE(plan.starved.empty());
    ASSERT_EQ(plan.tags.size(), size_t(n));
    EXPECT_EQ(plan.cycle_frames, 10u);
    const std::vector<uint32_t> levels = {1, 2, 10};  // the planner's rate levels: 10, 5, 1 Hz
    size_t lo = 9, hi = 0, cells = 0;
    for (const auto& [id, a] : plan.tags) {
      EXPECT_GE(a.rate_hz, 1.0);
      const size_t l = size_t(std::find(levels.begin(), levels.end(), a.frame_divider) - levels.begin());
      ASSERT_LT(l, levels.size());
      lo = std::min(lo, l), hi = std::max(hi, l);
      cells += 10 / a.frame_divider;
    }
    EXPECT_LE(hi - lo, 1u) << "rates differ by more than one step";
    EXPECT_LE(cells, 200u);
    EXPECT_DOUBLE_EQ(plan.total_rate_hz, double(cells));
    EXPECT_GE(plan.total_rate_hz, 0.8 * 200) << "capacity left unused";
    for (const auto& [cell, ids] : Cells(plan)) EXPECT_EQ(ids.size(), 1u);
  }
  // 300 tags: even 1 Hz each does not fit: the cycle doubles, every tag still gets a rate, the ones
  // below 1 Hz are starved, and nobody is dropped.
  std::vector<TagDemand> tags;
  for (int i = 0; i < 300; ++i) tags.push_back(Tag(uint64_t(i + 1), {10, 10, 1}, {1, 2, 3, 4}));
  const SlotPlan plan = planner.Plan(tags, nullptr);
  EXPECT_EQ(plan.cycle_frames, 20u);
  EXPECT_EQ(plan.tags.size(), 300u);
  size_t below = 0;
  for (const auto& [id, a] : plan.tags) {
    EXPECT_GE(a.rate_hz, 0.5);
    below += a.rate_hz < 1.0 ? 1 : 0;
  }
  EXPECT_EQ(plan.starved.size(), below);
  EXPECT_EQ(below, 200u);  // 400 cells: 100 tags x 2 + 200 tags x 1
}

TEST(SlotPlanTest, StillTagsGetDividersWithSpreadOffsets) {
  std::vector<PlannedAnchor> anchors;
  RoomAnchors(0, 0, 20, 1, &anchors);
  const SlotPlanner planner(SiteRf{}, anchors, Slots(2));
  std::vector<TagDemand> tags;
  for (int i = 0; i < 10; ++i) tags.push_back(Tag(uint64_t(i + 1), {10, 10, 1}, {1, 2, 3, 4}, 1.0, 1.0));
  tags.push_back(Tag(100, {10, 10, 1}, {1, 2, 3, 4}, 10.0, 1.0));
  const SlotPlan plan = planner.Plan(tags, nullptr);
  EXPECT_TRUE(plan.starved.empty());
  std::set<std::pair<uint32_t, uint32_t>> used;
  for (int i = 0; i < 10; ++i) {
    const SlotAssignment& a = plan.tags.at(uint64_t(i + 1));
    EXPECT_EQ(a.frame_divider, 10u);
    EXPECT_DOUBLE_EQ(a.rate_hz, 1.0);
    EXPECT_TRUE(used.insert({a.slot_index, a.frame_offset}).second) << "two still tags in one cell";
  }
  // The ten still tags fill one slot's ten superframes; the moving tag gets the other slot whole.
  const SlotAssignment& m = plan.tags.at(100);
  EXPECT_EQ(m.frame_divider, 1u);
  EXPECT_DOUBLE_EQ(m.rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(plan.total_rate_hz, 20.0);
}

TEST(SlotPlanTest, StableUnderReplanAndReassignTouchesFewTags) {
  const Rooms site = RoomGrid(2, 2);
  const SlotPlanner planner(site.rf, site.anchors, Slots(4));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<TagDemand> tags;
  for (uint64_t id = 1; id <= 40; ++id) {
    const int room = int(id % 4);
    const uint16_t a0 = uint16_t(100 + 4 * room);
    tags.push_back(Tag(id, {(room % 2) * 20 + 5 + 10 * u(rng), (room / 2) * 20 + 5 + 10 * u(rng), 1},
                       {a0, uint16_t(a0 + 1), uint16_t(a0 + 2), uint16_t(a0 + 3)}, id % 3 ? 10.0 : 1.0));
  }
  const SlotPlan first = planner.Plan(tags, nullptr);
  std::vector<TagDemand> shuffled = tags;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  // Shuffled input, same demands: the re-plan may take a better packing it finds from the previous
  // cells, changing few tags and never losing rate, and is then a fixed point.
  const SlotPlan again = planner.Plan(shuffled, &first);
  size_t changed_again = 0;
  for (const auto& [id, a] : again.tags) changed_again += first.tags.at(id) == a ? 0 : 1;
  EXPECT_LE(changed_again, 3u);
  EXPECT_GE(again.total_rate_hz, first.total_rate_hz);
  EXPECT_EQ(planner.Plan(tags, &again).tags, again.tags);
  EXPECT_EQ(planner.Plan(shuffled, &again).tags, again.tags);
  // One tag moves within its room: a re-plan keeps (nearly) everybody else.
  tags[5].position.x() += 1.0;
  const SlotPlan moved = planner.Plan(tags, &again);
  size_t diff = 0;
  for (const auto& [id, a] : moved.tags) diff += again.tags.at(id) == a ? 0 : 1;
  EXPECT_LE(diff, 2u);
  // Reassign after a rate change: only that tag (or very few) changes.
  SlotPlan plan = first;
  tags[7].asked_hz = tags[7].asked_hz == 10.0 ? 1.0 : 10.0;
  const std::vector<uint64_t> changed = planner.Reassign(tags, tags[7].device_id, &plan);
  EXPECT_LE(changed.size(), 3u);
  for (const auto& [id, a] : plan.tags) {
    if (std::find(changed.begin(), changed.end(), id) == changed.end()) {
      EXPECT_EQ(first.tags.at(id), a) << id;
    }
  }
  for (const auto& [cell, ids] : Cells(plan))
    for (size_t i = 0; i < ids.size(); ++i)
      for (size_t j = i + 1; j < ids.size(); ++j) {
        const auto ti = std::find_if(tags.begin(), tags.end(), [&](const TagDemand& t) { return t.device_id == ids[i]; });
        const auto tj = std::find_if(tags.begin(), tags.end(), [&](const TagDemand& t) { return t.device_id == ids[j]; });
        EXPECT_TRUE(planner.CanShare(*ti, *tj));
      }
}

TEST(SlotPlanTest, ReassignFromAnEmptyPlanAndOverFullKeepsTheFloor) {
  std::vector<PlannedAnchor> anchors;
  RoomAnchors(0, 0, 20, 1, &anchors);
  const SlotPlanner planner(SiteRf{}, anchors, Slots(2));  // 20 cells
  std::vector<TagDemand> tags;
  SlotPlan plan;
  // Tags arrive one by one: the first ones take 10 Hz, later ones make room down to the floor.
  for (uint64_t id = 1; id <= 20; ++id) {
    tags.push_back(Tag(id, {10, 10, 1}, {1, 2, 3, 4}));
    planner.Reassign(tags, id, &plan);
    ASSERT_EQ(plan.tags.size(), tags.size());
    for (const auto& [cell, ids] : Cells(plan)) ASSERT_EQ(ids.size(), 1u);
  }
  EXPECT_TRUE(plan.starved.empty());
  for (const auto& [id, a] : plan.tags) EXPECT_GE(a.rate_hz, 1.0) << id;
  // The 21st does not fit at 1 Hz: the cycle doubles, one other tag is slowed to 0.5 Hz to make
  // room, both are starved, nobody is dropped.
  tags.push_back(Tag(21, {10, 10, 1}, {1, 2, 3, 4}));
  const std::vector<uint64_t> changed = planner.Reassign(tags, 21, &plan);
  ASSERT_EQ(plan.tags.count(21), 1u);
  EXPECT_EQ(plan.tags.size(), 21u);
  EXPECT_EQ(plan.cycle_frames, 20u);
  EXPECT_DOUBLE_EQ(plan.tags.at(21).rate_hz, 0.5);
  ASSERT_EQ(changed.size(), 2u);
  EXPECT_EQ(plan.starved, changed);
  for (const auto& [cell, ids] : Cells(plan)) EXPECT_EQ(ids.size(), 1u);
}

TEST(SlotPlanTest, ReuseGrowsWithSiteArea) {
  // The same density (8 tags per 20 m room), 4 slots; 2, 8 and 16 rooms.
  double last = 0;
  for (auto [rows, cols] : {std::pair{1, 2}, std::pair{2, 4}, std::pair{4, 4}}) {
    const Rooms site = RoomGrid(rows, cols);
    const SlotPlanner planner(site.rf, site.anchors, Slots(4));
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<TagDemand> tags;
    uint64_t id = 1;
    for (int r = 0; r < rows * cols; ++r)
      for (int k = 0; k < 8; ++k) {
        const uint16_t a0 = uint16_t(100 + 4 * r);
        tags.push_back(Tag(id++, {(r % cols) * 20 + 5 + 10 * u(rng), (r / cols) * 20 + 5 + 10 * u(rng), 1},
                           {a0, uint16_t(a0 + 1), uint16_t(a0 + 2), uint16_t(a0 + 3)}));
      }
    const SlotPlan plan = planner.Plan(tags, nullptr);
    SCOPED_TRACE(rows * cols);
    EXPECT_TRUE(plan.starved.empty());
    EXPECT_GT(plan.reuse_factor, last * 1.5);
    EXPECT_GT(plan.total_rate_hz, 40.0 * 0.5 * rows * cols / 2);  // at least half of the 2-room's per-room rate
    last = plan.reuse_factor;
  }
  EXPECT_GT(last, 5.0);
}

}  // namespace
}  // namespace uwb
