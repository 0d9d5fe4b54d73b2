/// \file bc_check.cpp
/// Checks of a case's boundary conditions on its model (core/case.hpp): contradicting
/// conditions on one node component (an error) and directions in which nothing holds the
/// model (a warning). What counts as support is stated in core/README.md "Boundary conditions".
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "core/case.hpp"

namespace lamiflow {
namespace {

constexpr const char* AXIS[3] = {"x", "y", "z"};

/// A tool surface "faces" a direction when a unit normal of it has at least this component
/// along it (sin 1 deg): contact can then push the charge along that direction.
constexpr double FACING = 0.0175;

/// The file named in messages.
std::string file_of(const Case& c) { return c.file.empty() ? std::string("the case") : c.file; }

/// The conditions the charge's symmetry adds come first in s.bcs (build_model), then bc[0], ...
std::size_t auto_count(const Case& c, const ModelSpec& s) { return s.bcs.size() >= c.bcs.size() ? s.bcs.size() - c.bcs.size() : 0; }

std::string components_text(const std::vector<std::string>& comps) {
  std::string t;
  for (const auto& x : comps) t += (t.empty() ? "\"" : ", \"") + x + "\"";
  return "[" + t + "]";
}

/// "bc[1] (type = "velocity", nodes = "zmax", velocity = -1 mm/s with a history)" or the symmetry
/// plane of mesh.charge.symmetry.
std::string label(const Case& c, const ModelSpec& s, std::size_t b) {
  const std::size_t n_auto = auto_count(c, s);
  if (b < n_auto)
    return fmt::format("the symmetry plane of mesh.charge.symmetry = \"{}\" (node set \"{}\")", c.mesh.charge.symmetry,
                       s.bcs[b].node_set);
  const std::size_t i = b - n_auto;
  const BcSection& e = c.bcs[i];
  std::string t = fmt::format("bc[{}] (bc[{}].type = \"{}\", bc[{}].nodes = \"{}\", bc[{}].components = {}", i, i, e.type, i, e.nodes, i,
                              components_text(e.components));
  if (e.type == "velocity")
    t += fmt::format(", bc[{}].velocity = {:g} mm/s{}", i, e.velocity, e.history.empty() ? "" : fmt::format(" times bc[{}].history", i));
  return t + ")";
}

/// The velocity a condition prescribes at time t.
double prescribed(const BoundaryCondition& b, double t) { return b.kind == BcKind::velocity ? b.value * b.history(t) : 0.0; }

/// Whether two conditions prescribe the same velocity at every time: both are piecewise linear
/// in t and constant beyond their ends, so they agree everywhere when they agree at the
/// breakpoints of both.
bool same_motion(const BoundaryCondition& a, const BoundaryCondition& b) {
  std::vector<double> ts{0.0};
  ts.insert(ts.end(), a.history.t.begin(), a.history.t.end());
  ts.insert(ts.end(), b.history.t.begin(), b.history.t.end());
  for (const double t : ts) {
    const double va = prescribed(a, t), vb = prescribed(b, t);
    if (std::abs(va - vb) > 1e-12 * std::max({std::abs(va), std::abs(vb), 1e-300})) return false;
  }
  return true;
}

std::string motion_text(const BoundaryCondition& b) {
  if (b.kind == BcKind::fixed) return "holds it at zero velocity";
  if (b.history.t.empty()) return fmt::format("moves it at {:g} mm/s", b.value);
  return fmt::format("moves it at {:g} mm/s times its history", b.value);
}

}  // namespace

void check_bc_consistency(const Case& c, const ModelSpec& s) {
  const Mesh& m = s.mesh;
  const std::size_t nb = s.bcs.size(), nn = m.n_nodes();
  if (nb < 2) return;
  std::vector<std::vector<char>> same(nb, std::vector<char>(nb, 1));
  for (std::size_t a = 0; a < nb; ++a)
    for (std::size_t b = a + 1; b < nb; ++b) same[a][b] = same[b][a] = same_motion(s.bcs[a], s.bcs[b]) ? 1 : 0;
  // The first condition on each node component, and the first conflict with it.
  std::vector<std::int32_t> first(3 * nn, -1);
  std::size_t conflicts = 0;
  std::int32_t node = -1;
  int comp = 0;
  std::size_t b1 = 0, b2 = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    const auto it = m.node_sets.find(s.bcs[b].node_set);
    if (it == m.node_sets.end()) continue;  // named by the simulation's own check
    for (const std::int32_t n : it->second) {
      if (n < 0 || static_cast<std::size_t>(n) >= nn) continue;
      for (int k = 0; k < 3; ++k) {
        if (!s.bcs[b].components[k]) continue;
        std::int32_t& f = first[3 * static_cast<std::size_t>(n) + static_cast<std::size_t>(k)];
        if (f < 0) {
          f = static_cast<std::int32_t>(b);
        } else if (!same[static_cast<std::size_t>(f)][b]) {
          if (conflicts++ == 0 || n < node) node = n, comp = k, b1 = static_cast<std::size_t>(f), b2 = b;
        }
      }
    }
  }
  if (conflicts == 0) return;
  const std::size_t i = static_cast<std::size_t>(node);
  throw std::invalid_argument(fmt::format(
      "{}: contradicting boundary conditions on component {} of node {} at ({:.6g}, {:.6g}, {:.6g}) mm: {} {}, but {} {} "
      "({} node component{} with such a conflict); a node component takes one prescribed motion: change the node sets or "
      "the components",
      file_of(c), AXIS[comp], node, m.x[i], m.y[i], m.z[i], label(c, s, b1), motion_text(s.bcs[b1]), label(c, s, b2),
      motion_text(s.bcs[b2]), conflicts, conflicts == 1 ? "" : "s"));
}

