#include "core/ranging/range_bias.h"

#include <cmath>
#include <cstddef>

namespace uwb {
namespace {

struct BiasPoint {
  double rx_dbm;
  double bias_m;
};

// APS011 PRF64 (DW1000), ascending power. See range_bias.h for the origin.
constexpr BiasPoint kBiasTable[] = {
    {-93.0, 0.08},
    {-77.0, 0.00},
    {-61.0, -0.11},
};
constexpr size_t kBiasTableSize = sizeof(kBiasTable) / sizeof(kBiasTable[0]);

}  // namespace

double PowerRangeBiasM(double rx_dbm) {
  if (!std::isfinite(rx_dbm)) return 0.0;
  if (rx_dbm <= kBiasTable[0].rx_dbm) return kBiasTable[0].bias_m;
  for (size_t i = 1; i < kBiasTableSize; ++i) {
    const BiasPoint& lo = kBiasTable[i - 1];
    const BiasPoint& hi = kBiasTable[i];
    if (rx_dbm <= hi.rx_dbm) {
      const double t = (rx_dbm - lo.rx_dbm) / (hi.rx_dbm - lo.rx_dbm);
      return lo.bias_m + t * (hi.bias_m - lo.bias_m);
    }
  }
  return kBiasTable[kBiasTableSize - 1].bias_m;
}

double CorrectRangeForPower(double range_m, double rx_dbm) {
  return range_m - PowerRangeBiasM(rx_dbm);
}

}  // namespace uwb
