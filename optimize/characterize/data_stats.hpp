#pragma once
/// \file data_stats.hpp
/// Small statistics shared by the characterization tools.
#include <cmath>
#include <cstddef>
#include <vector>

namespace lamiflow::characterize {

inline double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (const double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

/// Sample standard deviation (n - 1); 0 for fewer than two values.
inline double sample_std(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean(v);
  double s = 0.0;
  for (const double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

/// Least-squares line y = a + b x through the points (x[i], y[i]) for i in idx.
struct LineFit {
  double intercept = 0.0, slope = 0.0;
  double slope_std_error = 0.0;  ///< standard error of the slope (0 for two points)
  std::size_t n = 0;
};

inline LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<std::size_t>& idx) {
  LineFit f;
  f.n = idx.size();
  if (f.n < 2) return f;
  double mx = 0.0, my = 0.0;
  for (const std::size_t i : idx) {
    mx += x[i];
    my += y[i];
  }
  mx /= static_cast<double>(f.n);
  my /= static_cast<double>(f.n);
  double sxx = 0.0, sxy = 0.0;
  for (const std::size_t i : idx) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  if (!(sxx > 0.0)) return f;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  if (f.n > 2) {
    double sr = 0.0;
    for (const std::size_t i : idx) {
      const double r = y[i] - f.intercept - f.slope * x[i];
      sr += r * r;
    }
    f.slope_std_error = std::sqrt(sr / static_cast<double>(f.n - 2) / sxx);
  }
  return f;
}

}  // namespace lamiflow::characterize