std::vector<std::string> bc_support_warnings(const Case& c, const ModelSpec& s) {
  std::vector<std::string> out;
  const std::size_t nn = s.mesh.n_nodes();
  if (nn == 0) return out;
  bool held[3] = {false, false, false};
  for (const BoundaryCondition& b : s.bcs) {
    const auto it = s.mesh.node_sets.find(b.node_set);
    if (it == s.mesh.node_sets.end() || it->second.empty()) continue;
    for (int k = 0; k < 3; ++k) held[k] = held[k] || b.components[k];
  }
  bool friction = false;
  const auto face = [&](std::array<double, 3> n) {
    const double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(l > 0.0)) return;
    for (int k = 0; k < 3; ++k) held[k] = held[k] || std::abs(n[k]) / l >= FACING;
  };
  for (const ToolSpec& t : s.tools) {
    friction = friction || t.friction > 0.0;
    if (t.shape != ToolShape::mesh) {
      face(t.normal);
      continue;
    }
    const auto& v = t.surface.vertices;
    for (const auto& tri : t.surface.triangles) {
      const auto& a = v[static_cast<std::size_t>(tri[0])];
      const auto& b = v[static_cast<std::size_t>(tri[1])];
      const auto& d = v[static_cast<std::size_t>(tri[2])];
      const std::array<double, 3> e1{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2{d[0] - a[0], d[1] - a[1], d[2] - a[2]};
      face({e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]});
      if (held[0] && held[1] && held[2]) break;
    }
  }
  if (friction) return out;  // Coulomb friction holds the tangential directions of every tool in contact
  for (int k = 0; k < 3; ++k) {
    if (held[k]) continue;
    out.push_back(fmt::format(
        "{}: nothing holds the model in {}: none of its {} nodes has a boundary condition on component {} (no fixed, "
        "velocity or symmetry condition), no tool surface faces {} and no tool has friction, so the charge can drift as a "
        "rigid body along {}; add a [[bc]] such as type = \"symmetry\", components = [\"{}\"] on the nodes of a plane {} = const",
        file_of(c), AXIS[k], nn, AXIS[k], AXIS[k], AXIS[k], AXIS[k], AXIS[k]));
  }
  return out;
}

}  // namespace lamiflow
