#include "daemon/scheduling/slot_plan.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

namespace uwb {
namespace {

constexpr double kRateEps = 1e-9;
// A re-plan gives up kept assignments only for this much more total rate (relative).
constexpr double kStabilityGain = 0.05;

// The prime factors of n, ascending.
std::vector<uint32_t> Factors(uint32_t n) {
  std::vector<uint32_t> f;
  for (uint32_t p = 2; n > 1 && p * p <= n; ++p)
    while (n % p == 0) f.push_back(p), n /= p;
  if (n > 1) f.push_back(n);
  return f;
}

// The rate levels of a cycle: a chain of frame dividers, each dividing the next (so patterns nest
// and a slower tag's cells always lie inside one faster pattern: no fragmentation): the base
// cycle's prime factors ascending (10: 1, 2, 10), then a lengthened cycle's (x 2: ..., 20).
std::vector<uint32_t> Chain(uint32_t cycle, uint32_t base) {
  std::vector<uint32_t> d = {1};
  if (base == 0 || cycle % base != 0) base = cycle;
  for (uint32_t f : Factors(base)) d.push_back(d.back() * f);
  for (uint32_t f : Factors(cycle / base)) d.push_back(d.back() * f);
  return d;
}

double DbmToMw(double dbm) { return std::pow(10.0, dbm / 10.0); }

}  // namespace

// Everything one Plan() / Reassign() call knows about its tags: positions, anchor sets as indices,
// lazily computed link bounds, the pair verdicts (CanShare) and the cell occupancy.
class SlotPlanContext {
 public:
  // dense: an n x n table of pair verdicts (Plan proves most pairs it meets); else a hash map
  // (Reassign proves few, mostly one tag's).
  SlotPlanContext(const SlotPlanner& planner, std::span<const TagDemand> tags, bool dense = true)
      : p_(planner), tags_(tags), n_(tags.size()), info_(n_),
        w_(dense ? n_ * n_ : 0, std::numeric_limits<float>::quiet_NaN()), dense_(dense) {
    index_.reserve(n_ * 2);
    for (size_t i = 0; i < n_; ++i) {
      const TagDemand& t = tags_[i];
      Info& in = info_[i];
      in.duplicate = !index_.emplace(t.device_id, static_cast<int>(i)).second;
      in.located = t.located && t.position.allFinite() && std::isfinite(t.sigma_m) && t.sigma_m >= 0;
      in.radius = 3.0 * (std::isfinite(t.sigma_m) ? std::max(t.sigma_m, 0.0) : 0.0) + p_.settings_.motion_margin_m;
      in.sharable = in.located && !t.anchors.empty() && p_.settings_.spatial_reuse;
      for (uint16_t a : t.anchors) {
        const auto it = p_.anchor_index_.find(a);
        if (it == p_.anchor_index_.end()) {
          in.sharable = false;  // an anchor the planner does not know: no proof possible
          continue;
        }
        in.set.push_back(it->second);
      }
    }
  }

  size_t size() const { return n_; }
  const TagDemand& tag(int i) const { return tags_[static_cast<size_t>(i)]; }
  bool duplicate(int i) const { return info_[static_cast<size_t>(i)].duplicate; }
  int IndexOf(uint64_t id) const {
    const auto it = index_.find(id);
    return it == index_.end() ? -1 : it->second;
  }

  // The load of b's exchange on a's: the most, over a's receivers, of the power of all of b's
  // transmitters there over what that receiver tolerates (below the Disturbs threshold, or with
  // capture what a's wanted frame still captures, if more). Loads add: a cell is safe when, for
  // every exchange in it, the loads of the others on it sum below 1. +inf: never together
  // (unlocated, discovery, overlapping sets, or a single load >= 1).
  float Load(int a, int b) {
    if (a == b) return std::numeric_limits<float>::infinity();
    if (!dense_) {
      const int lo = std::min(a, b), hi = std::max(a, b);
      const uint64_t key = uint64_t(lo) << 32 | uint32_t(hi);
      auto it = sparse_.find(key);
      if (it == sparse_.end()) it = sparse_.emplace(key, Prove(lo, hi)).first;
      return a == lo ? it->second.first : it->second.second;
    }
    float& v = w_[static_cast<size_t>(a) * n_ + static_cast<size_t>(b)];
    if (std::isnan(v)) {
      const auto [ab, ba] = Prove(a, b);
      v = ab;
      w_[static_cast<size_t>(b) * n_ + static_cast<size_t>(a)] = ba;
    }
    return v;
  }
  // The pair alone may share a cell.
  bool Share(int a, int b) { return Load(a, b) < 1 && Load(b, a) < 1; }

