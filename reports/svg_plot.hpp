#pragma once
/// \file svg_plot.hpp
/// Minimal line plots as standalone SVG files (no rendering library, no display): the plots
/// of the characterization tools (stress-strain, strain rate, tracked strain, kappa history).
#include <string>
#include <vector>

namespace lamiflow::reports {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
  bool markers = false;  ///< points instead of a polyline
  bool dashed = false;
};

struct Plot {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  std::vector<double> x_marks;  ///< vertical dashed lines (e.g. the plateau window)
};

/// The plot as SVG text (800 x 500 px, axes with ticks, legend).
std::string plot_svg(const Plot& p);

/// Writes plot_svg(p) to path; std::runtime_error when the file cannot be written.
void write_plot(const Plot& p, const std::string& path);

}  // namespace lamiflow::reports
