#include "optimize/characterize/rheology_tool.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "optimize/characterize/data_stats.hpp"
#include "reports/svg_plot.hpp"
#include "core/materials/orientation/orientation.hpp"

namespace lamiflow::characterize {

using reports::Plot;
using reports::PlotSeries;

namespace fs = std::filesystem;

RheologySpecimen reduce_rheometer(const CsvTable& tb, double diameter, double h0, double lo, double hi,
                                  int rate_points) {
  RheologySpecimen s;
  s.file = tb.path;
  s.diameter = diameter;
  s.h0 = h0;
  if (!(diameter > 0.0)) throw DataError(fmt::format("{}: diameter = {} mm must be > 0", tb.path, diameter));
  if (!(h0 > 0.0)) throw DataError(fmt::format("{}: thickness h0 = {} mm must be > 0", tb.path, h0));
  if (rate_points < 3 || rate_points % 2 == 0)
    throw std::invalid_argument(fmt::format("--rate-points = {} must be odd and >= 3", rate_points));
  const auto& t = tb.column("time");
  const auto& u = tb.column("displacement");
  const auto& F = tb.column("force");
  const std::size_t n = tb.rows();
  if (n < 3) throw DataError(fmt::format("{}: {} data rows, at least 3 needed", tb.path, n));
  check_not_negative(tb, "force", "N", "the force is positive in compression (is its sign flipped?)");
  for (std::size_t i = 1; i < n; ++i) {
    if (!(t[i] > t[i - 1]))
      throw DataError(fmt::format("{}: time {} s does not increase (previous row {} s)", tb.where(i), t[i], t[i - 1]));
    if (u[i] < u[i - 1])
      throw DataError(fmt::format("{}: displacement decreases from {} to {} mm; it must be monotonic (compression "
                                  "positive: the platen only closes)",
                                  tb.where(i), u[i - 1], u[i]));
  }
  s.t = t;
  s.h.resize(n);
  s.strain.resize(n);
  s.stress.resize(n);
  s.rate.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.h[i] = h0 - u[i];
    if (!(s.h[i] > 0.0))
      throw DataError(fmt::format("{}: displacement {} mm reaches the thickness h0 = {} mm (gap h <= 0)", tb.where(i),
                                  u[i], h0));
    // Eq. (1): sigma = 4 F h / (pi phi0^2 h0), eps = ln(h0 / h).
    s.stress[i] = 4.0 * F[i] * s.h[i] / (std::numbers::pi * diameter * diameter * h0);
    s.strain[i] = std::log(h0 / s.h[i]);
  }
  // Eq. (1): eps_rate = -hdot / h, hdot from a local least-squares line through rate_points
  // samples (fewer at the ends): differentiating noisy displacement sample by sample would
  // amplify the noise by 1 / dt.
  const std::size_t k = static_cast<std::size_t>(rate_points / 2);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i >= k ? i - k : 0, b = std::min(n - 1, i + k);
    std::vector<std::size_t> idx;
    for (std::size_t j = a; j <= b; ++j) idx.push_back(j);
    s.rate[i] = -fit_line(s.t, s.h, idx).slope / s.h[i];
  }
  if (!(lo >= 0.0) || !(hi > lo))
    throw std::invalid_argument(fmt::format("--window {},{}: needs 0 <= lo < hi (true strain)", lo, hi));
  const double smax = *std::max_element(s.strain.begin(), s.strain.end());
  s.window_lo = lo;
  s.window_hi = std::min(hi, smax);
  s.clipped = hi > smax;
  for (std::size_t i = 0; i < n; ++i)
    if (s.strain[i] >= lo && s.strain[i] <= hi) s.window.push_back(i);
  if (s.window.empty())
    throw DataError(fmt::format("{}: no samples in the window: true strain {} to {} requested, the data reach {:.4g} "
                                "(rows {} to {})",
                                tb.path, lo, hi, smax, tb.line.front(), tb.line.back()));
  double ss = 0.0, sr = 0.0;
  for (const std::size_t i : s.window) {
    ss += s.stress[i];
    sr += s.rate[i];
  }
  s.sigma_avg = ss / static_cast<double>(s.window.size());
  s.rate_avg = sr / static_cast<double>(s.window.size());
  if (!(s.rate_avg > 0.0))
    throw DataError(fmt::format("{}: mean strain rate {:.3g} 1/s in the window (lines {} to {}) is not positive",
                                tb.path, s.rate_avg, tb.line[s.window.front()], tb.line[s.window.back()]));
  if (!(s.sigma_avg > 0.0))
    throw DataError(fmt::format("{}: mean stress {:.3g} MPa in the window (lines {} to {}) is not positive: column 'force' "
                                "must be positive in compression",
                                tb.path, s.sigma_avg, tb.line[s.window.front()], tb.line[s.window.back()]));
  s.eta_E_apparent = s.sigma_avg / s.rate_avg;  // Eq. (2)
  return s;
}