 private:
  struct Info {
    bool duplicate = false, located = false, sharable = false;
    double radius = 0;
    std::vector<int> set;              // anchor indices
    std::vector<float> to_anchor;      // StrongestRxDbm(tag disc -> anchor), NaN until computed
    std::vector<float> want_anchor;    // WeakestRxDbm(tag disc -> anchor), NaN until computed
  };

  double Strongest(int t, int k) {
    Info& in = info_[static_cast<size_t>(t)];
    if (in.to_anchor.empty()) in.to_anchor.assign(p_.anchors_.size(), std::numeric_limits<float>::quiet_NaN());
    float& v = in.to_anchor[static_cast<size_t>(k)];
    if (std::isnan(v))
      v = static_cast<float>(p_.rf_.StrongestRxDbm(tag(t).position, in.radius, p_.anchors_[static_cast<size_t>(k)].position, 0));
    return v;
  }
  double Weakest(int t, int k) {
    Info& in = info_[static_cast<size_t>(t)];
    if (in.want_anchor.empty()) in.want_anchor.assign(p_.anchors_.size(), std::numeric_limits<float>::quiet_NaN());
    float& v = in.want_anchor[static_cast<size_t>(k)];
    if (std::isnan(v))
      v = static_cast<float>(p_.rf_.WeakestRxDbm(tag(t).position, in.radius, p_.anchors_[static_cast<size_t>(k)].position, 0));
    return v;
  }
  double AnchorRx(int j, int k) const {
    return p_.anchor_rx_dbm_[static_cast<size_t>(j) * p_.anchors_.size() + static_cast<size_t>(k)];
  }

  // b's load on a (see Load); tag_tag: StrongestRxDbm between the two tags' discs, computed at
  // most once per pair.
  double LoadFrom(int a, int b, double* tag_tag) {
    constexpr double kNever = std::numeric_limits<double>::infinity();
    const Info& ia = info_[static_cast<size_t>(a)];
    const Info& ib = info_[static_cast<size_t>(b)];
    const RfModel& m = p_.rf_.model();
    const double limit = DbmToMw(m.interference_floor_dbm - m.planning_margin_db);  // Disturbs: >= limit
    const double ratio = DbmToMw(m.capture_margin_db + m.planning_margin_db);       // Captures: want / ratio
    double load = 0;
    // a's anchors hearing tag a; interferers: b's anchors, tag b.
    for (int k : ia.set) {
      double sum = DbmToMw(Strongest(b, k));
      for (int j : ib.set) sum += DbmToMw(AnchorRx(j, k));
      double allow = limit;
      if (m.capture && sum >= limit) allow = std::max(limit, DbmToMw(Weakest(a, k)) / ratio);
      load = std::max(load, sum / allow);
      if (load >= 1) return kNever;
    }
    // Tag a hearing its anchors (the weakest one wanted); interferers: b's anchors, tag b.
    if (std::isnan(*tag_tag))
      *tag_tag = p_.rf_.StrongestRxDbm(tag(a).position, ia.radius, tag(b).position, ib.radius);
    double sum = DbmToMw(*tag_tag);
    for (int j : ib.set) sum += DbmToMw(Strongest(a, j));
    double allow = limit;
    if (m.capture && sum >= limit) {
      double want = std::numeric_limits<double>::infinity();
      for (int k : ia.set) want = std::min(want, Weakest(a, k));
      allow = std::max(limit, DbmToMw(want) / ratio);
    }
    load = std::max(load, sum / allow);
    return load >= 1 ? kNever : load;
  }

  // (load of b on a, load of a on b).
  std::pair<float, float> Prove(int a, int b) {
    constexpr float kNever = std::numeric_limits<float>::infinity();
    const Info& ia = info_[static_cast<size_t>(a)];
    const Info& ib = info_[static_cast<size_t>(b)];
    if (!ia.sharable || !ib.sharable) return {kNever, kNever};
    for (int k : ia.set)
      if (std::find(ib.set.begin(), ib.set.end(), k) != ib.set.end()) return {kNever, kNever};
    double tag_tag = std::numeric_limits<double>::quiet_NaN();
    const double ab = LoadFrom(a, b, &tag_tag);
    if (!(ab < 1)) return {kNever, kNever};
    const double ba = LoadFrom(b, a, &tag_tag);
    if (!(ba < 1)) return {kNever, kNever};
    return {static_cast<float>(ab), static_cast<float>(ba)};
  }

