#include "reports/html_report.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "reports/results_file.hpp"

namespace lamiflow::reports {
namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

}  // namespace

void write_report(const std::string& run_dir) {
  namespace fs = std::filesystem;
  const fs::path h5 = fs::path(run_dir) / "results.h5";
  ResultsReader r(h5.string());
  const fs::path out = fs::path(run_dir) / "report";
  fs::create_directories(out);
  const auto names = r.history_names();
  // history.csv: every history series, one row per sample.
  {
    std::ofstream csv(out / "history.csv");
    std::vector<std::vector<double>> cols;
    std::size_t rows = 0;
    for (std::size_t i = 0; i < names.size(); ++i) {
      csv << (i ? "," : "") << names[i];
      cols.push_back(r.history(names[i]));
      rows = std::max(rows, cols.back().size());
    }
    csv << "\n";
    for (std::size_t k = 0; k < rows; ++k) {
      for (std::size_t i = 0; i < cols.size(); ++i)
        csv << (i ? "," : "") << (k < cols[i].size() ? fmt::format("{:.9g}", cols[i][k]) : "");
      csv << "\n";
    }
  }
  const auto last = [&](const std::string& n) {
    if (std::find(names.begin(), names.end(), n) == names.end()) return std::nan("");
    const auto v = r.history(n);
    return v.empty() ? std::nan("") : v.back();
  };
  const auto maxabs = [&](const std::string& n) {
    if (std::find(names.begin(), names.end(), n) == names.end()) return std::nan("");
    double m = 0.0;
    for (double x : r.history(n)) m = std::max(m, std::abs(x));
    return m;
  };
  const std::size_t n_nodes = r.mesh_nodes().size() / 3;
  const std::size_t n_elem = r.mesh_hexahedra().size() / 8;
  const double wext = last("external_work");
  std::string rows;
  const auto row = [&](const std::string& k, const std::string& v) {
    rows += fmt::format("<tr><th>{}</th><td>{}</td></tr>\n", esc(k), esc(v));
  };
  row("Title", r.attribute("title"));
  row("Elements / nodes", fmt::format("{} / {}", n_elem, n_nodes));
  row("Frames", std::to_string(r.frame_count()));
  row("Simulated time", fmt::format("{:.6g} s", last("time")));
  row("Steps", r.attribute("steps"));
  row("Wall time", r.attribute("wall_seconds") + " s");
  row("Added mass (mass scaling)", fmt::format("{:.4g} x physical mass", last("added_mass_ratio")));
  row("External work", fmt::format("{:.6g} mJ", wext));
  row("Energy balance error", fmt::format("{:.3g} % of the external work", 100.0 * std::abs(last("energy_error")) / std::max(std::abs(wext), 1e-300)));
  row("Max volume error |J - 1|", fmt::format("{:.3g}", maxabs("max_volume_error")));
  if (!std::isnan(last("press_force"))) {
    row("Final gap", fmt::format("{:.6g} mm", last("gap")));
    row("Maximum press force", fmt::format("{:.6g} N", maxabs("press_force")));
  }
  std::string status = r.has_failure() ? "FAILED: " + r.failure().message : "completed";
  std::ofstream html(out / "index.html");
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>lamiflow report: "
       << esc(r.attribute("title")) << "</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:60em}"
       << "table{border-collapse:collapse}th,td{border:1px solid #ccc;padding:4px 8px;text-align:left}"
       << "pre{background:#f4f4f4;padding:1em;overflow:auto}</style></head><body>\n"
       << "<h1>" << esc(r.attribute("title")) << "</h1>\n<p>Status: <b>" << esc(status) << "</b></p>\n"
       << "<h2>Run statistics</h2>\n<table>\n" << rows << "</table>\n"
       << "<p>History series (all samples): <a href=\"history.csv\">history.csv</a>. Results: "
       << "<code>results.h5</code> (layout in the README).</p>\n"
       << "<h2>Resolved case</h2>\n<pre>" << esc(r.attribute("resolved_case")) << "</pre>\n</body></html>\n";
}

}  // namespace lamiflow::reports
