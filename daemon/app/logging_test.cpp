#include "daemon/app/logging.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <sstream>

namespace uwb {
namespace {

std::string LogOnce(bool journal, spdlog::level::level_enum level, const std::string& text) {
  std::ostringstream out;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(out);
  spdlog::logger logger("t", sink);
  logger.set_formatter(MakeLogFormatter(journal));
  logger.set_level(spdlog::level::trace);
  logger.log(level, text);
  logger.flush();
  return out.str();
}

TEST(Logging, JournalLinesHavePriorityPrefixAndNoTimestamp) {
  EXPECT_EQ(LogOnce(true, spdlog::level::info, "listening on 127.0.0.1:8080"), "<6>listening on 127.0.0.1:8080\n");
  EXPECT_EQ(LogOnce(true, spdlog::level::warn, "w"), "<4>w\n");
  EXPECT_EQ(LogOnce(true, spdlog::level::err, "e"), "<3>e\n");
  EXPECT_EQ(LogOnce(true, spdlog::level::critical, "c"), "<2>c\n");
  EXPECT_EQ(LogOnce(true, spdlog::level::debug, "d"), "<7>d\n");
}

TEST(Logging, TerminalLinesHaveTimestampAndLevel) {
  const std::string line = LogOnce(false, spdlog::level::warn, "hello");
  // "<4>YYYY-MM-DD HH:MM:SS.mmm warning hello\n"
  ASSERT_GE(line.size(), 3u + 23u);
  EXPECT_EQ(line.substr(0, 3), "<4>");
  EXPECT_EQ(line[7], '-');
  EXPECT_EQ(line[16], ':');
  EXPECT_NE(line.find(" warning hello\n"), std::string::npos) << line;
}

TEST(Logging, Levels) {
  spdlog::level::level_enum l = spdlog::level::info;
  EXPECT_TRUE(ParseLogLevel("error", &l));
  EXPECT_EQ(l, spdlog::level::err);
  EXPECT_FALSE(ParseLogLevel("verbose", &l));
  EXPECT_EQ(l, spdlog::level::err);
  InitLogging("warn", true);
  EXPECT_EQ(spdlog::default_logger()->level(), spdlog::level::warn);
  EXPECT_TRUE(SetLogLevel("debug"));
  EXPECT_EQ(spdlog::default_logger()->level(), spdlog::level::debug);
  EXPECT_FALSE(SetLogLevel("nope"));
  EXPECT_EQ(spdlog::default_logger()->level(), spdlog::level::debug);
}

}  // namespace
}  // namespace uwb
