// replay_bench: rows/s of the full `uwbctl replay` pipeline (parse + estimate + write) on a large
// synthetic log (sdk/synth: 8 tags, 5 anchors, noise, 3 % NLOS, 1 % outliers, 2 % dropouts), and of
// the CSV parse alone for comparison. The log is written once to a temporary directory.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "sdk/csv/csv_reader.h"
#include "sdk/csv/csv_writer.h"
#include "sdk/synth/range_log_synth.h"
#include "sdk/uwbctl/replay/replay.h"

namespace {

struct BenchLog {
  std::filesystem::path dir;
  uint64_t rows = 0;

  BenchLog() {
    dir = std::filesystem::temp_directory_path() / ("uwb_replay_bench_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    // 8 tags x 5 anchors x 10 Hz x 2500 s = 1 M ranges before dropouts: about 0.98 M rows (40 MB).
    const uwb::SynthScenario s = uwb::BenchScenario(8, 2500);
    uwb::CsvWriter anchors, ranges;
    if (!anchors.Open((dir / "anchors.csv").string()) || !ranges.Open((dir / "ranges.csv").string())) {
      std::fprintf(stderr, "replay_bench: cannot write %s\n", dir.c_str());
      std::exit(1);
    }
    uwb::WriteSynthAnchors(s, &anchors);
    rows = uwb::WriteSynthRanges(s, &ranges, nullptr);
    if (!anchors.Close() || !ranges.Close()) std::exit(1);
  }
  ~BenchLog() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

const BenchLog& Log() {
  static const BenchLog log;
  return log;
}

// state.range(0): 0 = the tag's EKF (must stay >= 1M rows/s), 1 = the window estimator.
void BM_ReplayPipeline(benchmark::State& state) {
  const BenchLog& log = Log();
  uwb::ReplayOptions options;
  options.estimator = state.range(0) == 0 ? uwb::ReplayEstimator::kEkf : uwb::ReplayEstimator::kWindow;
  options.anchors_path = (log.dir / "anchors.csv").string();
  options.ranges_path = (log.dir / "ranges.csv").string();
  options.out_path = (log.dir / "positions.csv").string();
  uint64_t rows = 0;
  uint64_t fixes = 0;
  double wall_s = 0;
  for (auto _ : state) {
    const uwb::ReplayResult r = uwb::RunReplay(options);
    if (r.outcome != uwb::ReplayOutcome::kOk) {
      state.SkipWithError(r.error.c_str());
      return;
    }
    rows += r.stats.rows;
    fixes = r.stats.fixes;
    wall_s += r.stats.seconds;
  }
  // rows/s per CPU second of this thread (the "one core" figure); wall_rows/s includes I/O waits
  // and any contention on the machine.
  state.counters["rows/s"] = benchmark::Counter(double(rows), benchmark::Counter::kIsRate);
  state.counters["wall_rows/s"] = wall_s > 0 ? double(rows) / wall_s : 0.0;
  state.counters["rows"] = double(log.rows);
  state.counters["fixes"] = double(fixes);
}
BENCHMARK(BM_ReplayPipeline)->ArgName("window")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_CsvParseOnly(benchmark::State& state) {
  const BenchLog& log = Log();
  static constexpr uwb::CsvColumn kSchema[] = {{"t_ns", true},   {"tag", true},    {"anchor", true},
                                               {"range_m", true}, {"rx_dbm", false}, {"fp_dbm", false}};
  uint64_t rows = 0;
  for (auto _ : state) {
    uwb::CsvReader r;
    if (!r.Open((log.dir / "ranges.csv").string(), kSchema)) {
      state.SkipWithError(r.error().ToString().c_str());
      return;
    }
    double sum = 0;
    while (r.Next()) {
      int64_t t = 0;
      double range = 0, rx = 0, fp = 0;
      r.GetInt64(0, &t);
      r.GetDouble(3, &range);
      r.GetDouble(4, &rx);
      r.GetDouble(5, &fp);
      sum += range + rx - fp + double(t & 1) + double(r.Field(1).size() + r.Field(2).size());
    }
    benchmark::DoNotOptimize(sum);
    rows += r.rows();
  }
  state.counters["rows/s"] = benchmark::Counter(double(rows), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CsvParseOnly)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
