// `uwbctl accuracy --positions P.csv --truth T.csv [--skip S] [--json] [--report DIR] [--anchors A.csv]
//  [--settle S] [--dwell-min S] [--ellipse-every N]`: error statistics of a track (replay output or
// uwbsim positions.csv) against ground truth (uwbsim truth.csv or a survey); with --report, a
// self-contained HTML page and accuracy.json (sdk/uwbctl/report/accuracy_report.h).
#pragma once

#include <CLI/CLI.hpp>

namespace uwb {

void AddAccuracyCommand(CLI::App& app, int* exit_code);

}  // namespace uwb
