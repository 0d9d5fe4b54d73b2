#pragma once
/// \file interp.hpp
/// Piecewise-linear interpolation, written once: time functions, press schedules, histories
/// read back at other times or gaps, model curves compared on measured samples.
#include <algorithm>
#include <cstddef>
#include <span>

namespace lamiflow {

/// The point a share w of the way from a to b, as (1 - w) a + w b: exact at both ends
/// (w = 0 gives a, w = 1 gives b), which the form a + w (b - a) is not.
constexpr double lerp_weighted(double a, double b, double w) { return (1.0 - w) * a + w * b; }

/// Value at x of the piecewise-linear function through (xs[i], ys[i]), xs strictly increasing
/// and as long as ys (not empty); constant beyond the ends.
inline double interp_linear(std::span<const double> xs, std::span<const double> ys, double x) {
  if (x <= xs.front()) return ys.front();
  if (x >= xs.back()) return ys.back();
  const auto it = std::upper_bound(xs.begin(), xs.end(), x);
  const std::size_t i = static_cast<std::size_t>(it - xs.begin());
  const double w = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
  return lerp_weighted(ys[i - 1], ys[i], w);
}

}  // namespace lamiflow
