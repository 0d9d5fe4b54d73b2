#include "optimize/bench/carrier_bench.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <variant>

#include <fmt/format.h>
#include <omp.h>

#include "geometry/model_builder.hpp"
#include "core/element/hex8.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/numeric/interp.hpp"
#include "core/simulation.hpp"

namespace lamiflow::optimize {

namespace {

/// Elements binned by their initial plan bounding box, for finding the element that holds a
/// material point of another mesh.
class PointLocator {
 public:
  explicit PointLocator(const Mesh& m) : m_mesh(m) {
    const std::size_t ne = m.n_elements();
    if (ne == 0) return;
    double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0, hsum = 0.0;
    m_box.resize(ne);
    for (std::size_t e = 0; e < ne; ++e) {
      // The element's own box (not started from the running bounds of the elements before it,
      // which made every box reach back to the mesh's minimum: every element in every cell).
      constexpr double big = std::numeric_limits<double>::max();
      std::array<double, 6> b{big, big, big, -big, -big, -big};
      for (int a = 0; a < 8; ++a) {
        const std::int32_t n = m.hex[8 * e + a];
        b[0] = std::min(b[0], m.x[n]);
        b[1] = std::min(b[1], m.y[n]);
        b[2] = std::min(b[2], m.z[n]);
        b[3] = std::max(b[3], m.x[n]);
        b[4] = std::max(b[4], m.y[n]);
        b[5] = std::max(b[5], m.z[n]);
      }
      m_box[e] = b;
      x0 = std::min(x0, b[0]);
      y0 = std::min(y0, b[1]);
      x1 = std::max(x1, b[3]);
      y1 = std::max(y1, b[4]);
      hsum += std::max(b[3] - b[0], b[4] - b[1]);
    }
    m_h = std::max(hsum / static_cast<double>(ne), 1e-9);
    m_x0 = x0 - 1e-6;
    m_y0 = y0 - 1e-6;
    m_nx = static_cast<int>((x1 - m_x0) / m_h) + 2;
    m_ny = static_cast<int>((y1 - m_y0) / m_h) + 2;
    m_cells.assign(static_cast<std::size_t>(m_nx) * m_ny, {});
    for (std::size_t e = 0; e < ne; ++e) {
      const auto& b = m_box[e];
      for (int i = cell(b[0], m_x0); i <= cell(b[3], m_x0); ++i)
        for (int j = cell(b[1], m_y0); j <= cell(b[4], m_y0); ++j)
          m_cells[static_cast<std::size_t>(i) * m_ny + j].push_back(static_cast<std::int32_t>(e));
    }
  }

  /// The element holding p in the initial configuration and p's natural coordinates there;
  /// the candidate with the smallest excursion |xi|_inf when p lies in none (a point on the
  /// outline of another discretisation). -1 when there is no candidate.
  long find(const std::array<double, 3>& p, std::array<double, 3>& xi) const {
    if (m_cells.empty()) return -1;
    const int i = std::clamp(cell(p[0], m_x0), 0, m_nx - 1), j = std::clamp(cell(p[1], m_y0), 0, m_ny - 1);
    long best = -1;
    double best_ex = std::numeric_limits<double>::max();
    const double tol = 1e-6 * m_h;
    // First the elements of p's own cell whose box holds p: a point inside the mesh lies in one
    // of them, and every element whose box does not hold it has an excursion above 1, so this
    // finds what the search below would (on a shared face either neighbour, which interpolate
    // the same position) with a few Newton solves instead of the whole neighbourhood's; the
    // search below remains for points outside every element.
    for (std::int32_t e : m_cells[static_cast<std::size_t>(i) * m_ny + j]) {
      if (!near_box(e, p, tol, tol)) continue;
      std::array<double, 3> s;
      if (natural(e, p, s) <= 1.0 + 1e-9) {
        xi = s;
        return e;
      }
    }
    for (int di = -1; di <= 1; ++di)
      for (int dj = -1; dj <= 1; ++dj) {
        const int a = i + di, b = j + dj;
        if (a < 0 || b < 0 || a >= m_nx || b >= m_ny) continue;
        for (std::int32_t e : m_cells[static_cast<std::size_t>(a) * m_ny + b]) {
          if (!near_box(e, p, m_h, tol + m_h)) continue;
          std::array<double, 3> s;
          const double ex = natural(e, p, s);
          if (ex < best_ex) {
            best_ex = ex;
            best = e;
            xi = s;
          }
          if (ex <= 1.0 + 1e-9) return e;
        }
      }
    return best;
  }

