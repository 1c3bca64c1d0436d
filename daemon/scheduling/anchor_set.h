// AnchorSetSelector: which 4-8 anchors a tag ranges with, chosen by the gateway from the tag's last
// server estimate (issue 12, "per-tag anchor sets").
//
// Criteria, for each candidate anchor within max_range_m of the tag:
//   - expected link: SiteRf::RxPowerDbm(anchor, tag) (path loss and walls) must be Heard();
//     line of sight is preferred (an NLOS link is long-biased, docs/architecture.md);
//   - whether it actually answered: AnchorAnswerStats over the recent window; an anchor that was
//     polled and answered less than min_answer_share is not chosen (it is probed again after
//     retry_after_s, so an anchor that came back is found again);
//   - geometry: the set is grown greedily by the information (DOP) it adds at the tag's position,
//     each anchor weighted by its expected link quality, in 2-D (fixed-height sites) or 3-D.
// Hysteresis: the current set is kept unless (a) it became unusable (fewer than min_anchors of it
// still good) or (b) a new set scores better by more than switch_gain (relative) AND the current one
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
};

// Recent answers of one anchor to one tag (the gateway counts them from the tag's RangeReports: a
// range with status OK is an answer, any other status a poll without one).
struct AnchorAnswerStats {
  uint16_t id = 0;
  uint32_t polled = 0;
  uint32_t answered = 0;
};

// The caller's per-tag memory of the selection.
struct AnchorSetState {
  std::vector<uint16_t> anchors;                              // current set, poll order
  double chosen_at_s = -std::numeric_limits<double>::infinity();
  double score = 0;                                           // of the current set when chosen
  std::vector<std::pair<uint16_t, double>> refused;           // anchor, when it was refused (s)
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
  SiteRf rf_;
  std::vector<PlannedAnchor> anchors_;
  AnchorSetSettings settings_;
};

}  // namespace uwb
