#include "daemon/calibration/tag_delay_solver.h"

#include <cmath>
#include <cstdio>
#include <map>

#include "core/time/device_time.h"

namespace uwb::calibration {
namespace {

// The standard normal's 1 - p quantile, 0 < p < 1 (Acklam's rational approximation, relative error
// below 1.2e-9: far finer than the test's threshold needs).
double NormalQuantile(double p) {
  const double q = 1 - p;
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  if (q > 1 - 0.02425) {
    const double r = std::sqrt(-2 * std::log(1 - q));
    return -(((((c[0] * r + c[1]) * r + c[2]) * r + c[3]) * r + c[4]) * r + c[5]) /
           ((((d[0] * r + d[1]) * r + d[2]) * r + d[3]) * r + 1);
  }
  if (q < 0.02425) {
    const double r = std::sqrt(-2 * std::log(q));
    return (((((c[0] * r + c[1]) * r + c[2]) * r + c[3]) * r + c[4]) * r + c[5]) /
           ((((d[0] * r + d[1]) * r + d[2]) * r + d[3]) * r + 1);
  }
  const double r = q - 0.5, s = r * r;
  return (((((a[0] * s + a[1]) * s + a[2]) * s + a[3]) * s + a[4]) * s + a[5]) * r /
         (((((b[0] * s + b[1]) * s + b[2]) * s + b[3]) * s + b[4]) * s + 1);
}

}  // namespace

double ChiSquareQuantile(int dof, double p) {
  const double k = double(dof < 1 ? 1 : dof);
  const double z = NormalQuantile(p);
  const double t = 1 - 2 / (9 * k) + z * std::sqrt(2 / (9 * k));
  return k * t * t * t;
}

Result<TagDelayResult> SolveTagDelay(BoardId tag, const Eigen::Vector3d& point_m, uint16_t current_register_ticks,
                                     const std::vector<TagRange>& ranges, const std::vector<TagAnchor>& anchors,
                                     const TagDelayOptions& options) {
  if (!point_m.allFinite()) return Status(StatusCode::kInvalidArgument, "point: not finite");
  TagDelayResult out;
  out.tag = tag;
  out.current_register_ticks = current_register_ticks;
  out.proposed_register_ticks = current_register_ticks;

  std::map<BoardId, size_t> known;
  std::vector<SurveyBoard> survey;
  survey.push_back(SurveyBoard{tag, point_m, current_register_ticks, std::nullopt});
  for (const TagAnchor& a : anchors) {
    if (a.id == tag) return Status(StatusCode::kInvalidArgument, BoardName(tag) + " is both the tag and an anchor");
    if (known.count(a.id) != 0) return Status(StatusCode::kInvalidArgument, BoardName(a.id) + " appears twice in the anchors");
    if (!a.position_m.allFinite()) return Status(StatusCode::kInvalidArgument, BoardName(a.id) + ": position not finite");
    known[a.id] = known.size();
    survey.push_back(SurveyBoard{a.id, a.position_m, 16385, 0.0});  // calibrated: its error is 0
  }
  std::vector<RangeSample> samples;
  std::map<BoardId, int> unknown;
  for (const TagRange& r : ranges) {
    if (known.count(r.anchor) == 0) {
      ++unknown[r.anchor];
      ++out.skipped_ranges;
      continue;
    }
    samples.push_back(RangeSample{tag, r.anchor, r.range_m, r.rx_dbm, 1});
  }
  for (const auto& [id, n] : unknown) {
    out.problems.push_back(std::to_string(n) + " range(s) to " + BoardName(id) + " skipped: not an anchor of the survey");
  }
  // Anchors with samples (before pooling: PoolPairs may still reject some; checked again below).
  const PairSet pooled = PoolPairs(samples, options.delay.pairs);
  int accepted = 0;
  for (const PairMeasurement& p : pooled.pairs) accepted += p.samples;
  out.skipped_ranges += int(pooled.rejected.size());
  if (int(pooled.pairs.size()) < options.min_anchors) {
    return Status(StatusCode::kFailedPrecondition,
                  "too few anchors: " + BoardName(tag) + " has accepted ranges to " + std::to_string(pooled.pairs.size()) +
                      " anchor(s) of the survey, at least " + std::to_string(options.min_anchors) +
                      " needed (is the tag on, and in range of the anchors?)");
  }
  if (accepted < options.min_ranges) {
    return Status(StatusCode::kFailedPrecondition,
                  "too few ranges: " + std::to_string(accepted) + " accepted range(s) from " + BoardName(tag) +
                      ", at least " + std::to_string(options.min_ranges) + " needed (collect for longer)");
  }

  Result<DelayCalibration> c = SolveAntennaDelays(samples, survey, options.delay);
  if (!c.ok()) return c.status();
  for (const std::string& p : c->problems) out.problems.push_back(p);
  const BoardDelay& t = c->boards.front();
  if (!t.estimated) return Status(StatusCode::kDegenerate, BoardName(tag) + ": delay not estimated: " + t.note);
  out.delay_error_ticks = t.delay_error_ticks;
  out.sigma_ticks = t.sigma_ticks;
  out.proposed_register_ticks = t.proposed_register_ticks;
  out.ranges = accepted;

  std::vector<TagAnchorResidual> per(anchors.size());
  std::vector<bool> heard(anchors.size(), false);
  for (const PairResidual& pr : c->pairs) {
    const BoardId a = pr.a == tag ? pr.b : pr.a;
    const size_t i = known[a];
    TagAnchorResidual& r = per[i];
    r.anchor = a;
    r.samples = pr.samples;
    r.distance_m = (point_m - anchors[i].position_m).norm();
    r.measured_m = pr.measured_m;
    r.residual_m = pr.residual_m;
    r.sigma_m = pr.sigma_m;
    r.weight = pr.weight;
    heard[i] = true;
    out.chi2 += std::pow(pr.residual_m / pr.sigma_m, 2);
  }
  for (size_t i = 0; i < per.size(); ++i) {
    if (heard[i]) out.anchors.push_back(per[i]);
  }
  out.dof = int(out.anchors.size()) - 1;
  out.chi2_limit = ChiSquareQuantile(out.dof, options.consistency_p);
  std::string beyond;
  int rejected = 0;
  for (const TagAnchorResidual& r : out.anchors) {
    if (r.weight <= 0) ++rejected;
    if (std::fabs(r.residual_m) > options.outlier_z * r.sigma_m) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s%s %+.3f m (%.1f sigma)", beyond.empty() ? "" : ", ", BoardName(r.anchor).c_str(),
                    r.residual_m, r.residual_m / r.sigma_m);
      beyond += buf;
    }
  }
  char buf[200];
  if (out.chi2 > out.chi2_limit || rejected > 0 || (t.flags & kFlagSuspectPosition) != 0) {
    out.inconsistent = true;
    std::snprintf(buf, sizeof buf,
                  "tag moved or wrong point: the anchors' residuals disagree beyond their noise (chi-square %.1f "
                  "over %d anchors, limit %.1f; %d rejected)",
                  out.chi2, int(out.anchors.size()), out.chi2_limit, rejected);
    out.note = buf;
    if (!beyond.empty()) out.note += "; beyond " + std::to_string(int(options.outlier_z)) + " sigma: " + beyond;
    if (!t.note.empty()) out.note += "; " + t.note;
  }
  return out;
}

}  // namespace uwb::calibration
