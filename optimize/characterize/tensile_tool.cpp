#include "optimize/characterize/tensile_tool.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "optimize/characterize/data_stats.hpp"
#include "reports/svg_plot.hpp"

namespace lamiflow::characterize {

using reports::Plot;
using reports::PlotSeries;

namespace fs = std::filesystem;

namespace {

/// 0, 45 or 90 for the supported specimen orientations (+/-45 and 135 are 45).
int specimen_kind(double angle, const std::string& file) {
  double a = std::fmod(std::abs(angle), 180.0);
  if (a > 90.0) a = 180.0 - a;
  for (const int k : {0, 45, 90})
    if (std::abs(a - k) < 1e-6) return k;
  throw DataError(fmt::format("{}: angle = {} deg: supported are 0 (D3039, E1), 90 (D3039, E2) and +/-45 (D3518, G12)",
                              file, angle));
}

std::pair<double, double> range_of(const std::string& s, const std::string& what) {
  const std::vector<double> r = parse_number_list(s, what);
  if (r.size() != 2 || !(r[0] >= 0.0) || !(r[1] > r[0]))
    throw std::invalid_argument(fmt::format("{} \"{}\": two strains lo,hi with 0 <= lo < hi needed", what, s));
  return {r[0], r[1]};
}

}  // namespace

TensileSpecimen reduce_tensile(const CsvTable& tb, double angle, double area, double lo, double hi) {
  TensileSpecimen s;
  s.file = tb.path;
  s.angle = angle;
  s.area = area;
  const int kind = specimen_kind(angle, tb.path);
  if (!(area > 0.0)) throw DataError(fmt::format("{}: cross-section area {} mm^2 must be > 0", tb.path, area));
  const auto& F = tb.column("force");
  const auto& ex = tb.column("strain_x");
  const bool has_y = tb.has("strain_y");
  if (kind == 45 && !has_y)
    throw DataError(fmt::format("{}: a 45-degree specimen needs the transverse strain: missing column 'strain_y' "
                                "(D3518: gamma12 = eps_x - eps_y)",
                                tb.path));
  const std::vector<double> ey_all = has_y ? tb.column("strain_y") : std::vector<double>(F.size(), 0.0);
  check_not_negative(tb, "force", "N", "the force is positive in tension (is its sign flipped?)");
  // The loading branch: up to the peak load (after it the specimen fails or is unloaded).
  const std::size_t peak = static_cast<std::size_t>(std::max_element(F.begin(), F.end()) - F.begin());
  for (std::size_t i = 0; i <= peak; ++i) {
    s.sigma_x.push_back(F[i] / area);
    s.eps_x.push_back(ex[i]);
    s.eps_y.push_back(ey_all[i]);
    if (kind == 45) {
      s.stress.push_back(F[i] / (2.0 * area));  // D3518: tau12 = P / 2A
      s.strain.push_back(ex[i] - ey_all[i]);    // gamma12 = eps_x - eps_y
    } else {
      s.stress.push_back(F[i] / area);
      s.strain.push_back(ex[i]);
    }
  }
  s.strength = s.stress.back();
  s.range_lo = lo;
  s.range_hi = hi;
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < s.strain.size(); ++i)
    if (s.strain[i] >= lo && s.strain[i] <= hi) idx.push_back(i);
  s.range_samples = idx.size();
  const char* what = kind == 45 ? "shear strain gamma12" : "axial strain";
  const double smax = *std::max_element(s.strain.begin(), s.strain.end());
  if (smax < hi)
    throw DataError(fmt::format("{}: the {} reaches only {:.4g} before the peak load (line {}): the chord range [{}, {}] "
                                "needs data up to {}",
                                tb.path, what, smax, tb.line[peak], lo, hi, hi));
  if (idx.size() < 3)
    throw DataError(fmt::format("{}: {} samples with {} in the chord range [{}, {}] before the peak load (line {}), "
                                "at least 3 needed; the {} reaches {:.4g}",
                                tb.path, idx.size(), what, lo, hi, tb.line[peak], what, smax));
  const LineFit fit = fit_line(s.strain, s.stress, idx);
  s.modulus = fit.slope;
  s.modulus_std_error = fit.slope_std_error;
  if (!(s.modulus > 0.0))
    throw DataError(fmt::format("{}: chord modulus {:.4g} MPa over the range [{}, {}] is not positive (lines {} to {})",
                                tb.path, s.modulus, lo, hi, tb.line[idx.front()], tb.line[idx.back()]));
  if (kind == 45) {
    // (eps_x + eps_y) / sigma_x = (S11 + S22 + 2 S12) / 2 for 45-degree off-axis tension.
    std::vector<double> sum(s.eps_x.size());
    for (std::size_t i = 0; i < sum.size(); ++i) sum[i] = s.eps_x[i] + s.eps_y[i];
    s.sum_slope = fit_line(s.sigma_x, sum, idx).slope;
  } else if (has_y) {
    s.nu = -fit_line(s.eps_x, s.eps_y, idx).slope;  // D3039 Poisson's ratio over the chord range
    s.has_nu = true;
  }
  return s;
}