  const SlotPlanner& p_;
  std::span<const TagDemand> tags_;
  size_t n_;
  std::vector<Info> info_;
  std::vector<float> w_;  // dense: n x n loads (w_[a n + b]: b's on a), NaN until proved
  bool dense_;
  std::unordered_map<uint64_t, std::pair<float, float>> sparse_;  // not dense: (lo, hi) -> (hi on lo, lo on hi)
  std::unordered_map<uint64_t, int> index_;
};

namespace {

// The cells of one cycle and who occupies them; the rate levels of the cycle.
class Grid {
 public:
  Grid(SlotPlanContext* ctx, uint32_t slots, uint32_t base, uint32_t cycle, size_t max_per_cell,
       uint32_t superframe_us)
      : ctx_(ctx), slots_(slots), max_per_cell_(std::max<size_t>(max_per_cell, 1)), superframe_us_(superframe_us),
        base_(base), at_(ctx->size()) {
    SetCycle(cycle);
  }

  uint32_t cycle() const { return cycle_; }
  uint32_t slots() const { return slots_; }
  const std::vector<uint32_t>& dividers() const { return divs_; }
  double Rate(uint32_t divider) const { return 1e6 / (double(divider) * superframe_us_); }
  const std::optional<SlotAssignment>& at(int t) const { return at_[static_cast<size_t>(t)]; }

  // Lengthens the cycle: every placed pattern (f = o mod n) stays the same cells.
  void SetCycle(uint32_t cycle) {
    cycle_ = std::max<uint32_t>(cycle, 1);
    divs_ = Chain(cycle_, base_);
    cells_.assign(size_t(slots_) * cycle_, {});
    loads_.assign(cells_.size(), {});
    dirty_.assign(cells_.size(), 0);
    for (size_t t = 0; t < at_.size(); ++t)
      if (at_[t]) Occupy(static_cast<int>(t), *at_[t]);
  }

  // The cells of a (slot, divider, offset) may take tag t: every occupant may share with it, and
  // in every cell the loads on each exchange (t's included) stay below 1 with t added.
  bool Fits(int t, uint32_t slot, uint32_t div, uint32_t off, size_t* load) {
    size_t n = 0;
    for (uint32_t f = off; f < cycle_; f += div) {
      const std::vector<int>& c = cells_[size_t(slot) * cycle_ + f];
      if (c.size() >= max_per_cell_) return false;
      for (int u : c)
        if (!ctx_->Share(t, u)) return false;
      n += c.size();
    }
    for (uint32_t f = off; f < cycle_; f += div) {
      const size_t cell = size_t(slot) * cycle_ + f;
      const std::vector<int>& c = cells_[cell];
      if (c.empty()) continue;
      const std::vector<float>& l = Loads(cell);
      double mine = 0;
      for (size_t j = 0; j < c.size(); ++j) {
        if (l[j] + ctx_->Load(c[j], t) >= 1) return false;
        mine += ctx_->Load(t, c[j]);
      }
      if (mine >= 1) return false;
    }
    *load = n;
    return true;
  }

  // The tags in the cells of (slot, div, off) that keep t out of them, all slower than t (a larger
  // divider); false if a blocker is as fast as t or a cell is full without one.
  bool Blockers(int t, uint32_t slot, uint32_t div, uint32_t off, std::vector<int>* out) {
    out->clear();
    for (uint32_t f = off; f < cycle_; f += div) {
      const std::vector<int>& c = cells_[size_t(slot) * cycle_ + f];
      size_t sharing = 0;
      for (int u : c) {
        if (ctx_->Share(t, u)) {
          ++sharing;
          continue;
        }
        if (at_[static_cast<size_t>(u)]->frame_divider <= div) return false;
        if (std::find(out->begin(), out->end(), u) == out->end()) out->push_back(u);
      }
      if (sharing >= max_per_cell_) return false;
    }
    return true;
  }

