#include "daemon/core/calibration_run.h"

#include "daemon/calibration/survey_alignment.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <utility>

namespace uwb {
namespace {

using calibration::BoardId;

Eigen::Vector3d SigmaOf(const Eigen::Matrix3d& cov) {
  return Eigen::Vector3d(std::sqrt(std::max(0.0, cov(0, 0))), std::sqrt(std::max(0.0, cov(1, 1))),
                         std::sqrt(std::max(0.0, cov(2, 2))));
}

// Moves the estimated boards of `s` (positions and covariances) onto the anchors' surveyed positions
// (survey_alignment.h); returns the fit.
Result<calibration::SurveyAlignment> AlignSelfSurvey(calibration::SelfSurvey* s, const std::vector<RunAnchor>& anchors,
                                                     bool three_d) {
  std::vector<std::pair<BoardId, std::pair<Eigen::Vector3d, Eigen::Vector3d>>> pairs;
  for (const calibration::BoardPosition& b : s->boards) {
    if (!b.estimated) continue;
    for (const RunAnchor& a : anchors)
      if (a.device_id == b.id) pairs.push_back({b.id, {b.position_m, a.position_m}});
  }
  auto fit = calibration::AlignToSurvey(pairs, three_d ? calibration::AlignmentMode::kFull
                                                       : calibration::AlignmentMode::kYawOnly);
  if (!fit.ok()) return fit.status();
  for (calibration::BoardPosition& b : s->boards) {
    if (!b.estimated) continue;
    b.position_m = fit->Apply(b.position_m);
    b.covariance_m2 = fit->ApplyCovariance(b.covariance_m2);
  }
  return fit;
}

}  // namespace

const char* CalibrationStateName(CalibrationState s) {
  switch (s) {
    case CalibrationState::kPlanned: return "planned";
    case CalibrationState::kPushing: return "pushing";
    case CalibrationState::kCollecting: return "collecting";
    case CalibrationState::kSolving: return "solving";
    case CalibrationState::kDone: return "done";
    case CalibrationState::kFailed: return "failed";
  }
  return "unknown";
}

CalibrationRun::CalibrationRun(uint32_t run_id, CalibrationOptions options, std::vector<RunAnchor> anchors,
                               int64_t start_ns)
    : options_(std::move(options)), anchors_(std::move(anchors)), start_ns_(start_ns) {
  progress_.run_id = run_id;
  const uint32_t n = uint32_t(anchors_.size());
  progress_.pairs_expected = n * (n - 1) / 2;
}

const RunAnchor* CalibrationRun::ByShort(uint16_t a) const {
  for (const RunAnchor& r : anchors_)
    if (r.short_address == a) return &r;
  return nullptr;
}

const RunAnchor* CalibrationRun::ByDevice(uint64_t d) const {
  for (const RunAnchor& r : anchors_)
    if (r.device_id == d) return &r;
  return nullptr;
}

void CalibrationRun::Pushed(int64_t revision, const CalibrationPlanInfo& plan, int64_t now_ns) {
  progress_.config_revision = revision;
  progress_.plan = plan;
  progress_.slots_per_initiator = plan.slots_per_initiator;
  progress_.state = CalibrationState::kPushing;
  pushed_ns_ = now_ns;
}

void CalibrationRun::OnReport(uint64_t device_id, const v1::AnchorRangeReport& report, int64_t now_ns) {
  if (finished() || progress_.state == CalibrationState::kSolving) return;
  const RunAnchor* from = ByDevice(device_id);
  if (from == nullptr || report.run_id() != progress_.run_id) {
    progress_.ignored_measurements += uint64_t(report.measurements_size());
    return;
  }
  if (progress_.state == CalibrationState::kPushing) progress_.state = CalibrationState::kCollecting;
  uint32_t& slot = slots_[device_id];
  slot = std::max(slot, report.round());
  for (const v1::RangeMeasurement& m : report.measurements()) {
    const RunAnchor* peer = ByShort(uint16_t(m.anchor_id()));
    if (peer == nullptr || peer == from || m.status() != v1::RANGE_STATUS_OK || !std::isfinite(m.range_m())) {
      ++progress_.ignored_measurements;
      continue;
    }
    calibration::RangeSample s;
    s.a = from->device_id;
    s.b = peer->device_id;
    s.range_m = m.range_m();
    s.rx_dbm = std::isfinite(m.rx_dbm()) && m.rx_dbm() != 0 ? double(m.rx_dbm()) : std::nan("");
    samples_.push_back(s);
    pairs_.insert(std::minmax(s.a, s.b));
    last_range_ns_ = now_ns;
  }
  progress_.samples = samples_.size();
  progress_.pairs_heard = uint32_t(pairs_.size());
}

bool CalibrationRun::RangingDone() const {
  if (progress_.slots_per_initiator == 0) return false;
  for (const RunAnchor& a : anchors_) {
    if (!a.initiator) continue;
    auto it = slots_.find(a.device_id);
    if (it == slots_.end() || it->second < progress_.slots_per_initiator) return false;
  }
  return true;
}

bool CalibrationRun::TimedOut(int64_t now_ns) const {
  if (pushed_ns_ == 0) return false;
  const double planned = progress_.plan.ranging_s;
  const double timeout = options_.timeout_s > 0 ? options_.timeout_s : 2 * planned + 15;
  const double elapsed = double(now_ns - pushed_ns_) * 1e-9;
  if (elapsed >= timeout) return true;
  // Every slot should have been used by now and nothing came for 2 s: what is missing is lost.
  return elapsed > planned + 3 && last_range_ns_ != 0 && double(now_ns - last_range_ns_) * 1e-9 > 2;
}

CalibrationProgress CalibrationRun::Progress(int64_t now_ns) const {
  CalibrationProgress p = progress_;
  const int64_t from = pushed_ns_ != 0 ? pushed_ns_ : start_ns_;
  p.elapsed_s = double(now_ns - from) * 1e-9;
  if (finished()) p.elapsed_s = result_.progress.elapsed_s;
  p.ranging_s = last_range_ns_ != 0 ? double(last_range_ns_ - pushed_ns_) * 1e-9 : 0;
  uint32_t lowest = UINT32_MAX;
  for (const RunAnchor& a : anchors_) {
    if (!a.initiator) continue;
    auto it = slots_.find(a.device_id);
    lowest = std::min(lowest, it == slots_.end() ? 0u : it->second);
  }
  p.slots_done_min = lowest == UINT32_MAX ? 0 : lowest;
  return p;
}

void CalibrationRun::Fail(std::string why) {
  result_.progress = Progress(last_range_ns_ != 0 ? last_range_ns_ : pushed_ns_);
  progress_.state = CalibrationState::kFailed;
  progress_.message = std::move(why);
  result_.progress.state = progress_.state;
  result_.progress.message = progress_.message;
}

void CalibrationRun::Solve() {
  result_ = CalibrationResult{};
  result_.progress = Progress(last_range_ns_ != 0 ? last_range_ns_ : pushed_ns_);
  // Anchors that never sent a report: named (the solver also flags them no_data).
  std::vector<std::string> silent;
  for (const RunAnchor& a : anchors_) {
    if (a.initiator && !slots_.count(a.device_id)) silent.push_back(a.anchor_id);
  }
  if (samples_.empty()) {
    std::string why = "no inter-anchor range arrived";
    if (!silent.empty()) {
      why += "; no report from anchor";
      for (const std::string& s : silent) why += " " + s;
    }
    return Fail(why);
  }
  std::vector<calibration::SurveyBoard> survey;
  for (const RunAnchor& a : anchors_) survey.push_back({a.device_id, a.position_m, a.antenna_delay_ticks, std::nullopt});
  std::vector<CalibrationAnchorResult> out;
  for (const RunAnchor& a : anchors_) {
    CalibrationAnchorResult r;
    r.current = a;
    r.proposed_delay_ticks = a.antenna_delay_ticks;
    r.proposed_position_m = a.position_m;
    out.push_back(r);
  }
  auto rename = [&](std::string s) {
    for (const RunAnchor& a : anchors_) {
      const std::string b = calibration::BoardName(a.device_id);
      const std::string named = "anchor " + a.anchor_id + " (" + b + ")";
      for (size_t at = s.find(b); at != std::string::npos; at = s.find(b, at + named.size())) {
        s.replace(at, b.size(), named);
      }
    }
    return s;
  };
  std::vector<std::pair<BoardId, double>> delay_errors;
  if (options_.delays) {
    auto d = calibration::SolveAntennaDelays(samples_, survey);
    if (!d.ok()) return Fail(rename(std::string("antenna delays: ") + d.status().message()));
    result_.complete = d->complete;
    result_.reduced_chi2 = d->reduced_chi2;
    for (const std::string& p : d->problems) result_.problems.push_back(rename(p));
    for (const calibration::BoardDelay& b : d->boards) {
      const RunAnchor* a = ByDevice(b.id);
      if (a == nullptr) continue;
      CalibrationAnchorResult& r = out[size_t(a - anchors_.data())];
      r.delay_estimated = b.estimated;
      r.delay_error_ticks = b.delay_error_ticks;
      r.delay_sigma_ticks = b.sigma_ticks;
      r.proposed_delay_ticks = b.estimated ? b.proposed_register_ticks : a->antenna_delay_ticks;
      r.suspected_displacement_m = b.suspected_displacement_m;
      r.pairs = b.pairs;
      r.rejected_pairs = b.rejected_pairs;
      r.residual_rms_m = b.residual_rms_m;
      r.max_abs_residual_m = b.max_abs_residual_m;
      r.flags |= b.flags;
      r.note = rename(b.note);
      if (b.estimated) delay_errors.emplace_back(b.id, b.delay_error_ticks);
    }
  }
  if (options_.self_survey) {
    calibration::SurveyConstraints c;
    c.mode = options_.three_d ? calibration::SurveyMode::k3D : calibration::SurveyMode::kHeightsKnown;
    auto id_of = [&](const std::string& anchor) -> std::optional<BoardId> {
      for (const RunAnchor& a : anchors_)
        if (a.anchor_id == anchor) return a.device_id;
      return std::nullopt;
    };
    c.origin = id_of(options_.origin);
    c.plus_x = id_of(options_.plus_x);
    c.plus_y = id_of(options_.plus_y);
    for (const RunAnchor& a : anchors_) c.heights_m.emplace_back(a.device_id, a.position_m.z());
    std::vector<BoardId> ids;
    for (const RunAnchor& a : anchors_) ids.push_back(a.device_id);
    auto s = calibration::SolveSelfSurvey(samples_, ids, c, delay_errors);
    if (!s.ok()) return Fail(rename(std::string("self-survey: ") + s.status().message()));
    std::vector<BoardId> moved;  // left out of the alignment
    result_.frame = "the run's constraints (origin " + options_.origin + ", +x " + options_.plus_x +
                    (options_.plus_y.empty() ? "" : ", +y " + options_.plus_y) + ")";
    if (options_.align_to_survey) {
      auto aligned = AlignSelfSurvey(&*s, anchors_, options_.three_d);
      if (aligned.ok()) {
        moved = aligned->outliers;
        char text[160];
        std::snprintf(text, sizeof text, "the survey's (aligned on %zu anchors, rms %.3f m)", aligned->used.size(),
                      aligned->rms_m);
        result_.frame = text;
      } else {
        result_.problems.push_back(std::string("self-survey not aligned to the survey (proposals in the run's frame): ") +
                                   aligned.status().message());
      }
    }
    result_.complete = (options_.delays ? result_.complete : true) && s->complete;
    for (const std::string& p : s->problems) result_.problems.push_back(rename(p));
    for (const calibration::BoardPosition& b : s->boards) {
      const RunAnchor* a = ByDevice(b.id);
      if (a == nullptr) continue;
      CalibrationAnchorResult& r = out[size_t(a - anchors_.data())];
      r.position_estimated = b.estimated;
      if (b.estimated) {
        r.proposed_position_m = b.position_m;
        r.position_sigma_m = SigmaOf(b.covariance_m2);
        r.position_cov_xy_m2 = b.covariance_m2(0, 1);
        if (std::find(moved.begin(), moved.end(), b.id) != moved.end()) {
          r.suspected_displacement_m = b.position_m - a->position_m;
          char text[96];
          std::snprintf(text, sizeof text, "%.2f m from its survey position (moved, or a wrong survey)",
                        r.suspected_displacement_m->norm());
          r.note += (r.note.empty() ? "" : "; ") + std::string(text);
        }
      }
      if (!options_.delays) {
        r.pairs = b.pairs;
        r.rejected_pairs = b.rejected_pairs;
        r.residual_rms_m = b.residual_rms_m;
      }
      r.flags |= b.flags;
      if (!b.note.empty()) r.note += (r.note.empty() ? "" : "; ") + rename(b.note);
    }
  }
  for (CalibrationAnchorResult& r : out) {
    r.flag_names = calibration::FlagNames(r.flags);
    const bool estimated = (!options_.delays || r.delay_estimated) && (!options_.self_survey || r.position_estimated);
    r.acceptable = estimated && (r.flags & (calibration::kFlagSuspectPosition | calibration::kFlagNoData)) == 0;
  }
  for (const std::string& s : silent) result_.problems.push_back("anchor " + s + " sent no range report");
  result_.anchors = std::move(out);
  progress_.state = CalibrationState::kDone;
  progress_.message = result_.complete ? "complete" : std::to_string(result_.problems.size()) + " problem(s)";
  result_.progress.state = progress_.state;
  result_.progress.message = progress_.message;
}

Result<std::vector<const CalibrationAnchorResult*>> CalibrationRun::ToAccept(const std::vector<std::string>& ids) const {
  if (state() != CalibrationState::kDone) {
    return Status(StatusCode::kFailedPrecondition,
                  std::string("calibration run ") + std::to_string(run_id()) + " is " + CalibrationStateName(state()) +
                      ": nothing to accept");
  }
  std::vector<const CalibrationAnchorResult*> out;
  if (ids.empty()) {
    for (const CalibrationAnchorResult& r : result_.anchors)
      if (r.acceptable && !r.accepted) out.push_back(&r);
    if (out.empty()) return Status(StatusCode::kFailedPrecondition, "no anchor of the run has an acceptable result");
    return out;
  }
  for (const std::string& id : ids) {
    const CalibrationAnchorResult* found = nullptr;
    for (const CalibrationAnchorResult& r : result_.anchors)
      if (r.current.anchor_id == id) found = &r;
    if (found == nullptr) return Status(StatusCode::kInvalidArgument, "anchor " + id + " is not in calibration run " + std::to_string(run_id()));
    if (!found->acceptable) {
      return Status(StatusCode::kInvalidArgument,
                    "anchor " + id + " has no acceptable result (" +
                        (found->flag_names.empty() ? std::string("not estimated") : found->flag_names) +
                        (found->note.empty() ? "" : ": " + found->note) + ")");
    }
    out.push_back(found);
  }
  return out;
}

void CalibrationRun::Restore(CalibrationState state, CalibrationResult result) {
  result_ = std::move(result);
  result_.progress.state = state;
  progress_ = result_.progress;
}

void CalibrationRun::MarkAccepted(const std::vector<std::string>& ids, int64_t revision) {
  for (CalibrationAnchorResult& r : result_.anchors)
    if (std::find(ids.begin(), ids.end(), r.current.anchor_id) != ids.end()) r.accepted = true;
  result_.accepted_revision = revision;
}

}  // namespace uwb
