#include "reports/html_report.hpp"
#include "reports/structural_solve.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "reports/report_templates.hpp"
#include "reports/results_file.hpp"
#include "reports/structural_export.hpp"
#include "reports/view3d.hpp"
#include "reports/vtk_export.hpp"

namespace lamiflow::reports {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }


std::string num(double v, const char* unit = "", int digits = 4) {
  if (std::isnan(v)) return "-";
  return fmt::format("{:.{}g}{}{}", v, digits, *unit ? " " : "", unit);
}

/// Key-value table.
struct Table {
  std::string html = "<table>\n";
  void row(const std::string& k, const std::string& v_html) { html += "<tr><th>" + html_escape(k) + "</th><td>" + v_html + "</td></tr>\n"; }
  std::string done() { return html + "</table>\n"; }
};

std::string figure(const std::string& png, const std::string& caption) {
  return fmt::format("<figure><img src=\"{}\" alt=\"{}\" loading=\"eager\"><figcaption>{}</figcaption></figure>\n", html_escape(png),
                     html_escape(caption), html_escape(caption));
}

/// The quality table of one `lamiflow map` (its OUT.map.json, structural_map.hpp), as HTML.
std::string map_quality_html(const std::string& path) {
  nlohmann::json j;
  try {
    std::ifstream in(path);
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    return "<p class=\"fail\">" + html_escape(path) + ": unreadable (" + html_escape(e.what()) + ")</p>\n";
  }
  const auto g = [&](const nlohmann::json& o, const char* k) { return o.contains(k) && o[k].is_number() ? o[k].get<double>() : NaN; };
  std::string h = fmt::format(
      "<h3>Map onto {} ({} {} elements, frame {}, t = {} s)</h3>\n<p>Covered {} % of the target's volume; {} elements partly "
      "outside the part, {} spanning several molding materials ({} % of the volume); {} material cards, grouping error max {} %, "
      "RMS {} %; {} sample points per direction.</p>\n",
      html_escape(j.value("target", std::string("?"))), j.value("elements", 0), html_escape(j.value("kind", std::string())), j.value("frame", 0),
      num(g(j, "time")), num(100 * g(j, "covered_fraction")), j.value("partial_elements", 0), j.value("mixed_elements", 0),
      num(100 * g(j, "mixed_fraction")), j.value("cards", 0), num(100 * g(j, "grouping_error_max")), num(100 * g(j, "grouping_error_rms")),
      j.value("points_per_direction", 0));
  h += "<table><tr><th>field</th><th>unit</th><th>samples</th><th>source mean</th><th>mapped mean</th><th>source RMS</th>"
       "<th>mapped RMS</th><th>difference RMS</th><th>difference max</th></tr>\n";
  if (j.contains("fields") && j["fields"].is_array())
    for (const auto& f : j["fields"])
      h += fmt::format("<tr><td>{}</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>"
                       "<td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>\n",
                       html_escape(f.value("field", std::string())), html_escape(f.value("unit", std::string())), f.value("samples", 0),
                       num(g(f, "source_mean")), num(g(f, "mapped_mean")), num(g(f, "source_rms")), num(g(f, "mapped_rms")), num(g(f, "diff_rms")),
                       num(g(f, "diff_max")));
  return h + "</table>\n";
}

std::string replace_all(std::string s, const std::string& key, const std::string& value) {
  const std::string k = "{{" + key + "}}";
  for (std::size_t p = s.find(k); p != std::string::npos; p = s.find(k, p + value.size())) s.replace(p, k.size(), value);
  return s;
}

void write_history_csv(const ResultsReader& r, const fs::path& file, std::map<std::string, std::vector<double>>& series) {
  const auto names = r.history_names();
  std::ofstream csv(file);
  std::size_t rows = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    csv << (i ? "," : "") << names[i];
    series[names[i]] = r.history(names[i]);
    rows = std::max(rows, series[names[i]].size());
  }
  csv << "\n";
  std::string line;
  for (std::size_t k = 0; k < rows; ++k) {
    line.clear();
    for (std::size_t i = 0; i < names.size(); ++i) {
      const auto& v = series[names[i]];
      if (i) line += ',';
      if (k < v.size()) line += fmt::format("{:.9g}", v[k]);
    }
    csv << line << "\n";
  }
}