TensileResult analyze_tensile(const TensileOptions& o) {
  if (o.files.empty()) throw std::invalid_argument("tensile: no data files given");
  const auto [alo, ahi] = range_of(o.axial_range, "--axial-range");
  const auto [slo, shi] = range_of(o.shear_range, "--shear-range");
  TensileResult r;
  for (const auto& f : o.files) {
    const CsvTable tb = read_csv(f);
    double angle = 0.0;
    if (auto m = tb.meta_number("angle")) angle = *m;
    else if (o.angle) angle = *o.angle;
    else throw DataError(fmt::format("{}: no specimen angle: give '# angle = 0' (or 45, 90) or --angle", f));
    double area = 0.0;
    if (auto m = tb.meta_number("area")) {
      area = *m;
    } else {
      const auto w = tb.meta_number("width") ? tb.meta_number("width") : o.width;
      const auto t = tb.meta_number("thickness") ? tb.meta_number("thickness") : o.thickness;
      if (!w || !t)
        throw DataError(fmt::format("{}: no cross section: give '# width = ...' and '# thickness = ...' (mm), "
                                    "'# area = ...' (mm^2), or --width and --thickness",
                                    f));
      area = *w * *t;
    }
    const int kind = specimen_kind(angle, f);
    r.specimens.push_back(kind == 45 ? reduce_tensile(tb, angle, area, slo, shi) : reduce_tensile(tb, angle, area, alo, ahi));
  }
  std::vector<double> e0, e90, g, nu0;
  for (const auto& s : r.specimens) {
    const int k = specimen_kind(s.angle, s.file);
    if (k == 0) {
      e0.push_back(s.modulus);
      if (s.has_nu) nu0.push_back(s.nu);
    } else if (k == 90) {
      e90.push_back(s.modulus);
    } else {
      g.push_back(s.modulus);
    }
  }
  r.n0 = static_cast<int>(e0.size());
  r.n90 = static_cast<int>(e90.size());
  r.n45 = static_cast<int>(g.size());
  if (!e0.empty()) r.E1 = mean(e0), r.E1_std = sample_std(e0), r.has_E1 = true;
  if (!e90.empty()) {
    r.E2 = mean(e90), r.E2_std = sample_std(e90), r.has_E2 = true;
  } else if (r.has_E1) {
    r.E2 = r.E1, r.E2_std = r.E1_std, r.has_E2 = true;
    r.notes.push_back("E2 = E1: no 90-degree specimens (balanced plain weave, as the seed's Table 1)");
  }
  if (!g.empty()) r.G12 = mean(g), r.G12_std = sample_std(g), r.has_G12 = true;
  if (!nu0.empty()) {
    r.nu12 = mean(nu0), r.nu12_std = sample_std(nu0), r.has_nu12 = true;
    r.nu12_source = fmt::format("ASTM D3039 Poisson's ratio -d eps_y / d eps_x of {} 0-degree specimen(s)", nu0.size());
  } else if (!g.empty() && r.has_E1) {
    // 45-degree off-axis tension: (eps_x + eps_y) / sigma_x = (1/E1 + 1/E2 - 2 nu12/E1) / 2.
    std::vector<double> nus, slopes;
    for (auto& s : r.specimens)
      if (specimen_kind(s.angle, s.file) == 45) {
        s.nu = 0.5 + r.E1 / (2.0 * r.E2) - r.E1 * s.sum_slope;
        s.has_nu = true;
        nus.push_back(s.nu);
        slopes.push_back(s.sum_slope);
      }
    r.nu12 = mean(nus), r.nu12_std = sample_std(nus), r.has_nu12 = true;
    r.nu12_source = fmt::format(
        "{} 45-degree specimen(s): nu12 = 1/2 + E1/(2 E2) - E1 d(eps_x + eps_y)/d sigma_x (sensitive: an error of "
        "1 % in that slope moves nu12 by about {:.3f})",
        nus.size(), 0.01 * r.E1 * std::abs(mean(slopes)));
  } else {
    r.notes.push_back("nu12 not measured: needs strain_y on 0-degree specimens, or 45-degree specimens with E1");
  }
  const auto cmt = [](double m, double sd, int n, const char* what) {
    return n > 1 ? fmt::format("mean of {} {} specimens, scatter {:.3g} ({:.2g} %)", n, what, sd, 100.0 * sd / m)
                 : fmt::format("1 {} specimen", what);
  };
  std::string b = fmt::format("# WFT material from `lamiflow tensile` ({} specimen(s)); units MPa\n[materials.{}]\n"
                              "type = \"orthotropic\"\n",
                              r.specimens.size(), o.material);
  if (r.has_E1) b += fmt::format("E1 = {:.6g}    # ASTM D3039 chord modulus, {}\n", r.E1, cmt(r.E1, r.E1_std, r.n0, "0-degree"));
  else b += "# E1: no 0-degree specimens, the default is kept\n";
  if (r.has_E2)
    b += fmt::format("E2 = {:.6g}    # {}\n", r.E2, r.n90 > 0 ? "ASTM D3039 chord modulus, " + cmt(r.E2, r.E2_std, r.n90, "90-degree")
                                                             : std::string("= E1 (no 90-degree specimens: balanced weave)"));
  if (r.has_nu12) b += fmt::format("nu12 = {:.4g}    # {}\n", r.nu12, r.nu12_source.substr(0, r.nu12_source.find(" (")));
  if (r.has_G12) b += fmt::format("G12 = {:.6g}    # ASTM D3518 shear chord modulus, {}\n", r.G12, cmt(r.G12, r.G12_std, r.n45, "45-degree"));
  else b += "# G12: no 45-degree specimens, the default is kept\n";
  r.block = b;
  return r;
}

