// The TagTracker's states and the transitions between them, written down as a table.
//
//   kAcquiring       no fix; ranges are buffered until multilateration (or, in 2-D with site bounds,
//                    two anchors whose second solution lies outside the bounds) gives one.
//   kTracking        enough distinct anchors heard (3-D: >= 3, 2-D: >= 2) within 2 * init_window_s;
//                    full robust updates.
//   kUnderDetermined fewer anchors heard than the dimension needs: updates correct only what the
//                    heard anchors observe, the velocity along the unobserved directions is damped
//                    (held at zero while the tag is still) and the covariance grows there.
//   kCoasting        no range fused for coast_flag_s: prediction only, velocity decaying.
//   kLost            no range fused for track_timeout_s: no fix is reported; the last position is
//                    kept as a prior whose variance grows, for the next ranges to resume from.
// A track whose position sigma grows beyond lost_max_sigma_m (under-determined or coasting) is
// dropped: a fix that says nothing is not reported.
//
// Every change of state goes through TagTracker::Transition() with one TrackerTransition, and only
// the (from, to) pairs of kTrackerTransitions are allowed (a debug check and the tests enforce it).
// Self-transitions that re-initialise the filter (kReacquired) are listed too.
// Motion (still or moving) is a separate flag, not a state: it changes the motion model inside
// kTracking and kUnderDetermined.
// Plain data; thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>

namespace uwb {

enum class TrackerMode : uint8_t {
  kAcquiring = 0,
  kTracking,
  kUnderDetermined,
  kCoasting,
  kLost,
};
inline constexpr size_t kTrackerModes = 5;

enum class TrackerTransition : uint8_t {
  kAcquired = 0,        // Acquiring -> Tracking: multilateration fix (inside the bounds)
  kAcquiredByBounds,    // Acquiring -> Tracking: 2-D fix from two anchors, mirror outside the bounds
  kAnchorsLost,         // Tracking -> UnderDetermined: fewer anchors heard than the dimension needs
  kAnchorsBack,         // UnderDetermined -> Tracking: enough anchors heard again
  kSilence,             // Tracking / UnderDetermined -> Coasting: nothing fused for coast_flag_s
  kResumed,             // Coasting -> Tracking / UnderDetermined: a range fused again
  kTimedOut,            // Coasting -> Lost: nothing fused for track_timeout_s
  kResumedFromPrior,    // Lost -> Tracking / UnderDetermined: no fix to acquire, the held prior is
                        //   close enough (sigma < lost_max_sigma_m) to carry on from
  kReacquiredFromLost,  // Lost -> Tracking: multilateration (or bounds) fix
  kPriorForgotten,      // Lost -> Acquiring: the prior's sigma exceeded lost_max_sigma_m
  kReacquired,          // Tracking / UnderDetermined / Coasting -> Tracking: re-initialised from a
                        //   fix (uncertain track, or a track inconsistent with every anchor)
  kGateRecovery,        // Tracking / UnderDetermined / Coasting -> Acquiring: most ranges of a
                        //   gate_recovery_s window rejected
  kTooUncertain,        // UnderDetermined / Coasting -> Acquiring: the position sigma exceeded
                        //   lost_max_sigma_m (a fix that says nothing is not reported)
  kReset,               // any -> Acquiring: Reset() or a mode change
};
inline constexpr size_t kTrackerTransitions = 14;

struct TrackerTransitionRule {
  TrackerMode from;
  TrackerTransition transition;
  TrackerMode to;
};

// The allowed transitions. kReset (from any state) is not listed: it is always allowed.
inline constexpr TrackerTransitionRule kTrackerTransitionTable[] = {
    {TrackerMode::kAcquiring, TrackerTransition::kAcquired, TrackerMode::kTracking},
    {TrackerMode::kAcquiring, TrackerTransition::kAcquiredByBounds, TrackerMode::kTracking},
    {TrackerMode::kTracking, TrackerTransition::kAnchorsLost, TrackerMode::kUnderDetermined},
    {TrackerMode::kUnderDetermined, TrackerTransition::kAnchorsBack, TrackerMode::kTracking},
    {TrackerMode::kTracking, TrackerTransition::kSilence, TrackerMode::kCoasting},
    {TrackerMode::kUnderDetermined, TrackerTransition::kSilence, TrackerMode::kCoasting},
    {TrackerMode::kCoasting, TrackerTransition::kResumed, TrackerMode::kTracking},
    {TrackerMode::kCoasting, TrackerTransition::kResumed, TrackerMode::kUnderDetermined},
    {TrackerMode::kCoasting, TrackerTransition::kTimedOut, TrackerMode::kLost},
    {TrackerMode::kLost, TrackerTransition::kResumedFromPrior, TrackerMode::kTracking},
    {TrackerMode::kLost, TrackerTransition::kResumedFromPrior, TrackerMode::kUnderDetermined},
    {TrackerMode::kLost, TrackerTransition::kReacquiredFromLost, TrackerMode::kTracking},
    {TrackerMode::kLost, TrackerTransition::kPriorForgotten, TrackerMode::kAcquiring},
    {TrackerMode::kTracking, TrackerTransition::kReacquired, TrackerMode::kTracking},
    {TrackerMode::kUnderDetermined, TrackerTransition::kReacquired, TrackerMode::kTracking},
    {TrackerMode::kCoasting, TrackerTransition::kReacquired, TrackerMode::kTracking},
    {TrackerMode::kTracking, TrackerTransition::kGateRecovery, TrackerMode::kAcquiring},
    {TrackerMode::kUnderDetermined, TrackerTransition::kGateRecovery, TrackerMode::kAcquiring},
    {TrackerMode::kCoasting, TrackerTransition::kGateRecovery, TrackerMode::kAcquiring},
    {TrackerMode::kUnderDetermined, TrackerTransition::kTooUncertain, TrackerMode::kAcquiring},
    {TrackerMode::kCoasting, TrackerTransition::kTooUncertain, TrackerMode::kAcquiring},
};

inline constexpr bool TransitionAllowed(TrackerMode from, TrackerTransition t, TrackerMode to) {
  if (t == TrackerTransition::kReset) return to == TrackerMode::kAcquiring;
  for (const TrackerTransitionRule& r : kTrackerTransitionTable) {
    if (r.from == from && r.transition == t && r.to == to) return true;
  }
  return false;
}

// Lower-case names, e.g. "under_determined", "anchors_lost". Never null.
const char* TrackerModeName(TrackerMode m);
const char* TrackerTransitionName(TrackerTransition t);

}  // namespace uwb
