#include "optimize/squeeze_response.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "core/materials/orientation/orientation.hpp"
#include "core/mesh/mesh.hpp"
#include "core/numeric/interp.hpp"
#include "core/model.hpp"
#include "core/simulation.hpp"

namespace lamiflow::optimize {

void validate(const SqueezeHistory& hist) {
  const std::size_t n = hist.t.size();
  if (n < 2) throw std::invalid_argument(fmt::format("squeeze history: {} samples, at least 2 needed", n));
  if (hist.h.size() != n || hist.rate.size() != n)
    throw std::invalid_argument(fmt::format("squeeze history: {} times, {} gaps and {} rates (must be equal)", n,
                                            hist.h.size(), hist.rate.size()));
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(hist.t[i]) || !std::isfinite(hist.h[i]) || !std::isfinite(hist.rate[i]))
      throw std::invalid_argument(fmt::format("squeeze history: sample {} is not finite", i));
    if (!(hist.h[i] > 0.0))
      throw std::invalid_argument(fmt::format("squeeze history: sample {}: gap h = {} mm must be > 0", i, hist.h[i]));
    if (i > 0 && !(hist.t[i] > hist.t[i - 1]))
      throw std::invalid_argument(fmt::format("squeeze history: sample {}: time {} s does not increase", i, hist.t[i]));
  }
}

namespace {

/// A in the platen frame: the cyclic permutation that takes `axis` to 3 (a rotation).
Sym3<double> to_platen_frame(const Sym3<double>& a, int axis) {
  if (axis == 2) return a;
  if (axis == 1) return {a.zz, a.xx, a.yy, a.xz, a.yz, a.xy};  // e'1 = z, e'2 = x, e'3 = y
  if (axis == 0) return {a.yy, a.zz, a.xx, a.yz, a.xy, a.xz};  // e'1 = y, e'2 = z, e'3 = x
  throw std::invalid_argument(fmt::format("squeeze axis {} must be 0, 1 or 2", axis));
}

/// Rate of deformation at unit compression rate (r = 1) in the platen frame, and the
/// compressive stress per unit rate, for orientation A.
struct UnitResponse {
  Sym3<double> D;
  double stress = 0.0;  ///< -(sigma_33) / r, MPa*s
};

UnitResponse unit_response(const SuspensionParams& p, const Sym3<double>& A) {
  const orientation::Closure cl = p.orientation.closure;
  if (p.viscosity == ViscosityModel::iiso) {
    // A scalar viscosity with sigma_11 = sigma_22 = 0 forces D11 = D22 (V3(b)).
    const Sym3<double> D{0.5, 0.5, -1.0, 0.0, 0.0, 0.0};
    const double eta = iiso_viscosity(p.eta_E, p.eta_S, orientation::double_contract_closure(cl, A, D), ddot(D, D));
    return {D, 3.0 * eta};  // Eq. (12): tau = 2 eta D, sigma_33 = tau_33 - tau_11 = -3 eta
  }
  const double off = std::max({std::abs(A.xy), std::abs(A.xz), std::abs(A.yz)});
  if (off > 1e-9)
    throw std::invalid_argument(fmt::format(
        "homogeneous squeeze with the full tensor viscosity needs A0 with principal axes along x, y, z "
        "(|A12|, |A13|, |A23| in the platen frame reach {:.3g}); use the solver response",
        off));
  const auto tau_of = [&](double a) {
    const Sym3<double> D{a, 1.0 - a, -1.0, 0.0, 0.0, 0.0};
    return tensor_viscous_stress(p.eta_E, p.eta_S, orientation::contract_closure(cl, A, D), ddot(A, D), D);
  };
  // tau is linear in D: f(a) = tau_11 - tau_22 = f0 + a (f1 - f0) vanishes for sigma_11 = sigma_22.
  const Sym3<double> t0 = tau_of(0.0), t1 = tau_of(1.0);
  const double f0 = t0.xx - t0.yy, f1 = t1.xx - t1.yy;
  if (!(std::abs(f1 - f0) > 1e-300)) throw std::invalid_argument("homogeneous squeeze: singular in-plane response");
  const double a = -f0 / (f1 - f0);
  const Sym3<double> tau = tau_of(a);
  return {Sym3<double>{a, 1.0 - a, -1.0, 0.0, 0.0, 0.0}, tau.xx - tau.zz};
}

}  // namespace

