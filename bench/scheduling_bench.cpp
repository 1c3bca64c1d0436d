// scheduling_bench: the gateway's per-tag scheduling (issue 12) on a big hall and on the warehouse:
// anchor-set choice, SlotPlanner::Plan (from scratch and a stable re-plan), Reassign of one tag, and
// what the plan offers: position updates/s, reuse factor (tag exchanges per occupied cell), starved
// tags, with capture off and on; also on walled offices of the hall's size, where reuse is possible.
// Plain main; prints the layout and one line per measurement.
// Asserts nothing (the numbers are the point); exits non-zero only on a broken plan (a tag missing).
//
//   scheduling_bench [--rack-height M]   (default: the brief's 2.5 m racks; 8 m racks, taller than
//                                         the anchors, show what blocked anchor-to-anchor links do)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "daemon/scheduling/anchor_set.h"
#include "daemon/scheduling/slot_plan.h"

namespace {

using namespace uwb;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

struct Site {
  std::string name;
  double w = 0, h = 0;
  std::vector<RfWall> walls;
  std::vector<RfObstacle> obstacles;
  std::vector<PlannedAnchor> anchors;
  std::vector<TagDemand> tags;  // positions and rates; anchor sets filled by the selector
};

// A tag of the benches' mix: 70 % moving at 10 Hz, 30 % still at 1 Hz, floor 1 Hz, located.
TagDemand MixTag(uint64_t device_id, int t, const Eigen::Vector3d& position, double sigma_m) {
  TagDemand d;
  d.device_id = device_id;
  d.position = position;
  d.asked_hz = t % 10 < 7 ? 10 : 1;
  d.floor_hz = 1;
  d.located = true;
  d.sigma_m = sigma_m;
  return d;
}

RfObstacle Box(double x0, double y0, double x1, double y1, double z1, double att) {
  return RfObstacle{{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}, 0.0, z1, att};
}

// Hall 100 x 60 m: 8 x 5 anchors at 6 m (12.5 x 12 m grid), 11 rack rows 1.5 m deep along x with a
// 4 m cross aisle at x = 48..52 (22 obstacles, 10 dB, rack_h high), 3.5 m aisles between the rows.
// 500 tags in the aisles: 70 % moving (10 Hz), 30 % still (1 Hz), floor 1 Hz, sigma 0.1..0.3 m.
Site Hall(double rack_h, std::mt19937* rng) {
  Site s;
  s.name = "hall";
  s.w = 100, s.h = 60;
  uint16_t id = 1;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 8; ++i) s.anchors.push_back({id++, {6.25 + 12.5 * i, 6.0 + 12.0 * j, 6.0}});
  for (int k = 0; k < 11; ++k) {
    const double y0 = 4.0 + 5.0 * k;
    s.obstacles.push_back(Box(5, y0, 48, y0 + 1.5, rack_h, 10));
    s.obstacles.push_back(Box(52, y0, 95, y0 + 1.5, rack_h, 10));
  }
  std::uniform_real_distribution<double> u(0, 1);
  for (int t = 0; t < 500; ++t) {
    const int aisle = int(u(*rng) * 10);  // between row k and k + 1
    const Eigen::Vector3d p{5 + 90 * u(*rng), 4.0 + 5.0 * aisle + 1.5 + 0.5 + 2.5 * u(*rng), 1.0};
    s.tags.push_back(MixTag(0x1000 + uint64_t(t), t, p, 0.1 + 0.2 * u(*rng)));
  }
  return s;
}

// Offices 100 x 60 m: 5 x 3 rooms of 20 x 20 m behind 4 m concrete walls (40 dB), 4 anchors per
// room at 3 m, 4 m in from its corners (60 anchors); 500 tags spread over the rooms (same mix).
// Not the hall: the case where spatial reuse is possible, and the slowest for Plan (many
// pairs need the full proof).
Site Offices(std::mt19937* rng) {
  Site s;
  s.name = "offices";
  s.w = 100, s.h = 60;
  for (int c = 1; c < 5; ++c) s.walls.push_back({{20.0 * c, 0}, {20.0 * c, 60}, 4.0, 40});
  for (int r = 1; r < 3; ++r) s.walls.push_back({{0, 20.0 * r}, {100, 20.0 * r}, 4.0, 40});
  uint16_t id = 1;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 5; ++c)
      for (auto [dx, dy] : {std::pair{4.0, 4.0}, std::pair{16.0, 4.0}, std::pair{16.0, 16.0}, std::pair{4.0, 16.0}})
        s.anchors.push_back({id++, {20.0 * c + dx, 20.0 * r + dy, 3.0}});
  std::uniform_real_distribution<double> u(0, 1);
  for (int t = 0; t < 500; ++t) {
    const int room = t % 15;
    const Eigen::Vector3d p{20.0 * (room % 5) + 3 + 14 * u(*rng), 20.0 * (room / 5) + 3 + 14 * u(*rng), 1.0};
    s.tags.push_back(MixTag(0x2000 + uint64_t(t), t, p, 0.1 + 0.2 * u(*rng)));
  }
  return s;
}

