#include "daemon/estimation/cross_check.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace uwb {

Discrepancy ComputeDiscrepancy(const Vector3& p_server, const Matrix3& cov_server, const Vector3& p_tag,
                               const Matrix3& cov_tag) {
  Discrepancy out;
  const Eigen::Vector3d d = (p_server - p_tag).cast<double>();
  const Eigen::Matrix3d s = (cov_server + cov_tag).cast<double>();
  out.metres = d.norm();
  if (!std::isfinite(out.metres)) return out;
  if (s(2, 2) < 1e-9) {
    const Eigen::Matrix2d s2 = s.topLeftCorner<2, 2>();
    Eigen::LLT<Eigen::Matrix2d> llt(s2);
    if (llt.info() != Eigen::Success) return out;
    const Eigen::Vector2d d2 = d.head<2>();
    out.normalised = std::sqrt(d2.dot(llt.solve(d2)));
    out.dimensions = 2;
  } else {
    Eigen::LLT<Eigen::Matrix3d> llt(s);
    if (llt.info() != Eigen::Success) return out;
    out.normalised = std::sqrt(d.dot(llt.solve(d)));
    out.dimensions = 3;
  }
  out.valid = std::isfinite(out.normalised);
  return out;
}

bool CrossCheck::OnComparison(double normalised, int64_t t_ns) {
  const CrossCheckState before = state_;
  last_ns_ = t_ns;
  have_last_ = true;
  if (normalised > options_.diverge_above) {
    if (above_ == 0) first_above_ns_ = t_ns;
    ++above_;
    below_ = 0;
  } else if (normalised < options_.agree_below) {
    ++below_;
    above_ = 0;
  } else {  // between the thresholds: hold the state, restart both runs
    above_ = 0;
    below_ = 0;
  }
  switch (state_) {
    case CrossCheckState::kNoData:
      // First verdict after no data: one comparison decides, so a tag shows up at once.
      if (normalised > options_.diverge_above) {
        if (above_ >= options_.enter_count) {
          state_ = CrossCheckState::kDiverged;
          diverged_since_ns_ = first_above_ns_;
        }
      } else {
        state_ = CrossCheckState::kAgree;
      }
      break;
    case CrossCheckState::kAgree:
      if (above_ >= options_.enter_count) {
        state_ = CrossCheckState::kDiverged;
        diverged_since_ns_ = first_above_ns_;
      }
      break;
    case CrossCheckState::kDiverged:
      if (below_ >= options_.exit_count) state_ = CrossCheckState::kAgree;
      break;
  }
  return state_ != before;
}

bool CrossCheck::OnTick(int64_t t_ns) {
  if (state_ == CrossCheckState::kNoData) return false;
  if (!have_last_ || t_ns - last_ns_ > options_.no_data_after_ns) {
    state_ = CrossCheckState::kNoData;
    above_ = below_ = 0;
    return true;
  }
  return false;
}

}  // namespace uwb