 private:
  int cell(double v, double v0) const { return static_cast<int>(std::floor((v - v0) / m_h)); }

  /// Whether p lies within m_xy (in plane) and m_z of element e's box.
  bool near_box(std::size_t e, const std::array<double, 3>& p, double m_xy, double m_z) const {
    const auto& bx = m_box[e];
    return !(p[0] < bx[0] - m_xy || p[0] > bx[3] + m_xy || p[1] < bx[1] - m_xy || p[1] > bx[4] + m_xy ||
             p[2] < bx[2] - m_z || p[2] > bx[5] + m_z);
  }

  /// Newton on x(xi) = p (trilinear map of element e); returns max |xi_i|, or the largest double
  /// when it does not converge.
  double natural(std::size_t e, const std::array<double, 3>& p, std::array<double, 3>& s) const {
    double X[8], Y[8], Z[8];
    gather_hex_nodes(m_mesh, e, X, Y, Z);
    s = {0.0, 0.0, 0.0};
    for (int it = 0; it < 20; ++it) {
      double r[3] = {-p[0], -p[1], -p[2]}, J[3][3] = {};
      for (int a = 0; a < 8; ++a) {
        const double fx = 1.0 + hex8::XI[a] * s[0], fy = 1.0 + hex8::ETA[a] * s[1], fz = 1.0 + hex8::ZETA[a] * s[2];
        const double N = 0.125 * fx * fy * fz;
        const double d[3] = {0.125 * hex8::XI[a] * fy * fz, 0.125 * hex8::ETA[a] * fx * fz, 0.125 * hex8::ZETA[a] * fx * fy};
        const double q[3] = {X[a], Y[a], Z[a]};
        for (int i = 0; i < 3; ++i) {
          r[i] += N * q[i];
          for (int k = 0; k < 3; ++k) J[i][k] += q[i] * d[k];
        }
      }
      const double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                         J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
      if (!(std::abs(det) > 0.0)) return std::numeric_limits<double>::max();
      const double inv[3][3] = {
          {(J[1][1] * J[2][2] - J[1][2] * J[2][1]) / det, (J[0][2] * J[2][1] - J[0][1] * J[2][2]) / det, (J[0][1] * J[1][2] - J[0][2] * J[1][1]) / det},
          {(J[1][2] * J[2][0] - J[1][0] * J[2][2]) / det, (J[0][0] * J[2][2] - J[0][2] * J[2][0]) / det, (J[0][2] * J[1][0] - J[0][0] * J[1][2]) / det},
          {(J[1][0] * J[2][1] - J[1][1] * J[2][0]) / det, (J[0][1] * J[2][0] - J[0][0] * J[2][1]) / det, (J[0][0] * J[1][1] - J[0][1] * J[1][0]) / det}};
      double step = 0.0;
      for (int i = 0; i < 3; ++i) {
        const double d = inv[i][0] * r[0] + inv[i][1] * r[1] + inv[i][2] * r[2];
        s[i] -= d;
        step = std::max(step, std::abs(d));
      }
      for (double& v : s) v = std::clamp(v, -3.0, 3.0);
      if (step < 1e-12) return std::max({std::abs(s[0]), std::abs(s[1]), std::abs(s[2])});
    }
    // Not converged (a far or distorted element): not a candidate. Its last iterate can lie
    // inside [-1, 1]^3 while x(xi) is millimetres from p, and was taken as p's element.
    return std::numeric_limits<double>::max();
  }