// warehouse.toml: 40 x 30 m, four 4 m rack rows (10 dB), the office walls, its 10 anchors at 6 m;
// 60 tags in the aisles (the same 70/30 mix).
Site Warehouse(std::mt19937* rng) {
  Site s;
  s.name = "warehouse";
  s.w = 40, s.h = 30;
  for (double y : {6.0, 12.0, 18.0, 24.0}) s.obstacles.push_back(Box(5, y, 35, y + 2, 4.0, 10));
  s.walls.push_back({{0, 4}, {4, 4}, 3.0, 6.0});
  s.walls.push_back({{4, 0}, {4, 4}, 3.0, 6.0});
  const double pos[10][2] = {{0.3, 0.3}, {20, 0.3}, {39.7, 0.3}, {0.3, 15}, {39.7, 15},
                             {0.3, 29.7}, {20, 29.7}, {39.7, 29.7}, {12, 10}, {28, 22}};
  for (int i = 0; i < 10; ++i) s.anchors.push_back({uint16_t(256 + i), {pos[i][0], pos[i][1], 6.0}});
  std::uniform_real_distribution<double> u(0, 1);
  const double aisles[5][2] = {{1, 5}, {8.5, 11.5}, {14.5, 17.5}, {20.5, 23.5}, {26.5, 29}};
  for (int t = 0; t < 60; ++t) {
    const auto& a = aisles[t % 5];
    const Eigen::Vector3d p{2 + 36 * u(*rng), a[0] + (a[1] - a[0]) * u(*rng), 1.5};
    s.tags.push_back(MixTag(512 + uint64_t(t), t, p, 0.1 + 0.2 * u(*rng)));
  }
  return s;
}

void PrintLayout(const Site& s, double rack_h) {
  std::printf("site %s: %.0f x %.0f m, %zu anchors, %zu walls, %zu obstacles (racks %.1f m high), %zu tags\n",
              s.name.c_str(), s.w, s.h, s.anchors.size(), s.walls.size(), s.obstacles.size(), rack_h, s.tags.size());
  std::printf("  anchors:");
  for (size_t i = 0; i < s.anchors.size(); ++i)
    std::printf("%s(%.2f, %.1f, %.1f)", i % 8 == 0 ? "\n    " : " ", s.anchors[i].position.x(), s.anchors[i].position.y(),
                s.anchors[i].position.z());
  std::printf("\n  obstacles (x0..x1, y0..y1, z 0..h, dB):");
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    const auto& f = s.obstacles[i].footprint;
    std::printf("%s[%.0f..%.0f, %.1f..%.1f, %.1f, %.0f]", i % 4 == 0 ? "\n    " : " ", f[0].x(), f[2].x(), f[0].y(),
                f[2].y(), s.obstacles[i].z_max_m, s.obstacles[i].attenuation_db);
  }
  size_t moving = 0;
  for (const auto& t : s.tags) moving += t.asked_hz > 1 ? 1 : 0;
  std::printf("\n  tags: %zu moving (10 Hz), %zu still (1 Hz), floor 1 Hz; asked total %.0f updates/s\n", moving,
              s.tags.size() - moving, 10.0 * moving + double(s.tags.size() - moving));
}

