#include "daemon/scheduling/anchor_set.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

namespace uwb {

struct AnchorSetSelector::Candidate {
  size_t index = 0;  // into anchors_
  uint16_t id = 0;
  bool los = false;
  double weight = 0;
  Eigen::Vector3d u{0, 0, 0};  // unit vector tag -> anchor
};

namespace {

const AnchorAnswerStats* FindStats(std::span<const AnchorAnswerStats> answers, uint16_t id) {
  for (const auto& s : answers)
    if (s.id == id) return &s;
  return nullptr;
}

bool Contains(const std::vector<uint16_t>& v, uint16_t id) { return std::find(v.begin(), v.end(), id) != v.end(); }

std::string Percent(double rel) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "better by %.0f %%", rel * 100.0);
  return buf;
}

}  // namespace

AnchorSetSelector::AnchorSetSelector(SiteRf rf, std::vector<PlannedAnchor> anchors, AnchorSetSettings settings)
    : rf_(std::move(rf)), anchors_(std::move(anchors)), settings_(settings) {
  settings_.max_anchors = std::clamp<size_t>(settings_.max_anchors, 1, kMaxTagSetAnchors);
  settings_.min_anchors = std::clamp<size_t>(settings_.min_anchors, 1, settings_.max_anchors);
  if (anchors_.empty()) return;
  grid_cell_m_ = std::max(settings_.max_range_m, 1.0);
  Eigen::Vector2d lo = anchors_[0].position.head<2>(), hi = lo;
  for (const auto& a : anchors_) {
    lo = lo.cwiseMin(a.position.head<2>());
    hi = hi.cwiseMax(a.position.head<2>());
  }
  grid_origin_ = lo;
  grid_nx_ = static_cast<int>((hi.x() - lo.x()) / grid_cell_m_) + 1;
  grid_ny_ = static_cast<int>((hi.y() - lo.y()) / grid_cell_m_) + 1;
  grid_.assign(static_cast<size_t>(grid_nx_) * grid_ny_, {});
  for (size_t i = 0; i < anchors_.size(); ++i) {
    const int cx = static_cast<int>((anchors_[i].position.x() - lo.x()) / grid_cell_m_);
    const int cy = static_cast<int>((anchors_[i].position.y() - lo.y()) / grid_cell_m_);
    grid_[static_cast<size_t>(cx) * grid_ny_ + cy].push_back(i);
  }
}

void AnchorSetSelector::Near(const Eigen::Vector3d& p, std::vector<size_t>* out) const {
  out->clear();
  if (grid_.empty()) return;
  const double r = settings_.max_range_m;
  auto cell = [&](double v, double o, int n) {
    return std::clamp(static_cast<int>(std::floor((v - o) / grid_cell_m_)), 0, n - 1);
  };
  const int x0 = cell(p.x() - r, grid_origin_.x(), grid_nx_), x1 = cell(p.x() + r, grid_origin_.x(), grid_nx_);
  const int y0 = cell(p.y() - r, grid_origin_.y(), grid_ny_), y1 = cell(p.y() + r, grid_origin_.y(), grid_ny_);
  for (int x = x0; x <= x1; ++x)
    for (int y = y0; y <= y1; ++y)
      for (size_t i : grid_[static_cast<size_t>(x) * grid_ny_ + y])
        if ((anchors_[i].position - p).squaredNorm() <= r * r) out->push_back(i);
}

double AnchorSetSelector::Score(const Eigen::Vector3d& p, const std::vector<const Candidate*>& set,
                                bool weighted) const {
  (void)p;
  if (settings_.two_d) {
    Eigen::Matrix2d j = Eigen::Matrix2d::Identity() * (weighted ? 1e-3 : 0.0);
    for (const Candidate* c : set) j += (weighted ? c->weight : 1.0) * c->u.head<2>() * c->u.head<2>().transpose();
    if (std::abs(j.determinant()) < 1e-12) return 0;
    return 1.0 / std::sqrt(j.inverse().trace());
  }
  Eigen::Matrix3d j = Eigen::Matrix3d::Identity() * (weighted ? 1e-3 : 0.0);
  for (const Candidate* c : set) j += (weighted ? c->weight : 1.0) * c->u * c->u.transpose();
  if (std::abs(j.determinant()) < 1e-12) return 0;
  return 1.0 / std::sqrt(j.inverse().trace());
}

