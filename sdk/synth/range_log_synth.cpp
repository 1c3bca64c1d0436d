#include "sdk/synth/range_log_synth.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace uwb {
namespace {

// xoshiro256** seeded by splitmix64; Box-Muller normals. Portable and deterministic.
class Rng {
 public:
  explicit Rng(uint64_t seed) {
    for (auto& w : s_) {
      seed += 0x9E3779B97F4A7C15ull;
      uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      w = z ^ (z >> 31);
    }
  }
  uint64_t Next() {
    const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1).
  double Uniform() { return double(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double a, double b) { return a + (b - a) * Uniform(); }
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0;
    do u = Uniform(); while (u <= 0);
    const double v = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u));
    spare_ = r * std::sin(2 * std::numbers::pi * v);
    has_spare_ = true;
    return r * std::cos(2 * std::numbers::pi * v);
  }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0;
};

std::vector<SynthAnchor> PaperAnchors() {
  return {{"0x02", {0.81, 3.63, 3.01}},
          {"0x03", {0.81, 6.38, 3.01}},
          {"0x04", {6.31, 7.66, 2.83}},
          {"0x05", {6.72, 3.65, 2.64}},
          {"0x06", {2.77, 0.07, 0.91}}};
}

bool Heard(const SynthScenario& s, const std::string& anchor, double t_s) {
  for (const SynthSparseStretch& sp : s.sparse) {
    if (t_s >= sp.start_s && t_s < sp.end_s) {
      return std::find(sp.anchors.begin(), sp.anchors.end(), anchor) != sp.anchors.end();
    }
  }
  return true;
}

const SynthWallStretch* Wall(const SynthScenario& s, const std::string& anchor, double t_s) {
  for (const SynthWallStretch& w : s.walls) {
    if (w.anchor == anchor && t_s >= w.start_s && t_s < w.end_s) return &w;
  }
  return nullptr;
}

}  // namespace

SynthScenario PaperRoomScenario() {
  SynthScenario s;
  s.anchors = PaperAnchors();
  s.tags = 1;
  s.duration_s = 60;
  s.rate_hz = 10;
  s.range_sigma_m = 0.05;
  s.dropout_probability = 0.02;
  s.nlos_probability = 0.02;
  s.outlier_probability = 0.005;
  s.walls = {{20.0, 30.0, "0x05", 0.45, 9.0}};
  s.sparse = {{40.0, 46.0, {"0x02", "0x03"}}};
  s.seed = 20240501;
  return s;
}

SynthScenario BenchScenario(int tags, double duration_s) {
  SynthScenario s;
  s.anchors = PaperAnchors();
  s.tags = tags;
  s.duration_s = duration_s;
  s.rate_hz = 10;
  s.nlos_probability = 0.03;
  s.outlier_probability = 0.01;
  s.dropout_probability = 0.02;
  s.seed = 7;
  return s;
}

std::string SynthTagId(int tag) { return "tag" + std::to_string(tag); }

Eigen::Vector3d SynthTagPosition(const SynthScenario& s, int tag, double t_s) {
  const double scale = 1.0 - 0.08 * tag;
  const double phase = 2 * std::numbers::pi * tag / std::max(1, s.tags);
  const double a = 2 * std::numbers::pi * t_s / s.loop_period_s + phase;
  return {s.loop_center.x() + scale * s.loop_radius_m.x() * std::cos(a),
          s.loop_center.y() + scale * s.loop_radius_m.y() * std::sin(a), s.tag_height_m};
}

void WriteSynthAnchors(const SynthScenario& s, CsvWriter* out) {
  for (const char* h : {"id", "x", "y", "z"}) out->Text(h);
  out->EndRow();
  for (const SynthAnchor& a : s.anchors) {
    out->Text(a.id);
    out->Fixed(a.position.x(), 3);
    out->Fixed(a.position.y(), 3);
    out->Fixed(a.position.z(), 3);
    out->EndRow();
  }
}

uint64_t WriteSynthRanges(const SynthScenario& s, CsvWriter* ranges, CsvWriter* truth) {
  Rng rng(s.seed);
  ranges->Text("t_ns");
  ranges->Text("tag");
  ranges->Text("anchor");
  ranges->Text("range_m");
  if (s.with_power) {
    ranges->Text("rx_dbm");
    ranges->Text("fp_dbm");
  }
  ranges->EndRow();
  if (truth != nullptr) {
    for (const char* h : {"t_ns", "tag", "x", "y", "z"}) truth->Text(h);
    truth->EndRow();
  }
  std::vector<std::string> tag_ids;
  for (int i = 0; i < s.tags; ++i) tag_ids.push_back(SynthTagId(i));

  uint64_t rows = 0;
  const int64_t rounds = static_cast<int64_t>(std::floor(s.duration_s * s.rate_hz));
  const int64_t period_ns = static_cast<int64_t>(std::llround(1e9 / s.rate_hz));
  for (int64_t k = 0; k < rounds; ++k) {
    for (int tag = 0; tag < s.tags; ++tag) {
      const int64_t t_ns = s.start_t_ns + k * period_ns + int64_t{tag} * 1'000'000;
      const double t_s = double(t_ns - s.start_t_ns) * 1e-9;
      const Eigen::Vector3d p = SynthTagPosition(s, tag, t_s);
      if (truth != nullptr) {
        truth->Int(t_ns);
        truth->Text(tag_ids[static_cast<size_t>(tag)]);
        truth->Fixed(p.x(), 4);
        truth->Fixed(p.y(), 4);
        truth->Fixed(p.z(), 4);
        truth->EndRow();
      }
      for (const SynthAnchor& a : s.anchors) {
        // Draw every random number every time so that the schedule does not shift the noise.
        const double u_drop = rng.Uniform();
        const double u_nlos = rng.Uniform();
        const double u_out = rng.Uniform();
        const double noise = rng.Normal();
        const double nlos_bias = rng.Uniform(s.nlos_bias_min_m, s.nlos_bias_max_m);
        const double outlier = rng.Uniform(s.outlier_min_m, s.outlier_max_m);
        const double n_rx = rng.Normal();
        const double n_gap = rng.Normal();
        if (!Heard(s, a.id, t_s) || u_drop < s.dropout_probability) continue;

        const double d = (p - a.position).norm();
        double range = d + s.range_sigma_m * noise;
        double gap_db = 2.0 + 0.7 * std::fabs(n_gap);  // LOS: first path carries most energy
        double extra_loss_db = 0;
        if (const SynthWallStretch* w = Wall(s, a.id, t_s)) {
          range += w->bias_m;
          gap_db = w->power_gap_db + 1.0 * n_gap;
          extra_loss_db = 5;
        } else if (u_nlos < s.nlos_probability) {
          range += nlos_bias;
          gap_db = 8.0 + 10.0 * (nlos_bias - s.nlos_bias_min_m) /
                             std::max(1e-9, s.nlos_bias_max_m - s.nlos_bias_min_m) + n_gap;
          extra_loss_db = 6;
        } else if (u_out < s.outlier_probability) {
          range += outlier;
        }
        const double rx = -60.0 - 20.0 * std::log10(std::max(d, 0.3)) - extra_loss_db + 1.0 * n_rx;
        ranges->Int(t_ns);
        ranges->Text(tag_ids[static_cast<size_t>(tag)]);
        ranges->Text(a.id);
        ranges->Fixed(range, 3);
        if (s.with_power) {
          ranges->Fixed(rx, 1);
          ranges->Fixed(rx - std::max(0.0, gap_db), 1);
        }
        ranges->EndRow();
        ++rows;
      }
    }
  }
  return rows;
}

}  // namespace uwb
