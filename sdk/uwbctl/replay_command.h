// `uwbctl replay`: the CLI front end of the replay engine (sdk/uwbctl/replay/replay.h).
//
//   uwbctl replay --anchors ANCHORS.csv --ranges RANGES.csv --out POSITIONS.csv
//                 [--fixed-height Z] [--filter FILE.toml] [--skip-bad] [--quiet]
//
// Exit codes: 0 success, 1 usage error, 2 bad input (missing or malformed file, bad header, bad row
// without --skip-bad, bad filter settings), 3 POSITIONS.csv cannot be written.
// stderr: progress (rows/s, percent) every 0.5 s on a TTY, every 5 s otherwise; the counts of
// skipped rows by reason; a summary line at the end.
#pragma once

#include <CLI/CLI.hpp>

namespace uwb {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitOutput = 3;

// Registers the subcommand on `app`. When it is selected and parsed, its callback runs the replay
// and stores the process exit code in *exit_code (which must outlive `app`).
void AddReplayCommand(CLI::App& app, int* exit_code);

}  // namespace uwb
