#include "daemon/calibration/range_pairs.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include "core/ranging/range_bias.h"

namespace uwb::calibration {

std::string BoardName(BoardId id) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "board 0x%016" PRIx64, id);
  return buf;
}

std::string FlagNames(uint32_t flags) {
  static constexpr std::pair<uint32_t, const char*> kNames[] = {
      {kFlagNoData, "no_data"},
      {kFlagNoPosition, "no_position"},
      {kFlagSuspectPosition, "suspect_position"},
      {kFlagRejectedPairs, "rejected_pairs"},
      {kFlagLowConfidence, "low_confidence"},
      {kFlagFewPairs, "few_pairs"},
      {kFlagNoPowerCorrection, "no_power_correction"},
      {kFlagFixed, "fixed"},
  };
  std::string out;
  for (const auto& [bit, name] : kNames) {
    if ((flags & bit) == 0) continue;
    if (!out.empty()) out += ',';
    out += name;
  }
  return out;
}

namespace {

struct Accepted {
  double range_m;
  double bias_m;
  uint32_t rounds;
  bool has_power;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string SampleName(size_t index, BoardId a, BoardId b) {
  return "sample " + std::to_string(index) + " (" + BoardName(a) + " - " + BoardName(b) + ")";
}

}  // namespace

PairSet PoolPairs(const std::vector<RangeSample>& samples, const PairOptions& options) {
  PairSet out;
  std::map<std::pair<BoardId, BoardId>, std::vector<Accepted>> by_pair;
  for (size_t i = 0; i < samples.size(); ++i) {
    const RangeSample& s = samples[i];
    const char* why = nullptr;
    char buf[96];
    if (s.a == s.b) {
      why = "a board ranged with itself";
    } else if (!std::isfinite(s.range_m)) {
      why = std::isnan(s.range_m) ? "range is NaN" : "range is infinite";
    } else if (s.range_m < 0) {
      std::snprintf(buf, sizeof buf, "negative range %.3f m", s.range_m);
      why = buf;
    } else if (s.range_m > options.max_range_m) {
      std::snprintf(buf, sizeof buf, "range %.1f m above the %.1f m limit", s.range_m, options.max_range_m);
      why = buf;
    } else if (s.rounds == 0) {
      why = "rounds is 0";
    } else if (!std::isnan(s.rx_dbm) && !std::isfinite(s.rx_dbm)) {
      why = "rx power is infinite";
    }
    if (why != nullptr) {
      out.rejected.push_back({i, s.a, s.b, SampleName(i, s.a, s.b) + ": " + why});
      continue;
    }
    const bool has_power = std::isfinite(s.rx_dbm);
    const double bias = (options.correct_power_bias && has_power) ? PowerRangeBiasM(s.rx_dbm) : 0.0;
    by_pair[{std::min(s.a, s.b), std::max(s.a, s.b)}].push_back({s.range_m - bias, bias, s.rounds, has_power});
  }

  for (auto& [key, list] : by_pair) {
    std::vector<double> values;
    values.reserve(list.size());
    for (const Accepted& x : list) values.push_back(x.range_m);
    const double median = Median(values);
    std::vector<double> dev;
    dev.reserve(values.size());
    for (double v : values) dev.push_back(std::fabs(v - median));
    const double mad = Median(dev);
    const double gate = std::max(options.outlier_mads * 1.4826 * mad, options.outlier_floor_m);

    PairMeasurement m;
    m.a = key.first;
    m.b = key.second;
    double sum_w = 0, sum = 0, sum_bias = 0;
    for (const Accepted& x : list) {
      if (std::fabs(x.range_m - median) > gate) {
        ++m.glitches;
        continue;
      }
      ++m.samples;
      m.rounds += x.rounds;
      if (!x.has_power) ++m.without_power;
      sum_w += x.rounds;
      sum += x.rounds * x.range_m;
      sum_bias += x.rounds * x.bias_m;
    }
    m.range_m = sum / sum_w;
    m.power_bias_m = sum_bias / sum_w;
    double ss = 0;
    for (const Accepted& x : list) {
      if (std::fabs(x.range_m - median) > gate) continue;
      ss += x.rounds * (x.range_m - m.range_m) * (x.range_m - m.range_m);
    }
    // Weighted sample variance of one round (rounds = 1 everywhere: the usual unbiased estimate).
    m.spread_m = m.samples > 1 ? std::sqrt(ss / (sum_w * (m.samples - 1) / m.samples)) : 0.0;
    const double one = m.samples >= options.min_samples_for_spread ? m.spread_m : options.default_range_sigma_m;
    m.sigma_m = std::sqrt(one * one / sum_w + options.model_sigma_m * options.model_sigma_m);
    out.pairs.push_back(m);
  }
  return out;
}

}  // namespace uwb::calibration
