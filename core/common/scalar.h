// Scalar type and fixed-size linear algebra types of core/.
//
// The scalar is chosen per build: float on a board (UWB_SCALAR_FLOAT=1, see UWB_MCU_FLAGS in
// cmake/UwbWarnings.cmake), double on the gateway and in tools. Code that needs more precision than a
// float gives (40-bit timestamps, products of tick intervals) uses int64_t and double explicitly,
// whatever the build; everything else uses Scalar.
#pragma once

#include <Eigen/Core>

namespace uwb {

#if defined(UWB_SCALAR_FLOAT) && UWB_SCALAR_FLOAT
using Scalar = float;
#else
using Scalar = double;
#endif

using Vector2 = Eigen::Matrix<Scalar, 2, 1>;
using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
using Matrix2 = Eigen::Matrix<Scalar, 2, 2>;
using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;

// Speed of light in vacuum, m/s (exact by definition of the metre).
inline constexpr double kSpeedOfLight = 299792458.0;

}  // namespace uwb
