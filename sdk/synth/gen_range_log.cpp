// gen-range-log: writes a synthetic anchors.csv, ranges.csv and truth.csv (sdk/synth/range_log_synth.h).
//
//   gen-range-log --out-dir DIR [--scenario paper-room|bench] [--tags N] [--duration S] [--seed N]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <string>

#include "sdk/synth/range_log_synth.h"

int main(int argc, char** argv) {
  CLI::App app{"gen-range-log: synthetic UWB range logs for uwbctl replay"};
  std::string out_dir;
  std::string scenario = "paper-room";
  int tags = 0;
  double duration_s = 0;
  uint64_t seed = 0;
  app.add_option("--out-dir", out_dir, "Directory for anchors.csv, ranges.csv, truth.csv")->required();
  app.add_option("--scenario", scenario, "paper-room (one tag, 60 s) or bench (8 tags)")
      ->check(CLI::IsMember({"paper-room", "bench"}));
  app.add_option("--tags", tags, "Number of tags (overrides the scenario)")->check(CLI::Range(1, 1000));
  app.add_option("--duration", duration_s, "Seconds (overrides the scenario)")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "Random seed (overrides the scenario)");
  CLI11_PARSE(app, argc, argv);

  uwb::SynthScenario s = scenario == "bench" ? uwb::BenchScenario(8, 600) : uwb::PaperRoomScenario();
  if (tags > 0) s.tags = tags;
  if (duration_s > 0) s.duration_s = duration_s;
  if (seed != 0) s.seed = seed;

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  const std::filesystem::path dir(out_dir);
  uwb::CsvWriter anchors, ranges, truth;
  if (!anchors.Open((dir / "anchors.csv").string()) || !ranges.Open((dir / "ranges.csv").string()) ||
      !truth.Open((dir / "truth.csv").string())) {
    std::fprintf(stderr, "gen-range-log: cannot create files in %s\n", out_dir.c_str());
    return 2;
  }
  uwb::WriteSynthAnchors(s, &anchors);
  const uint64_t rows = uwb::WriteSynthRanges(s, &ranges, &truth);
  bool ok = anchors.Close();
  ok = ranges.Close() && ok;
  ok = truth.Close() && ok;
  if (!ok) {
    std::fprintf(stderr, "gen-range-log: write failed in %s\n", out_dir.c_str());
    return 3;
  }
  std::fprintf(stderr, "gen-range-log: %llu range rows, %d tags, %.1f s -> %s\n",
               static_cast<unsigned long long>(rows), s.tags, s.duration_s, out_dir.c_str());
  return 0;
}