  const Mesh& m_mesh;
  std::vector<std::array<double, 6>> m_box;
  std::vector<std::vector<std::int32_t>> m_cells;
  double m_h = 1.0, m_x0 = 0.0, m_y0 = 0.0;
  int m_nx = 0, m_ny = 0;
};

std::array<double, 3> centroid(const Mesh& m, std::size_t e, const std::vector<double>& x, const std::vector<double>& y,
                               const std::vector<double>& z) {
  std::array<double, 3> c{0.0, 0.0, 0.0};
  for (int a = 0; a < 8; ++a) {
    const std::int32_t n = m.hex[8 * e + a];
    c[0] += 0.125 * x[n];
    c[1] += 0.125 * y[n];
    c[2] += 0.125 * z[n];
  }
  return c;
}

/// Value at gap g of a history whose gap does not increase with time (linear in the gap).
double at_gap(const std::vector<double>& gap, const std::vector<double>& v, double g) {
  if (gap.empty()) return std::numeric_limits<double>::quiet_NaN();
  if (g >= gap.front()) return v.front();
  for (std::size_t j = 1; j < gap.size(); ++j) {
    if (gap[j] > g) continue;
    const double d = gap[j - 1] - gap[j];
    if (!(d > 0.0)) return v[j];
    const double w = (gap[j - 1] - g) / d;
    return lerp_weighted(v[j - 1], v[j], w);
  }
  return v.back();
}

std::string fmt_controls(const CarrierControls& c) {
  return fmt::format("target_dt {:g} s, mesh {:g} mm, {} per layer, k = {}, {}{}", c.target_dt, c.mesh_size,
                     c.layer_divisions, c.orientation_interval, c.closure, c.model.empty() ? "" : ", " + c.model);
}

}  // namespace

std::vector<std::string> reduced_carrier_sets(const CarrierControls& c) {
  const long d = c.layer_divisions;
  std::vector<std::string> sets = {"mesh.charge.symmetry=\"quarter\"", "tray.length=500", "tray.width=400", "tray.depth=40",
          "tray.flange_width=80", "tray.corner_radius=30", "tray.bottom_fillet=10", "tray.flange_fillet=6",
          "tray.mesh_size=15", "charges[0].length=420", "charges[0].width=320",
          "charges[0].corner_chamfer=0",  // square corners, as the small-tray test
          "time.selective_mass=\"off\"",  // lumped scaling, as the table in core/README.md was measured
          "tray.curvature_segments=12",    // the fillet triangulation it was measured with
          // The penalty, press and volume check the table was measured with (the scene now holds
          // the LFT's volume and has a press capacity: core/README.md "Forming quality of the
          // tray scenes"; on this reduced tray the woven layer then gives way in compression).
          "materials.lft.kappa_mode=\"fixed\"", "press.capacity=0", "time.max_volume_change=0.75",
          // Fully Lagrangian, as the tables were measured (the scene now remaps its LFT layers;
          // --set time.remap_interval=20 measures the remapped reduced carrier).
          "time.remap_interval=0",
          // The woven sheet as large as the LFT sheets, as the tables were measured (the scene now
          // cuts it one element short: mesh.woven_edge_rings).
          "mesh.woven_edge_rings=0",
          fmt::format("charges[0].mesh_size={:g}", c.mesh_size), fmt::format("layers[0].divisions={}", d),
          fmt::format("layers[1].divisions={}", d), fmt::format("layers[2].divisions={}", d),
          "press.schedule=[[41.0, 20.0], [7.0, 20.0], [5.0, 2.0], [3.0, 2.0]]",
          fmt::format("time.target_dt={:g}", c.target_dt),
          fmt::format("time.orientation_interval={}", c.orientation_interval),
          "materials.lft.closure=\"" + c.closure + "\"",
          // First and last frame only, no sink: the last pass stores the fields (and brings
          // A up to date) and nothing is written.
          "output.frames=0", "output.progress_seconds=0"};
  if (!c.model.empty()) sets.push_back("materials.lft.model=\"" + c.model + "\"");
  return sets;
}

std::vector<std::string> quarter_carrier_sets(const CarrierControls& c) {
  const long d = c.layer_divisions;
  std::vector<std::string> sets = {"mesh.charge.symmetry=\"quarter\"", fmt::format("charges[0].mesh_size={:g}", c.mesh_size),
                                   fmt::format("layers[0].divisions={}", d), fmt::format("layers[1].divisions={}", 2 * d),
                                   fmt::format("layers[2].divisions={}", d), fmt::format("time.target_dt={:g}", c.target_dt),
                                   "output.frames=0", "output.progress_seconds=0"};
  return sets;
}

ConvergenceOptions quarter_convergence_defaults() {
  ConvergenceOptions o;
  o.model = CarrierModel::quarter;
  const double h = 5.4;  // templates/scenes/battery_carrier.toml charges[0].mesh_size
  o.base = {1e-4, h, 1, 1, "quadratic", ""};
  o.mesh_size = {2.0 * h, std::sqrt(2.0) * h, h};
  o.layer_divisions = {1, 2, 3};
  o.target_dt = {2e-4, 1e-4, 5e-5};
  return o;
}

namespace {

/// The --set list of one run: the carrier's own, then the command's overrides.
std::vector<std::string> run_sets(const CarrierControls& c, const std::vector<std::string>& extra, CarrierModel model) {
  std::vector<std::string> sets = model == CarrierModel::quarter ? quarter_carrier_sets(c) : reduced_carrier_sets(c);
  sets.insert(sets.end(), extra.begin(), extra.end());
  return sets;
}

}  // namespace

CarrierRun run_carrier(const std::string& scene, const CarrierControls& c, const std::vector<std::string>& extra,
                       const CaseReader& read_case, CarrierModel model) {
  CarrierRun r;
  r.controls = c;
  const std::vector<std::string> sets = run_sets(c, extra, model);
  try {
    Simulation sim(geometry::make_model(read_case(scene, sets)));
    r.n_elements = sim.n_elements();
    r.mesh = sim.mesh();
    const RunSummary s = sim.run(nullptr);
    r.steps = s.steps;
    r.wall = s.wall_seconds;
    r.added_mass = s.added_mass_ratio;
    r.energy_error = s.energy_balance_error;
    r.ke_w_late = s.ke_w_max_late;
    r.poor = s.poor_elements_max;
    r.inverted = s.inverted_elements_max;
    r.poor_behind_front = s.poor_elements_behind_front_max;
    r.lft_volume_error = s.max_volume_error_lft;
    r.gap_reached = s.gap_reached;
    r.x.assign(sim.x().begin(), sim.x().end());
    r.y.assign(sim.y().begin(), sim.y().end());
    r.z.assign(sim.z().begin(), sim.z().end());
    r.A.resize(sim.n_elements());
    r.lft.resize(sim.n_elements());
    for (std::size_t e = 0; e < sim.n_elements(); ++e) {
      for (int k = 0; k < 6; ++k) r.A[e][k] = sim.orientation(k)[e];
      r.lft[e] = std::holds_alternative<SuspensionParams>(sim.spec().materials[sim.element_material(e)].law);
    }
    r.gap = sim.history().at("gap");
    r.force = sim.history().at("press_force");
    r.ok = true;
  } catch (const std::exception& e) {
    r.message = e.what();
  }
  return r;
}

CarrierErrors compare_carrier_runs(const CarrierRun& ref, const CarrierRun& r) {
  CarrierErrors e;
  // Press force.
  const double fmax_ref = *std::max_element(ref.force.begin(), ref.force.end());
  const double fmax = *std::max_element(r.force.begin(), r.force.end());
  e.f_max = std::abs(fmax / fmax_ref - 1.0);
  e.f_end = std::abs(r.force.back() / ref.force.back() - 1.0);
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < ref.gap.size(); ++i) {
    const double g0 = ref.gap[i > 0 ? i - 1 : i], g1 = ref.gap[i + 1 < ref.gap.size() ? i + 1 : i];
    const double w = 0.5 * std::abs(g0 - g1);
    const double d = at_gap(r.gap, r.force, ref.gap[i]) - ref.force[i];
    num += w * d * d;
    den += w * ref.force[i] * ref.force[i];
  }
  e.f_l2 = den > 0.0 ? std::sqrt(num / den) : 0.0;
  // Orientation at the reference's LFT centroids, shape at the reference's nodes.
  const PointLocator loc(r.mesh);
  double sa = 0.0;
  std::size_t na = 0;
  for (std::size_t el = 0; el < ref.mesh.n_elements(); ++el) {
    if (!ref.lft[el]) continue;
    std::array<double, 3> xi{0.0, 0.0, 0.0};
    const long f = loc.find(centroid(ref.mesh, el, ref.mesh.x, ref.mesh.y, ref.mesh.z), xi);
    if (f < 0) continue;
    const auto& a = ref.A[el];
    const auto& b = r.A[f];
    double d2 = 0.0;
    for (int k = 0; k < 6; ++k) d2 += (k < 3 ? 1.0 : 2.0) * (a[k] - b[k]) * (a[k] - b[k]);
    sa += d2;
    e.a_max = std::max(e.a_max, std::sqrt(d2));
    ++na;
    ++e.a_points;
  }
  e.a_rms = na ? std::sqrt(sa / static_cast<double>(na)) : 0.0;
  double sx = 0.0;
  for (std::size_t n = 0; n < ref.mesh.n_nodes(); ++n) {
    std::array<double, 3> xi{0.0, 0.0, 0.0};
    const long f = loc.find({ref.mesh.x[n], ref.mesh.y[n], ref.mesh.z[n]}, xi);
    if (f < 0) continue;
    std::array<double, 3> p{0.0, 0.0, 0.0};
    for (int a = 0; a < 8; ++a) {
      const double N = 0.125 * (1.0 + hex8::XI[a] * xi[0]) * (1.0 + hex8::ETA[a] * xi[1]) * (1.0 + hex8::ZETA[a] * xi[2]);
      const std::int32_t m = r.mesh.hex[8 * f + a];
      p[0] += N * r.x[m];
      p[1] += N * r.y[m];
      p[2] += N * r.z[m];
    }
    const double d2 = (p[0] - ref.x[n]) * (p[0] - ref.x[n]) + (p[1] - ref.y[n]) * (p[1] - ref.y[n]) +
                      (p[2] - ref.z[n]) * (p[2] - ref.z[n]);
    sx += d2;
    ++e.x_points;
    e.x_max = std::max(e.x_max, std::sqrt(d2));
  }
  e.x_rms = e.x_points ? std::sqrt(sx / static_cast<double>(e.x_points)) : 0.0;
  return e;
}