std::vector<double> homogeneous_squeeze_stress(const SuspensionParams& p, const SqueezeHistory& hist, int axis) {
  validate(hist);
  const std::size_t n = hist.t.size();
  std::vector<double> out(n);
  Sym3<double> A = to_platen_frame(p.A0, axis);
  const Spin<double> W{};  // lubricated, traction-free: no spin in the homogeneous flow
  UnitResponse u = unit_response(p, A);
  out[0] = u.stress * hist.rate[0];
  for (std::size_t i = 1; i < n; ++i) {
    const double r = 0.5 * (hist.rate[i - 1] + hist.rate[i]);
    const double dt = hist.t[i] - hist.t[i - 1];
    if (r != 0.0) {
      const UnitResponse um = unit_response(p, A);
      A = orientation::advance(p.orientation, A, r * um.D, W, dt, orientation::Scheme::rk4, 1);
    }
    u = unit_response(p, A);
    out[i] = u.stress * hist.rate[i];
  }
  return out;
}

namespace {

/// Records time, press force and the current top-face area at every history sample.
class SqueezeSink final : public OutputSink {
 public:
  explicit SqueezeSink(std::vector<std::int32_t> top) : m_top(std::move(top)) {}
  void on_history(const Simulation& s) override {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const std::int32_t i : m_top) {
      x0 = std::min(x0, s.x()[i]);
      x1 = std::max(x1, s.x()[i]);
      y0 = std::min(y0, s.y()[i]);
      y1 = std::max(y1, s.y()[i]);
    }
    t.push_back(s.time());
    force.push_back(s.history().at("press_force").back());
    gap.push_back(s.history().at("gap").back());
    area.push_back((x1 - x0) * (y1 - y0));
  }
  std::vector<double> t, force, gap, area;

 private:
  std::vector<std::int32_t> m_top;
};

}  // namespace

std::vector<double> solver_squeeze_stress(const SuspensionParams& p, const SqueezeHistory& hist,
                                          const SolverResponseOptions& o, SolverResponseInfo* info) {
  validate(hist);
  if (o.steps < 100) throw std::invalid_argument(fmt::format("solver response: steps = {} must be >= 100", o.steps));
  const std::size_t n = hist.t.size();
  const double h0 = hist.h[0];
  const double duration = hist.t.back() - hist.t.front();
  ModelSpec s;
  s.title = "single-element lubricated squeeze (rheometer response)";
  s.mesh = make_block({0.0, 0.0, 0.0}, {h0, h0, h0}, {1, 1, 1}, 2, {});
  s.materials.push_back({"lft", p});
  s.element_material.assign(s.mesh.n_elements(), 0);
  BoundaryCondition bottom, sx, sy, top;
  bottom.node_set = "zmin";
  bottom.components = {false, false, true};
  sx.node_set = "xmin";
  sx.components = {true, false, false};
  sy.node_set = "ymin";
  sy.components = {false, true, false};
  top.kind = BcKind::velocity;
  top.node_set = "zmax";
  top.components = {false, false, true};
  top.value = -1.0;  // platen speed r h (mm/s) as the history factor
  for (std::size_t i = 0; i < n; ++i) {
    top.history.t.push_back(hist.t[i] - hist.t.front());
    top.history.value.push_back(hist.rate[i] * hist.h[i]);
  }
  top.press = true;
  top.gap_to = "zmin";
  s.bcs = {bottom, sx, sy, top};
  s.time.end_time = duration;
  s.time.safety = o.safety;
  // Fixed mass scaling to about o.steps steps. Inertia adds rho (v/h) L^2 / (16 eta*) to the
  // stress (V10); with these targets that is below 1e-4 (optimize/README.md "Material characterization").
  s.time.mass_scaling = MassScaling::fixed;
  s.time.target_dt = duration / static_cast<double>(o.steps);
  s.output.frames_enabled = false;
  s.output.progress_seconds = 0.0;
  s.output.history_every = std::max(1L, o.steps / static_cast<long>(4 * n));
  const std::vector<std::int32_t> top_nodes = s.mesh.node_sets.at("zmax");
  Simulation sim(std::move(s));
  SqueezeSink sink(top_nodes);
  const RunSummary sum = sim.run(&sink);
  std::vector<double> sigma(sink.t.size());
  for (std::size_t k = 0; k < sigma.size(); ++k) sigma[k] = sink.force[k] / sink.area[k];
  std::vector<double> out(n);
  double gap_err = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double tau = hist.t[i] - hist.t.front();
    out[i] = interp_linear(sink.t, sigma, tau);
    gap_err = std::max(gap_err, std::abs(interp_linear(sink.t, sink.gap, tau) - hist.h[i]));
  }
  if (info) {
    info->steps = sum.steps;
    info->added_mass_ratio = sum.added_mass_ratio;
    info->max_volume_error = sum.max_volume_error;
    info->max_gap_error = gap_err;
  }
  return out;
}

}  // namespace lamiflow::optimize
