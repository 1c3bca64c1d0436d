// Tests of mcu_core_tests that do not apply to the MCU build, each with why. The host builds run
// them (core_estimation_unit_test).
#include <gtest/gtest.h>

namespace testing::internal {

const Excluded kExcluded[] = {
    {"MotionModel.DecayingVelocityMatchesNumericIntegral",
     "checks f_vv and f_pv to 1e-12 and q_pp to 1e-6 relative, double precision; the MCU build's "
     "Scalar is float (f_vv off by ~3e-8, q_pp by 2.5e-5 at dt = 0.11 s)"},
    {nullptr, nullptr},
};

}  // namespace testing::internal