std::vector<const AnchorSetSelector::Candidate*> AnchorSetSelector::Grow(
    const Eigen::Vector3d& p, std::vector<const Candidate*> set, const std::vector<Candidate>& cands) const {
  size_t los_count = 0;
  for (const auto& c : cands) los_count += c.los ? 1 : 0;
  double score = Score(p, set, true);
  // Pass 0: LOS anchors only; pass 1: NLOS anchors, only up to min_anchors.
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1 && (los_count >= settings_.min_anchors || set.size() >= settings_.min_anchors)) break;
    while (set.size() < settings_.max_anchors) {
      if (pass == 1 && set.size() >= settings_.min_anchors) break;
      const Candidate* best = nullptr;
      double best_score = -1;
      for (const auto& c : cands) {
        if (c.los != (pass == 0)) continue;
        if (std::find(set.begin(), set.end(), &c) != set.end()) continue;
        set.push_back(&c);
        const double s = Score(p, set, true);
        set.pop_back();
        if (s > best_score) best_score = s, best = &c;
      }
      if (best == nullptr) break;
      if (set.size() >= settings_.min_anchors && best_score < score * (1.0 + settings_.min_gain)) break;
      set.push_back(best);
      score = best_score;
    }
  }
  return set;
}

AnchorSetChoice AnchorSetSelector::Choose(const Eigen::Vector3d& position, double sigma_m,
                                          std::span<const AnchorAnswerStats> answers, AnchorSetState* state,
                                          double now_s) const {
  if (!position.allFinite() || !std::isfinite(sigma_m)) return ChooseDiscovery(answers, state, now_s);
  const AnchorSetSettings& st = settings_;

  // Answer verdicts: refused anchors wait retry_after_s, then are probed on fresh counts.
  std::vector<uint16_t> excluded;
  std::string refused_now;
  for (auto it = state->refused.begin(); it != state->refused.end();) {
    if (now_s - it->second >= st.retry_after_s) {
      const AnchorAnswerStats* s = FindStats(answers, it->first);
      state->probes.push_back({it->first, now_s, s ? s->polled : 0u, s ? s->answered : 0u});
      it = state->refused.erase(it);
    } else {
      excluded.push_back(it->first);
      ++it;
    }
  }
  auto refuse = [&](uint16_t id) {
    state->refused.emplace_back(id, now_s);
    excluded.push_back(id);
    if (refused_now.empty() && Contains(state->anchors, id)) refused_now = "anchor " + std::to_string(id) + " stopped answering";
  };
  auto index_of = [&](uint16_t id) -> size_t {
    for (size_t i = 0; i < anchors_.size(); ++i)
      if (anchors_[i].id == id) return i;
    return anchors_.size();
  };
  std::vector<double> share(anchors_.size(), 1.0);
  std::vector<char> answering(anchors_.size(), 0);  // a verdict on >= min_polls polls, and good
  std::vector<uint16_t> probing;  // anchors judged on their counts since the probe began
  for (auto it = state->probes.begin(); it != state->probes.end();) {
    const AnchorAnswerStats* s = FindStats(answers, it->id);
    if (s != nullptr && (s->polled < it->polled0 || s->answered < it->answered0)) {
      it->polled0 = s->polled;  // the caller's window slid: restart the baseline
      it->answered0 = s->answered;
    }
    const uint32_t polled = s ? s->polled - it->polled0 : 0, answered = s ? s->answered - it->answered0 : 0;
    if (polled >= st.min_polls && answered < st.min_answer_share * polled) {
      refuse(it->id);
      it = state->probes.erase(it);
      continue;
    }
    // Passed (or no verdict yet): the probe stays the baseline, so answers missed before the
    // refusal, still in the caller's counts, do not refuse the anchor again.
    const size_t i = index_of(it->id);
    if (i < anchors_.size() && polled >= st.min_polls) {
      share[i] = static_cast<double>(answered) / polled;
      answering[i] = 1;
    }
    probing.push_back(it->id);
    ++it;
  }
  for (size_t i = 0; i < anchors_.size(); ++i) {
    const uint16_t id = anchors_[i].id;
    if (Contains(excluded, id) || Contains(probing, id)) continue;
    const AnchorAnswerStats* s = FindStats(answers, id);
    if (s == nullptr || s->polled < st.min_polls) continue;
    share[i] = static_cast<double>(s->answered) / s->polled;
    if (share[i] < st.min_answer_share) refuse(id);
    else answering[i] = 1;
  }

  // Candidates: in range, not refused, and Heard by the link budget or answering (the model's margin
  // is conservative; answers are evidence).
  std::vector<size_t> near;
  Near(position, &near);
  std::vector<Candidate> cands;
  cands.reserve(near.size());
  for (size_t i : near) {
    const PlannedAnchor& a = anchors_[i];
    if (Contains(excluded, a.id)) continue;
    const RfLink link = rf_.Link(a.position, position);
    if (!rf_.HeardDbm(link.rx_dbm) && !answering[i]) continue;
    Candidate c;
    c.index = i;
    c.id = a.id;
    c.los = link.blockers == 0;
    const double margin = link.rx_dbm - (rf_.model().sensitivity_dbm + rf_.model().planning_margin_db);
    c.weight = share[i] * (0.5 + 0.5 * std::clamp(margin / 20.0, 0.0, 1.0)) * (c.los ? 1.0 : st.nlos_weight);
    const Eigen::Vector3d d = a.position - position;
    c.u = d.norm() > 1e-9 ? Eigen::Vector3d(d / d.norm()) : Eigen::Vector3d::Zero();
    cands.push_back(c);
  }
  auto find_cand = [&](uint16_t id) -> const Candidate* {
    for (const auto& c : cands)
      if (c.id == id) return &c;
    return nullptr;
  };

  AnchorSetChoice out;
  std::vector<const Candidate*> chosen;
  const std::vector<uint16_t> previous = state->anchors;
  std::vector<const Candidate*> kept;
  uint16_t lost = 0;
  for (uint16_t id : previous) {
    if (const Candidate* c = find_cand(id)) kept.push_back(c);
    else if (lost == 0) lost = id;
  }
  const std::vector<const Candidate*> best = Grow(position, {}, cands);
  const double best_score = Score(position, best, true);
  if (previous.empty()) {
    chosen = best;
    out.reason = "first set";
  } else if (lost != 0) {
    chosen = Grow(position, kept, cands);  // keep the good rest, replace what was lost
    out.reason = !refused_now.empty() ? refused_now : "anchor " + std::to_string(lost) + " no longer heard";
  } else if (kept.size() < st.min_anchors && cands.size() > kept.size()) {
    chosen = Grow(position, kept, cands);  // a short set takes a good anchor as soon as there is one
    out.reason = "grown to " + std::to_string(chosen.size()) + " anchors";
  } else {
    const double current = Score(position, kept, true);
    const bool better = best_score > current * (1.0 + st.switch_gain);
    if (better && now_s - state->chosen_at_s >= st.min_dwell_s) {
      chosen = best;
      out.reason = Percent(current > 0 ? best_score / current - 1.0 : 1.0);
    } else {
      chosen = kept;
      out.reason = better ? "kept (min dwell)" : "kept";
    }
  }
  for (const Candidate* c : chosen) out.anchors.push_back(c->id);
  out.score = out.anchors.empty() ? 0 : Score(position, chosen, true);
  const double unweighted = Score(position, chosen, false);
  out.dop = unweighted > 0 ? 1.0 / unweighted : std::numeric_limits<double>::infinity();
  out.changed = out.anchors != previous;
  if (out.changed) {
    state->anchors = out.anchors;
    state->chosen_at_s = now_s;
  }
  state->score = out.score;
  return out;
}

