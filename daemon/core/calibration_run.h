// CalibrationRun: one field-calibration run of the gateway (issue 13; docs/calibration.md,
// "Calibration run"): what was asked, the inter-anchor ranges the anchors send up
// (AnchorRangeReport) while the calibration revision runs, its progress, and the solvers' result.
//
// States: kPlanned (made, the calibration revision not durable yet) -> kPushing (revision pushed,
// not every initiator acked it) -> kCollecting (ranges arriving) -> kSolving (the normal schedule
// being restored) -> kDone (a result) or kFailed (a result naming why: the solver's degenerate
// geometry naming the boards, no ranges from an anchor, the plan dropped, a timeout with no data).
// The run never changes the survey or the boards: Accept (GatewayCore::AcceptCalibration) does, as
// a survey edit the operator asks for.
// A range sample is an OK RangeMeasurement of a report of this run between two anchors of the run;
// anything else is counted (ignored_measurements) and left out. Progress: pairs heard (unordered
// pairs with at least one OK range) of the pairs expected (every pair of the run's anchors), and
// each initiator's slots (the report's `round`) of slots_per_initiator.
// GatewayCore drives it; this class does no I/O. Times are the gateway's monotonic ns.
// Thread-safety: none (the core thread).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "daemon/calibration/antenna_delay_solver.h"
#include "daemon/calibration/self_survey.h"
#include "daemon/configpush/calibration_plan.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

enum class CalibrationState : uint8_t { kPlanned, kPushing, kCollecting, kSolving, kDone, kFailed };
const char* CalibrationStateName(CalibrationState s);  // "planned", "pushing", ...

struct CalibrationOptions {
  uint32_t rounds = 10;               // passes of every initiator over its peers, 1..1000
  std::vector<std::string> anchors;   // survey anchor ids that initiate; empty: every anchor of the config
  bool delays = true;                 // solve antenna delays (positions: the survey)
  bool self_survey = false;           // solve positions (delays: this run's when `delays`, else calibrated)
  // Self-survey frame (anchor ids; heights: the survey's, mode heights-known unless `three_d`).
  std::string origin, plus_x, plus_y;
  bool three_d = false;
  bool align_to_survey = false;       // move the self-survey onto the survey (survey_alignment.h)
  double timeout_s = 0;               // 0: 2 x the planned ranging time + 15 s
  std::string who = "api";
};

// One anchor of the run as the survey has it when the run starts.
struct RunAnchor {
  std::string anchor_id;
  uint64_t device_id = 0;
  uint16_t short_address = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  uint16_t antenna_delay_ticks = 16385;
  bool initiator = true;
};

struct CalibrationAnchorResult {
  RunAnchor current;
  bool delay_estimated = false;
  double delay_error_ticks = 0;        // combined (TX + RX) error of the current register
  double delay_sigma_ticks = 0;
  uint16_t proposed_delay_ticks = 0;
  bool position_estimated = false;
  Eigen::Vector3d proposed_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d position_sigma_m = Eigen::Vector3d::Zero();
  double position_cov_xy_m2 = 0;       // x-y covariance of the proposed position (the ellipse's tilt)
  std::optional<Eigen::Vector3d> suspected_displacement_m;
  int pairs = 0, rejected_pairs = 0;
  double residual_rms_m = 0, max_abs_residual_m = 0;
  uint32_t flags = 0;                  // calibration::BoardFlag bits (delay and survey flags OR-ed)
  std::string flag_names, note;
  bool acceptable = false;             // estimated and not flagged suspect_position / no_data
  bool accepted = false;
};

struct CalibrationProgress {
  uint32_t run_id = 0;
  CalibrationState state = CalibrationState::kPlanned;
  int64_t config_revision = 0;         // the calibration revision
  uint32_t pairs_heard = 0, pairs_expected = 0;
  uint32_t slots_done_min = 0, slots_per_initiator = 0;  // the slowest initiator's slots
  uint64_t samples = 0, ignored_measurements = 0;
  double elapsed_s = 0;                // since the calibration revision was made
  double ranging_s = 0;                // from the revision to the last range (site time)
  CalibrationPlanInfo plan;
  std::string message;                 // failure or the solver's summary
};

struct CalibrationResult {
  CalibrationProgress progress;
  bool complete = false;               // the solver's: every board estimated, nothing rejected or suspect
  std::vector<CalibrationAnchorResult> anchors;
  std::vector<std::string> problems;
  double reduced_chi2 = 0;
  int64_t accepted_revision = 0;       // the revision that carried an accepted edit, 0: none
  std::string frame;                   // self-survey: the frame of the proposed positions, in words
};

class CalibrationRun {
 public:
  CalibrationRun(uint32_t run_id, CalibrationOptions options, std::vector<RunAnchor> anchors, int64_t start_ns);

  uint32_t run_id() const { return progress_.run_id; }
  CalibrationState state() const { return progress_.state; }
  const CalibrationOptions& options() const { return options_; }
  const std::vector<RunAnchor>& anchors() const { return anchors_; }
  bool finished() const { return state() == CalibrationState::kDone || state() == CalibrationState::kFailed; }

  void Pushed(int64_t revision, const CalibrationPlanInfo& plan, int64_t now_ns);
  void OnReport(uint64_t device_id, const v1::AnchorRangeReport& report, int64_t now_ns);
  // True when every initiator reported its last slot.
  bool RangingDone() const;
  bool TimedOut(int64_t now_ns) const;
  void Collecting() { progress_.state = CalibrationState::kCollecting; }
  void Solving() { progress_.state = CalibrationState::kSolving; }
  // Runs the solvers on what was collected: kDone with the result, or kFailed naming why.
  void Solve();
  void Fail(std::string why);
  // The anchors an accept of `ids` (empty: every acceptable one) changes, or kInvalidArgument naming
  // the first that is not in the run or not acceptable (and why).
  Result<std::vector<const CalibrationAnchorResult*>> ToAccept(const std::vector<std::string>& ids) const;
  void MarkAccepted(const std::vector<std::string>& ids, int64_t revision);

  // A run read back from the store (calibration_record.h): its state and result as stored.
  void Restore(CalibrationState state, CalibrationResult result);
  // Wall-clock times (ms since the Unix epoch) of the start and the finish, for the store; 0: unset.
  int64_t started_wall_ms() const { return started_wall_ms_; }
  int64_t finished_wall_ms() const { return finished_wall_ms_; }
  void set_started_wall_ms(int64_t ms) { started_wall_ms_ = ms; }
  void set_finished_wall_ms(int64_t ms) { finished_wall_ms_ = ms; }

  CalibrationProgress Progress(int64_t now_ns) const;
  const CalibrationResult& result() const { return result_; }
  const std::vector<calibration::RangeSample>& samples() const { return samples_; }

 private:
  const RunAnchor* ByShort(uint16_t a) const;
  const RunAnchor* ByDevice(uint64_t d) const;

  CalibrationOptions options_;
  std::vector<RunAnchor> anchors_;
  CalibrationProgress progress_;
  int64_t start_ns_ = 0, pushed_ns_ = 0, last_range_ns_ = 0;
  int64_t started_wall_ms_ = 0, finished_wall_ms_ = 0;
  std::vector<calibration::RangeSample> samples_;
  std::set<std::pair<uint64_t, uint64_t>> pairs_;
  std::map<uint64_t, uint32_t> slots_;  // initiator device -> highest slot reported
  CalibrationResult result_;
};

}  // namespace uwb
