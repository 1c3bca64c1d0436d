// AnchorErrorModel: what the tracker learns about one anchor's ranges while it runs.
//
// - bias_m: the anchor's range bias (metres, subtracted from its ranges), learnt from the post-fit
//   residuals of an over-determined track: bias += a (residual) with a = dt / bias_learn_s, pulled
//   towards 0 by dt / bias_prior_s (the prior), kept within [bias_min_m, bias_max_m]. The tracker
//   learns only while the tag moves (at one place a residual does not tell bias from geometry).
// - noise_scale2: the mean squared normalised innovation of its ranges (an exponential average over
//   noise_adapt_s, each sample capped at 9 so one outlier cannot inflate it), clamped to
//   [1, noise_max_scale^2]; the tracker multiplies the anchor's range variance by it.
// - range_avg_m: an exponential average of its ranges over still_time_s / 2: the lag of a range
//   behind it is the range-rate evidence of the StillDetector.
// Plain value, no heap; not thread-safe. Times in the tracker's ns base.
#pragma once

#include <cstdint>

#include "core/common/scalar.h"
#include "core/estimation/filter_settings.h"

namespace uwb {

struct AnchorErrorModel {
  Scalar bias_m = 0;
  Scalar noise_scale2 = 1;
  Scalar range_avg_m = 0;
  bool have_avg = false;

  // Feeds the range average; returns (range - average)^2 normalised by its variance under "still"
  // for a range of sigma `sigma_m` taken `interval_s` after the previous one, or -1 when there is no
  // usable average (first range, or a gap longer than 2 still_time_s).
  Scalar RangeRateStatistic(Scalar range_m, Scalar sigma_m, Scalar interval_s, const FilterSettings& s) {
    const Scalar tau = s.still_time_s / 2;
    if (!have_avg || interval_s > 4 * tau) {
      range_avg_m = range_m;
      have_avg = true;
      return -1;
    }
    const Scalar a = interval_s / (tau + interval_s);
    const Scalar d = range_m - range_avg_m;
    range_avg_m += a * d;
    // var(range - average) = sigma^2 (1 + a / (2 - a)) for independent noise on a still tag.
    return d * d / (sigma_m * sigma_m * (1 + a / (2 - a)));
  }

  // Variance multiplier for ranges `interval_s` apart (>= 1): correlation_time_s / interval.
  static Scalar CorrelationInflation(Scalar interval_s, const FilterSettings& s) {
    if (!(s.correlation_time_s > 0)) return 1;
    const Scalar f = s.correlation_time_s / (interval_s > Scalar(1e-4) ? interval_s : Scalar(1e-4));
    return f > 1 ? f : Scalar(1);
  }
  void LearnBias(Scalar residual_m, Scalar dt_s, const FilterSettings& s) {
    if (!(s.bias_learn_s > 0)) return;
    const Scalar a = dt_s / (s.bias_learn_s + dt_s);
    const Scalar pull = dt_s / (s.bias_prior_s + dt_s);
    bias_m += a * residual_m - pull * bias_m;
    bias_m = bias_m < s.bias_min_m ? s.bias_min_m : (bias_m > s.bias_max_m ? s.bias_max_m : bias_m);
  }
  void AdaptNoise(Scalar normalised_innovation2, Scalar dt_s, const FilterSettings& s) {
    if (!(s.noise_adapt_s > 0)) return;
    const Scalar sample = normalised_innovation2 < 9 ? normalised_innovation2 : Scalar(9);
    const Scalar a = dt_s / (s.noise_adapt_s + dt_s);
    // The innovations were normalised with the current scale: the sample estimates the ratio.
    noise_scale2 *= 1 + a * (sample - 1);
    const Scalar hi = s.noise_max_scale * s.noise_max_scale;
    noise_scale2 = noise_scale2 < 1 ? Scalar(1) : (noise_scale2 > hi ? hi : noise_scale2);
  }
};

// StillDetector: is the tag standing still? Two pieces of evidence, each an exponential average
// over still_time_s of samples capped at 16:
//   rate: the range-rate statistic of every anchor (AnchorErrorModel::RangeRateStatistic), about 1
//         for a still tag, large when ranges move;
//   nis:  the squared normalised innovation of every range, about 1 while the model fits.
// Still once rate stayed below still_enter_rate (and nis below still_exit_nis) for still_time_s;
// moving again as soon as either exceeds still_exit_nis.
inline constexpr Scalar kStillEnterRate = Scalar(1.8);

struct StillDetector {
  bool still = false;
  bool slow = false;
  int64_t slow_since_ns = 0;
  Scalar nis = 1;
  Scalar rate = 4;  // starts "unknown, moving"

  void Clear() { *this = StillDetector{}; }
  // One processed range: its squared normalised innovation and the interval since the previous one.
  void OnInnovation(Scalar r2, Scalar dt_s, const FilterSettings& s) {
    const Scalar a = dt_s / (s.still_time_s + dt_s);
    nis += a * ((r2 < 16 ? r2 : Scalar(16)) - nis);
  }
  void OnRangeRate(Scalar statistic, Scalar dt_s, const FilterSettings& s) {
    if (statistic < 0) return;
    const Scalar a = dt_s / (s.still_time_s + dt_s);
    rate += a * ((statistic < 16 ? statistic : Scalar(16)) - rate);
  }
  // Returns true when `still` changed.
  bool Evaluate(int64_t t_ns, const FilterSettings& s) {
    const bool was = still;
    if (still) {
      if (nis > s.still_exit_nis || rate > s.still_exit_nis) {
        still = false;
        slow = false;
      }
    } else if (rate < kStillEnterRate && nis < s.still_exit_nis) {
      if (!slow) {
        slow = true;
        slow_since_ns = t_ns;
      } else if (static_cast<double>(t_ns - slow_since_ns) * 1e-9 >= static_cast<double>(s.still_time_s)) {
        still = true;
      }
    } else {
      slow = false;
    }
    return still != was;
  }
};

}  // namespace uwb