AnchorSetChoice AnchorSetSelector::ChooseDiscovery(std::span<const AnchorAnswerStats> answers,
                                                   AnchorSetState* state, double now_s) const {
  AnchorSetChoice out;
  std::vector<const AnchorAnswerStats*> heard;
  for (const auto& s : answers) {
    if (s.answered == 0) continue;
    bool refused = false;
    for (const auto& r : state->refused) refused |= r.first == s.id && now_s - r.second < settings_.retry_after_s;
    bool known = false;
    for (const auto& a : anchors_) known |= a.id == s.id;
    if (!refused && known) heard.push_back(&s);
  }
  std::stable_sort(heard.begin(), heard.end(),
                   [](const AnchorAnswerStats* a, const AnchorAnswerStats* b) { return a->answered > b->answered; });
  std::vector<const PlannedAnchor*> base;
  for (const AnchorAnswerStats* s : heard) {
    if (out.anchors.size() >= settings_.max_anchors) break;
    out.anchors.push_back(s->id);
    for (const auto& a : anchors_)
      if (a.id == s->id) base.push_back(&a);
  }
  if (!base.empty()) {
    // Fill with the anchors nearest to the ones that answered.
    std::vector<std::pair<double, uint16_t>> rest;
    for (const auto& a : anchors_) {
      if (Contains(out.anchors, a.id)) continue;
      double d = std::numeric_limits<double>::infinity();
      for (const PlannedAnchor* b : base) d = std::min(d, (a.position - b->position).norm());
      rest.emplace_back(d, a.id);
    }
    std::sort(rest.begin(), rest.end());
    for (const auto& [d, id] : rest) {
      if (out.anchors.size() >= settings_.max_anchors) break;
      out.anchors.push_back(id);
    }
    out.reason = "discovery: " + std::to_string(base.size()) + " answered + nearest";
  } else {
    out.reason = "discovery: none answered, site table";
  }
  out.dop = std::numeric_limits<double>::infinity();
  out.changed = out.anchors != state->anchors;
  if (out.changed) {
    state->anchors = out.anchors;
    state->chosen_at_s = now_s;
  }
  state->score = 0;
  return out;
}

}  // namespace uwb