  // Best fit at `div`: the fitting (slot, offset) whose cells hold the most exchanges, slot-major;
  // `prefer` (if it is at `div` and fits) wins.
  bool Place(int t, uint32_t div, const SlotAssignment* prefer) {
    if (div == 0 || cycle_ % div != 0) return false;
    size_t load = 0;
    if (prefer != nullptr && prefer->frame_divider == div && prefer->slot_index < slots_ &&
        prefer->frame_offset < div && Fits(t, prefer->slot_index, div, prefer->frame_offset, &load)) {
      Put(t, {prefer->slot_index, div, prefer->frame_offset, Rate(div)});
      return true;
    }
    // Ties: the pattern whose parent (the next faster level's pattern holding it) is fullest, so
    // slow tags fill partly used lanes and leave whole lanes for faster ones.
    const auto level = std::find(divs_.begin(), divs_.end(), div);
    const uint32_t parent = level != divs_.end() && level != divs_.begin() ? *(level - 1) : 0;
    bool found = false;
    double best = 0;
    SlotAssignment a;
    for (uint32_t s = 0; s < slots_; ++s)
      for (uint32_t o = 0; o < div; ++o) {
        if (!Fits(t, s, div, o, &load)) continue;
        size_t parent_load = 0;
        if (parent > 0)
          for (uint32_t f = o % parent; f < cycle_; f += parent) parent_load += cells_[size_t(s) * cycle_ + f].size();
        const double score = double(load) + 1e-3 * double(parent_load);
        if (!found || score > best) {
          found = true;
          best = score;
          a = {s, div, o, Rate(div)};
        }
      }
    if (found) Put(t, a);
    return found;
  }

  void Put(int t, const SlotAssignment& a) {
    at_[static_cast<size_t>(t)] = a;
    Occupy(t, a);
  }
  void Remove(int t) {
    auto& a = at_[static_cast<size_t>(t)];
    if (!a) return;
    for (uint32_t f = a->frame_offset; f < cycle_; f += a->frame_divider) {
      const size_t cell = size_t(a->slot_index) * cycle_ + f;
      std::vector<int>& c = cells_[cell];
      c.erase(std::find(c.begin(), c.end(), t));
      dirty_[cell] = 1;
    }
    a.reset();
  }
  // A pattern valid in this grid (its divider is one of the levels, in range).
  bool Valid(const SlotAssignment& a) const {
    return a.slot_index < slots_ && std::find(divs_.begin(), divs_.end(), a.frame_divider) != divs_.end() &&
           a.frame_offset < a.frame_divider;
  }

  void Stats(SlotPlan* plan) const {
    size_t used = 0, occupied = 0;
    for (const auto& c : cells_) {
      used += c.size();
      occupied += c.empty() ? 0 : 1;
    }
    plan->reuse_factor = occupied > 0 ? double(used) / double(occupied) : 0;
  }

 private:
  void Occupy(int t, const SlotAssignment& a) {
    for (uint32_t f = a.frame_offset; f < cycle_; f += a.frame_divider) {
      const size_t cell = size_t(a.slot_index) * cycle_ + f;
      cells_[cell].push_back(t);
      dirty_[cell] = 1;
    }
  }
  // Per occupant of a cell: the sum of the others' loads on it (recomputed when the cell changed,
  // so that placements taken as planned cost nothing until a cell is tried).
  const std::vector<float>& Loads(size_t cell) {
    std::vector<float>& l = loads_[cell];
    if (dirty_[cell]) {
      const std::vector<int>& c = cells_[cell];
      l.assign(c.size(), 0.0f);
      for (size_t i = 0; i < c.size(); ++i)
        for (size_t j = 0; j < c.size(); ++j)
          if (i != j) l[i] += ctx_->Load(c[i], c[j]);
      dirty_[cell] = 0;
    }
    return l;
  }

