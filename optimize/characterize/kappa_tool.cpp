#include "optimize/characterize/kappa_tool.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "reports/svg_plot.hpp"
#include "core/numeric/interp.hpp"
#include "core/simulation.hpp"
#include "optimize/squeeze_response.hpp"

namespace lamiflow::characterize {

using reports::Plot;
using reports::PlotSeries;

namespace fs = std::filesystem;

namespace {

/// A0 in the element frame: the cyclic permutation (e'1, e'2, e'3) with e'2 = the press axis.
std::vector<double> to_element_frame(const std::vector<double>& a, int axis) {
  // a = [A11, A22, A33, A12, A13, A23]
  if (axis == 1) return a;
  if (axis == 2) return {a[1], a[2], a[0], a[5], a[3], a[4]};  // e' = (y, z, x)
  return {a[2], a[0], a[1], a[4], a[5], a[3]};                 // axis 0: e' = (z, x, y)
}

double mean_coordinate(const Mesh& m, const std::string& set, int axis) {
  const auto it = m.node_sets.find(set);
  if (it == m.node_sets.end() || it->second.empty())
    throw std::invalid_argument(fmt::format("node set '{}' does not exist in the mesh", set));
  const std::vector<double>& c = axis == 0 ? m.x : axis == 1 ? m.y : m.z;
  double s = 0.0;
  for (const auto i : it->second) s += c[i];
  return s / static_cast<double>(it->second.size());
}

double extent(const Mesh& m, int axis) {
  const std::vector<double>& c = axis == 0 ? m.x : axis == 1 ? m.y : m.z;
  const auto [lo, hi] = std::minmax_element(c.begin(), c.end());
  return *hi - *lo;
}

std::string choose_material(const Case& c, const std::string& wanted) {
  if (!wanted.empty()) {
    const auto it = c.materials.find(wanted);
    if (it == c.materials.end())
      throw std::invalid_argument(fmt::format("--material {}: the case has no [materials.{}]", wanted, wanted));
    if (it->second.type != "suspension")
      throw std::invalid_argument(fmt::format("--material {}: type = \"{}\", the kappa tool needs a suspension",
                                              wanted, it->second.type));
    return wanted;
  }
  std::set<std::string> used;
  if (c.layers.empty()) {
    for (const auto& [n, m] : c.materials)
      if (m.type == "suspension") used.insert(n);
  } else {
    for (const auto& l : c.layers)
      if (c.materials.count(l.material) && c.materials.at(l.material).type == "suspension") used.insert(l.material);
  }
  if (used.empty()) throw std::invalid_argument("the case has no suspension (LFT) material");
  if (used.size() > 1) {
    std::string names;
    for (const auto& n : used) names += (names.empty() ? "" : ", ") + n;
    throw std::invalid_argument(fmt::format("the case has several suspension materials ({}): choose one with --material", names));
  }
  return *used.begin();
}

}  // namespace

KappaModel kappa_element_model(const Case& c, const std::string& wanted) {
  KappaModel km;
  km.material = choose_material(c, wanted);
  MaterialSection mat = c.materials.at(km.material);
  for (const auto& l : c.layers)
    if (l.material == km.material && !l.A0.empty()) {
      mat.A0 = l.A0;
      km.notes.push_back("A0 from the first layer of that material");
      break;
    }
  const ModelSpec spec = build_model(c);
  std::vector<std::vector<double>> history;  // [t, speed] of the element's top face, mm/s
  double end_time = 0.0;
  int press_bc = -1;
  for (std::size_t i = 0; i < c.bcs.size(); ++i)
    if (c.bcs[i].press) {
      press_bc = static_cast<int>(i);
      break;
    }
  bool press_tool = false;
  for (const auto& t : c.tools) press_tool |= t.motion == "press";
  if (press_bc >= 0) {
    // A prescribed platen: velocity * history(t), the gap to gap_to.
    const BcSection& b = c.bcs[static_cast<std::size_t>(press_bc)];
    km.source = fmt::format("bc[{}] (press = true, nodes = \"{}\")", press_bc, b.nodes);
    km.process_axis = b.components.at(0)[0] - 'x';
    const double xp = mean_coordinate(spec.mesh, b.nodes, km.process_axis);
    // The far side: the gap_to set, else the centre of the mesh (the gap is then the extent).
    const double xg = b.gap_to.empty() ? mean_coordinate(spec.mesh, "all", km.process_axis)
                                       : mean_coordinate(spec.mesh, b.gap_to, km.process_axis);
    km.h0 = b.gap_to.empty() ? extent(spec.mesh, km.process_axis) : std::abs(xp - xg);
    const double towards = (xg - xp) * b.velocity;
    if (!(towards > 0.0))
      throw std::invalid_argument(fmt::format("bc[{}].velocity = {} mm/s moves '{}' away from '{}': it does not compress",
                                              press_bc, b.velocity, b.nodes, b.gap_to.empty() ? "the far face" : b.gap_to));
    const double v = std::abs(b.velocity);
    if (b.history.empty()) {
      history = {{0.0, v}};
    } else {
      for (const auto& r : b.history) history.push_back({r.at(0), v * r.at(1)});
    }
    end_time = c.time.end_time;
    TimeFunction f;
    for (const auto& r : history) f.t.push_back(r[0]), f.value.push_back(r[1]);
    // Stroke: the integral of the speed over the run (trapezoidal, fine steps).
    const int n = 20000;
    for (int k = 0; k < n; ++k) {
      const double ta = end_time * k / n, tb = end_time * (k + 1) / n;
      km.stroke += 0.5 * (f(ta) + f(tb)) * (tb - ta);
    }
  } else if (press_tool) {
    // The [press] with a moving tool: the element is the charge, from first contact on.
    const auto& d = c.press.direction;
    int axis = -1;
    for (int k = 0; k < 3; ++k)
      if (std::abs(std::abs(d[k]) - 1.0) < 1e-9 && std::abs(d[(k + 1) % 3]) < 1e-9 && std::abs(d[(k + 2) % 3]) < 1e-9) axis = k;
    if (axis < 0)
      throw std::invalid_argument(fmt::format("press.direction = [{}, {}, {}]: the kappa tool needs a direction along x, y or z",
                                              d[0], d[1], d[2]));
    km.source = "[press] with a moving tool";
    km.process_axis = axis;
    km.h0 = extent(spec.mesh, axis);
    double g0 = c.press.initial_gap;
    if (!(g0 > 0.0)) {
      const ToolSection* mv = nullptr;
      const ToolSection* fx = nullptr;
      for (const auto& t : c.tools) {
        if (t.motion == "press" && !mv) mv = &t;
        if (t.motion != "press" && t.shape != "mesh" && !fx) fx = &t;
      }
      g0 = (mv && fx && mv->shape != "mesh") ? std::abs(mv->point[axis] - fx->point[axis]) : km.h0;
    }
    const double gf = c.press.final_gap;
    if (!(gf < km.h0))
      throw std::invalid_argument(fmt::format("press.final_gap = {} mm is not below the charge thickness {} mm along the "
                                              "press direction: the press never compresses the charge",
                                              gf, km.h0));
    if (g0 < km.h0 - 1e-9)
      throw std::invalid_argument(fmt::format("the initial press gap {} mm is below the charge thickness {} mm", g0, km.h0));
    const auto speed_at = [&](double gap, double t) {
      double s = c.press.speed;
      const auto& sch = c.press.schedule;
      if (!sch.empty()) {
        std::vector<std::pair<double, double>> pts;
        for (const auto& r : sch) pts.emplace_back(r.at(0), r.at(1));
        std::sort(pts.begin(), pts.end());
        if (gap <= pts.front().first) s = pts.front().second;
        else if (gap >= pts.back().first) s = pts.back().second;
        else
          for (std::size_t i = 1; i < pts.size(); ++i)
            if (gap <= pts[i].first) {
              const double w = (gap - pts[i - 1].first) / (pts[i].first - pts[i - 1].first);
              s = (1 - w) * pts[i - 1].second + w * pts[i].second;
              break;
            }
      }
      return c.press.ramp_time > 0.0 ? s * std::min(1.0, t / c.press.ramp_time) : s;
    };
    // Integrate the press kinematics; keep the part after contact (gap <= h0).
    double vmin = c.press.speed;
    for (const auto& r : c.press.schedule) vmin = std::min(vmin, r.at(1));
    if (!(vmin > 0.0)) throw std::invalid_argument("press: the speed (or a schedule speed) is not positive");
    const double t_est = (g0 - gf) / vmin + c.press.ramp_time;
    const double dt = t_est / 200000.0;
    double t = 0.0, g = g0, tc = -1.0;
    std::vector<std::vector<double>> raw;
    while (g > gf && t < 10.0 * t_est) {
      const double s = speed_at(g, t);
      if (tc < 0.0 && g <= km.h0 + 1e-12) tc = t;
      if (tc >= 0.0) raw.push_back({t - tc, s});
      g -= s * dt;
      t += dt;
    }
    if (tc < 0.0) tc = t;
    raw.push_back({t - tc, speed_at(std::max(g, gf), t)});
    const std::size_t every = std::max<std::size_t>(1, raw.size() / 400);
    for (std::size_t i = 0; i < raw.size(); i += every) history.push_back(raw[i]);
    if (history.back()[0] != raw.back()[0]) history.push_back(raw.back());
    end_time = raw.back()[0];
    km.stroke = km.h0 - gf;
    if (c.press.capacity > 0.0) km.notes.push_back("press.capacity is ignored (the element follows the speed schedule)");
    if (g0 > km.h0) km.notes.push_back(fmt::format("the press closes {:.4g} mm before it touches the charge", g0 - km.h0));
  } else {
    throw std::invalid_argument("the case has no press: give a bc with press = true or a tool with motion = \"press\"");
  }
  if (!(end_time > 0.0)) throw std::invalid_argument("the compression lasts no time (time.end_time or the press schedule)");

  Case& e = km.element;
  e.info.title = fmt::format("kappa: single element of '{}'", c.info.title);
  e.mesh.type = "block";
  e.mesh.block.size = {km.h0, km.h0, km.h0};
  e.mesh.block.divisions = {1, 1, 1};
  e.mesh.block.stack_axis = "y";
  mat.A0 = to_element_frame(mat.A0, km.process_axis);
  e.materials[km.material] = mat;
  BcSection roll, sx, sz, top;
  roll.type = "fixed", roll.nodes = "ymin", roll.components = {"y"};
  sx.type = "symmetry", sx.nodes = "xmin", sx.components = {"x"};
  sz.type = "symmetry", sz.nodes = "zmin", sz.components = {"z"};
  top.type = "velocity", top.nodes = "ymax", top.components = {"y"}, top.velocity = -1.0;
  top.history = history;
  top.press = true, top.gap_to = "ymin";
  e.bcs = {roll, sx, sz, top};
  e.time = c.time;
  e.time.end_time = end_time;
  if (e.time.mass_scaling == "off" && !(e.time.dt > 0.0)) {
    e.time.mass_scaling = "fixed";
    e.time.target_dt = end_time / 20000.0;
    km.notes.push_back(fmt::format("the case has no mass scaling: the element uses fixed scaling to {:.3g} s (inertia "
                                   "negligible in this slow flow, V10)",
                                   e.time.target_dt));
  }
  e.output.frames = 200;
  e.output.history_every = 0;
  e.output.progress_seconds = 0.0;
  e.output.write_frames = true;
  return km;
}

namespace {

class ElementRecorder final : public OutputSink {
 public:
  explicit ElementRecorder(KappaHistory& h) : m_h(h) {}
  void on_frame(const Simulation& s) override {
    const auto& sets = s.mesh().node_sets;
    double top = 0.0, bot = 0.0;
    for (const auto i : sets.at("ymax")) top += s.y()[i];
    for (const auto i : sets.at("ymin")) bot += s.y()[i];
    m_h.t.push_back(s.time());
    m_h.gap.push_back(top / static_cast<double>(sets.at("ymax").size()) - bot / static_cast<double>(sets.at("ymin").size()));
    m_h.sigma22.push_back(s.stress(1)[0]);
    m_h.pressure.push_back(s.pressure()[0]);
    m_h.J.push_back(s.jacobian()[0]);
    m_h.kappa.push_back(s.kappa()[0]);
  }

