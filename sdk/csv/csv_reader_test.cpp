#include "sdk/csv/csv_reader.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "sdk/csv/csv_writer.h"

namespace uwb {
namespace {

// The survey schema the daemon will use: id,x,y,z[,antenna_delay,device].
constexpr std::array<CsvColumn, 6> kSurvey = {{
    {"id", true}, {"x", true}, {"y", true}, {"z", true}, {"antenna_delay", false}, {"device", false}}};
enum { kId, kX, kY, kZ, kDelay, kDevice };

TEST(CsvReaderTest, ReadsRowsByColumnNameInAnyOrder) {
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("s.csv", "z,id,y,x\n3.01,0x02,3.63,0.81\n2.83, 0x04 ,7.66,6.31\n", kSurvey));
  EXPECT_FALSE(r.Has(kDelay));
  EXPECT_FALSE(r.Has(kDevice));
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Field(kId), "0x02");
  double x = 0, z = 0;
  ASSERT_TRUE(r.GetDouble(kX, &x));
  ASSERT_TRUE(r.GetDouble(kZ, &z));
  EXPECT_DOUBLE_EQ(x, 0.81);
  EXPECT_DOUBLE_EQ(z, 3.01);
  EXPECT_EQ(r.line(), 2u);
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Field(kId), "0x04");  // trimmed
  EXPECT_EQ(r.line(), 3u);
  EXPECT_FALSE(r.Next());
  EXPECT_FALSE(r.has_error());
  EXPECT_EQ(r.rows(), 2u);
  EXPECT_EQ(r.bytes_consumed(), r.bytes_total());
}

TEST(CsvReaderTest, OptionalColumnsAndEmptyOptionalValues) {
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("s.csv", "id,x,y,z,antenna_delay\nA,1,2,3,16385\nB,1,2,3,\n", kSurvey));
  ASSERT_TRUE(r.Has(kDelay));
  ASSERT_TRUE(r.Next());
  double d = 0;
  bool present = false;
  ASSERT_TRUE(r.GetOptionalDouble(kDelay, &d, &present));
  EXPECT_TRUE(present);
  EXPECT_EQ(d, 16385);
  ASSERT_TRUE(r.Next());
  ASSERT_TRUE(r.GetOptionalDouble(kDelay, &d, &present));
  EXPECT_FALSE(present);
  bool dev_present = true;
  ASSERT_TRUE(r.GetOptionalDouble(kDevice, &d, &dev_present));  // column absent
  EXPECT_FALSE(dev_present);
}

TEST(CsvReaderTest, CrlfBomBlankLinesAndNoFinalNewline) {
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("s.csv", "\xEF\xBB\xBFid,x,y,z\r\n\r\nA,1,2,3\r\n   \nB,4,5,6", kSurvey));
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Field(kId), "A");
  EXPECT_EQ(r.line(), 3u);
  double z = 0;
  ASSERT_TRUE(r.GetDouble(kZ, &z));
  EXPECT_EQ(z, 3);  // no '\r' left in the last field
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Field(kId), "B");
  EXPECT_EQ(r.line(), 5u);
  ASSERT_TRUE(r.GetDouble(kZ, &z));
  EXPECT_EQ(z, 6);
  EXPECT_FALSE(r.Next());
  EXPECT_FALSE(r.has_error());
}

TEST(CsvReaderTest, QuotedFields) {
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("s.csv", "id,x,y,z\n\"hall, \"\"north\"\"\",1,\"2\",3\n", kSurvey));
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Field(kId), "hall, \"north\"");
  EXPECT_EQ(r.Field(kY), "2");
  EXPECT_EQ(r.Field(kZ), "3");
}