  SlotPlanContext* ctx_;
  uint32_t slots_;
  size_t max_per_cell_;
  uint32_t superframe_us_;
  uint32_t base_;
  uint32_t cycle_ = 1;
  std::vector<uint32_t> divs_;
  std::vector<std::vector<int>> cells_;
  std::vector<std::vector<float>> loads_;  // per cell, per occupant (see Loads)
  std::vector<char> dirty_;
  std::vector<std::optional<SlotAssignment>> at_;
};

// Rate levels of a tag in a grid: index into dividers() (0 = fastest).
struct Levels {
  size_t max = 0;    // fastest level not above asked_hz (the slowest one if none is)
  size_t floor = 0;  // slowest level at or above floor_hz (the fastest one if none is)
};

Levels LevelsOf(const Grid& g, const TagDemand& t) {
  const auto& d = g.dividers();
  Levels l;
  l.max = d.size() - 1;
  for (size_t i = 0; i < d.size(); ++i)
    if (g.Rate(d[i]) <= t.asked_hz * (1 + kRateEps)) {
      l.max = i;
      break;
    }
  l.floor = 0;
  for (size_t i = d.size(); i-- > 0;)
    if (g.Rate(d[i]) >= t.floor_hz * (1 - kRateEps)) {
      l.floor = i;
      break;
    }
  l.floor = std::max(l.floor, l.max);  // a floor above asked: asked wins
  return l;
}

size_t LevelOf(const Grid& g, uint32_t divider) {
  const auto& d = g.dividers();
  return static_cast<size_t>(std::find(d.begin(), d.end(), divider) - d.begin());
}

// Max-min key: below floor first (rate / floor), then rate / asked.
double Key(const Grid& g, const TagDemand& t, uint32_t divider) {
  const double r = g.Rate(divider);
  if (t.floor_hz > 0 && r < t.floor_hz * (1 - kRateEps)) return r / t.floor_hz;
  return 1.0 + (t.asked_hz > 0 ? r / t.asked_hz : 1.0);
}

void Finish(const Grid& g, SlotPlanContext& ctx, const std::vector<int>& order, SlotPlan* plan) {
  plan->tags.clear();
  plan->starved.clear();
  plan->total_rate_hz = 0;
  plan->cycle_frames = g.cycle();
  for (int t : order) {
    const TagDemand& d = ctx.tag(t);
    const auto& a = g.at(t);
    if (a) {
      plan->tags[d.device_id] = *a;
      plan->total_rate_hz += a->rate_hz;
    }
    if (!a || a->rate_hz < std::min(d.floor_hz, d.asked_hz) * (1 - kRateEps)) plan->starved.push_back(d.device_id);
  }
  g.Stats(plan);
}

// The cycles tried when over-full: cycle x 1, 2, 5, 10, ... up to max_cycle (at least the base).
std::vector<uint32_t> Cycles(uint32_t base, uint32_t max_cycle) {
  std::vector<uint32_t> c = {base};
  for (uint32_t m : {2u, 5u, 10u, 20u, 50u, 100u})
    if (uint64_t(base) * m <= max_cycle) c.push_back(base * m);
  return c;
}

}  // namespace

SlotPlanner::SlotPlanner(SiteRf rf, std::vector<PlannedAnchor> anchors, SlotPlanSettings settings)
    : rf_(std::move(rf)), anchors_(std::move(anchors)), settings_(settings) {
  settings_.cycle_frames = std::max<uint32_t>(settings_.cycle_frames, 1);
  settings_.superframe_period_us = std::max<uint32_t>(settings_.superframe_period_us, 1);
  settings_.max_cycle_frames = std::max(settings_.max_cycle_frames, settings_.cycle_frames);
  const size_t n = anchors_.size();
  for (size_t i = 0; i < n; ++i) anchor_index_.emplace(anchors_[i].id, static_cast<int>(i));
  anchor_rx_dbm_.assign(n * n, 0);
  for (size_t j = 0; j < n; ++j)
    for (size_t k = 0; k < n; ++k)
      anchor_rx_dbm_[j * n + k] =
          j == k ? 0 : rf_.StrongestRxDbm(anchors_[j].position, 0, anchors_[k].position, 0);
}

uint32_t SlotPlanner::SlotCount() const {
  if (settings_.slot_count > 0) return settings_.slot_count;
  return std::max<uint32_t>(1, settings_.slot_length_us > 0 ? settings_.superframe_period_us / settings_.slot_length_us : 1);
}

bool SlotPlanner::CanShare(const TagDemand& a, const TagDemand& b) const {
  const TagDemand two[2] = {a, b};
  SlotPlanContext ctx(*this, two);
  return ctx.Share(0, 1);
}

SlotPlan SlotPlanner::Plan(std::span<const TagDemand> tags, const SlotPlan* previous) const {
  SlotPlanContext ctx(*this, tags);
  SlotPlan base;
  base.superframe_period_us = settings_.superframe_period_us;
  base.slot_count = SlotCount();
  base.slot_length_us = settings_.slot_length_us;
  std::vector<int> order;
  for (size_t i = 0; i < tags.size(); ++i)
    if (!ctx.duplicate(static_cast<int>(i))) order.push_back(static_cast<int>(i));
  std::sort(order.begin(), order.end(), [&](int x, int y) { return ctx.tag(x).device_id < ctx.tag(y).device_id; });

  // The previous assignment of a tag (preferred by every placement below when at the same divider).
  std::vector<const SlotAssignment*> prev(tags.size(), nullptr);
  if (previous != nullptr)
    for (int t : order) {
      const auto it = previous->tags.find(ctx.tag(t).device_id);
      if (it != previous->tags.end()) prev[static_cast<size_t>(t)] = &it->second;
    }
  auto prev_of = [&](int t) { return prev[static_cast<size_t>(t)]; };

  // The plan, with (use_prev) or without the previous cells preferred while rates are planned.
  auto solve = [&](bool use_prev) {
    SlotPlan plan = base;
    auto pref = [&](int t) -> const SlotAssignment* { return use_prev ? prev_of(t) : nullptr; };

    // 1. Everybody at the slowest level; lengthen the cycle until everybody fits (or the longest).
    const std::vector<uint32_t> cycles = Cycles(settings_.cycle_frames, settings_.max_cycle_frames);
    Grid grid(&ctx, plan.slot_count, settings_.cycle_frames, cycles[0], settings_.max_tags_per_cell, settings_.superframe_period_us);
    for (size_t ci = 0; ci < cycles.size(); ++ci) {
      grid = Grid(&ctx, plan.slot_count, settings_.cycle_frames, cycles[ci], settings_.max_tags_per_cell, settings_.superframe_period_us);
      bool all = true;
      for (int t : order) all &= grid.Place(t, grid.cycle(), pref(t));
      if (all) break;
      if (ci + 1 == cycles.size()) break;  // the longest cycle: who did not fit is starved
    }

    // 2. Max-min fair upgrades, one level at a time, lowest key first. A tag that cannot go up is
    // frozen; a tag is not raised more than one level above a frozen tag it cannot share with.
    // Returns the number of upgrades.
    auto upgrade = [&](Grid& g) {
      size_t ups = 0;
      std::vector<char> frozen(tags.size(), 0);
      std::vector<size_t> level(tags.size(), 0);
      std::vector<Levels> lv(tags.size());
      for (int t : order) {
        lv[static_cast<size_t>(t)] = LevelsOf(g, ctx.tag(t));
        if (!g.at(t)) frozen[static_cast<size_t>(t)] = 1;
        else level[static_cast<size_t>(t)] = LevelOf(g, g.at(t)->frame_divider);
      }
      std::vector<int> frozen_list;
      for (;;) {
        int pick = -1;
        double best = std::numeric_limits<double>::infinity();
        for (int t : order) {
          const size_t i = static_cast<size_t>(t);
          if (frozen[i]) continue;
          if (level[i] <= lv[i].max) {  // at (or above) asked: done
            frozen[i] = 2;
            continue;
          }
          // Ties (equal keys): a tag that was faster in the previous plan goes first (stability).
          const double k = Key(g, ctx.tag(t), g.at(t)->frame_divider);
          const bool was_faster = pref(t) != nullptr && pref(t)->frame_divider < g.at(t)->frame_divider;
          const bool pick_was_faster =
              pick >= 0 && pref(pick) != nullptr && pref(pick)->frame_divider < g.at(pick)->frame_divider;
          if (k < best - 1e-12 || (k < best + 1e-12 && was_faster && !pick_was_faster)) best = k, pick = t;
        }
        if (pick < 0) break;
        const size_t i = static_cast<size_t>(pick);
        bool held = false;
        for (int u : frozen_list)
          if (level[static_cast<size_t>(u)] > level[i] && !ctx.Share(pick, u)) {
            held = true;  // level numbers grow as rates fall: u is slower than pick already
            break;
          }
        if (held) {
          frozen[i] = 1;
          frozen_list.push_back(pick);
          continue;
        }
        const SlotAssignment old = *g.at(pick);
        g.Remove(pick);
        if (g.Place(pick, g.dividers()[level[i] - 1], pref(pick))) {
          --level[i];
          ++ups;
        } else {
          g.Put(pick, old);
          frozen[i] = 1;
          frozen_list.push_back(pick);
        }
      }
      return ups;
    };
    // Upgrades move tags out of cells and leave holes; a repack places the same rates afresh, fastest
    // first (with nesting patterns this leaves no holes), then tags left out try the slowest level;
    // then upgrades again, while they gain.
    auto repack = [&](const Grid& g, Grid* out) {
      std::vector<int> by_rate;
      for (int t : order)
        if (g.at(t)) by_rate.push_back(t);
      std::stable_sort(by_rate.begin(), by_rate.end(),
                       [&](int x, int y) { return g.at(x)->frame_divider < g.at(y)->frame_divider; });
      *out = Grid(&ctx, plan.slot_count, settings_.cycle_frames, g.cycle(), settings_.max_tags_per_cell,
                  settings_.superframe_period_us);
      for (int t : by_rate)
        if (!out->Place(t, g.at(t)->frame_divider, pref(t))) return false;
      for (int t : order)
        if (!g.at(t)) out->Place(t, out->cycle(), pref(t));
      return true;
    };
    upgrade(grid);
    for (int round = 0; round < 4; ++round) {
      Grid packed = grid;
      if (!repack(grid, &packed)) break;
      grid = packed;
      if (upgrade(grid) == 0) break;
    }

    // 3. Stability: the same rates placed again with each tag's previous cells preferred; used only
    // if every tag fits as it did in step 2.
    if (previous != nullptr && !previous->tags.empty()) {
      Grid stable(&ctx, plan.slot_count, settings_.cycle_frames, grid.cycle(), settings_.max_tags_per_cell, settings_.superframe_period_us);
      bool ok = true;
      std::vector<int> rest;
      for (int t : order) {
        if (!grid.at(t)) continue;
        const auto it = previous->tags.find(ctx.tag(t).device_id);
        if (it != previous->tags.end() && it->second.frame_divider == grid.at(t)->frame_divider &&
            stable.Valid(it->second)) {
          if (!stable.Place(t, grid.at(t)->frame_divider, &it->second) ||
              !(stable.at(t)->slot_index == it->second.slot_index && stable.at(t)->frame_offset == it->second.frame_offset)) {
            stable.Remove(t);
            rest.push_back(t);
          }
        } else {
          rest.push_back(t);
        }
      }
      std::stable_sort(rest.begin(), rest.end(),
                       [&](int x, int y) { return grid.at(x)->frame_divider < grid.at(y)->frame_divider; });
      // Fastest first, as a repack. A tag that does not fit (kept slower tags hold its lanes) takes
      // the lane with the fewest slower blockers, which are placed again after it.
      size_t evictions = 0;
      for (size_t qi = 0; qi < rest.size() && ok; ++qi) {
        const int t = rest[qi];
        const uint32_t div = grid.at(t)->frame_divider;
        if (stable.Place(t, div, nullptr)) continue;
        std::vector<int> best_blockers;
        SlotAssignment lane;
        bool found = false;
        for (uint32_t sl = 0; sl < stable.slots(); ++sl)
          for (uint32_t o = 0; o < div; ++o) {
            std::vector<int> blockers;
            if (!stable.Blockers(t, sl, div, o, &blockers)) continue;
            if (!found || blockers.size() < best_blockers.size()) {
              found = true;
              best_blockers = std::move(blockers);
              lane = {sl, div, o, stable.Rate(div)};
            }
          }
        evictions += best_blockers.size();
        if (!found || evictions > 2 * order.size()) {
          ok = false;
          break;
        }
        for (int u : best_blockers) {
          stable.Remove(u);
          rest.push_back(u);
        }
        ok = stable.Place(t, div, &lane);
      }
      if (ok) {
        Finish(stable, ctx, order, &plan);
        return plan;
      }
    }
    Finish(grid, ctx, order, &plan);
    return plan;
  };
  // Both, when there is a previous plan: the fewer starved tags, then (total rates within 1 %) the
  // more assignments kept, else the higher total rate.
  SlotPlan fresh = solve(false);
  if (previous == nullptr || previous->tags.empty()) return fresh;
  SlotPlan steady = solve(true);
  auto kept = [&](const SlotPlan& p) {
    size_t n = 0;
    for (const auto& [id, a] : p.tags) {
      const auto it = previous->tags.find(id);
      n += it != previous->tags.end() && it->second == a ? 1 : 0;
    }
    return n;
  };
  if (steady.starved.size() != fresh.starved.size())
    return steady.starved.size() < fresh.starved.size() ? steady : fresh;
  if (fresh.total_rate_hz > (1 + kStabilityGain) * steady.total_rate_hz) return fresh;
  if (steady.total_rate_hz > (1 + kStabilityGain) * fresh.total_rate_hz) return steady;
  return kept(steady) >= kept(fresh) ? steady : fresh;
}

std::vector<uint64_t> SlotPlanner::Reassign(std::span<const TagDemand> tags, uint64_t device_id,
                                            SlotPlan* plan) const {
  std::vector<uint64_t> changed;
  SlotPlanContext ctx(*this, tags, /*dense=*/false);
  const uint32_t slots = SlotCount();
  std::unordered_map<uint64_t, SlotAssignment> before = plan->tags;
  if (plan->slot_count != slots || plan->superframe_period_us != settings_.superframe_period_us ||
      plan->cycle_frames == 0 || plan->cycle_frames % settings_.cycle_frames != 0 ||
      plan->cycle_frames > settings_.max_cycle_frames) {
    // No plan yet, or one made for other settings: a new one, keeping what still fits.
    *plan = SlotPlan{};
    plan->superframe_period_us = settings_.superframe_period_us;
    plan->slot_count = slots;
    plan->slot_length_us = settings_.slot_length_us;
    plan->cycle_frames = settings_.cycle_frames;
  }
  Grid grid(&ctx, slots, settings_.cycle_frames, plan->cycle_frames, settings_.max_tags_per_cell, settings_.superframe_period_us);
  std::vector<int> order;
  for (size_t i = 0; i < tags.size(); ++i)
    if (!ctx.duplicate(static_cast<int>(i))) order.push_back(static_cast<int>(i));
  const int me = ctx.IndexOf(device_id);
  std::optional<SlotAssignment> mine;
  // The others keep their cells as planned (not proved again: Plan() does that); one whose pattern
  // is invalid for this grid is re-placed.
  std::vector<int> homeless;
  for (int t : order) {
    const auto it = before.find(ctx.tag(t).device_id);
    if (it == before.end()) continue;
    if (t == me) {
      mine = it->second;
      continue;
    }
    if (grid.Valid(it->second))
      grid.Put(t, it->second);
    else
      homeless.push_back(t);
  }
  // t's levels, fastest first, in the current cycle.
  auto place_here = [&](int t, const SlotAssignment* prefer) {
    const Levels l = LevelsOf(grid, ctx.tag(t));
    for (size_t v = l.max; v < grid.dividers().size(); ++v)
      if (grid.Place(t, grid.dividers()[v], prefer)) return true;
    return false;
  };
  auto at_floor = [&](int t) {
    return grid.at(t) && LevelOf(grid, grid.at(t)->frame_divider) <= LevelsOf(grid, ctx.tag(t)).floor;
  };
  // Slows by one level the fastest (highest key) placed tag that t cannot share with (keep_floor:
  // only a tag that stays at or above its floor).
  auto slow_one = [&](int t, bool keep_floor) {
    int victim = -1;
    double best = -1;
    for (int u : order) {
      if (u == t || !grid.at(u)) continue;
      const size_t lvl = LevelOf(grid, grid.at(u)->frame_divider);
      if (lvl + 1 >= grid.dividers().size() || (keep_floor && lvl + 1 > LevelsOf(grid, ctx.tag(u)).floor)) continue;
      if (ctx.Share(t, u)) continue;
      const double k = Key(grid, ctx.tag(u), grid.at(u)->frame_divider);
      if (k > best) best = k, victim = u;
    }
    if (victim < 0) return false;
    const SlotAssignment old = *grid.at(victim);
    grid.Remove(victim);
    if (!grid.Place(victim, grid.dividers()[LevelOf(grid, old.frame_divider) + 1], &old)) {
      grid.Put(victim, old);
      return false;
    }
    changed.push_back(ctx.tag(victim).device_id);
    return true;
  };
  auto lengthen = [&] {
    const std::vector<uint32_t> cyc = Cycles(settings_.cycle_frames, settings_.max_cycle_frames);
    const auto next = std::upper_bound(cyc.begin(), cyc.end(), grid.cycle());
    if (next == cyc.end()) return false;
    grid.SetCycle(*next);  // every placed pattern keeps its cells
    return true;
  };
  // Max-min for one tag: the fastest level that fits; below its floor, others above theirs are
  // slowed to make room; not placed at all, the others are slowed below their floors and the cycle
  // lengthened (the lowest rate the cycle allows) before it is given up (starved, no entry).
  auto place = [&](int t, const SlotAssignment* prefer) {
    place_here(t, prefer);
    for (int tries = 0; !at_floor(t) && tries < 16 && slow_one(t, true); ++tries) {
      grid.Remove(t);
      place_here(t, prefer);
    }
    while (!grid.at(t)) {
      for (int tries = 0; !grid.at(t) && tries < 4 && slow_one(t, false); ++tries) place_here(t, prefer);
      if (grid.at(t) || !lengthen()) break;
      place_here(t, prefer);
    }
  };
  if (me >= 0) {
    place(me, mine ? &*mine : nullptr);
    if (!grid.at(me) || !mine || !(*grid.at(me) == *mine)) changed.push_back(device_id);
  } else if (before.count(device_id) != 0) {
    changed.push_back(device_id);  // gone from the demands: its entry goes
  }
  for (int t : homeless) {
    place(t, nullptr);
    changed.push_back(ctx.tag(t).device_id);
  }
  Finish(grid, ctx, order, plan);
  std::sort(changed.begin(), changed.end());
  changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
  return changed;
}

}  // namespace uwb
