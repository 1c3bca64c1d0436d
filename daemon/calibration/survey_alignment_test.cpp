#include "daemon/calibration/survey_alignment.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace uwb::calibration {
namespace {

using Pairs = std::vector<std::pair<BoardId, std::pair<Eigen::Vector3d, Eigen::Vector3d>>>;

// Surveyed anchors of a 12 x 9 m room (heights 2.2-2.9 m) and a self-survey of them in another frame.
Pairs Room(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  const Eigen::Vector3d surveyed[] = {{0.4, 0.3, 2.5}, {11.6, 0.5, 2.9}, {11.2, 8.7, 2.2}, {0.2, 8.1, 2.6}, {6.0, 4.4, 2.8}};
  Pairs p;
  BoardId id = 1;
  for (const Eigen::Vector3d& s : surveyed) p.push_back({id++, {r.transpose() * (s - t), s}});
  return p;
}

TEST(SurveyAlignment, ExactYawAndTranslationAreRecovered) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(2.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d t(3.5, -7.25, 0);
  auto a = AlignToSurvey(Room(r, t), AlignmentMode::kYawOnly);
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_TRUE(a->rotation.isApprox(r, 1e-9));
  EXPECT_TRUE(a->translation_m.isApprox(t, 1e-9));
  EXPECT_LT(a->rms_m, 1e-9);
  EXPECT_EQ(a->used.size(), 5u);
  EXPECT_TRUE(a->outliers.empty());
}

TEST(SurveyAlignment, ExactThreeDRotationIsRecoveredWithoutAMirror) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  const Eigen::Vector3d t(-1, 2, 0.3);
  auto a = AlignToSurvey(Room(r, t), AlignmentMode::kFull);
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_TRUE(a->rotation.isApprox(r, 1e-9));
  EXPECT_NEAR(a->rotation.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(a->translation_m.isApprox(t, 1e-9));
}

TEST(SurveyAlignment, AMovedAnchorIsLeftOutAndTheOthersStayExact) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d t(10, 5, 0);
  Pairs p = Room(r, t);
  p[2].second.first += r.transpose() * Eigen::Vector3d(0.5, 0, 0);  // board 3 hangs 0.5 m off its survey
  auto a = AlignToSurvey(p, AlignmentMode::kYawOnly);
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_EQ(a->outliers.size(), 1u);
  EXPECT_EQ(a->outliers[0], 3u);
  EXPECT_LT(a->rms_m, 1e-9);
  EXPECT_NEAR((a->Apply(p[2].second.first) - p[2].second.second).norm(), 0.5, 1e-9);
}

TEST(SurveyAlignment, NoisySolutionsKeepEveryAnchorAndAnHonestRms) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.02);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(0.3 * trial, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Pairs p = Room(r, Eigen::Vector3d(trial, -trial, 0));
    for (auto& x : p) x.second.first += Eigen::Vector3d(noise(rng), noise(rng), 0);
    auto a = AlignToSurvey(p, AlignmentMode::kYawOnly);
    ASSERT_TRUE(a.ok());
    EXPECT_TRUE(a->outliers.empty()) << "trial " << trial;  // 2 cm noise is below the 10 cm floor
    EXPECT_LT(a->rms_m, 0.06) << "trial " << trial;
    EXPECT_GT(a->rms_m, 0.002) << "trial " << trial;
  }
}

TEST(SurveyAlignment, DegenerateGeometriesAreNamed) {
  Pairs one = {{1, {Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(1, 1, 2)}}};
  EXPECT_EQ(AlignToSurvey(one, AlignmentMode::kYawOnly).status().code(), StatusCode::kDegenerate);
  Pairs stacked = {{1, {Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(1, 1, 2)}},
                   {2, {Eigen::Vector3d(0, 0, 3), Eigen::Vector3d(1, 1, 3)}}};
  const Status s = AlignToSurvey(stacked, AlignmentMode::kYawOnly).status();
  EXPECT_EQ(s.code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(s.message()).find("coincide"), std::string::npos) << s.message();
  Pairs line;
  for (int i = 0; i < 4; ++i) line.push_back({BoardId(i + 1), {Eigen::Vector3d(i, 0, 2), Eigen::Vector3d(0, i, 2)}});
  const Status c = AlignToSurvey(line, AlignmentMode::kFull).status();
  EXPECT_EQ(c.code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(c.message()).find("collinear"), std::string::npos) << c.message();
}

}  // namespace
}  // namespace uwb::calibration
