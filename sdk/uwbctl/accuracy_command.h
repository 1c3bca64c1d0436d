// `uwbctl accuracy --positions P.csv --truth T.csv [--skip S] [--json]`: error statistics of a track
// (replay output or uwbsim positions.csv) against ground truth (uwbsim truth.csv or a survey).
#pragma once

#include <CLI/CLI.hpp>

namespace uwb {

void AddAccuracyCommand(CLI::App& app, int* exit_code);

}  // namespace uwb