namespace {

SuspensionParams calibration_params(const RheologyOptions& o) {
  SuspensionParams p;
  p.viscosity = o.calibrate == "tensor" ? ViscosityModel::tensor : ViscosityModel::iiso;
  p.orientation.closure = orientation::parse_closure(o.closure);
  const std::vector<double> a = parse_number_list(o.A0, "--A0");
  if (a.size() != 6)
    throw std::invalid_argument(fmt::format("--A0 \"{}\": 6 components A11 A22 A33 A12 A13 A23 needed", o.A0));
  p.A0 = {a[0], a[1], a[2], a[3], a[4], a[5]};
  if (!(o.kappa > 0.0)) throw std::invalid_argument(fmt::format("--kappa = {} must be > 0 (MPa)", o.kappa));
  p.kappa = o.kappa;
  validate(p, "rheology --calibrate");
  return p;
}

std::string stem(const std::string& path) { return fs::path(path).stem().string(); }

}  // namespace

RheologyResult analyze_rheology(const RheologyOptions& o) {
  if (o.files.empty()) throw std::invalid_argument("rheology: no data files given");
  const std::vector<double> w = parse_number_list(o.window, "--window");
  if (w.size() != 2) throw std::invalid_argument(fmt::format("--window \"{}\": two numbers lo,hi needed", o.window));
  if (!(o.ratio > 0.0)) throw std::invalid_argument(fmt::format("--ratio = {} must be > 0", o.ratio));
  if (!o.thickness.empty() && o.thickness.size() != 1 && o.thickness.size() != o.files.size())
    throw std::invalid_argument(fmt::format("--thickness: {} values for {} files (give one for all, or one per file)",
                                            o.thickness.size(), o.files.size()));
  if (!o.calibrate.empty() && o.calibrate != "iiso" && o.calibrate != "tensor")
    throw std::invalid_argument(fmt::format("--calibrate \"{}\": one of iiso, tensor", o.calibrate));
  if (o.response != "homogeneous" && o.response != "solver")
    throw std::invalid_argument(fmt::format("--response \"{}\": one of homogeneous, solver", o.response));
  RheologyResult r;
  r.window_lo = w[0];
  r.window_hi = w[1];
  r.ratio = o.ratio;
  r.used_hi = 0.0;
  for (std::size_t f = 0; f < o.files.size(); ++f) {
    const CsvTable tb = read_csv(o.files[f]);
    double d = 0.0, h0 = 0.0;
    if (o.diameter) d = *o.diameter;
    else if (auto m = tb.meta_number("diameter")) d = *m;
    else throw DataError(fmt::format("{}: no diameter: give --diameter or a '# diameter = ...' line", tb.path));
    if (!o.thickness.empty()) h0 = o.thickness.size() == 1 ? o.thickness[0] : o.thickness[f];
    else if (auto m = tb.meta_number("thickness")) h0 = *m;
    else throw DataError(fmt::format("{}: no thickness h0: give --thickness or a '# thickness = ...' line", tb.path));
    r.specimens.push_back(reduce_rheometer(tb, d, h0, w[0], w[1], o.rate_points));
    r.clipped = r.clipped || r.specimens.back().clipped;
    r.used_hi = std::max(r.used_hi, r.specimens.back().window_hi);
  }
  std::vector<double> app;
  for (const auto& s : r.specimens) app.push_back(s.eta_E_apparent);
  r.eta_E_apparent = mean(app);
  r.eta_E_apparent_std = sample_std(app);
  r.eta_S = r.eta_E_apparent / r.ratio;

  if (!o.calibrate.empty()) {
    optimize::SqueezeFitOptions fo;
    fo.base = calibration_params(o);
    fo.ratio = o.ratio;
    fo.fit_ratio = o.fit_ratio;
    fo.response = o.response == "solver" ? optimize::Response::solver : optimize::Response::homogeneous;
    fo.solver.steps = o.solver_steps;
    std::vector<optimize::SqueezeSpecimen> sp;
    for (const auto& s : r.specimens)
      sp.push_back({s.file, {s.t, s.h, s.rate}, s.stress, s.window});
    r.fit = optimize::fit_squeeze_viscosity(sp, fo);
    r.calibrated = true;
    std::vector<double> each;
    for (std::size_t i = 0; i < sp.size(); ++i) {
      r.specimens[i].model_stress = r.fit.model_stress[i];
      if (sp.size() > 1) {
        optimize::SqueezeFitOptions fi = fo;
        fi.fit_ratio = false;
        fi.ratio = r.fit.ratio;
        fi.eta_E_start = r.fit.eta_E;
        r.specimens[i].eta_E_model = optimize::fit_squeeze_viscosity({sp[i]}, fi).eta_E;
      } else {
        r.specimens[i].eta_E_model = r.fit.eta_E;
      }
      each.push_back(r.specimens[i].eta_E_model);
    }
    r.eta_E_model_std = sample_std(each);
    const auto& A = fo.base.A0;
    r.model = fmt::format("{} viscosity, {} closure, A0 = [{:g}, {:g}, {:g}, {:g}, {:g}, {:g}], {} response", o.calibrate,
                          o.closure, A.xx, A.yy, A.zz, A.xy, A.xz, A.yz,
                          o.response == "solver" ? "single-element solver" : "homogeneous lubricated squeeze");
  }
  return r;
}