TEST(CsvReaderTest, MalformedQuotesAreErrors) {
  for (const char* row : {"\"open,1,2,3", "\"a\"b,1,2,3", "a\"b,1,2,3"}) {
    const std::string text = std::string("id,x,y,z\n") + row + "\n";  // must outlive the reader
    CsvReader r;
    ASSERT_TRUE(r.OpenBuffer("s.csv", text, kSurvey));
    EXPECT_FALSE(r.Next()) << row;
    EXPECT_EQ(r.error().kind, CsvErrorKind::kBadQuote) << row;
    EXPECT_EQ(r.error().line, 2u);
  }
}

TEST(CsvReaderTest, NumberErrorsCarryFileLineColumnAndText) {
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("ranges.csv", "id,x,y,z\nA,abc,2,3\nB,1.5x,2,3\nC,nan,,1e999\n", kSurvey));
  double v = 0;
  ASSERT_TRUE(r.Next());
  EXPECT_FALSE(r.GetDouble(kX, &v));
  EXPECT_EQ(r.error().kind, CsvErrorKind::kNotANumber);
  EXPECT_EQ(r.error().ToString(), "ranges.csv:2: x: not a number 'abc'");
  ASSERT_TRUE(r.Next());  // clears the error
  EXPECT_FALSE(r.has_error());
  EXPECT_FALSE(r.GetDouble(kX, &v));  // trailing garbage
  EXPECT_EQ(r.error().ToString(), "ranges.csv:3: x: not a number '1.5x'");
  ASSERT_TRUE(r.Next());
  EXPECT_FALSE(r.GetDouble(kX, &v));
  EXPECT_EQ(r.error().kind, CsvErrorKind::kNotANumber);  // nan is not accepted
  EXPECT_FALSE(r.GetDouble(kY, &v));
  EXPECT_EQ(r.error().kind, CsvErrorKind::kEmptyField);
  EXPECT_FALSE(r.GetDouble(kZ, &v));
  EXPECT_EQ(r.error().kind, CsvErrorKind::kOutOfRange);
}

TEST(CsvReaderTest, Int64Parsing) {
  constexpr std::array<CsvColumn, 1> kT = {{{"t_ns", true}}};
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("r.csv", "t_ns\n1700000000123456789\n+5\n-7\n1.5\n99999999999999999999\n", kT));
  int64_t t = 0;
  ASSERT_TRUE(r.Next());
  ASSERT_TRUE(r.GetInt64(0, &t));
  EXPECT_EQ(t, 1700000000123456789LL);
  ASSERT_TRUE(r.Next());
  ASSERT_TRUE(r.GetInt64(0, &t));
  EXPECT_EQ(t, 5);
  ASSERT_TRUE(r.Next());
  ASSERT_TRUE(r.GetInt64(0, &t));
  EXPECT_EQ(t, -7);
  ASSERT_TRUE(r.Next());
  EXPECT_FALSE(r.GetInt64(0, &t));
  EXPECT_EQ(r.error().ToString(), "r.csv:5: t_ns: not an integer '1.5'");
  ASSERT_TRUE(r.Next());
  EXPECT_FALSE(r.GetInt64(0, &t));
  EXPECT_EQ(r.error().kind, CsvErrorKind::kOutOfRange);
}

TEST(CsvReaderTest, FieldCountMismatchIsReportedAndSkippable) {
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("s.csv", "id,x,y,z\nA,1,2\nB,1,2,3,4\nC,1,2,3\n", kSurvey));
  EXPECT_FALSE(r.Next());
  EXPECT_EQ(r.error().ToString(), "s.csv:2: expected 4 fields, found 3");
  EXPECT_FALSE(r.Next());
  EXPECT_EQ(r.error().ToString(), "s.csv:3: expected 4 fields, found 5");
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Field(kId), "C");
  EXPECT_EQ(r.rows(), 1u);
}

