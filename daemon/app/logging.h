// Logging of uwbd: spdlog to stdout, one line per message, flushed per line, in a form journald
// understands: every line starts with the syslog priority "<N>" (sd-daemon(3) convention, e.g.
// "<6>" for info, "<4>" warn, "<3>" error). Under journald (JOURNAL_STREAM set) lines carry no
// timestamp (journald adds its own); on a terminal they carry a local timestamp and the level name.
// Thread-safety: InitLogging/SetLogLevel from the main thread; logging itself from any thread.
#pragma once

#include <spdlog/common.h>
#include <spdlog/formatter.h>

#include <memory>
#include <string_view>

namespace uwb {

// "trace".."off" -> level; false for an unknown name.
bool ParseLogLevel(std::string_view name, spdlog::level::level_enum* level);
// Syslog priority of a level: trace/debug 7, info 6, warn 4, error 3, critical 2.
int SyslogPriority(spdlog::level::level_enum level);
// The line formatter described above. `journal`: no timestamp.
std::unique_ptr<spdlog::formatter> MakeLogFormatter(bool journal);
// True when stdout goes to journald (JOURNAL_STREAM is set).
bool StdoutIsJournal();

// Installs the stdout logger as spdlog's default logger at `level` (an invalid name means info), and
// routes libprotobuf's own log lines (e.g. "String field contains invalid UTF-8" for any datagram or
// request that carries such a string) through it as warnings, at most 10 per 10 s plus one line
// saying how many were suppressed, so that no peer can flood the log through protobuf.
void InitLogging(std::string_view level, bool journal);
// The protobuf part of InitLogging alone (tests).
void RouteProtobufLogging();
// Changes the level of the default logger; false for an unknown name (level unchanged).
bool SetLogLevel(std::string_view level);

}  // namespace uwb