 private:
  KappaHistory& m_h;
};

/// Runs the element case; fills the frame history and the incompressible closed form.
std::unique_ptr<Simulation> run_element(const Case& e, KappaHistory& h) {
  ModelSpec spec = build_model(e);
  const SuspensionParams p = std::get<SuspensionParams>(spec.materials.at(0).law);
  const BoundaryCondition top = spec.bcs.back();
  auto sim = std::make_unique<Simulation>(std::move(spec));
  ElementRecorder rec(h);
  const RunSummary sum = sim->run(&rec);
  h.max_volume_error = sum.max_volume_error;
  h.steps = sum.steps;
  // V1: the incompressible homogeneous solution along y, sigma22 = -3 eta* v/h under IISO.
  optimize::SqueezeHistory sh;
  for (std::size_t k = 0; k < h.t.size(); ++k) {
    if (!sh.t.empty() && !(h.t[k] > sh.t.back())) continue;
    sh.t.push_back(h.t[k]);
    sh.h.push_back(h.gap[k]);
    sh.rate.push_back(std::abs(top.value * top.history(h.t[k])) / h.gap[k]);
  }
  const std::vector<double> cf = optimize::homogeneous_squeeze_stress(p, sh, 1);
  h.sigma22_closed_form.clear();
  for (std::size_t k = 0, j = 0; k < h.t.size(); ++k) {
    while (j + 1 < sh.t.size() && sh.t[j] < h.t[k]) ++j;
    h.sigma22_closed_form.push_back(-cf[j]);
  }
  return sim;
}

/// Comparisons skip the start-up transient: the first STARTUP of the run, in which an
/// impulsively started platen (V1) sets the element moving.
constexpr double STARTUP = 0.05;

double closed_form_error(const KappaHistory& h) {
  double emax = 0.0, smax = 0.0;
  for (std::size_t k = 0; k < h.t.size(); ++k) {
    if (h.t[k] < STARTUP * h.t.back()) continue;
    emax = std::max(emax, std::abs(h.sigma22[k] - h.sigma22_closed_form[k]));
    smax = std::max(smax, std::abs(h.sigma22_closed_form[k]));
  }
  return smax > 0.0 ? emax / smax : 0.0;
}

}  // namespace

KappaResult analyze_kappa(const KappaOptions& o, const CaseReader& read_case) {
  if (o.frames < 2) throw std::invalid_argument(fmt::format("--frames = {} must be >= 2", o.frames));
  std::vector<std::string> sets = o.sets;
  sets.push_back("output.progress_seconds=0");
  const Case process = read_case(o.case_file, sets);
  KappaResult r;
  r.model = kappa_element_model(process, o.material);
  r.model.element.output.frames = o.frames;
  Case adaptive = r.model.element;
  MaterialSection& ma = adaptive.materials.at(r.model.material);
  ma.kappa_mode = "adaptive";
  r.kappa_initial = ma.kappa;
  const auto sim = run_element(adaptive, r.adaptive);
  // The representative kappa: its time average over the adaptive run (seed A2.2, Fig. A3b).
  const auto& ht = sim->history().at("time");
  const auto& hk = sim->history().at("kappa_mean");
  r.history_t = ht;
  r.history_kappa = hk;
  double integral = 0.0;
  for (std::size_t i = 1; i < ht.size(); ++i) integral += 0.5 * (hk[i] + hk[i - 1]) * (ht[i] - ht[i - 1]);
  r.kappa_average = ht.back() > ht.front() ? integral / (ht.back() - ht.front()) : hk.back();
  double s = 0.0;
  for (const double k : hk) s += k;
  r.kappa_sample_mean = s / static_cast<double>(hk.size());
  r.kappa_min = *std::min_element(hk.begin(), hk.end());
  r.kappa_max = *std::max_element(hk.begin(), hk.end());

  Case fixed = r.model.element;
  MaterialSection& mf = fixed.materials.at(r.model.material);
  mf.kappa_mode = "fixed";
  mf.kappa = r.kappa_average;
  run_element(fixed, r.fixed);

  double smax = 0.0;
  for (std::size_t k = 0; k < r.adaptive.t.size(); ++k) {
    if (r.adaptive.t[k] < STARTUP * r.adaptive.t.back()) continue;
    const double sf = interp_linear(r.fixed.t, r.fixed.sigma22, r.adaptive.t[k]);
    r.stress_difference = std::max(r.stress_difference, std::abs(r.adaptive.sigma22[k] - sf));
    smax = std::max(smax, std::abs(r.adaptive.sigma22[k]));
  }
  r.stress_difference_rel = smax > 0.0 ? r.stress_difference / smax : 0.0;
  r.closed_form_error_adaptive = closed_form_error(r.adaptive);
  r.closed_form_error_fixed = closed_form_error(r.fixed);
  r.final_volume_error_adaptive = 1.0 - r.adaptive.J.back();
  r.final_volume_error_fixed = 1.0 - r.fixed.J.back();
  return r;
}

int run_kappa_tool(const KappaOptions& o, const CaseReader& read_case, std::ostream& out) {
  const KappaResult r = analyze_kappa(o, read_case);
  const KappaModel& m = r.model;
  const char axis = static_cast<char>('x' + m.process_axis);
  if (!o.plots_dir.empty()) {
    fs::create_directories(o.plots_dir);
    Plot pk{"Adaptive kappa, Eq. (19), single element", "time (s)", "kappa (MPa)", {}, {}};
    pk.series.push_back({"adaptive kappa", r.history_t, r.history_kappa});
    PlotSeries avg{"time average", {r.history_t.front(), r.history_t.back()}, {r.kappa_average, r.kappa_average}};
    avg.dashed = true;
    pk.series.push_back(avg);
    write_plot(pk, (fs::path(o.plots_dir) / "kappa_history.svg").string());
    Plot ps{"sigma22 of the single element", "time (s)", "sigma22 (MPa)", {}, {}};
    ps.series.push_back({"adaptive kappa", r.adaptive.t, r.adaptive.sigma22});
    ps.series.push_back({fmt::format("fixed kappa = {:.4g} MPa", r.kappa_average), r.fixed.t, r.fixed.sigma22});
    PlotSeries cf{"incompressible closed form", r.adaptive.t, r.adaptive.sigma22_closed_form};
    cf.dashed = true;
    ps.series.push_back(cf);
    write_plot(ps, (fs::path(o.plots_dir) / "kappa_stress.svg").string());
    Plot pj{"Volume change 1 - J", "time (s)", "1 - J (-)", {}, {}};
    std::vector<double> ja, jf;
    for (const double j : r.adaptive.J) ja.push_back(1.0 - j);
    for (const double j : r.fixed.J) jf.push_back(1.0 - j);
    pj.series.push_back({"adaptive kappa", r.adaptive.t, ja});
    pj.series.push_back({"fixed kappa", r.fixed.t, jf});
    write_plot(pj, (fs::path(o.plots_dir) / "kappa_volume.svg").string());
  }
  if (o.json) {
    nlohmann::json j;
    j["case"] = o.case_file;
    j["material"] = m.material;
    j["source"] = m.source;
    j["process_axis"] = std::string(1, axis);
    j["h0"] = m.h0;
    j["stroke"] = m.stroke;
    j["end_time"] = m.element.time.end_time;
    j["A0_element"] = m.element.materials.at(m.material).A0;
    j["kappa_initial"] = r.kappa_initial;
    j["kappa_average"] = r.kappa_average;
    j["kappa_sample_mean"] = r.kappa_sample_mean;
    j["kappa_min"] = r.kappa_min;
    j["kappa_max"] = r.kappa_max;
    j["stress_difference"] = r.stress_difference;
    j["stress_difference_relative"] = r.stress_difference_rel;
    j["closed_form_error_adaptive"] = r.closed_form_error_adaptive;
    j["closed_form_error_fixed"] = r.closed_form_error_fixed;
    j["volume_error_adaptive"] = r.adaptive.max_volume_error;
    j["volume_error_fixed"] = r.fixed.max_volume_error;
    j["final_volume_loss_adaptive"] = r.final_volume_error_adaptive;
    j["final_volume_loss_fixed"] = r.final_volume_error_fixed;
    j["notes"] = m.notes;
    nlohmann::json h;
    h["time"] = r.adaptive.t;
    h["gap"] = r.adaptive.gap;
    h["kappa"] = r.adaptive.kappa;
    h["sigma22_adaptive"] = r.adaptive.sigma22;
    h["sigma22_fixed"] = r.fixed.sigma22;
    h["sigma22_closed_form"] = r.adaptive.sigma22_closed_form;
    j["history"] = h;
    out << j.dump(2) << "\n";
    return 0;
  }
  out << fmt::format("adaptive kappa (seed A2.2, Eq. 19) for '{}'\n", m.element.info.title);
  out << fmt::format("single element: {:.4g} mm cube of '{}', compressed along y (the case's {} axis) by {:.4g} mm "
                     "in {:.4g} s; from {}\n",
                     m.h0, m.material, axis, m.stroke, m.element.time.end_time, m.source);
  const auto& A = m.element.materials.at(m.material).A0;
  out << fmt::format("A0 in the element frame: [{:g}, {:g}, {:g}, {:g}, {:g}, {:g}]\n", A[0], A[1], A[2], A[3], A[4], A[5]);
  for (const auto& n : m.notes) out << "note: " << n << "\n";
  out << fmt::format("{:>10} {:>10} {:>12} {:>14} {:>14} {:>12}\n", "time s", "gap mm", "kappa MPa", "sigma22 adapt",
                     "sigma22 fixed", "1 - J adapt");
  const std::size_t n = r.adaptive.t.size();
  for (std::size_t k = 0; k < n; k += std::max<std::size_t>(1, n / 10))
    out << fmt::format("{:>10.4g} {:>10.4g} {:>12.4g} {:>14.5g} {:>14.5g} {:>12.3e}\n", r.adaptive.t[k], r.adaptive.gap[k],
                       r.adaptive.kappa[k], r.adaptive.sigma22[k], interp_linear(r.fixed.t, r.fixed.sigma22, r.adaptive.t[k]),
                       1.0 - r.adaptive.J[k]);
  out << fmt::format("kappa: initial {:.4g}, min {:.4g}, max {:.4g} MPa; time average {:.4g} MPa (mean of the samples "
                     "{:.4g}); the seed's representative value is 88.7 MPa for its conditions\n",
                     r.kappa_initial, r.kappa_min, r.kappa_max, r.kappa_average, r.kappa_sample_mean);
  out << fmt::format("rerun with fixed kappa = {:.4g} MPa: max |sigma22 difference| {:.3g} MPa ({:.3g} % of max "
                     "|sigma22|; here and below after the start-up, the first 5 % of the run)\n",
                     r.kappa_average, r.stress_difference, 100.0 * r.stress_difference_rel);
  out << fmt::format("volume error max |J - 1|: adaptive {:.3g} %, fixed {:.3g} % (final volume loss {:.3g} % and "
                     "{:.3g} %)\n",
                     100.0 * r.adaptive.max_volume_error, 100.0 * r.fixed.max_volume_error,
                     100.0 * r.final_volume_error_adaptive, 100.0 * r.final_volume_error_fixed);
  out << fmt::format("sigma22 against the incompressible closed form (V1): adaptive {:.3g} %, fixed {:.3g} % of max "
                     "|sigma22|\n",
                     100.0 * r.closed_form_error_adaptive, 100.0 * r.closed_form_error_fixed);
  out << fmt::format("case file: materials.{}.kappa = {:.4g}\n", m.material, r.kappa_average);
  return 0;
}

}  // namespace lamiflow::characterize
