#include "core/estimation/nlos.h"

#include <limits>

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(Nlos, GradesBetweenThresholdsAndRejectsAbove) {
  const FilterSettings s;  // 6 dB, 12 dB, x4
  const NlosAssessment unknown = AssessNlos(std::numeric_limits<Scalar>::quiet_NaN(), s);
  EXPECT_FALSE(unknown.suspected);
  EXPECT_FALSE(unknown.reject);
  EXPECT_EQ(unknown.sigma_scale, 1);
  const NlosAssessment los = AssessNlos(Scalar(6.0), s);
  EXPECT_FALSE(los.suspected);
  EXPECT_EQ(los.sigma_scale, 1);
  const NlosAssessment mid = AssessNlos(Scalar(9.0), s);
  EXPECT_TRUE(mid.suspected);
  EXPECT_FALSE(mid.reject);
  EXPECT_NEAR(mid.sigma_scale, 2.5, 1e-6);  // 1 + (4 - 1) * 0.5
  const NlosAssessment edge = AssessNlos(Scalar(12.0), s);
  EXPECT_FALSE(edge.reject);
  EXPECT_NEAR(edge.sigma_scale, 4.0, 1e-6);
  const NlosAssessment bad = AssessNlos(Scalar(12.5), s);
  EXPECT_TRUE(bad.suspected);
  EXPECT_TRUE(bad.reject);
}

TEST(Nlos, EqualThresholdsRejectWithoutDividingByZero) {
  FilterSettings s;
  s.nlos_reject_db = s.nlos_inflate_db;
  const NlosAssessment a = AssessNlos(s.nlos_inflate_db + Scalar(0.1), s);
  EXPECT_TRUE(a.reject);
  EXPECT_TRUE(std::isfinite(a.sigma_scale));
}

}  // namespace
}  // namespace uwb
