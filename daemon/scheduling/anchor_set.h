// AnchorSetSelector: which 4-8 anchors a tag ranges with, chosen by the gateway from the tag's last
// server estimate (issue 12, "per-tag anchor sets").
//
// Criteria, for each candidate anchor within max_range_m of the tag:
//   - expected link: SiteRf::RxPowerDbm(anchor, tag) (path loss and walls) must be Heard(), unless
//     the anchor is answering the tag (at least min_polls polls, answer share >= min_answer_share:
//     the model's margin is conservative, answers are evidence); line of sight is preferred (an
//     NLOS link is long-biased, docs/architecture.md);
//   - whether it actually answered: AnchorAnswerStats over the recent window; an anchor that was
//     polled and answered less than min_answer_share is not chosen (it is probed again after
//     retry_after_s, so an anchor that came back is found again; while probed, the verdict counts
//     only the polls and answers added since the probe began, see AnchorProbe);
//   - geometry: the set is grown greedily by the information (DOP) it adds at the tag's position,
//     each anchor weighted by its expected link quality, in 2-D (fixed-height sites) or 3-D.
//     Line-of-sight anchors are taken first; an NLOS anchor only fills a set that has fewer than
//     min_anchors LOS ones. Beyond min_anchors an anchor is added only if it raises the score by
//     at least min_gain (relative): fewer anchors in a set leave more room for spatial reuse.
//   Score of a set = 1 / weighted DOP = 1 / sqrt(trace((sum_i w_i u_i u_i^T + 1e-3 I)^-1)), u_i the
//   unit vector tag -> anchor i (its horizontal part in 2-D), w_i = answer share x (0.5 + 0.5 x
//   clamp(link margin / 20 dB, 0, 1)) x (1 if LOS else nlos_weight), the margin over Heard's threshold.
// Hysteresis: the current set is kept unless (a) one of its anchors is no longer good (out of
// range, not Heard, refused): the good rest is kept and grown again (so a drop changes one anchor,
// not the set), or (b) it has fewer than min_anchors and a good anchor outside it exists (the set is
// grown, keeping its anchors), or (c) a new set scores better by more than switch_gain (relative) AND the current one
// has been in use for min_dwell_s. So a tag on a boundary does not flap.
// Discovery: a tag without a usable estimate gets the anchors that answered it recently plus their
// nearest neighbours (ChooseDiscovery); none answered -> an empty set, meaning "the site's anchor
// table" (the tag's discovery round, docs/protocol.md).
//
// Units: metres, seconds (any monotonic origin), dBm. The selector is immutable after construction
// and thread-safe; the per-tag AnchorSetState is the caller's (one per tag, not shared).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "daemon/scheduling/site_rf.h"

namespace uwb {

inline constexpr size_t kMaxTagSetAnchors = 8;  // = TagSchedule.anchors max_count (device.options)

struct PlannedAnchor {
  uint16_t id = 0;  // short address
  Eigen::Vector3d position{0, 0, 0};
};

struct AnchorSetSettings {
  size_t min_anchors = 4;
  size_t max_anchors = 6;          // <= kMaxTagSetAnchors
  double max_range_m = 40.0;
  double switch_gain = 0.25;       // a new set must score this much (relative) better
  double min_dwell_s = 1.0;
  double min_answer_share = 0.5;   // polled anchors answering less than this are not chosen
  uint32_t min_polls = 5;          // fewer polls than this: no verdict on the anchor yet
  double retry_after_s = 10.0;     // a refused anchor may be tried again after this
  bool two_d = false;              // fixed-height site: score the horizontal geometry only
  double min_gain = 0.05;          // beyond min_anchors, an anchor must raise the score this much
  double nlos_weight = 0.3;        // score weight of an NLOS anchor (LOS = 1)
};

// Recent answers of one anchor to one tag (the gateway counts them from the tag's RangeReports: a
// range with status OK is an answer, any other status a poll without one).
struct AnchorAnswerStats {
  uint16_t id = 0;
  uint32_t polled = 0;
  uint32_t answered = 0;
};

// A refused anchor being tried again (after retry_after_s): the verdict counts only the polls and
// answers added to its AnchorAnswerStats since the probe began (polled0/answered0 = the counts then;
// if the caller's counts drop below them, e.g. a sliding window, the baseline restarts there). A
// probe that passes stays as the anchor's baseline (old misses in the caller's counts do not refuse
// it again); one that fails refuses the anchor for another retry_after_s.
struct AnchorProbe {
  uint16_t id = 0;
  double since_s = 0;
  uint32_t polled0 = 0, answered0 = 0;
};

// The caller's per-tag memory of the selection.
struct AnchorSetState {
  std::vector<uint16_t> anchors;                              // current set, poll order
  double chosen_at_s = -std::numeric_limits<double>::infinity();
  double score = 0;                                           // of the current set when chosen
  std::vector<std::pair<uint16_t, double>> refused;           // anchor, when it was refused (s)
  std::vector<AnchorProbe> probes;                            // refused anchors tried again
};

struct AnchorSetChoice {
  std::vector<uint16_t> anchors;  // poll order (best first); empty = the site table (discovery)
  double score = 0;               // higher is better; 0 for an empty set
  double dop = 0;                 // HDOP (two_d) or PDOP of the set at the position; inf if singular
  bool changed = false;           // differs from the state's previous set
  std::string reason;             // "kept", "better by 31 %", "anchor 261 stopped answering", ...
};

class AnchorSetSelector {
 public:
  AnchorSetSelector(SiteRf rf, std::vector<PlannedAnchor> anchors, AnchorSetSettings settings);

  // The set for a tag at `position` (site frame) with a horizontal 1-sigma of `sigma_m`, given its
  // recent answers; updates *state when the set changes. now_s: monotonic seconds.
  AnchorSetChoice Choose(const Eigen::Vector3d& position, double sigma_m,
                         std::span<const AnchorAnswerStats> answers, AnchorSetState* state, double now_s) const;
  // The discovery set of a tag with no usable estimate (see the header comment).
  AnchorSetChoice ChooseDiscovery(std::span<const AnchorAnswerStats> answers, AnchorSetState* state,
                                  double now_s) const;

  const std::vector<PlannedAnchor>& anchors() const { return anchors_; }
  const SiteRf& rf() const { return rf_; }
  const AnchorSetSettings& settings() const { return settings_; }

 private:
  struct Candidate;
  // Indices into anchors_ within max_range_m of p (horizontal grid of max_range_m cells).
  void Near(const Eigen::Vector3d& p, std::vector<size_t>* out) const;
  double Score(const Eigen::Vector3d& p, const std::vector<const Candidate*>& set, bool weighted) const;
  std::vector<const Candidate*> Grow(const Eigen::Vector3d& p, std::vector<const Candidate*> set,
                                     const std::vector<Candidate>& cands) const;

  SiteRf rf_;
  std::vector<PlannedAnchor> anchors_;
  AnchorSetSettings settings_;
  Eigen::Vector2d grid_origin_{0, 0};
  double grid_cell_m_ = 1;
  int grid_nx_ = 0, grid_ny_ = 0;
  std::vector<std::vector<size_t>> grid_;  // grid_nx_ x grid_ny_ cells of anchor indices
};

}  // namespace uwb