/// report_data.js: the plotted history series, decimated to about 1500 samples.
std::string report_data_js(const std::map<std::string, std::vector<double>>& series) {
  std::string js = "// Written by lamiflow report: history series for the plots (history.csv has every sample).\n"
                   "window.LAMIFLOW_REPORT = {\"series\": {\n";
  const auto t = series.find("time");
  const std::size_t n = t == series.end() ? 0 : t->second.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + 1499) / 1500);
  bool first = true;
  for (const auto& [name, v] : series) {
    const bool wanted = name == "time" || name == "gap" || name == "press_force" || name.rfind("tool_force_", 0) == 0 ||
                        name == "kinetic_energy" || name == "internal_energy" || name == "external_work" ||
                        name == "viscous_dissipation" || name == "hourglass_energy" || name == "dt" ||
                        name == "added_mass_ratio" || name == "energy_error";
    if (!wanted || v.size() != n) continue;
    js += first ? "" : ",\n";
    first = false;
    js += "\"" + name + "\": [";
    for (std::size_t i = 0; i < n; i += stride) {
      const std::size_t k = (i + stride >= n) ? n - 1 : i;
      if (i) js += ',';
      js += std::isfinite(v[k]) ? fmt::format("{:.7g}", v[k]) : std::string("null");
      if (k == n - 1) break;
    }
    js += "]";
  }
  js += "\n}};\n";
  return js;
}

std::string status_cell(CheckStatus s) {
  switch (s) {
    case CheckStatus::pass: return "<span class=\"pass\">pass</span>";
    case CheckStatus::fail: return "<span class=\"fail\">FAIL</span>";
    default: return "<span class=\"na\">n/a</span>";
  }
}

/// report/ is regenerated as a whole (old images go); vtk/ only when it is written again.
void remove_previous_outputs(const fs::path& report, const fs::path& vtk, bool rewrite_vtk) {
  std::error_code ec;
  if (fs::exists(report, ec))
    for (const auto& e : fs::directory_iterator(report, ec))
      if (e.path().extension() == ".png") fs::remove(e.path(), ec);
  if (rewrite_vtk && fs::exists(vtk, ec))
    for (const auto& e : fs::directory_iterator(vtk, ec))
      if (e.path().extension() == ".vtu" || e.path().extension() == ".vtp") fs::remove(e.path(), ec);
}

}  // namespace

std::vector<double> seed_snapshot_gaps(double g_start, double g_end) {
  std::vector<double> gaps;
  for (int k = 0; k < 5; ++k) gaps.push_back(g_end + (g_start - g_end) / std::pow(2.0, k));
  gaps.push_back(g_end);
  return gaps;
}

std::vector<int> snapshot_frames(const std::vector<double>& frame_gap, std::vector<double> gaps) {
  const int n = static_cast<int>(frame_gap.size());
  std::set<int> picked;
  const bool have_gap = n > 0 && std::none_of(frame_gap.begin(), frame_gap.end(), [](double g) { return std::isnan(g); });
  if (!have_gap) {
    for (int k = 0; k < 6 && n > 0; ++k) picked.insert(static_cast<int>(std::lround(k * (n - 1) / 5.0)));
    return {picked.begin(), picked.end()};
  }
  if (gaps.empty()) gaps = seed_snapshot_gaps(frame_gap.front(), frame_gap.back());
  for (double g : gaps) {
    int best = 0;
    for (int k = 1; k < n; ++k)
      if (std::abs(frame_gap[k] - g) < std::abs(frame_gap[best] - g)) best = k;
    picked.insert(best);
  }
  return {picked.begin(), picked.end()};
}

