// Power-dependent range bias of DW-series receivers, and its correction.
//
// The leading-edge detector fires later on weak signals and earlier on strong ones, so the measured
// range depends on the received power. The table is the DW1000 application note APS011 ("Sources of
// error in DW1000 based two-way ranging schemes") curve for PRF 64 MHz as reproduced in
// shared/reference/dw3000-facts.md: +8 cm at -93 dBm, 0 at -77 dBm, -11 cm at -61 dBm. It is a DW1000
// characterisation (none was found for the DW3000); between the points the bias is interpolated
// linearly in dBm, outside them it is clamped to the end values. Pure functions, thread-safe.
#pragma once

namespace uwb {

// Expected range bias at received power `rx_dbm` (the received level of the frame, dBm), metres,
// defined as measured minus true range. Non-finite input gives 0 (no correction).
double PowerRangeBiasM(double rx_dbm);

// range_m - PowerRangeBiasM(rx_dbm), metres.
double CorrectRangeForPower(double range_m, double rx_dbm);

}  // namespace uwb
