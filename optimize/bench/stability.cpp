#include "optimize/bench/stability.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <fmt/format.h>
#include <omp.h>

#include "geometry/model_builder.hpp"
#include "core/contact/rigid_tool.hpp"
#include "core/element/hex8.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/materials/orientation/orientation.hpp"
#include "core/simulation.hpp"
#include "core/time/accuracy.hpp"

namespace lamiflow::optimize {
namespace fs = std::filesystem;

namespace {

// Table 2 of the seed paper.
constexpr double ETA_E = 4.7, ETA_S = 0.094, RHO_LFT = 1.455e-9;
/// eta* = eta_S + (eta_E - 3 eta_S) / 12: V1/V3(a) viscosity for A planar isotropic (or
/// random in the plane normal to the press), both viscosity models.
constexpr double eta_star(double eta_e, double eta_s) { return eta_s + (eta_e - 3.0 * eta_s) / 12.0; }

// Tolerances (every finished run must meet them; see core/README.md "Stability stress tests").
/// V8: energy balance as a fraction of the external work.
constexpr double TOL_ENERGY = 0.01;
/// V10 is exact for the homogeneous squeeze at constant speed, but the start-up (ramp) and the
/// mass added by dynamic scaling as the elements thin leave transients of the inertia term's
/// own size: `bench squeeze` measured the force error within 12 % of the V10 term at an 18 %
/// term. The force tolerance gets 15 % of the V10 term on top of the case's tolerance.
constexpr double V10_MODEL_SHARE = 0.15;
/// Contact with a rigid tool: penetration after a step is round-off (core/README.md, 1e-15 mm measured).
constexpr double TOL_PENETRATION = 1e-6;  // mm
/// Eigenvalues and trace of A after project_admissible: it accepts A when its principal minors
/// are >= 0, so an eigenvalue at 0 can sit a few round-offs of the minors below it.
constexpr double TOL_ADMISSIBLE = 1e-9;

std::string fmt_num(double v) { return fmt::format("{:g}", v); }

/// Base of every squeeze-disk case: kappa 1e3 (|J - 1| <= 2e-4 at h = 2 mm), quiet, history only.
std::vector<std::string> disk(bool quick, std::vector<std::string> extra) {
  std::vector<std::string> s = {"materials.lft.kappa=1e3", "output.progress_seconds=0", "output.write_frames=false"};
  if (quick)
    s.insert(s.end(), {"mesh.cylinder.core_divisions=2", "mesh.cylinder.ring_divisions=2", "layers[0].divisions=1"});
  s.insert(s.end(), extra.begin(), extra.end());
  return s;
}

StabilityCase squeeze_case(std::string group, std::string parameter, bool quick, std::vector<std::string> extra,
                           double coeff = 3.0 * eta_star(ETA_E, ETA_S)) {
  StabilityCase c;
  c.group = std::move(group);
  c.parameter = std::move(parameter);
  c.scene = "squeeze_disk.toml";
  c.sets = disk(quick, std::move(extra));
  c.coeff = coeff;
  c.r0 = 20.0;
  c.h0 = 4.0;
  // The ramp ends at 0.1 s; the start-up transient of the mass-scaled flow is up to 3.7e-3 at
  // 0.2 s (disk 2x2x8; tensor at eta_E/eta_S = 1000) and below 3e-4 from 0.3 s on.
  c.t_start = 0.3;
  return c;
}

/// V1-type block (templates/scenes/block25.toml, compressed along y, lateral faces free).
StabilityCase block_case(std::string group, std::string parameter, std::vector<std::string> extra) {
  StabilityCase c;
  c.group = std::move(group);
  c.parameter = std::move(parameter);
  c.scene = "block25.toml";
  c.sets = {"materials.lft.kappa=1e4", "output.progress_seconds=0", "output.write_frames=false"};
  c.sets.insert(c.sets.end(), extra.begin(), extra.end());
  c.coeff = 3.0 * eta_star(ETA_E, ETA_S);
  c.kappa = 1e4;
  c.h0 = 1.0;
  // The platen starts impulsively: samples from 0.1 s on, 10 times the inertial-viscous time
  // rho a^2 / eta* = 0.01 s of the mass-scaled 1 mm block (rho ~ 4.8e-3 at target_dt 1e-5).
  c.t_start = 0.1;
  c.ramp = 0.0;
  // Lateral inertia of the 1 x 1 mm cross-section (a quarter of a 2 x 2 mm square, see the
  // corner case): estimated by V10 with R^2 = (8/3) a^2, a = 1 mm; allowed in full.
  c.r0 = std::sqrt(8.0 / 3.0);
  c.inertia_bound = true;
  return c;
}

/// The ridge scene (templates/scenes/stability/ridge.toml): mm between the block and the apex
/// of the ridge at t = 0.
constexpr double RIDGE_CLEARANCE = 0.5;

// --- checks ----------------------------------------------------------------------------------

/// Largest edge over smallest edge of any element of the reference mesh.
double max_aspect_ratio(const Mesh& m) {
  static constexpr int EDGES[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                       {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  double worst = 1.0;
  for (std::size_t e = 0; e < m.n_elements(); ++e) {
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (const auto& ed : EDGES) {
      const auto a = m.hex[8 * e + ed[0]], b = m.hex[8 * e + ed[1]];
      const double l = std::hypot(m.x[a] - m.x[b], m.y[a] - m.y[b], m.z[a] - m.z[b]);
      lo = std::min(lo, l);
      hi = std::max(hi, l);
    }
    worst = std::max(worst, hi / lo);
  }
  return worst;
}

bool all_finite(const Simulation& s, std::string& where) {
  for (const auto& [k, v] : s.history())
    for (double x : v)
      if (!std::isfinite(x)) {
        where = "history/" + k;
        return false;
      }
  for (auto f : {s.x(), s.y(), s.z(), s.vx(), s.vy(), s.vz()})
    for (double x : f)
      if (!std::isfinite(x)) {
        where = "node fields";
        return false;
      }
  for (int k = 0; k < 6; ++k)
    for (double x : s.orientation(k))
      if (!std::isfinite(x)) {
        where = "orientation";
        return false;
      }
  return true;
}

/// Smallest eigenvalue and largest trace error of A over the elements (core's symmetric
/// eigen solver, the one the admissibility test of Eq. 9's update uses).
void orientation_bounds(const Simulation& s, double& min_eig, double& trace_err) {
  min_eig = std::numeric_limits<double>::infinity();
  trace_err = 0.0;
  for (std::size_t e = 0; e < s.n_elements(); ++e) {
    const Sym3<double> A{s.orientation(0)[e], s.orientation(1)[e], s.orientation(2)[e],
                         s.orientation(3)[e], s.orientation(4)[e], s.orientation(5)[e]};
    double lmin = 0.0;
    orientation::is_admissible(A, 1e-9, &lmin);
    min_eig = std::min(min_eig, lmin);
    trace_err = std::max(trace_err, std::abs(trace(A) - 1.0));
  }
}

void check_squeeze(const StabilityCase& c, const Simulation& s, StabilityResult& r, bool trace) {
  const auto& h = s.history();
  const double area0 = reference_volume(s.mesh()) / c.h0;
  double worst = 0.0, worst_tol = c.tol, v10_max = 0.0;
  // Start-up: the ramp, then 5 relaxation times eta / kappa of the penalty pressure towards its
  // quasi-static J (eta = coeff / 3: 0.05 s at kappa = 10, Table 2 viscosities).
  const double t_start = std::max(c.t_start, c.ramp + 5.0 * (c.coeff / 3.0) / c.kappa);
  double t_worst = 0.0, h_worst = 0.0;
  for (std::size_t i = 0; i < h.at("time").size(); ++i) {
    if (h.at("time")[i] < t_start) continue;
    const double gap = h.at("gap")[i];
    // Penalty volume change of the homogeneous squeeze: p = |sigma| / 3 (sigma_rr = 0, tr tau = 0),
    // J = 1 - p / kappa. J follows h, so tr D = dJ/dt / J = -(p / kappa) v / h: the deviatoric
    // rate, and with it |sigma|, is smaller by the factor 1 - p / (3 kappa) (first order in p / kappa).
    const double sigma_inc = c.coeff * c.v / gap;
    const double p = sigma_inc / 3.0;
    const double sigma = sigma_inc * (1.0 - p / (3.0 * c.kappa));
    const double J = 1.0 - p / c.kappa;
    double v10 = 0.0;
    if (c.r0 > 0.0) {
      // V10: mean platen stress of the inertial homogeneous squeeze adds (3/16) rho (v/h)^2 R^2.
      const double rho = RHO_LFT * (1.0 + h.at("added_mass_ratio")[i]);
      const double R2 = c.r0 * c.r0 * c.h0 / gap / J;
      v10 = 3.0 / 16.0 * rho * (c.v / gap) * (c.v / gap) * R2 / sigma;
    }
    const double f_exact = sigma * area0 * (c.h0 / gap) * J * (c.inertia_bound ? 1.0 : 1.0 + v10);
    const double err = std::abs(h.at("press_force")[i] / f_exact - 1.0);
    if (trace && i % 50 == 0)
      fmt::print(stderr, "t {:.4g} gap {:.4g} F {:.5g} F_exact {:.5g} rel {:.3e} V10 {:.3e}\n", h.at("time")[i], gap,
                 h.at("press_force")[i], f_exact, h.at("press_force")[i] / f_exact - 1.0, v10);
    const double tol = c.tol + (c.inertia_bound ? 1.0 : V10_MODEL_SHARE) * v10;
    v10_max = std::max(v10_max, v10);
    if (err / tol > worst / worst_tol) {
      worst = err;
      worst_tol = tol;
      t_worst = h.at("time")[i];
      h_worst = gap;
    }
  }
  r.error = worst;
  r.tol = worst_tol;
  const double w = std::abs(h.at("external_work").back());
  const double ebal = std::abs(h.at("energy_error").back()) / std::max(w, 1e-300);
  const double ke = kinetic_ratio(s);
  r.pass = worst <= worst_tol && ebal <= TOL_ENERGY && ke <= QUASI_STATIC_KE_RATIO;
  double a[3] = {0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    for (double x : s.orientation(k)) a[k] += x;
    a[k] /= static_cast<double>(s.n_elements());
  }
  r.detail = fmt::format("worst at t = {:.3g} s, h = {:.3g} mm; V10 term <= {:.2g}; KE/W {:.2g}; energy balance {:.2g}; added mass {:.3g}; "
                         "max aspect ratio {:.3g}; mean A11, A22, A33 at the end {:.3f}, {:.3f}, {:.3f}",
                         t_worst, h_worst, v10_max, ke, ebal, h.at("added_mass_ratio").back(), max_aspect_ratio(s.mesh()), a[0],
                         a[1], a[2]);
  if (ke > QUASI_STATIC_KE_RATIO) r.detail += fmt::format(" (KE/W > {:g}: inertia-dominated, `run` warns)", QUASI_STATIC_KE_RATIO);
  if (c.flag_inertia) r.pass = ke > QUASI_STATIC_KE_RATIO && ebal <= TOL_ENERGY;
  if (ebal > TOL_ENERGY) r.detail += fmt::format(" (> {:g})", TOL_ENERGY);
}

void check_ridge(const Simulation& s, StabilityResult& r) {
  const auto& h = s.history();
  const double gap0 = h.at("gap").front();
  double early = 0.0, pen = 0.0, fmin = 0.0;
  for (std::size_t i = 0; i < h.at("time").size(); ++i) {
    // Before the press has moved the block by the clearance, nothing can touch the ridge (the
    // block only lags behind the press plane, it never runs ahead of it).
    if (gap0 - h.at("gap")[i] < RIDGE_CLEARANCE - 1e-3) early = std::max(early, h.at("tool_force_ridge")[i]);
    pen = std::max(pen, h.at("max_penetration")[i]);
    fmin = std::min(fmin, h.at("press_force")[i]);
  }
  const double w = std::abs(h.at("external_work").back());
  const double ebal = std::abs(h.at("energy_error").back()) / std::max(w, 1e-300);
  r.error = early;  // N: must be exactly 0
  r.tol = 0.0;
  r.pass = early == 0.0 && pen <= TOL_PENETRATION && fmin >= 0.0 && ebal <= TOL_ENERGY;
  r.detail = fmt::format("ridge force before reach {:.3g} N (must be 0), max penetration {:.2g} mm, min press force {:.3g} N, "
                         "energy balance {:.2g}, final ridge force {:.3g} N",
                         early, pen, fmin, ebal, h.at("tool_force_ridge").back());
}

void check_admissible(const Simulation& s, StabilityResult& r) {
  double min_eig, trace_err;
  orientation_bounds(s, min_eig, trace_err);
  const auto& h = s.history();
  const double ebal = std::abs(h.at("energy_error").back()) / std::max(std::abs(h.at("external_work").back()), 1e-300);
  // project_admissible clips negative eigenvalues and renormalises the trace every step.
  r.pass = min_eig >= -TOL_ADMISSIBLE && trace_err <= TOL_ADMISSIBLE && ebal <= TOL_ENERGY;
  r.error = -1.0;
  r.detail = fmt::format("min eigenvalue of A {:.2g}, |tr A - 1| {:.2g}, energy balance {:.2g} (no closed form: V3(b))",
                         min_eig, trace_err, ebal);
}

}  // namespace

double reference_volume(const Mesh& m) {
  double v = 0.0;
  for (std::size_t e = 0; e < m.n_elements(); ++e) {
    double x[8], y[8], z[8];
    gather_hex_nodes(m, e, x, y, z);
    v += 8.0 * det(hex8::parametric_gradient(x, y, z));
  }
  return v;
}

double kinetic_ratio(const Simulation& s) { return quasi_static(s.history()).ke_w_max_late; }

std::vector<StabilityCase> stability_cases(bool quick) {
  std::vector<StabilityCase> out;
  const double eta3 = 3.0 * eta_star(ETA_E, ETA_S);
  const auto add = [&](StabilityCase c, bool in_quick, bool error_ok, std::string note) {
    c.error_ok = error_ok;
    c.note = std::move(note);
    if (!quick || in_quick) out.push_back(std::move(c));
  };

  // 1. Time step: a fixed step f times the estimate (mass scaling to 4e-5 s at safety 1, so
  //    every scaled element's estimate is the target).
  for (double f : {0.5, 0.75, 1.0, 1.25, 1.5, 3.0, 10.0}) {
    const bool q = f == 1.0 || f == 1.5 || f == 10.0;
    add(squeeze_case("time step factor", fmt_num(f), quick, {"time.safety=1", fmt::format("time.dt={:g}", f * 4e-5)}), q,
        f > 1.0, f <= 1.0 ? "V3(a) force" : "V3(a) force or a clean error");
  }
  // 2. Viscosity ratio eta_E / eta_S with eta_E = 4.7 (IISO; tensor at the ends).
  for (double ratio : {3.0, 10.0, 50.0, 300.0, 1000.0}) {
    const double es = ETA_E / ratio;
    const bool q = ratio == 3.0 || ratio == 1000.0;
    add(squeeze_case("eta_E/eta_S", fmt_num(ratio) + " (iiso)", quick, {fmt::format("materials.lft.eta_S={:.17g}", es)},
                     3.0 * eta_star(ETA_E, es)),
        q, false, "V3(a) force, eta* = eta_S + (eta_E - 3 eta_S)/12");
    if (ratio == 3.0 || ratio == 1000.0)
      add(squeeze_case("eta_E/eta_S", fmt_num(ratio) + " (tensor)", quick,
                       {fmt::format("materials.lft.eta_S={:.17g}", es), "materials.lft.viscosity=\"tensor\""},
                       3.0 * eta_star(ETA_E, es)),
          false, false, "V3(a) force");
  }
  // 3. Penalty kappa (the closed form carries J = 1 - p / kappa).
  for (double k : {10.0, 100.0, 1e3, 1e4, 1e5}) {
    StabilityCase c = squeeze_case("kappa (MPa)", fmt_num(k), quick, {fmt::format("materials.lft.kappa={:g}", k)});
    c.kappa = k;
    // The penalty pressure settles on its quasi-static J with the relaxation time eta* / kappa
    // (0.05 s at kappa = 10): check_squeeze waits 5 of them after the ramp (0.1 s).
    add(c, k == 10.0 || k == 1e5, false, "V3(a) force with J = 1 - p/kappa");
  }
  // 4. Element aspect ratio: V1 blocks of flat and tall elements (closed form for any block),
  //    and a disk with 8 elements through 4 mm.
  {
    // Flat elements in one column (the thin direction along the press): the column's zig-zag
    // (hourglass) mode grows under the compressive stress, held only by the viscous hourglass
    // control c_hg (8/3) eta sqrt(A_max), far weaker than a thin element's physical resistance
    // to it (core/README.md "Known limitations"). AR 10 holds with hourglass = 1 or a 5x smaller
    // target step; AR 20 does not.
    StabilityCase c = block_case("aspect ratio", "10 (flat: 1 x 0.1 x 1), target_dt 1e-5",
                                 {"mesh.block.size=[1.0, 1.0, 1.0]", "mesh.block.divisions=[1, 10, 1]"});
    c.limitation = "flat elements in a column";
    add(c, false, false, "V1 force");
    add(block_case("aspect ratio", "10 (flat), target_dt 1e-5, hourglass 1",
                   {"mesh.block.size=[1.0, 1.0, 1.0]", "mesh.block.divisions=[1, 10, 1]", "materials.lft.hourglass=1"}),
        true, false, "V1 force");
    add(block_case("aspect ratio", "10 (flat), target_dt 2e-6",
                   {"mesh.block.size=[1.0, 1.0, 1.0]", "mesh.block.divisions=[1, 10, 1]", "time.target_dt=2e-6"}),
        false, false, "V1 force");
    StabilityCase d = block_case("aspect ratio", "20 (flat: 1 x 0.05 x 1), target_dt 1e-5, hourglass 1",
                                 {"mesh.block.size=[1.0, 1.0, 1.0]", "mesh.block.divisions=[1, 20, 1]", "materials.lft.hourglass=1"});
    d.limitation = "flat elements in a column";
    add(d, false, false, "V1 force");
  }
  add(block_case("aspect ratio", "10 (tall: 0.1 x 1 x 0.1)", {"mesh.block.size=[1.0, 1.0, 1.0]", "mesh.block.divisions=[10, 1, 10]"}),
      true, false, "V1 force");
  {
    StabilityCase c = squeeze_case("aspect ratio", "disk 2x2x8", false,
                                   {"mesh.cylinder.core_divisions=2", "mesh.cylinder.ring_divisions=2", "layers[0].divisions=8",
                                    "time.target_dt=5e-6"});
    add(c, false, false, "V3(a) force");
  }
  // 5. Compression to 10 % of the initial thickness.
  {
    StabilityCase c = block_case("compression to 10 %", "V1 cube 1 -> 0.1 mm", {"mesh.block.size=[1.0, 1.0, 1.0]",
                                 "mesh.block.divisions=[1, 1, 1]", "time.end_time=0.9"});
    add(c, true, false, "V1 force to h = 0.1 mm");
    StabilityCase d = squeeze_case("compression to 10 %", "disk 4 -> 0.4 mm, fixed scaling", quick,
                                   {"time.end_time=3.65", "time.mass_scaling=\"fixed\""});
    add(d, false, false, "V3(a) force to h = 0.4 mm");
    // Dynamic mass scaling to a fixed target adds mass as the elements thin: rho ~ (h0/h)^2 and
    // the V10 term ~ (h0/h)^4, inertia-dominated at h = 0.4 mm.
    StabilityCase e = squeeze_case("compression to 10 %", "disk 4 -> 0.4 mm, dynamic scaling", quick, {"time.end_time=3.65"});
    e.flag_inertia = true;
    add(e, false, true, "inertia-dominated: flagged by KE/W (run warns)");
  }
  // 6. Contact with sharp mold corners.
  {
    StabilityCase c;
    c.group = "sharp corners";
    c.parameter = "three-plane corner";
    c.scene = "stability/corner.toml";
    c.coeff = eta3;
    c.h0 = 2.0;
    c.kappa = 1e3;
    // Inertia of the homogeneous flow in the 8 x 8 mm square the corner model is a quarter of:
    // the mean of (3/8) rho (v/h)^2 (a^2 - x^2 + a^2 - y^2) over the square is (1/2) rho (v/h)^2 a^2,
    // V10's (3/16) rho (v/h)^2 R^2 with R^2 = (8/3) a^2, a = 4 mm at h0 (an estimate: the square's
    // free faces are not stress-free in it, hence the V10 allowance).
    c.r0 = 4.0 * std::sqrt(8.0 / 3.0);
    c.inertia_bound = true;
    add(c, true, false, "V3(a) force (walls = symmetry planes)");
    StabilityCase d;
    d.group = "sharp corners";
    d.parameter = "60-degree STL ridge";
    d.scene = "stability/ridge.toml";
    d.check = StabilityCheck::ridge;
    add(d, true, true, "no contact before reach, no penetration; or a clean error");
  }
  // 7. Initial orientation at the edge of the admissible set (eigenvalues 0 and 1).
  {
    add(squeeze_case("orientation edge", "A0 = e3 e3 (iiso)", quick, {"materials.lft.A0=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]"}, ETA_E),
        true, false, "sigma_zz = -eta_E v/h (fibres along the press, a fixed point of Eq. 9)");
    {
      // Eq. (11) with the fibres along the compression: a tilt theta of the fibres adds
      // (eta_E - 3 eta_S) D33 theta to tau13, a negative stiffness (viscous fibre buckling);
      // the homogeneous solution is unstable and the force collapses once the tilt has grown
      // (core/README.md "Known limitations"). IISO's scalar viscosity has no such term.
      StabilityCase c = squeeze_case("orientation edge", "A0 = e3 e3 (tensor)", quick,
                                     {"materials.lft.A0=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]", "materials.lft.viscosity=\"tensor\""}, ETA_E);
      c.limitation = "Eq. 11 fibre buckling";
      add(c, false, false, "sigma_zz = -eta_E v/h");
    }
    StabilityCase c = squeeze_case("orientation edge", "A0 = e1 e1 (tensor)", quick,
                                   {"materials.lft.A0=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "materials.lft.viscosity=\"tensor\"",
                                    "time.target_dt=1e-5", "time.end_time=1.05"},
                                   4.0 * ETA_E * ETA_S / (ETA_E + ETA_S));
    c.r0 = 0.0;    // V10 is derived for the isotropic flow; inertia term estimated <= 0.6 % (V3(c) test)
    c.tol = 1e-2;  // as V3(c)
    add(c, false, false, "V3(c) force, sigma_zz = -4 eta_E eta_S/(eta_E + eta_S) v/h");
    StabilityCase d = squeeze_case("orientation edge", "A0 = e1 e1 (iiso)", quick,
                                   {"materials.lft.A0=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "time.end_time=1.05"});
    d.check = StabilityCheck::admissible;
    add(d, true, false, "A admissible (V3(b): known limitation, no closed form)");
  }
  // 8. Press speed: slow and fast, with the mass-scaling target scaled by 1/v (the V10 term,
  //    rho v/h R^2/(16 eta*) with rho ~ dt, stays that of 1 mm/s) and fast with the target kept.
  for (double v : {0.01, 100.0}) {
    StabilityCase c = squeeze_case("press speed (mm/s)", fmt_num(v) + ", target_dt 4e-5/v", quick,
                                   {fmt::format("bc[1].velocity={:g}", -v), fmt::format("bc[1].history=[[0.0, 0.0], [{:g}, 1.0]]", 0.1 / v),
                                    fmt::format("time.end_time={:g}", 2.05 / v), fmt::format("time.target_dt={:g}", 4e-5 / v)});
    c.v = v;
    c.t_start = 0.3 / v;
    c.ramp = 0.1 / v;
    add(c, true, false, "V3(a) force");
  }
  {
    const double v = 100.0;
    StabilityCase c = squeeze_case("press speed (mm/s)", "100, target_dt 4e-5", quick,
                                   {fmt::format("bc[1].velocity={:g}", -v), fmt::format("bc[1].history=[[0.0, 0.0], [{:g}, 1.0]]", 0.1 / v),
                                    fmt::format("time.end_time={:g}", 2.05 / v)});
    c.v = v;
    c.t_start = 0.3 / v;
    c.ramp = 0.1 / v;
    c.flag_inertia = true;
    add(c, true, true, "inertia-dominated: flagged by KE/W (run warns)");
  }
  // 9. Accuracy presets: time.target_dt = 0 takes the target from the V10 inertia budget of
  //    time.accuracy; the force error against the inertia-free closed form must stay within it.
  for (const char* a : {"draft", "standard", "fine"}) {
    StabilityCase c = squeeze_case("accuracy preset", a, quick, {"time.target_dt=0", fmt::format("time.accuracy=\"{}\"", a)});
    c.r0 = 0.0;  // no V10 correction: the preset's budget is the error against the inertia-free force
    c.tol = accuracy_inertia_budget(a);
    add(c, true, false, "V3(a) force within the preset's inertia budget");
  }
  return out;
}

StabilityResult run_stability_case(const StabilityCase& c, const std::string& scenes_dir, const CaseReader& read_case, bool trace) {
  StabilityResult r;
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<Simulation> sim;
  try {
    const std::string file = (fs::path(scenes_dir) / c.scene).string();
    std::vector<std::string> sets = c.sets;
    sets.push_back("output.progress_seconds=0");
    sim = std::make_unique<Simulation>(geometry::make_model(read_case(file, sets)));  // reads the STL
  } catch (const std::exception& e) {
    r.outcome = "bad input";
    r.detail = e.what();
    return r;
  }
  try {
    const RunSummary s = sim->run(nullptr);
    r.steps = s.steps;
  } catch (const SimulationError& e) {
    r.steps = e.step;
    r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const bool clean = e.step >= 0 && e.element >= 0 && std::isfinite(e.position[0]) && std::isfinite(e.position[1]) &&
                       std::isfinite(e.position[2]) && std::string(e.what()).find("step") != std::string::npos;
    r.outcome = clean ? "clean error" : "unclear error";
    r.pass = clean && c.error_ok;
    r.detail = e.what();
    return r;
  }
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string where;
  if (!all_finite(*sim, where)) {
    r.outcome = "NaN";
    r.detail = "non-finite values in " + where + " of a finished run";
    return r;
  }
  switch (c.check) {
    case StabilityCheck::squeeze: check_squeeze(c, *sim, r, trace); break;
    case StabilityCheck::ridge: check_ridge(*sim, r); break;
    case StabilityCheck::admissible: check_admissible(*sim, r); break;
  }
  r.outcome = r.pass ? (c.flag_inertia ? "flagged" : "ok") : (c.limitation.empty() ? "WRONG" : "off: " + c.limitation);
  return r;
}

int bench_stability(const StabilityBenchOptions& o, const CaseReader& read_case) {
  if (o.threads > 0) omp_set_num_threads(o.threads);
  fmt::print("| group | parameter | expected | outcome | error vs closed form | tolerance | steps | wall (s) | measured / message |\n"
             "|---|---|---|---|---|---|---|---|---|\n");
  int failed = 0;
  for (const StabilityCase& c : stability_cases(o.quick)) {
    if (!o.group.empty() && c.group.find(o.group) == std::string::npos) continue;
    if (!o.parameter.empty() && c.parameter.find(o.parameter) == std::string::npos) continue;
    StabilityCase cc = c;
    cc.sets.insert(cc.sets.end(), o.sets.begin(), o.sets.end());
    const StabilityResult r = run_stability_case(cc, o.scenes, read_case, o.trace);
    failed += r.pass || !c.limitation.empty() ? 0 : 1;
    std::string detail = r.detail;
    std::replace(detail.begin(), detail.end(), '|', '/');
    std::replace(detail.begin(), detail.end(), '\n', ' ');
    fmt::print("| {} | {} | {} | {}{} | {} | {} | {} | {:.2f} | {} |\n", c.group, c.parameter, c.note, r.outcome,
               r.pass || !c.limitation.empty() ? "" : " (FAIL)", r.error >= 0 ? fmt::format("{:.2e}", r.error) : "-",
               r.error >= 0 ? fmt::format("{:.2e}", r.tol) : "-", r.steps, r.wall_seconds, detail);
    std::fflush(stdout);
  }
  fmt::print("\n{} case(s) failed\n", failed);
  return failed == 0 ? 0 : 1;
}

}  // namespace lamiflow::optimize