TEST(CsvReaderTest, HeaderErrors) {
  struct Case {
    const char* text;
    CsvErrorKind kind;
    const char* message;
  };
  const Case cases[] = {
      {"", CsvErrorKind::kEmptyFile, "s.csv: empty file (no header line)"},
      {"\n  \n", CsvErrorKind::kEmptyFile, "s.csv: empty file (no header line)"},
      {"id,x,y\n", CsvErrorKind::kMissingColumn, "s.csv:1: header: missing required column 'z'"},
      {"id,x,x,y,z\n", CsvErrorKind::kBadHeader, "s.csv:1: header: duplicate column 'x'"},
      {"id,x,,y,z\n", CsvErrorKind::kBadHeader, "s.csv:1: header: column 3 has no name"},
      {"id,x,y,z,zz\n", CsvErrorKind::kUnknownColumn,
       "s.csv:1: header: unknown column 'zz' (known: id,x,y,z,antenna_delay,device)"},
  };
  for (const Case& c : cases) {
    CsvReader r;
    EXPECT_FALSE(r.OpenBuffer("s.csv", c.text, kSurvey)) << c.text;
    EXPECT_EQ(r.error().kind, c.kind) << c.text;
    EXPECT_EQ(r.error().ToString(), c.message);
  }
}

TEST(CsvReaderTest, UnknownColumnsCanBeIgnored) {
  CsvReader r;
  CsvOptions options;
  options.unknown_columns = UnknownColumns::kIgnore;
  ASSERT_TRUE(r.OpenBuffer("s.csv", "note,id,x,y,z\nhello,A,1,2,3\n", kSurvey, options));
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Field(kId), "A");
  EXPECT_EQ(r.Field(kX), "1");
}

TEST(CsvReaderTest, MissingFileIsAnIoError) {
  CsvReader r;
  EXPECT_FALSE(r.Open("/nonexistent/dir/anchors.csv", kSurvey));
  EXPECT_EQ(r.error().kind, CsvErrorKind::kIo);
  EXPECT_EQ(r.error().ToString(), "/nonexistent/dir/anchors.csv: cannot open: No such file or directory");
}

TEST(CsvReaderTest, FailRecordsCallerErrors) {
  CsvReader r;
  ASSERT_TRUE(r.OpenBuffer("a.csv", "id,x,y,z\nA,1,2,3\n", kSurvey));
  ASSERT_TRUE(r.Next());
  EXPECT_EQ(r.Fail(kId, "duplicate anchor id 'A'").ToString(), "a.csv:2: id: duplicate anchor id 'A'");
  EXPECT_EQ(r.error().kind, CsvErrorKind::kInvalidValue);
}

TEST(CsvReaderTest, WriterOutputReadsBack) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("csv_rt_" + std::to_string(::getpid()) + ".csv");
  {
    CsvWriter w;
    ASSERT_TRUE(w.Open(path.string()));
    w.Text("id");
    w.Text("x");
    w.Text("y");
    w.Text("z");
    w.EndRow();
    for (int i = 0; i < 100000; ++i) {  // more than one buffer
      w.Text(i % 2 ? "a,\"b\"" : "plain");
      w.Fixed(i * 0.001, 4);
      w.General(-1.0 / (i + 1), 6);
      w.Int(-i);
      w.EndRow();
    }
    ASSERT_TRUE(w.Close());
  }
  CsvReader r;
  ASSERT_TRUE(r.Open(path.string(), kSurvey));
  int n = 0;
  while (r.Next()) {
    double x = 0, y = 0, z = 0;
    ASSERT_TRUE(r.GetDouble(kX, &x));
    ASSERT_TRUE(r.GetDouble(kY, &y));
    ASSERT_TRUE(r.GetDouble(kZ, &z));
    ASSERT_EQ(r.Field(kId), n % 2 ? "a,\"b\"" : "plain");
    ASSERT_NEAR(x, n * 0.001, 1e-9);
    ASSERT_NEAR(y, -1.0 / (n + 1), 1e-5 / (n + 1));  // 6 significant digits
    ASSERT_EQ(z, -n);
    ++n;
  }
  EXPECT_FALSE(r.has_error()) << r.error().ToString();
  EXPECT_EQ(n, 100000);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace uwb
