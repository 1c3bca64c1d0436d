#include "daemon/calibration/calibration_synth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/ranging/range_bias.h"
#include "core/time/device_time.h"

namespace uwb::calibration {

double SynthRxDbm(double distance_m, const SynthOptions& o) {
  return o.tx_power_dbm - o.path_loss_1m_db - 10.0 * o.path_loss_exponent * std::log10(std::max(distance_m, 0.1));
}

std::vector<RangeSample> SynthesizeRanges(const std::vector<SynthBoard>& boards, const SynthOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<RangeSample> out;
  for (size_t i = 0; i < boards.size(); ++i) {
    for (size_t j = i + 1; j < boards.size(); ++j) {
      const double dist = (boards[i].position_m - boards[j].position_m).norm();
      const double mean_rx = SynthRxDbm(dist, o);
      if (mean_rx < o.min_rx_dbm) continue;
      const double noise = o.noise_min_m + (o.noise_max_m - o.noise_min_m) * uniform(rng);
      double nlos = 0;
      for (const auto& [a, b] : o.nlos_pairs) {
        if ((a == boards[i].id && b == boards[j].id) || (a == boards[j].id && b == boards[i].id)) nlos = o.nlos_bias_m;
      }
      for (int r = 0; r < o.rounds; ++r) {
        const double rx = mean_rx + o.fading_db * unit(rng);
        RangeSample s;
        s.a = boards[i].id;
        s.b = boards[j].id;
        s.range_m = dist + 0.5 * kMetresPerDeviceTick * (boards[i].delay_error_ticks + boards[j].delay_error_ticks) +
                    (o.power_bias ? PowerRangeBiasM(rx) : 0.0) + noise * unit(rng) + nlos;
        s.rx_dbm = o.report_power ? rx + o.diag_noise_db * unit(rng) : std::numeric_limits<double>::quiet_NaN();
        out.push_back(s);
      }
    }
  }
  return out;
}

}  // namespace uwb::calibration