int bench_carrier(const CarrierBenchOptions& opt, const CaseReader& read_case) {
  CarrierBenchOptions o = opt;
  if (o.quick) {
    // Seconds: a coarse reference and one variant per control.
    o.reference = {2e-4, 30.0, 1, 1, "quadratic", ""};
    o.target_dt = {4e-4};
    o.mesh_size = {40.0};
    o.layer_divisions = {};
    o.orientation_interval = {10};
    o.closure = {"hybrid"};
    o.all_coarse = false;
  }
  if (o.threads > 0) omp_set_num_threads(o.threads);
  // Bad input (a scene that is not there, a --set key or value it refuses) stops here with the
  // reader's message (file, key, value), before any run, instead of failing every row.
  (void)read_case(o.scene, run_sets(o.reference, o.sets, CarrierModel::reduced));
  std::vector<std::pair<std::string, std::pair<std::string, CarrierControls>>> plan;
  plan.push_back({"reference", {"-", o.reference}});
  // One control at a time away from the reference.
  const auto vary = [&](const char* control, const auto& values, auto member, const char* label) {
    for (const auto& v : values) {
      CarrierControls c = o.reference;
      if (c.*member == v) continue;  // the reference itself: nothing to compare
      c.*member = v;
      plan.push_back({control, {fmt::format(fmt::runtime(label), v), c}});
    }
  };
  vary("time.target_dt", o.target_dt, &CarrierControls::target_dt, "{:g} s");
  vary("in-plane mesh", o.mesh_size, &CarrierControls::mesh_size, "{:g} mm");
  vary("elements per layer", o.layer_divisions, &CarrierControls::layer_divisions, "{}");
  vary("time.orientation_interval", o.orientation_interval, &CarrierControls::orientation_interval, "{}");
  vary("closure (model)", o.closure, &CarrierControls::closure, "{}");
  vary("orientation model", o.model, &CarrierControls::model, "{}");
  if (o.all_coarse) {
    CarrierControls c = o.reference;
    if (!o.target_dt.empty()) c.target_dt = *std::max_element(o.target_dt.begin(), o.target_dt.end());
    if (!o.mesh_size.empty()) c.mesh_size = *std::max_element(o.mesh_size.begin(), o.mesh_size.end());
    if (!o.layer_divisions.empty()) c.layer_divisions = *std::min_element(o.layer_divisions.begin(), o.layer_divisions.end());
    plan.push_back({"all coarse", {fmt::format("{:g} s, {:g} mm, {} per layer", c.target_dt, c.mesh_size, c.layer_divisions), c}});
  }
  std::string extra;
  for (const auto& x : o.sets) extra += (extra.empty() ? "" : ", ") + x;
  fmt::print("Reduced carrier ({}): reference {}{}\n\n", o.scene, fmt_controls(o.reference),
             extra.empty() ? "" : "; overrides in every run: " + extra);
  std::optional<CarrierRun> ref;
  bool header = false;
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const auto& [group, pc] = plan[i];
    fmt::print(stderr, "bench carrier: run {}/{}: {} {} ({})\n", i + 1, plan.size(), group, pc.first, fmt_controls(pc.second));
    CarrierRun r = run_carrier(o.scene, pc.second, o.sets, read_case);
    if (i == 0) {
      if (!r.ok) {
        fmt::print("reference run failed: {}\n", r.message);
        return 1;
      }
      ref = std::move(r);
      fmt::print("Reference: {} elements, {} steps, {:.1f} s, added mass {:.3g}, KE/W (second half) {:.2g}, energy "
                 "balance {:.1e}; max press force {:.4g} N, final {:.4g} N at gap {:.4g} mm\n\n",
                 ref->n_elements, ref->steps, ref->wall, ref->added_mass, ref->ke_w_late, ref->energy_error,
                 *std::max_element(ref->force.begin(), ref->force.end()), ref->force.back(), ref->gap.back());
      continue;
    }
    if (!header) {
      fmt::print("| control | value | elements | steps | added mass | KE/W | wall (s) | max force error | final force error | "
                 "force L2 over gap | A RMS | A max | shape RMS (mm) | shape max (mm) |\n"
                 "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
      fmt::print("| reference | {} | {} | {} | {:.3g} | {:.2g} | {:.2f} | 0 | 0 | 0 | 0 | 0 | 0 | 0 |\n",
                 fmt_controls(ref->controls), ref->n_elements, ref->steps, ref->added_mass, ref->ke_w_late, ref->wall);
      header = true;
    }
    if (!r.ok) {
      std::string m = r.message;
      std::replace(m.begin(), m.end(), '|', '/');
      std::replace(m.begin(), m.end(), '\n', ' ');
      fmt::print("| {} | {} | - | - | - | - | - | failed: {} | | | | | | |\n", group, pc.first, m);
      std::fflush(stdout);
      continue;
    }
    const CarrierErrors e = compare_carrier_runs(*ref, r);
    fmt::print("| {} | {} | {} | {} | {:.3g} | {:.2g} | {:.2f} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |\n",
               group, pc.first, r.n_elements, r.steps, r.added_mass, r.ke_w_late, r.wall, e.f_max, e.f_end, e.f_l2, e.a_rms,
               e.a_max, e.x_rms, e.x_max);
    std::fflush(stdout);
  }
  return 0;
}

