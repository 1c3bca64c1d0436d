#include "daemon/store/survey_csv.h"

#include <gtest/gtest.h>

#include <fstream>

#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::MustOpen;
using testing_util::TempDir;

TEST(SurveyCsv, ParsesRequiredAndOptionalColumns) {
  const std::string text =
      "\xEF\xBB\xBFid, x, y, z, antenna_delay, device\r\n"
      "A1,0,0,2.5,,\r\n"
      "\r\n"
      "A2,5.25,0,2.5,16400,0x00000000000000A2\r\n"
      "\"A3\",5,4,2.5,16390,163\r\n";
  auto rows = ParseSurveyCsv("site.csv", text);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 3u);
  const auto& r = *rows;
  EXPECT_EQ(r[0].id, "A1");
  EXPECT_DOUBLE_EQ(r[0].z_m, 2.5);
  EXPECT_FALSE(r[0].antenna_delay_ticks.has_value());
  EXPECT_FALSE(r[0].device_id.has_value());
  EXPECT_EQ(r[0].line, 2);
  EXPECT_EQ(r[1].line, 4);
  EXPECT_DOUBLE_EQ(r[1].x_m, 5.25);
  EXPECT_EQ(r[1].antenna_delay_ticks, 16400);
  EXPECT_EQ(r[1].device_id, uint64_t{0xA2});
  EXPECT_EQ(r[2].id, "A3");
  EXPECT_EQ(r[2].device_id, uint64_t{163});
}

TEST(SurveyCsv, MinimalHeaderInAnyOrder) {
  auto rows = ParseSurveyCsv("s.csv", "z,y,x,id\n1,2,3,B\n");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_DOUBLE_EQ((*rows)[0].x_m, 3);
  EXPECT_DOUBLE_EQ((*rows)[0].z_m, 1);
}

struct BadCase {
  const char* text;
  const char* expected;  // substring of the message
};

TEST(SurveyCsv, ErrorsNameFileLineAndColumn) {
  const BadCase cases[] = {
      {"id,x,y\nA1,0,0\n", "s.csv:1: header: missing required column 'z'"},
      {"id,x,y,z,height\nA1,0,0,0,1\n", "height"},                       // unknown column
      {"id,x,y,z\nA1,0,0,2\nA2,abc,0,2\n", "s.csv:3: x: "},              // not a number
      {"id,x,y,z\nA1,0,nan,2\n", "s.csv:2: y: "},                        // not finite
      {"id,x,y,z\nA1,0,0,2\nA2,1e308,0,2\n", "s.csv:3: x: beyond 10 km (|value| <= 10000 m), got \"1e308\""},
      {"id,x,y,z\nA1,0,-10000.5,2\n", "s.csv:2: y: beyond 10 km"},
      {"id,x,y,z\nA1,0,0,20000\n", "s.csv:2: z: beyond 10 km"},
      {"id,x,y,z\nA1,0,0,2\nA1,1,1,2\n", "s.csv:3: id: anchor A1 appears twice (first on line 2)"},
      {"id,x,y,z\nthis-id-is-far-too-long-for-an-anchor,0,0,2\n", "s.csv:2: id: "},
      {"id,x,y,z,antenna_delay\nA1,0,0,2,70000\n", "s.csv:2: antenna_delay: "},
      {"id,x,y,z,device\nA1,0,0,2,0xZZ\n", "s.csv:2: device: not a device id"},
      {"id,x,y,z,device\nA1,0,0,2,5\nA2,0,0,2,0x5\n", "s.csv:3: device: device 0x5 appears twice"},
      {"id,x,y,z\nA1,0,0\n", "s.csv:2"},  // field count
  };
  for (const BadCase& c : cases) {
    auto rows = ParseSurveyCsv("s.csv", c.text);
    ASSERT_FALSE(rows.ok()) << c.text;
    EXPECT_EQ(rows.status().code(), StatusCode::kInvalidArgument) << c.text;
    EXPECT_NE(std::string(rows.status().message()).find(c.expected), std::string::npos)
        << "text: " << c.text << "\nmessage: " << rows.status().message();
  }
}

TEST(SurveyCsv, CoordinatesExactlyAt10KmAreAccepted) {
  auto rows = ParseSurveyCsv("s.csv", "id,x,y,z,antenna_delay\nA1,10000,-10000,10000,65535\n");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  EXPECT_DOUBLE_EQ((*rows)[0].y_m, -10000);
}

TEST(SurveyCsv, LoadsFileAndImportsIt) {
  TempDir dir;
  const std::string csv = dir.File("survey.csv");
  {
    std::ofstream out(csv);
    out << "id,x,y,z,antenna_delay,device\nA1,0,0,2,,1\nA2,4,0,2,,2\nA3,4,4,2,16388,\n";
  }
  auto rows = LoadSurveyCsvFile(csv);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  auto report = store->ImportSurvey(*rows, SurveyImportMode::kAddMissingOnly, "uwbd --survey");
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->added.size(), 3u);
  EXPECT_EQ(store->GetAnchor("A3")->fields.antenna_delay_ticks, 16388);
  EXPECT_EQ(store->GetAnchor("A2")->fields.device_id, uint64_t{2});

  auto missing = LoadSurveyCsvFile(dir.File("absent.csv"));
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(missing.status().message()).find("absent.csv"), std::string::npos);
}

}  // namespace
}  // namespace uwb
