#include "sdk/uwbctl/replay/anchors_csv.h"

#include <gtest/gtest.h>

#include <string>

namespace uwb {
namespace {

TEST(AnchorsCsvTest, ReadsThePaperRoom) {
  const std::string text =
      "id,x,y,z\n0x02,0.81,3.63,3.01\n0x03,0.81,6.38,3.01\n0x04,6.31,7.66,2.83\n"
      "0x05,6.72,3.65,2.64\n0x06,2.77,0.07,0.91\n";
  AnchorSet set;
  CsvError error;
  ASSERT_TRUE(ParseAnchorsCsv("anchors.csv", text, &set, &error)) << error.ToString();
  ASSERT_EQ(set.table.size(), 5u);
  EXPECT_EQ(set.Find("0x04"), 2);
  EXPECT_EQ(set.Find("0x07"), kNoAnchor);
  EXPECT_DOUBLE_EQ(double(set.table.at(2).position.y()), 7.66);
  EXPECT_EQ(set.table.at(2).id, 2u);
  EXPECT_EQ(set.table.at(2).range_bias_m, 0);
}

TEST(AnchorsCsvTest, OptionalBiasColumn) {
  const std::string text = "id,x,y,z,range_bias_m\nA,0,0,2,0.12\nB,5,0,2,\n";
  AnchorSet set;
  CsvError error;
  ASSERT_TRUE(ParseAnchorsCsv("a.csv", text, &set, &error)) << error.ToString();
  EXPECT_NEAR(double(set.table.at(0).range_bias_m), 0.12, 1e-6);
  EXPECT_EQ(set.table.at(1).range_bias_m, 0);
}

TEST(AnchorsCsvTest, Errors) {
  struct Case {
    std::string text;
    std::string message;
  };
  const Case cases[] = {
      {"id,x,y,z\nA,0,0,2\nA,1,1,2\n", "a.csv:3: id: duplicate anchor id 'A'"},
      {"id,x,y,z\n,0,0,2\n", "a.csv:2: id: empty anchor id"},
      {"id,x,y,z\n" + std::string(33, 'x') + ",0,0,2\n", "a.csv:2: id: anchor id longer than 32 characters"},
      {"id,x,y,z\nA,0,zero,2\n", "a.csv:2: y: not a number 'zero'"},
      {"id,x,y\nA,0,0\n", "a.csv:1: header: missing required column 'z'"},
      {"id,x,y,z\n", "a.csv: no anchors"},
      {"id,x,y,z\nA,0,0\n", "a.csv:2: expected 4 fields, found 3"},
  };
  for (const Case& c : cases) {
    AnchorSet set;
    CsvError error;
    EXPECT_FALSE(ParseAnchorsCsv("a.csv", c.text, &set, &error)) << c.text;
    EXPECT_EQ(error.ToString(), c.message);
  }
}

TEST(AnchorsCsvTest, TooManyAnchors) {
  std::string text = "id,x,y,z\n";
  for (size_t i = 0; i <= kMaxAnchors; ++i) text += "a" + std::to_string(i) + ",0,0," + std::to_string(i) + "\n";
  AnchorSet set;
  CsvError error;
  EXPECT_FALSE(ParseAnchorsCsv("a.csv", text, &set, &error));
  EXPECT_EQ(error.line, kMaxAnchors + 2);
  EXPECT_NE(error.reason.find("more than"), std::string::npos);
}

}  // namespace
}  // namespace uwb