namespace {

void write_outputs(const RheologyResult& r, const std::string& dir) {
  fs::create_directories(dir);
  Plot ps{"Rheometer: true stress against true strain (Eq. 1)", "true strain ln(h0/h)", "true stress (MPa)", {}, {}};
  Plot pr{"Rheometer: true strain rate (Eq. 1)", "true strain ln(h0/h)", "strain rate -hdot/h (1/s)", {}, {}};
  ps.x_marks = {r.window_lo, r.used_hi};
  pr.x_marks = ps.x_marks;
  for (const auto& s : r.specimens) {
    ps.series.push_back({stem(s.file), s.strain, s.stress});
    pr.series.push_back({stem(s.file), s.strain, s.rate});
    std::ofstream out(fs::path(dir) / (stem(s.file) + "_reduced.csv"));
    out << "time,gap,strain,strain_rate,stress" << (s.model_stress.empty() ? "" : ",stress_model") << "\n";
    for (std::size_t i = 0; i < s.t.size(); ++i) {
      out << fmt::format("{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}", s.t[i], s.h[i], s.strain[i], s.rate[i], s.stress[i]);
      if (!s.model_stress.empty()) out << fmt::format(",{:.9g}", s.model_stress[i]);
      out << "\n";
    }
  }
  if (r.calibrated)
    for (const auto& s : r.specimens) {
      PlotSeries m{stem(s.file) + " model", s.strain, s.model_stress};
      m.dashed = true;
      ps.series.push_back(m);
    }
  write_plot(ps, (fs::path(dir) / "rheology_stress_strain.svg").string());
  write_plot(pr, (fs::path(dir) / "rheology_strain_rate.svg").string());
}

}  // namespace

