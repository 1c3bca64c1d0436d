// Synthetic range logs for `uwbctl replay` tests, benchmarks and the shipped sample.
//
// A scenario is a set of anchors and tags walking elliptical loops at a fixed height. Each tag ranges
// to every anchor once per round (rate_hz); the rows of one round share a timestamp, tags are offset
// by 1 ms so their rows interleave in time order. Range = true distance + Gaussian noise, plus
// - NLOS (random per range, or a scheduled "wall" stretch for one anchor): a positive bias and a
//   received-minus-first-path power gap that the tracker's NLOS test sees,
// - gross outliers (positive, LOS-looking powers: only the innovation gate can catch them),
// - dropouts, and scheduled stretches in which only some anchors are heard.
// Powers: rx_dbm from free-space-like path loss, fp_dbm = rx_dbm - gap (about 2 dB LOS).
// This is a stand-in for the firmware simulator of a later issue, not a radio model.
//
// Deterministic for a given seed (own PRNG and Box-Muller). Host-only. Thread-safety: plain functions.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sdk/csv/csv_writer.h"

namespace uwb {

struct SynthAnchor {
  std::string id;
  Eigen::Vector3d position;  // site frame, metres
};

// One anchor behind a wall during [start_s, end_s): its ranges are biased and their power gap grows.
struct SynthWallStretch {
  double start_s = 0;
  double end_s = 0;
  std::string anchor;
  double bias_m = 0.4;
  double power_gap_db = 9.0;  // mean rx - fp, dB
};

// Only `anchors` are heard during [start_s, end_s).
struct SynthSparseStretch {
  double start_s = 0;
  double end_s = 0;
  std::vector<std::string> anchors;
};

struct SynthScenario {
  std::vector<SynthAnchor> anchors;
  int tags = 1;
  double duration_s = 60;
  double rate_hz = 10;
  int64_t start_t_ns = 1'000'000'000;
  // Tag i walks an ellipse around `loop_center` (x, y) with radii loop_radius_m scaled by
  // 1 - 0.08 i, period loop_period_s, phase 2 pi i / tags, at height tag_height_m.
  Eigen::Vector2d loop_center{3.8, 3.9};
  Eigen::Vector2d loop_radius_m{2.0, 2.3};
  double loop_period_s = 20;
  double tag_height_m = 1.2;

  double range_sigma_m = 0.05;
  double dropout_probability = 0.02;
  double nlos_probability = 0.0;  // per range
  double nlos_bias_min_m = 0.2;
  double nlos_bias_max_m = 1.0;
  double outlier_probability = 0.0;  // per range
  double outlier_min_m = 1.0;
  double outlier_max_m = 5.0;
  bool with_power = true;
  std::vector<SynthWallStretch> walls;
  std::vector<SynthSparseStretch> sparse;
  uint64_t seed = 1;
};

// The seed paper's room and anchors (shared/reference/paper-facts.md), one tag, 60 s at 10 Hz, with a
// wall-biased stretch of anchor 0x05 (20-30 s), a stretch with only 0x02 and 0x03 (40-46 s), 2 %
// random NLOS and 0.5 % outliers.
SynthScenario PaperRoomScenario();
// The benchmark load: paper room, `tags` tags, `duration_s`, 3 % NLOS, 1 % outliers, 2 % dropouts.
SynthScenario BenchScenario(int tags, double duration_s);

// True position of tag `tag` at `t_s` seconds after the start.
Eigen::Vector3d SynthTagPosition(const SynthScenario& s, int tag, double t_s);

// Tag id of tag i: "tag<i>" ("tag0", "tag1", ...).
std::string SynthTagId(int tag);

// Writes `id,x,y,z` rows with header.
void WriteSynthAnchors(const SynthScenario& s, CsvWriter* out);
// Writes RANGES.csv (header t_ns,tag,anchor,range_m[,rx_dbm,fp_dbm]) and, when `truth` is not null,
// truth (t_ns,tag,x,y,z, one row per tag per round). Returns the number of range rows.
uint64_t WriteSynthRanges(const SynthScenario& s, CsvWriter* ranges, CsvWriter* truth);

}  // namespace uwb