int Run(Site s, double rack_h) {
  PrintLayout(s, rack_h);
  int bad = 0;
  for (bool capture : {false, true}) {
    RfModel model;
    model.capture = capture;
    const SiteRf rf(model, s.walls, s.obstacles);
    if (const Status st = rf.Validate(); !st.ok()) {
      std::fprintf(stderr, "scheduling_bench: %s\n", std::string(st.message()).c_str());
      return 2;
    }
    AnchorSetSettings sets;
    sets.two_d = true;
    const AnchorSetSelector selector(rf, s.anchors, sets);
    std::vector<TagDemand> tags = s.tags;
    const auto t0 = Clock::now();
    size_t no_set = 0, total_set = 0, four = 0;
    for (auto& t : tags) {
      AnchorSetState st;
      t.anchors = selector.Choose(t.position, t.sigma_m, {}, &st, 0).anchors;
      no_set += t.anchors.empty() ? 1 : 0;
      four += t.anchors.size() >= 4 ? 1 : 0;
      total_set += t.anchors.size();
    }
    const double choose_ms = Ms(Clock::now() - t0);
    SlotPlanSettings ps;  // 100 ms superframe, 5 ms slots (20 slots), 1 s cycle
    const SlotPlanner planner(rf, s.anchors, ps);
    auto t1 = Clock::now();
    const SlotPlan plan = planner.Plan(tags, nullptr);
    const double plan_ms = Ms(Clock::now() - t1);
    t1 = Clock::now();
    const SlotPlan again = planner.Plan(tags, &plan);
    const double replan_ms = Ms(Clock::now() - t1);
    size_t same = 0;
    for (const auto& [id, a] : again.tags) same += plan.tags.count(id) && plan.tags.at(id) == a ? 1 : 0;
    // Reassign: 50 tags in turn change rate (moving <-> still) and move 1.5 m.
    SlotPlan live = plan;
    double re_sum = 0, re_max = 0;
    size_t re_changed = 0;
    const int n_re = 50;
    for (int k = 0; k < n_re; ++k) {
      TagDemand& t = tags[size_t(k * 7) % tags.size()];
      t.asked_hz = t.asked_hz > 1 ? 1 : 10;
      t.position.x() = std::clamp(t.position.x() + 1.5, 0.0, s.w);
      const auto t2 = Clock::now();
      re_changed += planner.Reassign(tags, t.device_id, &live).size();
      const double ms = Ms(Clock::now() - t2);
      re_sum += ms, re_max = std::max(re_max, ms);
    }
    // The periodic re-plan after those 50 changes: how many schedules it changes.
    const SlotPlan after = planner.Plan(tags, &live);
    size_t kept_after = 0;
    for (const auto& [id, a] : after.tags) kept_after += live.tags.count(id) && live.tags.at(id) == a ? 1 : 0;
    size_t floor_ok = 0;
    double min_moving = 1e9;
    for (const auto& t : s.tags) {
      const auto it = plan.tags.find(t.device_id);
      if (it == plan.tags.end()) continue;
      floor_ok += it->second.rate_hz >= t.floor_hz ? 1 : 0;
      if (t.asked_hz > 1) min_moving = std::min(min_moving, it->second.rate_hz);
    }
    if (plan.tags.size() + 0 < s.tags.size() - plan.starved.size()) bad = 1;
    std::printf("  capture %-3s: anchor sets %.1f ms for %zu tags (mean %.1f anchors, %zu with >= 4, %zu without a set)\n",
                capture ? "on" : "off", choose_ms, tags.size(), double(total_set) / double(tags.size()), four, no_set);
    std::printf("    Plan %.1f ms (re-plan with previous %.1f ms, %zu of %zu assignments kept)\n", plan_ms, replan_ms,
                same, again.tags.size());
    std::printf("    Reassign mean %.2f ms, max %.2f ms (%d calls, %.1f tags changed per call)\n", re_sum / n_re, re_max,
                n_re, double(re_changed) / n_re);
    std::printf("    re-plan after the 50 changes: %zu of %zu assignments kept, %.0f updates/s, starved %zu\n",
                kept_after, after.tags.size(), after.total_rate_hz, after.starved.size());
    std::printf("    plan: %u slots x %u superframes, %.0f position updates/s, reuse factor %.2f, starved %zu, "
                "at floor %zu/%zu, slowest moving tag %.1f Hz\n",
                plan.slot_count, plan.cycle_frames, plan.total_rate_hz, plan.reuse_factor, plan.starved.size(),
                floor_ok, s.tags.size(), min_moving);
  }
  return bad;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<double> racks = {2.5};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--rack-height") == 0 && i + 1 < argc) {
      racks = {std::atof(argv[++i])};
    } else {
      std::fprintf(stderr, "usage: scheduling_bench [--rack-height M]\n");
      return 2;
    }
  }
  int rc = 0;
  for (double h : racks) {
    std::mt19937 rng(12);
    rc |= Run(Hall(h, &rng), h);
  }
  std::mt19937 rng(12);
  rc |= Run(Warehouse(&rng), 4.0);
  rc |= Run(Offices(&rng), 0.0);
  return rc;
}