int run_tensile_tool(const TensileOptions& o, std::ostream& out) {
  const TensileResult r = analyze_tensile(o);
  if (!o.output.empty()) {
    std::ofstream f(o.output);
    if (!f) throw std::runtime_error(fmt::format("{}: cannot write the material block", o.output));
    f << r.block;
  }
  if (!o.plots_dir.empty()) {
    fs::create_directories(o.plots_dir);
    Plot p0{"Tensile 0/90 degree: axial stress against axial strain (D3039)", "axial strain", "stress P/A (MPa)", {}, {}};
    Plot p45{"Tensile 45 degree: shear stress against shear strain (D3518)", "gamma12 = eps_x - eps_y", "tau12 = P/2A (MPa)", {}, {}};
    for (const auto& s : r.specimens) {
      Plot& p = specimen_kind(s.angle, s.file) == 45 ? p45 : p0;
      p.series.push_back({fs::path(s.file).stem().string(), s.strain, s.stress});
      p.x_marks = {s.range_lo, s.range_hi};
    }
    if (!p0.series.empty()) write_plot(p0, (fs::path(o.plots_dir) / "tensile_axial.svg").string());
    if (!p45.series.empty()) write_plot(p45, (fs::path(o.plots_dir) / "tensile_shear.svg").string());
  }
  if (o.json) {
    nlohmann::json j;
    nlohmann::json sp = nlohmann::json::array();
    for (const auto& s : r.specimens) {
      nlohmann::json e{{"file", s.file},         {"angle", s.angle},
                       {"area", s.area},         {"range", {s.range_lo, s.range_hi}},
                       {"range_samples", s.range_samples}, {"modulus", s.modulus},
                       {"modulus_std_error", s.modulus_std_error}, {"strength", s.strength}};
      if (s.has_nu) e["nu"] = s.nu;
      sp.push_back(e);
    }
    j["specimens"] = sp;
    if (r.has_E1) j["E1"] = r.E1, j["E1_std"] = r.E1_std;
    if (r.has_E2) j["E2"] = r.E2, j["E2_std"] = r.E2_std;
    if (r.has_G12) j["G12"] = r.G12, j["G12_std"] = r.G12_std;
    if (r.has_nu12) j["nu12"] = r.nu12, j["nu12_std"] = r.nu12_std, j["nu12_source"] = r.nu12_source;
    j["notes"] = r.notes;
    j["block"] = r.block;
    out << j.dump(2) << "\n";
    return 0;
  }
  out << fmt::format("tensile data reduction (ASTM D3039 / D3518), {} specimen(s)\n", r.specimens.size());
  out << fmt::format("{:<28} {:>6} {:>10} {:>17} {:>8} {:>14} {:>10} {:>10}\n", "specimen", "angle", "area mm^2",
                     "chord range", "samples", "modulus MPa", "nu", "peak MPa");
  for (const auto& s : r.specimens)
    out << fmt::format("{:<28} {:>6g} {:>10.4g} {:>8g}-{:<8g} {:>8} {:>14.5g} {:>10} {:>10.4g}\n",
                       fs::path(s.file).filename().string(), s.angle, s.area, s.range_lo, s.range_hi, s.range_samples,
                       s.modulus, s.has_nu ? fmt::format("{:.4f}", s.nu) : std::string("-"), s.strength);
  if (r.has_E1) out << fmt::format("E1 = {:.5g} MPa (scatter {:.3g} MPa, {} specimens)\n", r.E1, r.E1_std, r.n0);
  if (r.has_E2) out << fmt::format("E2 = {:.5g} MPa{}\n", r.E2, r.n90 ? "" : " (= E1)");
  if (r.has_G12) out << fmt::format("G12 = {:.5g} MPa (scatter {:.3g} MPa, {} specimens)\n", r.G12, r.G12_std, r.n45);
  if (r.has_nu12) out << fmt::format("nu12 = {:.4f} (scatter {:.3g}); {}\n", r.nu12, r.nu12_std, r.nu12_source);
  for (const auto& n : r.notes) out << "note: " << n << "\n";
  out << "\n" << r.block;
  if (!o.output.empty()) out << fmt::format("(written to {})\n", o.output);
  return 0;
}

}  // namespace lamiflow::characterize
