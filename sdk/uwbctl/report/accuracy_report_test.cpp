#include "sdk/uwbctl/report/accuracy_report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sdk/uwbctl/report/html_escape.h"

namespace uwb {
namespace {

namespace fs = std::filesystem;

const char kHostileTag[] = "<script>alert(\"x\")</script>&'";

class AccuracyReportTest : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("uwb_report_test_" + std::to_string(::getpid()) + "_" +
                                        testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // Tag "a" rests at the paper's point (2,2) for 10 s, then at (3,3) for 10 s (10 Hz); the
    // hostile tag walks. Estimates carry a covariance and a known error.
    std::ostringstream truth, pos;
    truth << "t_ns,tag,x,y,z\n";
    pos << "t_ns,tag,x,y,z,cov_xx,cov_xy,cov_xz,cov_yy,cov_yz,cov_zz,flags\n";
    for (int i = 0; i < 200; ++i) {
      const int64_t t = int64_t(i) * 100'000'000;
      const double x = i < 100 ? 2 : 3, y = x;
      truth << t << ",a," << x << "," << y << ",0\n";
      pos << t << ",a," << x + 0.03 + 0.01 * (i % 3) << "," << y << ",0.1,0.0004,0.0001,0,0.0009,0,0,1\n";
      truth << t << ",\"" << EscapeCsv(kHostileTag) << "\"," << i * 0.05 << ",1,1\n";
      pos << t << ",\"" << EscapeCsv(kHostileTag) << "\"," << i * 0.05 << "," << 1 + 0.2 * std::sin(i) << ",1.5,"
          << "0.01,0,0,0.04,0,0,1\n";
    }
    positions_ = Write("positions.csv", pos.str());
    truth_path_ = Write("truth.csv", truth.str());
    anchors_ = Write("anchors.csv", "id,x,y,z\n0x02,0.81,3.63,3.01\nA&<b>,6.31,7.66,2.83\n0x06,2.77,0.07,0.91\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  static std::string EscapeCsv(const std::string& s) {
    std::string out;
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out;
  }
  std::string Write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  static size_t Count(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
  }

  fs::path dir_;
  std::string positions_, truth_path_, anchors_;
};

TEST_F(AccuracyReportTest, WritesFiguresTablesAndJsonMatchingComputeAccuracy) {
  const AccuracyOptions options{positions_, truth_path_, 0};
  Result<AccuracyReportData> data = LoadAccuracyReportData(options, anchors_, DwellOptions{});
  ASSERT_TRUE(data.ok()) << data.status().message();
  const fs::path out = dir_ / "report" / "nested";
  ASSERT_TRUE(WriteAccuracyReport(out.string(), *data).ok());

  const std::string html = Read(out / "index.html");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(Count(html, "<svg "), 3u);  // error over time, CDF, site plan
  EXPECT_NE(html.find("clipPath id=\"err-time\""), std::string::npos);
  EXPECT_NE(html.find("clipPath id=\"err-cdf\""), std::string::npos);
  EXPECT_NE(html.find("clipPath id=\"plan\""), std::string::npos);
  EXPECT_GE(Count(html, "<polyline"), 6u);  // per tag: error, CDF, estimate and truth paths
  EXPECT_GE(Count(html, "<ellipse"), 2u * 40u);  // about 40 per tag
  EXPECT_EQ(Count(html, "<table>"), 2u);         // summary and static points
  EXPECT_NE(html.find("<th>RMSE</th>"), std::string::npos);
  EXPECT_NE(html.find("<th>p95</th>"), std::string::npos);
  EXPECT_NE(html.find("<h2>Static points</h2>"), std::string::npos);
  EXPECT_NE(html.find("<td>67.7</td>"), std::string::npos);   // the paper's mean at (2,2), cm
  EXPECT_NE(html.find("<td>121.4</td>"), std::string::npos);  // and at (3,3)
  // Self-contained: nothing fetched, no script.
  for (const char* bad : {"http:", "https:", "src=", "href=", "<script", "url(http", "@import"}) {
    EXPECT_EQ(html.find(bad), std::string::npos) << bad;
  }

  const nlohmann::json j = nlohmann::json::parse(Read(out / "accuracy.json"));
  const Result<AccuracyReport> direct = ComputeAccuracy(options);
  ASSERT_TRUE(direct.ok());
  ASSERT_EQ(j["tags"].size(), direct->tags.size());
  const auto check = [](const nlohmann::json& tj, const TagAccuracy& a) {
    for (const auto& [key, stats] : {std::pair{"horizontal", a.horizontal}, std::pair{"spatial", a.spatial}}) {
      const nlohmann::json& s = tj.at(key);
      EXPECT_EQ(s.at("count").get<uint64_t>(), stats.count);
      EXPECT_DOUBLE_EQ(s.at("mean_m").get<double>(), stats.mean_m);
      EXPECT_DOUBLE_EQ(s.at("rms_m").get<double>(), stats.rms_m);
      EXPECT_DOUBLE_EQ(s.at("median_m").get<double>(), stats.median_m);
      EXPECT_DOUBLE_EQ(s.at("p95_m").get<double>(), stats.p95_m);
      EXPECT_DOUBLE_EQ(s.at("max_m").get<double>(), stats.max_m);
    }
    EXPECT_EQ(tj.at("unscored").get<uint64_t>(), a.unscored);
  };
  for (const auto& [tag, a] : direct->tags) {
    SCOPED_TRACE(tag);
    ASSERT_TRUE(j["tags"].contains(tag));
    check(j["tags"][tag], a);
  }
  check(j["all"], direct->all);
  EXPECT_EQ(j["format"], "uwb-accuracy/1");
  EXPECT_NEAR(j["tags"]["a"]["horizontal"]["mean_m"].get<double>(), 0.04, 0.001);

  // Static points: (2,2) and (3,3) of tag "a", 80 fixes each after the 2 s settle.
  ASSERT_EQ(j["points"].size(), 2u);
  EXPECT_EQ(j["points"][0]["x"], 2.0);
  EXPECT_EQ(j["points"][0]["scored"], 80);
  EXPECT_EQ(j["points"][1]["settling"], 20);
  EXPECT_NEAR(j["points"][0]["mean_2d_m"].get<double>(), 0.04, 0.001);
  EXPECT_NEAR(j["points"][0]["paper"]["mean_2d_m"].get<double>(), 0.6766, 1e-9);
  EXPECT_EQ(j["points_summary"]["points"], 2);
  EXPECT_NEAR(j["points_summary"]["paper_mean_of_means_m"].get<double>(), 0.43, 0.01);
}

TEST_F(AccuracyReportTest, HostileIdsAreEscaped) {
  Result<AccuracyReportData> data = LoadAccuracyReportData({positions_, truth_path_, 0}, anchors_, DwellOptions{});
  ASSERT_TRUE(data.ok()) << data.status().message();
  const std::string html = RenderAccuracyHtml(*data);
  EXPECT_EQ(html.find(kHostileTag), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<b>"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;&amp;&#39;"), std::string::npos);
  EXPECT_NE(html.find("A&amp;&lt;b&gt;"), std::string::npos);  // the anchor id on the plan
  // The JSON keeps the id as data.
  const nlohmann::json j = nlohmann::json::parse(RenderAccuracyJson(*data));
  EXPECT_TRUE(j["tags"].contains(kHostileTag));
  EXPECT_EQ(HtmlEscape(std::string("a\x01z")), "a&#xFFFD;z");
}

TEST_F(AccuracyReportTest, LinesBreakWhereATagHadNoFix) {
  // Fixes at 10 Hz for 0-5 s and 15-20 s; truth throughout.
  std::ostringstream truth, pos;
  truth << "t_ns,tag,x,y,z\n";
  pos << "t_ns,tag,x,y,z\n";
  for (int i = 0; i <= 200; ++i) {
    const int64_t t = int64_t(i) * 100'000'000;
    truth << t << ",g," << i * 0.01 << ",0,0\n";
    if (i <= 50 || i >= 150) pos << t << ",g," << i * 0.01 << ",0.1,0\n";
  }
  Result<AccuracyReportData> data =
      LoadAccuracyReportData({Write("gp.csv", pos.str()), Write("gt.csv", truth.str()), 0}, "", DwellOptions{});
  ASSERT_TRUE(data.ok()) << data.status().message();
  const std::string html = RenderAccuracyHtml(*data);
  const auto svg_of = [&](const std::string& id) {
    const size_t at = html.find("clipPath id=\"" + id + "\"");
    return html.substr(at, html.find("</svg>", at) - at);
  };
  EXPECT_EQ(Count(svg_of("err-time"), "<polyline"), 2u);
  EXPECT_EQ(Count(svg_of("err-cdf"), "<polyline"), 1u);
  EXPECT_EQ(Count(svg_of("plan"), "<polyline"), 3u);  // truth, and the estimates in two pieces
}

TEST_F(AccuracyReportTest, BadInputNamesFileAndLine) {
  const std::string bad = Write("bad.csv", "t_ns,tag,x,y,z\n0,a,1,2,3\n1,a,oops,2,3\n");
  Result<AccuracyReportData> data = LoadAccuracyReportData({bad, truth_path_, 0}, "", DwellOptions{});
  ASSERT_FALSE(data.ok());
  EXPECT_NE(std::string(data.status().message()).find("bad.csv:3: x:"), std::string::npos) << data.status().message();
  data = LoadAccuracyReportData({positions_, (dir_ / "missing.csv").string(), 0}, "", DwellOptions{});
  ASSERT_FALSE(data.ok());
  EXPECT_NE(std::string(data.status().message()).find("missing.csv"), std::string::npos);
  const std::string bad_cov = Write("badcov.csv", "t_ns,tag,x,y,z,cov_xx,cov_xy,cov_yy\n0,a,1,2,3,1,0,\n");
  data = LoadAccuracyReportData({bad_cov, truth_path_, 0}, "", DwellOptions{});
  ASSERT_FALSE(data.ok());
  EXPECT_NE(std::string(data.status().message()).find("badcov.csv:2: cov_yy:"), std::string::npos)
      << data.status().message();
  // An output directory that cannot be created.
  data = LoadAccuracyReportData({positions_, truth_path_, 0}, "", DwellOptions{});
  ASSERT_TRUE(data.ok());
  const Status st = WriteAccuracyReport((fs::path(positions_) / "sub").string(), *data);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(std::string(st.message()).find("positions.csv/sub"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace uwb
