#include "daemon/app/logging.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <google/protobuf/stubs/logging.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "daemon/http/log_rate_limiter.h"

namespace uwb {
namespace {

class PriorityFlag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    const std::string p = "<" + std::to_string(SyslogPriority(msg.level)) + ">";
    dest.append(p.data(), p.data() + p.size());
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<PriorityFlag>(); }
};

}  // namespace

bool ParseLogLevel(std::string_view name, spdlog::level::level_enum* level) {
  static constexpr std::pair<std::string_view, spdlog::level::level_enum> kLevels[] = {
      {"trace", spdlog::level::trace}, {"debug", spdlog::level::debug}, {"info", spdlog::level::info},
      {"warn", spdlog::level::warn},   {"error", spdlog::level::err},   {"critical", spdlog::level::critical},
      {"off", spdlog::level::off}};
  for (const auto& [n, l] : kLevels) {
    if (n == name) {
      *level = l;
      return true;
    }
  }
  return false;
}

int SyslogPriority(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::trace:
    case spdlog::level::debug: return 7;
    case spdlog::level::info: return 6;
    case spdlog::level::warn: return 4;
    case spdlog::level::err: return 3;
    case spdlog::level::critical: return 2;
    default: return 6;
  }
}

std::unique_ptr<spdlog::formatter> MakeLogFormatter(bool journal) {
  auto f = std::make_unique<spdlog::pattern_formatter>();
  f->add_flag<PriorityFlag>('*');
  f->set_pattern(journal ? "%*%v" : "%*%Y-%m-%d %H:%M:%S.%e %l %v");
  return f;
}

bool StdoutIsJournal() { return std::getenv("JOURNAL_STREAM") != nullptr; }

void InitLogging(std::string_view level, bool journal) {
  auto logger = std::make_shared<spdlog::logger>("uwbd", std::make_shared<spdlog::sinks::stdout_sink_mt>());
  logger->set_formatter(MakeLogFormatter(journal));
  spdlog::level::level_enum l = spdlog::level::info;
  ParseLogLevel(level, &l);
  logger->set_level(l);
  logger->flush_on(spdlog::level::trace);  // every line reaches journald / the pipe at once
  spdlog::set_default_logger(std::move(logger));
  RouteProtobufLogging();
}

void RouteProtobufLogging() {
  google::protobuf::SetLogHandler([](google::protobuf::LogLevel level, const char* file, int line,
                                     const std::string& message) {
    static LogRateLimiter limiter(10, std::chrono::seconds(10));
    const LogRateLimiter::Decision d = limiter.Admit(LogRateLimiter::Clock::now());
    if (d.announce) {
      spdlog::warn("libprotobuf: further messages suppressed for a while (rate limit)");
      return;
    }
    if (!d.log) return;
    const auto lvl = level >= google::protobuf::LOGLEVEL_ERROR ? spdlog::level::warn : spdlog::level::info;
    if (d.dropped_before > 0) {
      spdlog::log(lvl, "libprotobuf {}:{}: {} ({} similar messages suppressed)", file ? file : "?", line, message,
                  d.dropped_before);
    } else {
      spdlog::log(lvl, "libprotobuf {}:{}: {}", file ? file : "?", line, message);
    }
  });
}

bool SetLogLevel(std::string_view level) {
  spdlog::level::level_enum l;
  if (!ParseLogLevel(level, &l)) return false;
  spdlog::set_level(l);
  return true;
}

}  // namespace uwb
