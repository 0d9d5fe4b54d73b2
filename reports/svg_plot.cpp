#include "reports/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "reports/html_report.hpp"

namespace lamiflow::reports {

namespace {


/// "Nice" tick step for a range (1, 2 or 5 times a power of ten, about 6 ticks).
double tick_step(double span) {
  if (!(span > 0.0)) return 1.0;
  const double raw = span / 6.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * p) return m * p;
  return 10.0 * p;
}

const char* COLORS[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};

}  // namespace

std::string plot_svg(const Plot& p) {
  const double W = 800, H = 500, L = 80, R = 200, T = 40, B = 60;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& s : p.series)
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  for (const double m : p.x_marks) {
    x0 = std::min(x0, m);
    x1 = std::max(x1, m);
  }
  if (x0 > x1) x0 = 0, x1 = 1;
  if (y0 > y1) y0 = 0, y1 = 1;
  if (y0 > 0.0 && y0 < 0.5 * y1) y0 = 0.0;  // show the origin when it is close
  if (x1 - x0 <= 0.0) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 <= 0.0) y0 -= 0.5 * std::max(1e-12, std::abs(y0)), y1 += 0.5 * std::max(1e-12, std::abs(y1));
  const double dx = tick_step(x1 - x0), dy = tick_step(y1 - y0);
  x0 = std::floor(x0 / dx) * dx;
  x1 = std::ceil(x1 / dx) * dx;
  y0 = std::floor(y0 / dy) * dy;
  y1 = std::ceil(y1 / dy) * dy;
  const auto px = [&](double x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
  const auto py = [&](double y) { return H - B - (y - y0) / (y1 - y0) * (H - T - B); };
  std::string o = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      W, H, W, H);
  o += fmt::format("<text x=\"{}\" y=\"22\" font-size=\"15\" text-anchor=\"middle\">{}</text>\n", (L + W - R) / 2,
                   reports::html_escape(p.title));
  o += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n", L, T,
                   W - L - R, H - T - B);
  for (double x = x0; x <= x1 + 1e-9 * dx; x += dx) {
    o += fmt::format("<line x1=\"{0:.2f}\" y1=\"{1}\" x2=\"{0:.2f}\" y2=\"{2}\" stroke=\"#ddd\"/>", px(x), T, H - B);
    o += fmt::format("<text x=\"{:.2f}\" y=\"{}\" text-anchor=\"middle\">{:.6g}</text>\n", px(x), H - B + 16,
                     std::abs(x) < 1e-12 * dx ? 0.0 : x);
  }
  for (double y = y0; y <= y1 + 1e-9 * dy; y += dy) {
    o += fmt::format("<line x1=\"{0}\" y1=\"{1:.2f}\" x2=\"{2}\" y2=\"{1:.2f}\" stroke=\"#ddd\"/>", L, py(y), W - R);
    o += fmt::format("<text x=\"{}\" y=\"{:.2f}\" text-anchor=\"end\">{:.6g}</text>\n", L - 6, py(y) + 4,
                     std::abs(y) < 1e-12 * dy ? 0.0 : y);
  }
  o += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", (L + W - R) / 2, H - 18,
                   reports::html_escape(p.x_label));
  o += fmt::format("<text x=\"18\" y=\"{0}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {0})\">{1}</text>\n",
                   (T + H - B) / 2, reports::html_escape(p.y_label));
  for (const double m : p.x_marks)
    o += fmt::format("<line x1=\"{0:.2f}\" y1=\"{1}\" x2=\"{0:.2f}\" y2=\"{2}\" stroke=\"#e75480\" "
                     "stroke-dasharray=\"6 4\"/>\n",
                     px(m), T, H - B);
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    const auto& s = p.series[k];
    const char* c = COLORS[k % 8];
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (s.markers) {
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          o += fmt::format("<circle cx=\"{:.2f}\" cy=\"{:.2f}\" r=\"2.5\" fill=\"{}\"/>", px(s.x[i]), py(s.y[i]), c);
      o += "\n";
    } else {
      o += fmt::format("<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"{} points=\"", c,
                       s.dashed ? " stroke-dasharray=\"5 3\"" : "");
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) o += fmt::format("{:.2f},{:.2f} ", px(s.x[i]), py(s.y[i]));
      o += "\"/>\n";
    }
    const double ly = T + 10 + 18 * static_cast<double>(k);
    o += fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"2\"/>", W - R + 12, ly,
                     W - R + 32, ly, c);
    o += fmt::format("<text x=\"{}\" y=\"{}\">{}</text>\n", W - R + 38, ly + 4, reports::html_escape(s.label));
  }
  o += "</svg>\n";
  return o;
}

void write_plot(const Plot& p, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write the plot", path));
  out << plot_svg(p);
}

}  // namespace lamiflow::reports