ReportSummary write_report(const std::string& run_dir, const ReportOptions& o) {
  const auto t_start = Clock::now();
  ReportSummary sum;
  const fs::path dir(run_dir);
  ResultsReader r((dir / "results.h5").string());
  const fs::path out = dir / "report";
  fs::create_directories(out);
  remove_previous_outputs(out, dir / "vtk", o.vtk && r.frame_count() > 0);
  std::map<std::string, std::vector<double>> series;
  write_history_csv(r, out / "history.csv", series);
  const RunContext c = [&] {
    try {
      return make_run_context(r);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(fmt::format("results file '{}': {}", (dir / "results.h5").string(), e.what()));
    }
  }();
  const int n = r.frame_count();
  std::vector<double> frame_time(static_cast<std::size_t>(n)), frame_gap(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    frame_time[k] = r.frame_time(k);
    frame_gap[k] = gap_at(c, frame_time[k]);
  }
  const std::vector<int> snaps = snapshot_frames(frame_gap, o.gaps);
  sum.read_seconds += seconds_since(t_start);

  // One pass over the frames: metrics, VTK files, images.
  std::unique_ptr<ImageRenderer> img;
  if (n == 0) sum.images_note = "the run wrote no frames (output.frames = 0 or output.write_frames = false)";
  else if (!o.images) sum.images_note = "images were not requested (--no-images)";
  if (o.images && n > 0) {
    const auto t0 = Clock::now();
    const FrameData first = read_frame(r, c, 0, false), last = read_frame(r, c, n - 1, false);
    img = std::make_unique<ImageRenderer>(c, o.image, first, last);
    if (!img->available()) {
      sum.images_note = "offscreen rendering is not available: " + img->why_not();
      img.reset();
    }
    sum.image_seconds += seconds_since(t0);
  }
  std::unique_ptr<VtkSeriesWriter> vtk;
  if (o.vtk && n > 0) vtk = std::make_unique<VtkSeriesWriter>(c, run_dir);
  std::unique_ptr<View3dWriter> view3d;
  {
    std::error_code ec;
    fs::remove_all(out / "view3d", ec);  // a report without the view has no stale data either
  }
  if (o.view3d && n > 0) {
    const auto t0 = Clock::now();
    view3d = std::make_unique<View3dWriter>(c, out, n, snaps, o.view3d_budget);
    sum.view3d_seconds += seconds_since(t0);
  }
  // The structural load case (`lamiflow structure`, structural_solve.hpp), if one was solved.
  bool structure_found = false;
  const StructuralSolution structure = read_structural_solution((dir / "structure").string(), img != nullptr, structure_found);
  const bool structure_stale = structure_found && structure.results_stamp != structural_results_stamp((dir / "results.h5").string());
  std::vector<std::string> structure_html;
  RunMetrics& m = sum.metrics;
  FillResult fill;
  std::vector<std::string> snapshot_html, fibre_html, map_html;
  const auto caption = [&](const FrameData& f) {
    return std::isnan(f.gap) ? fmt::format("t = {:.4g} s (frame {})", f.time, f.index)
                             : fmt::format("h = {:.4g} mm, t = {:.4g} s (frame {})", f.gap, f.time, f.index);
  };
  for (int k = 0; k < n; ++k) {
    const bool is_last = k == n - 1;
    const bool is_snap = std::find(snaps.begin(), snaps.end(), k) != snaps.end();
    auto t0 = Clock::now();
    const FrameData f = read_frame(r, c, k, vtk != nullptr || (view3d && view3d->wants(k)) || is_last);
    sum.read_seconds += seconds_since(t0);
    t0 = Clock::now();
    const FrameMetrics fm = frame_metrics(c, f);
    accumulate(m, f, fm);
    if (is_last) {
      fill = frame_fill(c, f, o.thresholds);
      add_part_metrics(m, c, f, fill, o.thresholds);
    }
    sum.metrics_seconds += seconds_since(t0);
    if (vtk) {
      t0 = Clock::now();
      vtk->write_frame(f, fm, is_last ? &fill : nullptr);
      ++sum.vtk_frames;
      sum.vtk_seconds += seconds_since(t0);
    }
    if (view3d) {
      t0 = Clock::now();
      view3d->write_frame(f, fm);
      sum.view3d_seconds += seconds_since(t0);
    }
    if (!img) continue;
    t0 = Clock::now();
    const auto draw = [&](const std::string& png, const std::string& cap, std::vector<std::string>& into, auto&& fn) {
      fn((out / png).string());
      if (fs::exists(out / png)) {
        into.push_back(figure(png, cap));
        ++sum.images;
      }
    };
    if (structure.solved && !structure_stale && k == structure.frame && !structure.displacement.empty()) {
      const std::string cap = caption(f);
      std::vector<double> umag(c.n_nodes()), vm(c.n_elements(), NaN);
      for (std::size_t i = 0; i < umag.size(); ++i)
        umag[i] = std::hypot(structure.displacement[3 * i], structure.displacement[3 * i + 1], structure.displacement[3 * i + 2]);
      for (std::size_t st = 0; st < c.topo.n_stacks(); ++st) {  // the largest through the laminate, shown on its top
        double hi = NaN;
        for (auto i = c.topo.stack_offsets[st]; i < c.topo.stack_offsets[st + 1]; ++i) {
          const double v = structure.von_mises[static_cast<std::size_t>(c.topo.stack_elements[i])];
          if (std::isfinite(v) && !(v <= hi)) hi = v;
        }
        for (auto i = c.topo.stack_offsets[st]; i < c.topo.stack_offsets[st + 1]; ++i) vm[static_cast<std::size_t>(c.topo.stack_elements[i])] = hi;
      }
      draw("structure_displacement.png", "Structural load case: displacement magnitude (CalculiX), on the part of " + cap, structure_html,
           [&](const std::string& p) { img->skin_map(f, umag, false, "mm", "|u| of the load case, formed part of " + cap, p); });
      draw("structure_von_mises.png", "Structural load case: von Mises stress, the largest through the laminate (CalculiX), on the part of " + cap,
           structure_html, [&](const std::string& p) { img->skin_map(f, vm, true, "MPa", "von Mises (max through the laminate), " + cap, p); });
    }
    if (is_snap) {
      const std::string cap = caption(f);
      draw(fmt::format("deformation_{:06d}.png", k), "Deformation, " + cap, snapshot_html,
           [&](const std::string& p) { img->deformation(f, "Deformation, " + cap, p); });
      if (img->fibre_layer() >= 0)
        draw(fmt::format("fibres_{:06d}.png", k), "Fibre orientation, " + cap, fibre_html,
             [&](const std::string& p) { img->fibre(f, fm, "Fibre orientation (layer " + std::to_string(img->fibre_layer()) + "), " + cap, p); });
    }
    if (is_last) {
      const std::string cap = caption(f);
      static const std::pair<int, const char*> comps[] = {{0, "xx"}, {1, "yy"}, {3, "xy"}};
      if (img->fibre_layer() >= 0)
        for (const auto& [comp, name] : comps)
          draw(fmt::format("stress_{}.png", name), fmt::format("sigma_{} with fibre directions, {}", name, cap), map_html,
               [&](const std::string& p) { img->stress(f, fm, comp, fmt::format("sigma_{} (layer {}), {}", name, img->fibre_layer(), cap), p); });
      draw("thickness.png", "Formed thickness, " + cap, map_html, [&](const std::string& p) { img->thickness(f, fm, "Thickness, " + cap, p); });
      draw("contact.png", "Contact pressure on the bottom skin, " + cap, map_html,
           [&](const std::string& p) { img->contact(f, "Contact pressure (bottom skin), " + cap, p); });
      if (!std::isnan(fill.fraction))
        draw("fill.png", fmt::format("Lower mold covered by the charge ({:.1f} %), {}", 100 * fill.fraction, cap), map_html,
             [&](const std::string& p) { img->fill(f, fill, fmt::format("Fill of the lower mold: {:.1f} %, {}", 100 * fill.fraction, cap), p); });
      // Local stiffness of the LFT (core/README.md "Structural stiffness") where the case has
      // [structure.lft]: E along the first principal direction of A and E1/E2.
      std::vector<double> E1, ratio;
      std::string why;
      if (img->fibre_layer() >= 0 && local_stiffness_maps(c, f.orientation, E1, ratio, why)) {
        draw("stiffness_e1.png", "LFT modulus along the first principal direction of A, " + cap, map_html,
             [&](const std::string& p) { img->element_map(f, fm, E1, "MPa", "E1 (layer " + std::to_string(img->fibre_layer()) + "), " + cap, p); });
        draw("stiffness_anisotropy.png", "LFT anisotropy E1/E2, " + cap, map_html,
             [&](const std::string& p) { img->element_map(f, fm, ratio, "-", "E1/E2 (layer " + std::to_string(img->fibre_layer()) + "), " + cap, p); });
      }
      if (!fm.shear_angle.empty())
        draw("wft_shear.png", "WFT in-plane shear angle, " + cap, map_html,
             [&](const std::string& p) { img->shear(f, fm, o.thresholds.locking_angle, "WFT shear angle, " + cap, p); });
    }
    sum.image_seconds += seconds_since(t0);
  }
  if (vtk) {
    const auto t0 = Clock::now();
    vtk->finish();
    sum.vtk_seconds += seconds_since(t0);
  }
  if (view3d) {
    const auto t0 = Clock::now();
    view3d->finish();
    sum.view3d_frames = view3d->frames();
    sum.view3d_bytes = view3d->bytes();
    sum.view3d_seconds += seconds_since(t0);
  }
  m.fill = fill.fraction;
  m.fill_note = n == 0 ? "no frames written" : c.fill_note;
  add_history_metrics(m, r, c);
  sum.verdict = judge(m, o.thresholds);
  sum.feasible = sum.verdict.feasible;
  sum.determined = sum.verdict.determined;

  // ---- HTML
  const std::string title = r.attribute("title").empty() ? "lamiflow run" : r.attribute("title");
  std::string verdict = fmt::format(
      "<p><span class=\"banner {}\">{}</span></p>\n", sum.feasible ? "ok" : "bad",
      sum.feasible ? std::string("FEASIBLE: every applicable check passes")
                   : (sum.determined ? std::string("NOT FEASIBLE")
                                     : "NOT DETERMINED: " +
                                           std::string(m.status == k_status_running ? "the run is incomplete (killed or still running)"
                                                       : m.status == k_status_interrupted ? "the run was interrupted"
                                                                                          : "the run did not complete (a write failed)")));
  verdict += "<table>\n<tr><th>check</th><th>result</th><th>value</th><th>limit</th><th>reason</th></tr>\n";
  for (const VerdictItem& it : sum.verdict.items)
    verdict += fmt::format("<tr><td>{}</td><td>{}</td><td class=\"num\">{}</td><td>{}</td><td>{}</td></tr>\n", html_escape(it.name),
                           status_cell(it.status), html_escape(it.value), html_escape(it.limit), html_escape(it.reason));
  verdict += "</table>\n";
  const Thresholds& th = o.thresholds;
  verdict += fmt::format(
      "<p class=\"note\">Thresholds: full fill {:.3g} % of the lower mold, covered where the charge lies within {:.3g} "
      "of its initial thickness ({:.3g} mm) of the mold; press capacity {}; WFT locking angle {:.3g}&deg;; wrinkling "
      "indicator {:.3g}; scaled Jacobian &ge; {:.3g}. Report defaults unless given to <code>lamiflow report</code> "
      "(reports/README.md &ldquo;Results, images and the report&rdquo; defines each metric).</p>\n",
      100 * th.fill_required, th.fill_tolerance, th.fill_tolerance * c.topo.initial_thickness,
      th.press_capacity > 0 ? fmt::format("{:.4g} N (given)", th.press_capacity)
                            : (c.info.capacity > 0 ? fmt::format("{:.4g} N (press.capacity of the case)", c.info.capacity)
                                                   : std::string("none (press.capacity = 0)")),
      th.locking_angle, th.wrinkling_limit, th.min_scaled_jacobian);

  const CaseInfo& ci = c.info;
  Table cs;
  cs.row("Title", html_escape(title));
  cs.row("Status", m.completed ? "completed"
                                : "<span class=\"fail\">" + html_escape(m.status == k_status_running ? std::string("incomplete (results.h5 says running)") : m.status) +
                                      (m.failure.empty() ? std::string() : ": " + html_escape(m.failure)) + "</span>");
  cs.row("Mesh", html_escape(ci.mesh_type.empty() ? "-" : ci.mesh_type) + fmt::format(", {} layers", ci.layers.size()));
  if (m.has_press) {
    cs.row("Mold gap", fmt::format("{} &rarr; {} (target {})", num(m.initial_gap, "mm"), num(m.final_gap, "mm"), num(m.target_gap, "mm")));
    cs.row("Press", fmt::format("speed {} mm/s, schedule {}, ramp {} s, dwell {} s, capacity {}", num(ci.press_speed),
                                html_escape(ci.press_schedule), num(ci.ramp_time), num(ci.dwell),
                                ci.capacity > 0 ? num(ci.capacity, "N") : std::string("unlimited")));
  }
  if (!c.tools.empty()) {
    std::string tl = "<table><tr><th>tool</th><th>shape</th><th>motion</th><th>triangles</th></tr>";
    for (std::size_t k = 0; k < c.tools.size(); ++k) {
      std::string shape = "-";
      for (const ToolInfo& t : ci.tools)
        if (t.name == c.tools[k]) shape = t.shape + (t.file.empty() ? "" : " (" + t.file + ")");
      tl += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td class=\"num\">{}</td></tr>", html_escape(c.tools[k]), html_escape(shape),
                        c.tool_moving[k] ? "press" : "fixed", c.tool_triangles[k].size() / 3);
    }
    cs.row("Tools", tl + "</table>");
  }
  cs.row("Time integration", fmt::format("mass scaling {}, target dt {} s, end time {}", html_escape(ci.mass_scaling.empty() ? "-" : ci.mass_scaling),
                                         num(ci.target_dt), ci.end_time > 0 ? num(ci.end_time, "s") : std::string("until the press has closed")));
  cs.row("Frames", fmt::format("{} written ({} requested)", n, ci.frames));

  // Materials and mesh.
  std::map<int, std::size_t> per_layer;
  for (auto l : c.layer) ++per_layer[l];
  std::string mats = "<h3>Laminate (bottom to top)</h3>\n<table><tr><th>layer</th><th>material</th><th>type</th><th>thickness</th>"
                     "<th>divisions</th><th>angle / A0</th><th>elements</th></tr>\n";
  for (std::size_t i = 0; i < ci.layers.size(); ++i) {
    const LayerInfo& l = ci.layers[i];
    const auto it = ci.materials.find(l.material);
    const std::string type = it == ci.materials.end() ? "?" : it->second.type;
    std::string extra;
    if (type == "orthotropic") extra = fmt::format("warp at {:.4g}&deg; from x", (it == ci.materials.end() ? 0.0 : it->second.angle) + l.angle);
    else if (!l.A0.empty()) extra = "A0 = " + fmt::format("[{:.3g}]", fmt::join(l.A0, ", "));
    else extra = "the material's A0";
    mats += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td class=\"num\">{} mm</td><td class=\"num\">{}</td><td>{}</td><td class=\"num\">{}</td></tr>\n", i,
                        html_escape(l.material), html_escape(type), num(l.thickness), l.divisions, extra, per_layer[static_cast<int>(i)]);
  }
  mats += "</table>\n";
  for (const auto& [name, mi] : ci.materials) {
    mats += fmt::format("<h3>Material {} ({})</h3>\n<table>", html_escape(name), html_escape(mi.type));
    std::string row_k, row_v;
    for (const MaterialValue& mv : material_values(mi)) {
      row_k += "<th>" + html_escape(mv.key) + (mv.unit == "-" || mv.unit.empty() ? "" : " (" + html_escape(mv.unit) + ")") + "</th>";
      row_v += "<td>" + html_escape(mv.value) + "</td>";
    }
    mats += "<tr>" + row_k + "</tr><tr>" + row_v + "</tr></table>\n";
  }
  Table mesh;
  std::string params;
  for (const auto& [k, v] : ci.mesh_params) params += (params.empty() ? "" : ", ") + html_escape(k) + " = " + html_escape(v);
  mesh.row("Generator", html_escape(ci.mesh_type.empty() ? "-" : ci.mesh_type) + (params.empty() ? "" : " (" + params + ")"));
  mesh.row("Elements / nodes", fmt::format("{} / {} (8-node hexahedra, one-point integration)", c.n_elements(), c.n_nodes()));
  mesh.row("Through-thickness columns / stacks", fmt::format("{} / {}", c.topo.n_columns(), c.topo.n_stacks()));
  mesh.row("Element size", fmt::format("{} in plane (mean edge), laminate {} thick along {}", num(c.topo.element_size, "mm"),
                                       num(c.topo.initial_thickness, "mm"), "xyz"[c.topo.stack_axis]));
  mesh.row("Reference bounding box", fmt::format("[{:.4g}, {:.4g}] x [{:.4g}, {:.4g}] x [{:.4g}, {:.4g}] mm", c.topo.bbox_min[0], c.topo.bbox_max[0],
                                                 c.topo.bbox_min[1], c.topo.bbox_max[1], c.topo.bbox_min[2], c.topo.bbox_max[2]));
  mats += "<h3>Mesh</h3>\n" + mesh.done();

  // Run statistics.
  Table st;
  st.row("Elements / nodes", fmt::format("{} / {}", c.n_elements(), c.n_nodes()));
  st.row("Steps", html_escape(r.attribute("steps").empty() ? "-" : r.attribute("steps")));
  const std::string wall = r.attribute("wall_seconds");
  st.row("Wall time of the run", html_escape(wall.empty() || wall == "-" ? std::string("-") : wall + " s"));
  st.row("Simulated time", num(series.count("time") && !series["time"].empty() ? series["time"].back() : NaN, "s"));
  st.row("Added mass (mass scaling)", num(m.added_mass_ratio, "", 4) + " &times; the physical mass");
  st.row("Energy-balance error", num(100 * m.energy_error, "%", 3) + " of the external work (" + num(m.external_work, "mJ") + ")");
  st.row("Volume error max |J - 1|", num(m.max_volume_error, "", 3));
  st.row("Quasi-static: max KE / W_ext", num(m.max_ke_ratio, "", 3));
  if (m.has_press) {
    st.row("Final gap", num(m.final_gap, "mm"));
    st.row("Maximum press force", num(m.max_press_force, "N"));
  }
  st.row("Formed thickness (final frame)", fmt::format("{} to {}", num(m.min_thickness, "mm"), num(m.max_thickness, "mm")));
  st.row("Fill of the lower mold", std::isnan(m.fill) ? html_escape(m.fill_note.empty() ? "-" : "not evaluated: " + m.fill_note) : num(100 * m.fill, "%"));
  st.row("Max WFT shear angle", std::isnan(m.max_shear) ? std::string("- (no woven layer)") : num(m.max_shear, "deg", 3));
  st.row("Wrinkling indicator (final / max)", num(m.wrinkling_final, "", 3) + " / " + num(m.wrinkling_max, "", 3));
  st.row("Min scaled Jacobian", num(m.min_quality, "", 3));
  if (series.count("poor_elements") && !series["poor_elements"].empty()) {
    // The run's own count over its history samples (time.min_corner_jacobian), and the part of
    // it behind the flow front's band (core/README.md "Energy accounting and failure detection").
    const auto most = [](const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); };
    std::string t = fmt::format("{:.0f}", most(series["poor_elements"]));
    if (series.count("poor_elements_behind_front"))
      t += fmt::format("; behind the flow front's band (the charge's outer two element rings): {:.0f}",
                       most(series["poor_elements_behind_front"]));
    st.row("Elements below the run's quality limit (most in one history sample)", t);
  }
  st.row("Charge area / mass (whole part)", num(m.charge_area, "mm&sup2;") + " / " + num(1e3 * m.charge_mass, "kg", 4));
  st.row("Overflow beyond the trim line (final frame)",
         m.trim.empty() ? std::string("- (no trim line)") : num(100 * m.overflow_fraction, "%", 3) + " of the charge volume");
  st.row("Mean fibre alignment λ1 (LFT, final frame)", num(m.mean_alignment, "", 3));
  if (!m.completed) st.row("Failure", "<span class=\"fail\">" + html_escape(m.failure) + "</span>");

  const auto gallery = [&](const std::vector<std::string>& figs, const std::string& intro) {
    if (figs.empty()) return "<p class=\"note\">No images: " + html_escape(sum.images_note.empty() ? "not applicable to this run" : sum.images_note) + ".</p>\n";
    std::string h = intro.empty() ? "" : "<p class=\"note\">" + intro + "</p>\n";
    h += "<div class=\"gallery\">\n";
    for (const auto& f : figs) h += f;
    return h + "</div>\n";
  };
  const std::string snapshots = gallery(
      snapshot_html, o.gaps.empty() ? "Frames closest to the gaps of the seed's Fig. 10 rule (halving the distance to the final gap); "
                                      "half model cut through the xz-plane, upper mold hidden, layers coloured (blue: LFT, orange: WFT)."
                                    : "Frames closest to the requested gaps; half model cut through the xz-plane, upper mold hidden.");
  const std::string fibres = gallery(
      fibre_html, "One line per element of the top of the fibre layer along the first eigenvector of A; length and colour "
                  "by the first eigenvalue: a blue dot is planar random (0.5), a long red line aligned (1), as the seed's Fig. 11.");
  const std::string maps = gallery(map_html, "Final frame. Stress maps of the fibre layer with its fibre directions in black (seed Fig. 12); "
                                             "colour limits at the 99th percentile.");

  std::string structure_section;
  if (!structure_found) {
    structure_section = "<p class=\"note\">No structural load case: the case has no <code>[structure.load]</code> (supports and a force "
                        "or pressure, solved by CalculiX on the formed part; templates/README.md), or <code>lamiflow structure</code> "
                        "has not been run.</p>\n";
  } else {
    Table t;
    t.row("Load case", html_escape(structure.load_text.empty() ? "-" : structure.load_text));
    t.row("Part", fmt::format("frame {} (t = {:.6g} s): {} nodes, {} hexahedra as C3D8I{}", structure.frame, structure.time, structure.nodes,
                              structure.elements,
                              structure.inverted ? fmt::format(", <span class=\"fail\">{} with an inverted corner</span>", structure.inverted) : std::string()));
    if (structure_stale)
      t.row("Status", "<span class=\"fail\">from an earlier results.h5 than this one: run <code>lamiflow structure</code> again</span>");
    else if (!structure.solved)
      t.row("Status", "<span class=\"fail\">not solved: " + html_escape(structure.why) + "</span>");
    else {
      t.row("Status", fmt::format("solved by CalculiX in {:.3g} s", structure.ccx_seconds));
      t.row("Max displacement |u|", num(structure.max_displacement, "mm") + fmt::format(" (node {})", structure.max_displacement_node + 1));
      if (std::isfinite(structure.load_point_displacement))
        t.row("Load point: mean u along the force", num(structure.load_point_displacement, "mm"));
      t.row("Max von Mises stress", num(structure.max_von_mises, "MPa") + fmt::format(" (element {})", structure.max_von_mises_element + 1));
      std::string per;
      for (std::size_t l = 0; l < structure.layer_max_von_mises.size(); ++l)
        per += fmt::format("{}layer {}: {}", per.empty() ? "" : ", ", l, num(structure.layer_max_von_mises[l], "MPa"));
      t.row("Max von Mises per layer", per);
    }
    t.row("Files", "<code>structure/part.inp</code> (the deck: <code>model.inp</code> and the step), <code>structure/structure.vtu</code> "
                   "(displacement, von Mises; ParaView), <code>structure/part.dat</code>, <code>structure/ccx.log</code>");
    structure_section = t.done();
    if (!structure_html.empty())
      structure_section += gallery(structure_html, "Top skin of the formed part seen from above; stresses are the von Mises stress of each "
                                                   "element's mean stress, the largest of its stack through the laminate, colour limit at the "
                                                   "99th percentile.");
  }
  // Maps onto structural meshes (`lamiflow map` records each in RUN_DIR/maps/).
  std::string maps_section;
  {
    std::error_code ec;
    std::vector<fs::path> jsons;
    for (const auto& de : fs::directory_iterator(dir / "maps", ec))
      if (de.path().extension() == ".json") jsons.push_back(de.path());
    std::sort(jsons.begin(), jsons.end());
    for (const fs::path& p : jsons) maps_section += map_quality_html(p.string());
    if (jsons.empty())
      maps_section = "<p class=\"note\">No map onto a structural mesh: <code>lamiflow map RUN_DIR TARGET -o OUT.inp</code> records its "
                     "quality here.</p>\n";
  }

  std::string files = "<ul>\n<li><code>results.h5</code>: every field (reports/README.md &ldquo;Results file&rdquo;)</li>\n";
  if (sum.vtk_frames > 0)
    files += fmt::format("<li><code>results.pvd</code> with <code>vtk/</code>: {} frames of the charge (.vtu) and its tools (.vtp), for ParaView</li>\n", sum.vtk_frames);
  files += "<li><a href=\"history.csv\">history.csv</a>: every history series</li>\n"
           "<li><code>summary.json</code>, <code>resolved.toml</code> next to this folder</li>\n</ul>\n";

  sum.seconds = seconds_since(t_start);
  std::string html = template_text("index.html", o.template_dir);
  html = replace_all(html, "title", html_escape(title));
  html = replace_all(html, "run_status", m.completed ? std::string("run completed")
                                      : m.status == k_status_running ? std::string("run incomplete (killed or still running)")
                                      : "run " + html_escape(m.status) + (m.failure.empty() ? std::string() : ": " + html_escape(m.failure)));
  html = replace_all(html, "verdict", verdict);
  html = replace_all(html, "case_summary", cs.done());
  html = replace_all(html, "materials", mats);
  html = replace_all(html, "statistics", st.done());
  html = replace_all(html, "snapshots", snapshots);
  html = replace_all(html, "fibres", fibres);
  html = replace_all(html, "maps", maps);
  html = replace_all(html, "structure", structure_section);
  html = replace_all(html, "structure_maps", maps_section);
  html = replace_all(html, "files", files);
  html = replace_all(html, "view3d_frames", std::to_string(sum.view3d_frames));
  // The index and the first frame load while the page parses (async): a large view opens sooner.
  html = replace_all(html, "view3d_head",
                     sum.view3d_frames > 0 ? "<script async src=\"view3d/index.js\"></script>\n<script async src=\"view3d/frame_000000.js\"></script>"
                                           : std::string());
  html = replace_all(html, "view3d_note",
                     sum.view3d_frames > 0
                         ? fmt::format("<p class=\"note\">Drawn in the page by vtk.js (vendored as vtk.js, BSD-3-Clause) from "
                                       "<code>view3d/</code> ({:.3g} MB for {} frames{}): the surface of each layer, the molds, "
                                       "one colour scale for all frames.</p>",
                                       1e-6 * static_cast<double>(sum.view3d_bytes), sum.view3d_frames,
                                       sum.view3d_frames < n ? fmt::format(" of {}: the first, the last, the snapshots and evenly spaced "
                                                                           "ones, within the size budget of {:.3g} MB",
                                                                           n, 1e-6 * static_cast<double>(o.view3d_budget))
                                                             : std::string())
                         : "<p class=\"note\">No 3D view: " +
                               html_escape(n == 0 ? std::string("the run wrote no frames") : std::string("not requested (--no-view3d)")) + ".</p>");
  html = replace_all(html, "footer", fmt::format("lamiflow 0.1.0, regenerated from results.h5 by <code>lamiflow report</code>: {} images, {} VTK frames, {} 3D-view frames, {:.2f} s.",
                                                 sum.images, sum.vtk_frames, sum.view3d_frames, sum.seconds));
  html = replace_all(html, "resolved_case", html_escape(r.attribute("resolved_case")));
  {
    std::ofstream f(out / "index.html");
    f << html;
    if (!f) throw std::runtime_error("cannot write " + (out / "index.html").string());
  }
  std::ofstream(out / "report_data.js") << report_data_js(series);
  for (const std::string& name : template_names()) {
    if (name == "index.html") continue;
    std::ofstream f(out / name, std::ios::binary);
    f << template_text(name, o.template_dir);
  }
  sum.index_html = (out / "index.html").string();
  sum.seconds = seconds_since(t_start);
  return sum;
}

std::string html_escape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

}  // namespace lamiflow::reports
