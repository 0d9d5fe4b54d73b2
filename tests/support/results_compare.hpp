#pragma once
/// \file results_compare.hpp
/// Test support: how far two runs' results.h5 and summary.json are apart (restart tests).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "reports/results_file.hpp"
#include "tests/support/subprocess.hpp"

namespace lamiflow::test {

/// The largest relative difference found and where; `mismatch` names a structural difference
/// (frame count, a missing series or field, a size), which no tolerance covers.
struct RunDifference {
  double max_rel = 0.0;
  std::string where;
  std::string mismatch;
  void add(const std::vector<double>& a, const std::vector<double>& b, const std::string& name) {
    if (a.size() != b.size()) {
      if (mismatch.empty()) mismatch = name + ": " + std::to_string(a.size()) + " against " + std::to_string(b.size()) + " values";
      return;
    }
    // Relative to the field's magnitude, so that entries near zero do not count as large.
    double scale = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) scale = std::max({scale, std::abs(a[i]), std::abs(b[i])});
    for (std::size_t i = 0; i < a.size(); ++i) {
      const double d = a[i] == b[i] ? 0.0 : std::abs(a[i] - b[i]) / std::max(scale, 1e-300);
      if (!(d <= max_rel)) {  // NaN counts as a difference as well
        max_rel = std::isnan(d) ? INFINITY : d;
        where = name + "[" + std::to_string(i) + "]";
      }
    }
  }
};

/// Numbers of a flat JSON object by key (summary.json); null as NaN.
inline std::map<std::string, double> json_numbers(const std::string& text) {
  std::map<std::string, double> out;
  const std::regex kv("\"([a-z_]+)\": (-?[0-9.eE+-]+|null|true|false)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), kv); it != std::sregex_iterator(); ++it) {
    const std::string v = (*it)[2];
    out[(*it)[1]] = v == "null" ? NAN : v == "true" ? 1.0 : v == "false" ? 0.0 : std::stod(v);
  }
  return out;
}

/// Every frame (time and fields), every history series and the figures of summary.json of
/// two run folders (wall-time figures left out).
inline RunDifference compare_runs(const std::filesystem::path& a, const std::filesystem::path& b) {
  RunDifference d;
  const reports::ResultsReader ra((a / "results.h5").string()), rb((b / "results.h5").string());
  if (ra.frame_count() != rb.frame_count()) {
    d.mismatch = "frames: " + std::to_string(ra.frame_count()) + " against " + std::to_string(rb.frame_count());
    return d;
  }
  for (int k = 0; k < ra.frame_count(); ++k) {
    d.add({ra.frame_time(k)}, {rb.frame_time(k)}, "frame " + std::to_string(k) + " time");
    for (const char* f : {"positions", "velocities", "orientation", "stress", "pressure", "jacobian", "viscosity",
                          "contact_pressure", "tool_offsets"}) {
      if (ra.has_frame_field(k, f) != rb.has_frame_field(k, f)) d.mismatch = "frame " + std::to_string(k) + " " + f;
      if (ra.has_frame_field(k, f) && rb.has_frame_field(k, f))
        d.add(ra.frame_field(k, f), rb.frame_field(k, f), "frame " + std::to_string(k) + " " + f);
    }
  }
  if (ra.history_names() != rb.history_names()) d.mismatch = "history series differ";
  for (const std::string& n : ra.history_names()) d.add(ra.history(n), rb.history(n), "history " + n);
  if (ra.status() != rb.status()) d.mismatch = "status " + ra.status() + " against " + rb.status();
  if (ra.attribute("steps") != rb.attribute("steps")) d.mismatch = "steps " + ra.attribute("steps") + " against " + rb.attribute("steps");
  const auto ja = json_numbers(read_text(a / "summary.json")), jb = json_numbers(read_text(b / "summary.json"));
  for (const auto& [k, v] : ja) {
    if (k.find("seconds") != std::string::npos || k == "element_cycles_per_s") continue;
    const auto it = jb.find(k);
    if (it == jb.end()) {
      d.mismatch = "summary.json " + k;
      continue;
    }
    if (!(std::isnan(v) && std::isnan(it->second))) d.add({v}, {it->second}, "summary " + k);
  }
  return d;
}

}  // namespace lamiflow::test