int run_rheology_tool(const RheologyOptions& o, std::ostream& out) {
  const RheologyResult r = analyze_rheology(o);
  if (!o.plots_dir.empty()) write_outputs(r, o.plots_dir);
  const std::string clip_note =
      r.clipped ? fmt::format("window: true strain {:g} to {:g} requested, clipped to the data: {:g} to {:.4g}",
                              r.window_lo, r.window_hi, r.window_lo, r.used_hi)
                : fmt::format("window: true strain {:g} to {:g}", r.window_lo, r.window_hi);
  if (o.json) {
    nlohmann::json j;
    j["window_requested"] = {r.window_lo, r.window_hi};
    j["window"] = {r.window_lo, r.used_hi};
    j["window_clipped"] = r.clipped;
    j["window_note"] = clip_note;
    j["ratio"] = r.ratio;
    j["eta_E_apparent"] = r.eta_E_apparent;
    j["eta_E_apparent_std"] = r.eta_E_apparent_std;
    j["eta_S"] = r.eta_S;
    nlohmann::json sp = nlohmann::json::array();
    for (const auto& s : r.specimens) {
      nlohmann::json e;
      e["file"] = s.file;
      e["diameter"] = s.diameter;
      e["h0"] = s.h0;
      e["samples"] = s.t.size();
      e["window"] = {s.window_lo, s.window_hi};
      e["window_clipped"] = s.clipped;
      e["window_samples"] = s.window.size();
      e["sigma_avg"] = s.sigma_avg;
      e["strain_rate_avg"] = s.rate_avg;
      e["eta_E_apparent"] = s.eta_E_apparent;
      if (r.calibrated) e["eta_E_model"] = s.eta_E_model;
      sp.push_back(e);
    }
    j["specimens"] = sp;
    if (r.calibrated) {
      j["eta_E_model"] = r.fit.eta_E;
      j["eta_S_model"] = r.fit.eta_S;
      j["calibration"] = {{"model", r.model},
                          {"viscosity", o.calibrate},
                          {"closure", o.closure},
                          {"response", o.response},
                          {"eta_E_model", r.fit.eta_E},
                          {"eta_S_model", r.fit.eta_S},
                          {"ratio", r.fit.ratio},
                          {"ratio_fitted", r.fit.ratio_fitted},
                          {"ratio_identifiable", r.fit.ratio_identifiable},
                          {"note", r.fit.note},
                          {"eta_E_model_std", r.eta_E_model_std},
                          {"residual_rms", r.fit.rms},
                          {"residual_relative", r.fit.rms_relative},
                          {"evaluations", r.fit.evaluations},
                          {"algorithm", r.fit.algorithm},
                          {"stop_reason", r.fit.stop_reason}};
    }
    out << j.dump(2) << "\n";
    return 0;
  }
  out << fmt::format("rheometer data reduction (seed Eqs. 1-2), {} specimen(s)\n", r.specimens.size());
  out << clip_note << "\n";
  out << fmt::format("{:<28} {:>8} {:>8} {:>8} {:>16} {:>14} {:>14}{}\n", "specimen", "phi0 mm", "h0 mm", "samples",
                     "window samples", "sigma_avg MPa", "rate_avg 1/s",
                     "   eta_E apparent MPa*s" + std::string(r.calibrated ? "   eta_E model MPa*s" : ""));
  for (const auto& s : r.specimens) {
    out << fmt::format("{:<28} {:>8.4g} {:>8.4g} {:>8} {:>16} {:>14.5g} {:>14.5g} {:>23.5g}", fs::path(s.file).filename().string(),
                       s.diameter, s.h0, s.t.size(), s.window.size(), s.sigma_avg, s.rate_avg, s.eta_E_apparent);
    if (r.calibrated) out << fmt::format(" {:>20.5g}", s.eta_E_model);
    out << "\n";
  }
  const double cv = r.eta_E_apparent > 0 ? r.eta_E_apparent_std / r.eta_E_apparent : 0.0;
  out << fmt::format("eta_E (apparent, Eq. 2) = {:.4g} MPa*s, scatter {:.3g} MPa*s ({:.2g} %, sample std over {})\n",
                     r.eta_E_apparent, r.eta_E_apparent_std, 100.0 * cv, r.specimens.size());
  out << fmt::format("eta_S = eta_E / {:g} = {:.4g} MPa*s\n", r.ratio, r.eta_S);
  if (r.calibrated) {
    out << fmt::format("model-consistent fit ({}):\n", r.model);
    out << fmt::format("  eta_E = {:.5g} MPa*s, eta_S = {:.5g} MPa*s (ratio {:.4g}{}), per-specimen scatter {:.3g} MPa*s\n",
                       r.fit.eta_E, r.fit.eta_S, r.fit.ratio, r.fit.ratio_fitted ? ", fitted" : ", fixed",
                       r.eta_E_model_std);
    out << fmt::format("  residual {:.4g} MPa rms ({:.3g} % of the mean window stress), {} model evaluations, {} ({})\n",
                       r.fit.rms, 100.0 * r.fit.rms_relative, r.fit.evaluations, r.fit.algorithm, r.fit.stop_reason);
    if (!r.fit.note.empty()) out << "  " << r.fit.note << "\n";
    out << fmt::format("  case file: materials.<name>.eta_E = {:.5g}, eta_S = {:.5g} (the apparent {:.4g} is what "
                       "the squeeze measures, 3 eta* under this model, not eta_E)\n",
                       r.fit.eta_E, r.fit.eta_S, r.eta_E_apparent);
  }
  if (!o.plots_dir.empty())
    out << fmt::format("plots and reduced data: {}/rheology_stress_strain.svg, rheology_strain_rate.svg, *_reduced.csv\n",
                       o.plots_dir);
  return 0;
}

}  // namespace lamiflow::characterize
