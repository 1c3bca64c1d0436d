#include "core/ranging/rx_power.h"

#include <cmath>

namespace uwb {
namespace {

Status CheckCommon(const RxDiagnostics& d) {
  if (d.preamble_acc_count == 0) {
    return Status(StatusCode::kInvalidArgument, "rx_power: preamble accumulation count N is 0");
  }
  if (d.dgc_decision > 7) {
    return Status(StatusCode::kInvalidArgument, "rx_power: DGC decision above 7");
  }
  return Status::Ok();
}

double NSquared(const RxDiagnostics& d) {
  const double n = static_cast<double>(d.preamble_acc_count);
  return n * n;
}

double DgcGainDb(const RxDiagnostics& d) { return 6.0 * static_cast<double>(d.dgc_decision); }

}  // namespace

double RxLevelConstantDb(Prf prf) { return prf == Prf::k64MHz ? 121.7 : 113.8; }

Result<double> FirstPathLevelDbm(const RxDiagnostics& d) {
  const Status s = CheckCommon(d);
  if (!s.ok()) return s;
  const double f1 = static_cast<double>(d.fp_ampl1_raw) / 4.0;
  const double f2 = static_cast<double>(d.fp_ampl2_raw) / 4.0;
  const double f3 = static_cast<double>(d.fp_ampl3_raw) / 4.0;
  const double energy = f1 * f1 + f2 * f2 + f3 * f3;
  if (energy <= 0.0) {
    return Status(StatusCode::kInvalidArgument, "rx_power: first-path amplitudes are all 0");
  }
  return 10.0 * std::log10(energy / NSquared(d)) - RxLevelConstantDb(d.prf) + DgcGainDb(d);
}

Result<double> ReceivedLevelDbm(const RxDiagnostics& d) {
  const Status s = CheckCommon(d);
  if (!s.ok()) return s;
  if (d.cir_power == 0) {
    return Status(StatusCode::kInvalidArgument, "rx_power: CIR power C is 0");
  }
  const double k = d.c0_silicon ? 2097152.0 : 131072.0;  // 2^21 or 2^17
  const double c = static_cast<double>(d.cir_power);
  return 10.0 * std::log10(c * k / NSquared(d)) - RxLevelConstantDb(d.prf) + DgcGainDb(d);
}

Result<double> ReceivedMinusFirstPathDb(const RxDiagnostics& d) {
  const Result<double> rx = ReceivedLevelDbm(d);
  if (!rx.ok()) return rx.status();
  const Result<double> fp = FirstPathLevelDbm(d);
  if (!fp.ok()) return fp.status();
  return *rx - *fp;
}

}  // namespace uwb