double observed_order(double h1, double h2, double h3, double d12, double d23) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!(h1 > h2 && h2 > h3 && h3 > 0.0 && d12 > 0.0 && d23 > 0.0)) return nan;
  const double l1 = std::log(h1 / h2), l2 = std::log(h2 / h3);
  if (std::abs(l1 - l2) <= 1e-9 * l1) return std::log(d12 / d23) / l1;
  // g(p) = (h1^p - h2^p) / (h2^p - h3^p) = (h2/h3)^p expm1(p l1) / expm1(p l2), increasing in p,
  // l1 / l2 at p = 0; compared in logarithms, since it spans many decades over the range.
  const auto log_g = [&](double p) {
    if (std::abs(p) < 1e-12) return std::log(l1 / l2);
    return p * l2 + std::log(std::expm1(p * l1) / std::expm1(p * l2));
  };
  const double target = std::log(d12 / d23);
  double lo = -20.0, hi = 20.0;
  if (!(log_g(lo) <= target && target <= log_g(hi))) return nan;
  for (int it = 0; it < 200 && hi - lo > 1e-13; ++it) {
    const double mid = 0.5 * (lo + hi);
    (log_g(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

int bench_convergence(const ConvergenceOptions& opt, const CaseReader& read_case) {
  ConvergenceOptions o = opt;
  if (o.quick) {
    o.base = {4e-4, 40.0, 1, 1, "quadratic", ""};
    o.mesh_size = {80.0, 40.0, 20.0};
    o.layer_divisions = {};
    o.target_dt = {8e-4, 4e-4, 2e-4};
  }
  if (o.threads > 0) omp_set_num_threads(o.threads);
  // Bad input stops here, before any run (as in bench_carrier).
  (void)read_case(o.scene, run_sets(o.base, o.sets, o.model));
  struct Series {
    std::string control;
    std::vector<std::string> labels;
    std::vector<CarrierControls> levels;
    double ratio = 0.0;  ///< refinement ratio of both steps (0: not constant)
    double h[3] = {0.0, 0.0, 0.0};  ///< the levels' sizes, coarse to fine (1/n for elements per layer)
  };
  std::vector<Series> plan;
  const auto ratio_of = [](double a, double b, double c) {
    const double r1 = a / b, r2 = b / c;
    return std::abs(r1 - r2) <= 1e-9 * r1 ? r1 : 0.0;
  };
  const auto add = [&](const char* name, const auto& values, auto member, const char* label, bool finer_is_larger) {
    if (values.size() != 3) return;
    Series sr{name, {}, {}, 0.0};
    for (const auto& v : values) {
      CarrierControls c = o.base;
      c.*member = v;
      sr.levels.push_back(c);
      sr.labels.push_back(fmt::format(fmt::runtime(label), v));
    }
    const double a = static_cast<double>(values[0]), b = static_cast<double>(values[1]), c = static_cast<double>(values[2]);
    sr.h[0] = finer_is_larger ? 1.0 / a : a;
    sr.h[1] = finer_is_larger ? 1.0 / b : b;
    sr.h[2] = finer_is_larger ? 1.0 / c : c;
    sr.ratio = ratio_of(sr.h[0], sr.h[1], sr.h[2]);
    plan.push_back(std::move(sr));
  };
  add("in-plane mesh", o.mesh_size, &CarrierControls::mesh_size, "{:g} mm", false);
  add("elements per layer", o.layer_divisions, &CarrierControls::layer_divisions, "{}", true);
  add("time.target_dt", o.target_dt, &CarrierControls::target_dt, "{:g} s", false);
  const bool quarter = o.model == CarrierModel::quarter;
  fmt::print("Convergence on the {} ({}): base {}\n\n", quarter ? "quarter carrier" : "reduced carrier", o.scene,
             // The quarter carrier keeps the scene's orientation interval and closure: only the
             // three controls it varies are named.
             quarter ? fmt::format("target_dt {:g} s, mesh {:g} mm, {} per LFT layer (twice as many through the woven layer)",
                                   o.base.target_dt, o.base.mesh_size, o.base.layer_divisions)
                     : fmt_controls(o.base));
  fmt::print("| control | levels | elements | wall (s) | step | max force | final force | A RMS | A max | shape RMS (mm) | "
             "shape max (mm) |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::string json = "{\"scene\": \"" + o.scene + "\", \"carrier\": \"" + (quarter ? "quarter" : "reduced") + "\", \"controls\": [";
  bool ok = true;
  std::size_t n_json = 0;
  const auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.4g}", v) : std::string("null"); };
  // The base's controls are a level of every control: each distinct set of controls runs once.
  std::vector<CarrierRun> done;
  for (const Series& sr : plan) {
    std::vector<CarrierRun> runs;
    for (std::size_t l = 0; l < 3; ++l) {
      const auto same = std::find_if(done.begin(), done.end(), [&](const CarrierRun& d) { return d.controls == sr.levels[l]; });
      if (same != done.end()) {
        fmt::print(stderr, "bench convergence: {} level {}/3: {} (the run of these controls above)\n", sr.control, l + 1, sr.labels[l]);
        runs.push_back(*same);
      } else {
        fmt::print(stderr, "bench convergence: {} level {}/3: {}\n", sr.control, l + 1, sr.labels[l]);
        runs.push_back(run_carrier(o.scene, sr.levels[l], o.sets, read_case, o.model));
        done.push_back(runs.back());
        const CarrierRun& r = runs.back();
        if (r.ok)
          fmt::print(stderr,
                     "bench convergence: {} level {}/3: {} elements, {} steps in {:.0f} s, gap {:.4g} mm, below a corner "
                     "scaled Jacobian of 0.2 at most {} ({} inverted; {} behind the front's band), LFT max |J - 1| {:.3g}\n",
                     sr.control, l + 1, r.n_elements, r.steps, r.wall, r.gap_reached, r.poor, r.inverted,
                     r.poor_behind_front, r.lft_volume_error);
      }
      if (!runs.back().ok) {
        fmt::print("| {} | {} | - | - | - | failed: {} | | | | | |\n", sr.control, sr.labels[l], runs.back().message);
        ok = false;
      }
    }
    if (!runs[0].ok || !runs[1].ok || !runs[2].ok) continue;
    // Differences between successive levels, the finer run as the reference.
    const auto t0 = std::chrono::steady_clock::now();
    const CarrierErrors d12 = compare_carrier_runs(runs[1], runs[0]);
    const CarrierErrors d23 = compare_carrier_runs(runs[2], runs[1]);
    fmt::print(stderr, "bench convergence: {}: levels compared in {:.1f} s\n", sr.control,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const auto row = [&](const char* step, const CarrierErrors& e, std::size_t coarse, std::size_t fine) {
      fmt::print("| {} | {} -> {} | {} -> {} | {:.1f} + {:.1f} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |\n",
                 sr.control, sr.labels[coarse], sr.labels[fine], runs[coarse].n_elements, runs[fine].n_elements,
                 runs[coarse].wall, runs[fine].wall, step, e.f_max, e.f_end, e.a_rms, e.a_max, e.x_rms, e.x_max);
    };
    row("1-2", d12, 0, 1);
    row("2-3", d23, 1, 2);
    const double r = sr.ratio;
    const auto order = [&](double e12, double e23) { return observed_order(sr.h[0], sr.h[1], sr.h[2], e12, e23); };
    const std::string ratios = r > 0 ? fmt::format("{:g}", r) : fmt::format("{:g}, {:g}", sr.h[0] / sr.h[1], sr.h[1] / sr.h[2]);
    fmt::print("| {} | observed order (r = {}) | | | | {} | {} | {} | {} | {} | {} |\n", sr.control, ratios,
               num(order(d12.f_max, d23.f_max)), num(order(d12.f_end, d23.f_end)), num(order(d12.a_rms, d23.a_rms)),
               num(order(d12.a_max, d23.a_max)), num(order(d12.x_rms, d23.x_rms)), num(order(d12.x_max, d23.x_max)));
    std::fflush(stdout);
    const auto errs = [&](const CarrierErrors& e) {
      return fmt::format("{{\"max_force\": {}, \"final_force\": {}, \"a_rms\": {}, \"a_max\": {}, \"shape_rms\": {}, \"shape_max\": {}}}",
                         num(e.f_max), num(e.f_end), num(e.a_rms), num(e.a_max), num(e.x_rms), num(e.x_max));
    };
    json += fmt::format("{}{{\"control\": \"{}\", \"levels\": [\"{}\", \"{}\", \"{}\"], \"ratio\": {}, \"d12\": {}, \"d23\": {}, "
                        "\"order_max_force\": {}, \"order_a_rms\": {}, \"order_shape_rms\": {}}}",
                        n_json++ ? ", " : "", sr.control, sr.labels[0], sr.labels[1], sr.labels[2], num(r), errs(d12), errs(d23),
                        num(order(d12.f_max, d23.f_max)), num(order(d12.a_rms, d23.a_rms)), num(order(d12.x_rms, d23.x_rms)));
  }
  json += "]}";
  fmt::print("\njson: {}\n", json);
  return ok ? 0 : 1;
}

}  // namespace lamiflow::optimize
