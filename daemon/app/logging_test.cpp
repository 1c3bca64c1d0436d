#include "daemon/app/logging.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <sstream>

#include "uwb/v1/device.pb.h"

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

// A Hello whose firmware_version is not UTF-8 makes libprotobuf log an error per parse: from the
// network, at will. Routed through spdlog and rate-limited, 200 of them give at most 11 lines.
TEST(Logging, ProtobufLinesGoThroughSpdlogRateLimited) {
  std::ostringstream out;
  auto logger = std::make_shared<spdlog::logger>("t", std::make_shared<spdlog::sinks::ostream_sink_mt>(out));
  logger->set_formatter(MakeLogFormatter(true));
  auto previous = spdlog::default_logger();
  spdlog::set_default_logger(logger);
  RouteProtobufLogging();
  const std::string bad_hello = "\x1a\x01\xff";  // Hello.firmware_version = "\xff"
  for (int i = 0; i < 200; ++i) {
    v1::Hello h;
    EXPECT_FALSE(h.ParseFromString(bad_hello));
  }
  logger->flush();
  spdlog::set_default_logger(previous);
  const std::string text = out.str();
  size_t lines = 0;
  for (char c : text) lines += c == '\n';
  EXPECT_GE(lines, 2u) << text;
  EXPECT_LE(lines, 11u) << text;
  EXPECT_NE(text.find("libprotobuf"), std::string::npos) << text;
  EXPECT_NE(text.find("suppressed"), std::string::npos) << text;
  EXPECT_EQ(text.rfind("<4>", 0), 0u) << "a warning, with the journald priority";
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
