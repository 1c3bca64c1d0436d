// Tests of mcu_core_tests that do not apply to the MCU build, each with why. The host builds run
// them (core_estimation_unit_test).
#include <gtest/gtest.h>

namespace testing::internal {

const Excluded kExcluded[] = {
    {"MotionModel.DecayingVelocityMatchesNumericIntegral",
     "checks f_vv and f_pv to 1e-12, double precision; the MCU build's Scalar is float (error ~4e-8)"},
    {nullptr, nullptr},
};

}  // namespace testing::internal
