#include "core/time/accuracy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "core/element/hex8.hpp"
#include "core/materials/suspension.hpp"
#include "core/simulation.hpp"

namespace lamiflow {

double accuracy_inertia_budget(const std::string& preset) {
  if (preset == "draft") return 5e-2;
  if (preset == "standard") return 1e-2;
  if (preset == "fine") return 2e-3;
  throw std::invalid_argument(fmt::format("time.accuracy = \"{}\" is not admissible: draft, standard or fine", preset));
}

InertiaTarget inertia_target_dt(const ModelSpec& s, double budget) {
  const Mesh& m = s.mesh;
  InertiaTarget out;
  // Press axis d, speed v, final gap.
  std::array<double, 3> d{0, 0, 0};
  if (s.press.enabled) {
    d = s.press.direction;
    out.speed = s.press.schedule_speed.empty() ? s.press.speed
                                               : *std::max_element(s.press.schedule_speed.begin(), s.press.schedule_speed.end());
    out.h_end = s.press.final_gap;
  } else {
    for (const BoundaryCondition& bc : s.bcs) {
      if (!bc.press) continue;
      for (int k = 0; k < 3; ++k) d[k] = bc.components[k] ? 1.0 : 0.0;
      double f = 1.0;
      if (!bc.history.value.empty()) {
        f = 0.0;
        for (double x : bc.history.value) f = std::max(f, std::abs(x));
      }
      out.speed = std::abs(bc.value) * f;
      break;
    }
  }
  const double dn = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (!(dn > 0.0) || !(out.speed > 0.0))
    throw std::invalid_argument(
        "time.target_dt = 0 with mass scaling on: the accuracy rule (time.accuracy) needs a press (a tool with motion = "
        "\"press\", or a [[bc]] with press = true and a velocity); otherwise give time.target_dt in s");
  for (double& c : d) c /= dn;
  // Thickness along d and the flow centre: a plane symmetry or fixed bc of one in-plane
  // component fixes that coordinate of the centre; otherwise the middle of the charge.
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300}, tmin = 1e300, tmax = -1e300;
  for (std::size_t i = 0; i < m.n_nodes(); ++i) {
    const double p[3] = {m.x[i], m.y[i], m.z[i]};
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
    const double t = p[0] * d[0] + p[1] * d[1] + p[2] * d[2];
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
  }
  out.h0 = tmax - tmin;
  if (!s.press.enabled) {
    out.h_end = out.h0 - out.speed * s.time.end_time;
  }
  out.h_end = std::clamp(out.h_end, 0.05 * out.h0, out.h0);
  double c[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
  for (const BoundaryCondition& bc : s.bcs) {
    if (bc.kind != BcKind::fixed || !m.node_sets.count(bc.node_set)) continue;
    int n_comp = 0, k = 0;
    for (int j = 0; j < 3; ++j)
      if (bc.components[j]) ++n_comp, k = j;
    if (n_comp != 1 || std::abs(d[k]) > 0.5) continue;
    const auto& ids = m.node_sets.at(bc.node_set);
    if (ids.empty()) continue;
    const double* X = k == 0 ? m.x.data() : (k == 1 ? m.y.data() : m.z.data());
    bool planar = true;
    for (auto n : ids) planar &= std::abs(X[n] - X[ids.front()]) <= 1e-9 * std::max(1.0, hi[k] - lo[k]);
    if (planar) c[k] = X[ids.front()];
  }
  for (std::size_t i = 0; i < m.n_nodes(); ++i) {
    double r[3] = {m.x[i] - c[0], m.y[i] - c[1], m.z[i] - c[2]};
    const double rn = r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
    for (int k = 0; k < 3; ++k) r[k] -= rn * d[k];
    out.r0 = std::max(out.r0, std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]));
  }
  // Squeeze viscosity and the thinnest suspension element.
  out.eta_star = std::numeric_limits<double>::infinity();
  for (const MaterialSpec& ms : s.materials)
    if (const auto* p = std::get_if<SuspensionParams>(&ms.law))
      out.eta_star = std::min(out.eta_star, p->eta_S + (p->eta_E - 3.0 * p->eta_S) / 12.0);
  if (!std::isfinite(out.eta_star))
    throw std::invalid_argument("time.target_dt = 0 with mass scaling on: the accuracy rule needs a suspension material; give time.target_dt in s");
  // V10 at gap g: rho v(g) R0^2 h0 / (16 eta* g^2), times (h0/g)^2 with dynamic scaling (the
  // density of a thinning element grows so); the largest over the squeeze, g in [h_end, h0],
  // equals the budget. v(g): the press schedule (piecewise linear in the gap, constant beyond
  // its ends) or the constant speed.
  const auto speed_at = [&](double g) {
    const auto& gs = s.press.schedule_gap;
    const auto& vs = s.press.schedule_speed;
    if (!s.press.enabled || gs.empty()) return out.speed;
    std::size_t lo_i = 0, hi_i = 0;
    for (std::size_t i = 0; i < gs.size(); ++i) {
      if (gs[i] < gs[lo_i]) lo_i = i;
      if (gs[i] > gs[hi_i]) hi_i = i;
    }
    if (g <= gs[lo_i]) return vs[lo_i];
    if (g >= gs[hi_i]) return vs[hi_i];
    for (std::size_t i = 0; i + 1 < gs.size(); ++i) {
      const double a = gs[i], b = gs[i + 1];
      if ((g - a) * (g - b) <= 0.0 && a != b) return vs[i] + (vs[i + 1] - vs[i]) * (g - a) / (b - a);
    }
    return out.speed;
  };
  const bool dynamic = s.time.mass_scaling == MassScaling::dynamic;
  double worst = 0.0;
  for (int i = 0; i <= 200; ++i) {
    const double g = out.h_end + (out.h0 - out.h_end) * i / 200.0;
    const double f = speed_at(g) / (g * g) * (dynamic ? (out.h0 / g) * (out.h0 / g) : 1.0);
    if (f > worst) {
      worst = f;
      out.speed = speed_at(g);
    }
  }
  out.rho = 16.0 * out.eta_star * budget / (out.r0 * out.r0 * out.h0 * worst);
  double dt = std::numeric_limits<double>::infinity();
  for (std::size_t e = 0; e < m.n_elements(); ++e) {
    const auto* p = std::get_if<SuspensionParams>(&s.materials[s.element_material[e]].law);
    if (!p) continue;
    double x[8], y[8], z[8];
    for (int a = 0; a < 8; ++a) {
      const auto n = m.hex[8 * e + a];
      x[a] = m.x[n];
      y[a] = m.y[n];
      z[a] = m.z[n];
    }
    const double L = 8.0 * det(hex8::parametric_gradient(x, y, z)) / std::sqrt(hex8::max_face_area_sq(x, y, z));
    dt = std::min(dt, element_stable_dt(p->kappa, viscous_modulus_bound(*p), std::max(out.rho, p->density), L));
  }
  out.target_dt = s.time.safety * dt;
  return out;
}

}  // namespace lamiflow
