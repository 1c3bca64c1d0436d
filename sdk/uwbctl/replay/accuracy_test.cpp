#include "sdk/uwbctl/replay/accuracy.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace uwb {
namespace {

std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("uwb_accuracy_" + std::to_string(::getpid()) + name);
  std::ofstream(path) << text;
  return path.string();
}

TEST(AccuracyTest, InterpolatesTruthAndSummarises) {
  const std::string truth = WriteTemp("truth.csv", "t_ns,tag,x,y,z\n0,a,0,0,0\n1000,a,10,0,0\n");
  // At t=500 truth is (5,0,0): errors 0.3 (2D) and 0.5 (3D); at t=1000 exact; t=2000 outside.
  const std::string pos = WriteTemp("pos.csv",
                                    "t_ns,tag,x,y,z,cov_xx\n500,a,5.3,0,0.4,1\n1000,a,10,0,0,1\n2000,a,1,1,1,1\n");
  const Result<AccuracyReport> r = ComputeAccuracy({pos, truth, 0});
  ASSERT_TRUE(r.ok()) << r.status().message();
  const TagAccuracy& a = r->tags.at("a");
  EXPECT_EQ(a.horizontal.count, 2u);
  EXPECT_EQ(a.unscored, 1u);
  EXPECT_NEAR(a.horizontal.mean_m, 0.15, 1e-9);
  EXPECT_NEAR(a.horizontal.max_m, 0.3, 1e-9);
  EXPECT_NEAR(a.spatial.max_m, 0.5, 1e-9);
  EXPECT_NEAR(a.spatial.rms_m, std::sqrt(0.25 / 2), 1e-9);
}

TEST(AccuracyTest, UnknownTagIsUnscoredAndBadRowsFail) {
  const std::string truth = WriteTemp("truth2.csv", "t_ns,tag,x,y,z\n0,a,0,0,0\n10,a,0,0,0\n");
  const std::string pos = WriteTemp("pos2.csv", "t_ns,tag,x,y,z\n5,b,0,0,0\n");
  const Result<AccuracyReport> r = ComputeAccuracy({pos, truth, 0});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->all.unscored, 1u);
  EXPECT_EQ(r->all.horizontal.count, 0u);
  const std::string bad = WriteTemp("pos3.csv", "t_ns,tag,x,y,z\n5,a,zz,0,0\n");
  const Result<AccuracyReport> failed = ComputeAccuracy({bad, truth, 0});
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(failed.status().message()).find("pos3.csv:2: x:"), std::string::npos)
      << failed.status().message();
  EXPECT_FALSE(ComputeAccuracy({pos, "/nonexistent/truth.csv", 0}).ok());
}

TEST(AccuracyTest, PercentilesOfKnownList) {
  std::vector<double> e;
  for (int i = 1; i <= 100; ++i) e.push_back(i);
  const ErrorStats s = SummariseErrors(&e);
  EXPECT_EQ(s.median_m, 50);
  EXPECT_EQ(s.p95_m, 95);
  EXPECT_EQ(s.max_m, 100);
  EXPECT_NEAR(s.mean_m, 50.5, 1e-12);
}

}  // namespace
}  // namespace uwb
