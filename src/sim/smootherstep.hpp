#pragma once
/// @file smootherstep.hpp
/// Internal to liod_sim: the quintic smoothstep used by speed profiles and agents' motion.

#include <algorithm>

namespace liod::sim::detail {

/// Quintic smoothstep S(x) = 10x^3 - 15x^4 + 6x^5 on [0, 1] (clamped): zero first and second
/// derivatives at both ends. S'(1/2) = 15/8 is its peak slope.
inline double smootherstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}
inline double smootherstep_slope(double x) {
  if (x <= 0.0 || x >= 1.0) return 0.0;
  return 30.0 * x * x * (1.0 - x) * (1.0 - x);
}
/// Integral of S from 0 to x, for x in [0, 1].
inline double smootherstep_integral(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * x * (2.5 + x * (-3.0 + x));
}
inline constexpr double kSmootherstepPeakSlope = 1.875;

}  // namespace liod::sim::detail
