#include "daemon/calibration/survey_alignment.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace uwb::calibration {
namespace {

using Pair = std::pair<BoardId, std::pair<Eigen::Vector3d, Eigen::Vector3d>>;

// Least-squares rigid fit of `from` onto `to` over `pairs`; false when the rotation is not fixed.
bool Fit(const std::vector<const Pair*>& pairs, AlignmentMode mode, SurveyAlignment* out) {
  Eigen::Vector3d mean_from = Eigen::Vector3d::Zero(), mean_to = Eigen::Vector3d::Zero();
  for (const Pair* p : pairs) {
    mean_from += p->second.first;
    mean_to += p->second.second;
  }
  mean_from /= double(pairs.size());
  mean_to /= double(pairs.size());
  if (mode == AlignmentMode::kYawOnly) {
    // Rotation about z: angle from the 2-D cross-covariance.
    double s = 0, c = 0, spread = 0;
    for (const Pair* p : pairs) {
      const Eigen::Vector2d a = (p->second.first - mean_from).head<2>();
      const Eigen::Vector2d b = (p->second.second - mean_to).head<2>();
      c += a.dot(b);
      s += a.x() * b.y() - a.y() * b.x();
      spread += b.squaredNorm();
    }
    if (spread < 1e-6) return false;
    const double yaw = std::atan2(s, c);
    out->rotation = Eigen::Matrix3d::Identity();
    out->rotation.topLeftCorner<2, 2>() << std::cos(yaw), -std::sin(yaw), std::sin(yaw), std::cos(yaw);
    out->translation_m = mean_to - out->rotation * mean_from;
    out->translation_m.z() = 0;  // heights are the survey's already
    return true;
  }
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (const Pair* p : pairs) h += (p->second.first - mean_from) * (p->second.second - mean_to).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  if (sv(1) < 1e-6 * std::max(1.0, sv(0))) return false;  // collinear: rotation about the line free
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  out->rotation = svd.matrixV() * d * svd.matrixU().transpose();
  out->translation_m = mean_to - out->rotation * mean_from;
  return true;
}

}  // namespace

Result<SurveyAlignment> AlignToSurvey(const std::vector<Pair>& pairs, AlignmentMode mode, double outlier_m) {
  const size_t min_pairs = mode == AlignmentMode::kYawOnly ? 2 : 3;
  if (pairs.size() < min_pairs) {
    return Status(StatusCode::kDegenerate, "aligning to the survey needs at least " + std::to_string(min_pairs) +
                                               " surveyed anchors, the run has " + std::to_string(pairs.size()));
  }
  std::vector<const Pair*> used;
  for (const Pair& p : pairs) used.push_back(&p);
  auto residual = [mode](const SurveyAlignment& fit, const Pair& p) {
    Eigen::Vector3d e = fit.Apply(p.second.first) - p.second.second;
    if (mode == AlignmentMode::kYawOnly) e.z() = 0;
    return e.norm();
  };
  auto rms = [&](const SurveyAlignment& fit, const std::vector<const Pair*>& set) {
    double sum = 0;
    for (const Pair* p : set) sum += residual(fit, *p) * residual(fit, *p);
    return std::sqrt(sum / double(set.size()));
  };
  SurveyAlignment a;
  const char* free_rotation = mode == AlignmentMode::kYawOnly
                                  ? "aligning to the survey: the surveyed anchors coincide in x, y (the rotation is free)"
                                  : "aligning to the survey: the surveyed anchors are collinear (the rotation is free)";
  if (!Fit(used, mode, &a)) return Status(StatusCode::kDegenerate, free_rotation);
  // Leave-one-out: the anchor that stands out most against a fit of the others is dropped while it
  // is further than max(outlier_m, 3 x their rms) from where that fit puts it.
  while (used.size() > min_pairs) {
    size_t worst = used.size();
    double worst_score = 0, worst_residual = 0, worst_rms = 0;
    for (size_t i = 0; i < used.size(); ++i) {
      std::vector<const Pair*> others = used;
      others.erase(others.begin() + std::ptrdiff_t(i));
      SurveyAlignment fit;
      if (!Fit(others, mode, &fit)) continue;
      const double r = residual(fit, *used[i]);
      const double o = rms(fit, others);
      const double score = r / std::max(o, 1e-6);
      if (score > worst_score) {
        worst = i;
        worst_score = score;
        worst_residual = r;
        worst_rms = o;
      }
    }
    if (worst == used.size() || worst_residual <= std::max(outlier_m, 3.0 * worst_rms)) break;
    a.outliers.push_back(used[worst]->first);
    used.erase(used.begin() + std::ptrdiff_t(worst));
    if (!Fit(used, mode, &a)) return Status(StatusCode::kDegenerate, free_rotation);
  }
  a.rms_m = rms(a, used);
  for (const Pair* p : used) a.used.push_back(p->first);
  return a;
}

}  // namespace uwb::calibration
