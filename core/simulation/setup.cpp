/// \file setup.cpp
/// Setup: element order (by material, Morton), execution plan (chunks and colours),
/// reference element data, boundary conditions.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>

#include <fmt/format.h>
#include <omp.h>

#include "core/element/chunk_kernels.hpp"
#include "core/element/hex8.hpp"
#include "core/materials/orthotropic_kernel.hpp"
#include "core/materials/suspension_kernel.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/simulation/detail.hpp"
#include "core/simulation.hpp"

namespace lamiflow {

using namespace kernel;

// ---------------------------------------------------------------------------------------------
// Setup
// ---------------------------------------------------------------------------------------------

namespace {

const char* material_where(const MaterialSpec& m) { return m.name.c_str(); }

/// Reference Jacobian of element e (the mesh's connectivity and reference positions).
Mat3<double> reference_jacobian(const Mesh& mesh, std::size_t e) {
  double x[8], y[8], z[8];
  gather_hex_nodes(mesh, e, x, y, z);
  return hex8::parametric_gradient(x, y, z);
}

/// Stress-Voigt vector (order 11,22,33,12,13,23) of a unit uniaxial stress n (x) n
/// (shear = false, a = b = n) or a unit shear stress a (x) b + b (x) a (shear = true), so that
/// v . S . v is the compliance 1/E_n or 1/G_ab for the engineering-Voigt compliance S.
std::array<double, 6> voigt_dyad(const double a[3], const double b[3], bool shear) {
  const double f = shear ? 2.0 : 1.0;
  return {f * a[0] * b[0], f * a[1] * b[1], f * a[2] * b[2],
          shear ? a[0] * b[1] + a[1] * b[0] : a[0] * b[1],
          shear ? a[0] * b[2] + a[2] * b[0] : a[0] * b[2],
          shear ? a[1] * b[2] + a[2] * b[1] : a[1] * b[2]};
}

double quad_form(const std::array<double, 36>& s, const std::array<double, 6>& v) {
  double r = 0.0;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) r += v[i] * s[6 * i + j] * v[j];
  return r;
}

}  // namespace

Simulation::Simulation(ModelSpec spec) : m_spec(std::move(spec)) {
  Mesh& mesh = m_spec.mesh;
  const std::size_t ne = mesh.n_elements();
  if (ne == 0) throw std::invalid_argument("the model has no elements");
  if (m_spec.element_material.size() != ne)
    throw std::invalid_argument("element_material must have one entry per element");
  for (const MaterialSpec& m : m_spec.materials)
    std::visit([&](const auto& p) { validate(p, fmt::format("materials.{}", m.name)); }, m.law);
  // Elements sorted by material: each material runs its own tight kernel over a contiguous
  // range, so a scene without an elastic layer pays nothing for it.
  // Within a material, a large mesh is put in Morton (Z-curve) order of the element centroids:
  // the chunks of consecutive elements are then compact in space, so they share nodes with few
  // other chunks (few colours, little synchronisation) and their node gathers stay in cache.
  // An unstructured (polygon) charge mesh comes from gmsh in an order without that locality
  // (measured on the quarter carrier: 2.5 M element-cycles/s against 7 M structured). Small
  // meshes keep their order (they fit in cache).
  std::vector<std::size_t> order(ne);
  std::iota(order.begin(), order.end(), 0);
  std::vector<std::uint64_t> zkey(ne, 0);
  if (ne >= LOCALITY_MIN_ELEMENTS) {
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    const double* X[3] = {mesh.x.data(), mesh.y.data(), mesh.z.data()};
    for (std::size_t i = 0; i < mesh.n_nodes(); ++i)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], X[k][i]);
        hi[k] = std::max(hi[k], X[k][i]);
      }
    for (std::size_t e = 0; e < ne; ++e) {
      std::uint64_t key = 0;
      std::uint32_t q[3];
      for (int k = 0; k < 3; ++k) {
        double c = 0.0;
        for (int a = 0; a < 8; ++a) c += 0.125 * X[k][mesh.hex[8 * e + a]];
        const double t = hi[k] > lo[k] ? (c - lo[k]) / (hi[k] - lo[k]) : 0.0;
        q[k] = static_cast<std::uint32_t>(std::min(2097151.0, std::max(0.0, t * 2097151.0)));
      }
      for (int bit = 20; bit >= 0; --bit)
        for (int k = 0; k < 3; ++k) key = (key << 1) | ((q[k] >> bit) & 1u);
      zkey[e] = key;
    }
  }
  // Cost of an element order: the number of distinct 64-node blocks each chunk of CHUNK
  // consecutive elements touches, summed (the cache lines its gathers and scatters load). The
  // Morton order is kept only where it is cheaper than the mesh's own order by that measure (a
  // structured block's lexicographic order already streams through its nodes).
  const auto gather_cost = [&](const std::vector<std::size_t>& ord) {
    std::vector<std::int64_t> stamp(mesh.n_nodes() / 64 + 1, -1);
    std::int64_t cost = 0;
    for (std::size_t i = 0; i < ord.size(); ++i) {
      const auto chunk = static_cast<std::int64_t>(i / CHUNK);
      for (int a = 0; a < 8; ++a) {
        std::int64_t& st = stamp[static_cast<std::size_t>(mesh.hex[8 * ord[i] + a]) / 64];
        if (st != chunk) {
          st = chunk;
          ++cost;
        }
      }
    }
    return cost;
  };
  std::vector<std::size_t> by_material = order;
  std::stable_sort(by_material.begin(), by_material.end(), [&](std::size_t a, std::size_t b) {
    return m_spec.element_material[a] < m_spec.element_material[b];
  });
  bool morton = false;
  if (ne >= LOCALITY_MIN_ELEMENTS) {
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      const int ma = m_spec.element_material[a], mb = m_spec.element_material[b];
      return ma != mb ? ma < mb : zkey[a] < zkey[b];
    });
    morton = gather_cost(order) < gather_cost(by_material);
  }
  if (!morton) order = std::move(by_material);
  {
    std::vector<std::int32_t> hex(8 * ne), layer(ne), mat(ne);
    for (std::size_t i = 0; i < ne; ++i) {
      std::copy_n(mesh.hex.begin() + 8 * order[i], 8, hex.begin() + 8 * i);
      layer[i] = mesh.layer[order[i]];
      mat[i] = m_spec.element_material[order[i]];
    }
    mesh.hex = std::move(hex);
    mesh.layer = std::move(layer);
    m_spec.element_material = std::move(mat);
  }
  if (morton) {
    // Nodes numbered in the order the (Morton-ordered) elements first use them, so that a
    // chunk's node gathers and force scatters touch neighbouring memory. The node sets follow;
    // results refer to this numbering (the mesh the simulation reports).
    const std::size_t nn0 = mesh.n_nodes();
    std::vector<std::int32_t> new_id(nn0, -1);
    std::int32_t next = 0;
    for (std::int32_t& n : mesh.hex) {
      if (new_id[n] < 0) new_id[n] = next++;
      n = new_id[n];
    }
    for (std::size_t i = 0; i < nn0; ++i)
      if (new_id[i] < 0) new_id[i] = next++;  // a node of no element (an error later: zero mass)
    for (std::vector<double>* c : {&mesh.x, &mesh.y, &mesh.z}) {
      std::vector<double> p(nn0);
      for (std::size_t i = 0; i < nn0; ++i) p[new_id[i]] = (*c)[i];
      *c = std::move(p);
    }
    for (auto& [name, ids] : mesh.node_sets) {
      for (std::int32_t& n : ids) n = new_id[n];
      std::sort(ids.begin(), ids.end());
    }
  }
  m_conn = mesh.hex;
  m_x = mesh.x;
  m_y = mesh.y;
  m_z = mesh.z;
  const std::size_t nn = mesh.n_nodes();
  for (auto* v : {&m_vx, &m_vy, &m_vz, &m_fx, &m_fy, &m_fz, &m_mass, &m_inv_mass}) v->assign(nn, 0.0);
  // Below a few thousand elements a step takes tens of microseconds: thread start-up and
  // barriers would cost more than they save (and far more on a loaded machine).
  m_parallel = ne >= PARALLEL_MIN_ELEMENTS;
  for (const MaterialSpec& m : m_spec.materials)
    if (const auto* sp = std::get_if<SuspensionParams>(&m.law)) m_limit_penalty |= sp->kappa_mode == KappaMode::limit;
  setup_elements();
  setup_chunks();
  setup_bcs();
  m_front_band = flow_front_band(m_conn, n_nodes(), m_dof_bc, FRONT_BAND_RINGS);
  setup_mass();
  setup_contact();
  setup_remap();
}

void Simulation::setup_elements() {
  const Mesh& mesh = m_spec.mesh;
  const std::size_t ne = mesh.n_elements();
  m_V0.resize(ne);
  m_rho.resize(ne);
  m_rho_phys.resize(ne);
  m_kappa.assign(ne, 0.0);
  m_dte.assign(ne, 0.0);
  for (auto& a : m_A) a.assign(ne, 0.0);
  bool any_ortho = false;
  for (const auto& m : m_spec.materials) any_ortho |= std::holds_alternative<OrthotropicParams>(m.law);
  if (any_ortho) {
    for (auto& a : m_J0inv) a.assign(ne, 0.0);
    for (auto& a : m_c0) a.assign(ne, 0.0);
    for (auto& a : m_khg) a.assign(ne, 0.0);
  }
  for (auto& a : m_sig) a.assign(ne, 0.0);
  m_p.assign(ne, 0.0);
  m_jac.assign(ne, 1.0);
  m_eta.assign(ne, 0.0);
  m_stiffness.resize(m_spec.materials.size());
  m_wave_modulus.assign(m_spec.materials.size(), 0.0);
  for (std::size_t k = 0; k < m_spec.materials.size(); ++k)
    if (const auto* o = std::get_if<OrthotropicParams>(&m_spec.materials[k].law)) {
      m_stiffness[k] = stiffness_global(*o);
      // P-wave modulus bound of the stable step: the largest eigenvalue of the normal-stress
      // block [C11 C12 C13; C12 C22 C23; C13 C23 C33] (a free element's in-plane dilatation
      // mode is stiffer than max C_ii by sqrt(1 + C12/C11); V6 review).
      const auto& C = m_stiffness[k];
      const Sym3<double> blk{C[0], C[7], C[14], C[1], C[2], C[8]};
      double lam[3], vec[3][3];
      orientation::eigen_sym(blk, lam, vec);
      m_wave_modulus[k] = lam[0];
    }

  for (std::size_t e = 0; e < ne; ++e) {
    const Mat3<double> j0 = reference_jacobian(mesh, e);
    const double d0 = det(j0);
    if (!(d0 > 0.0)) {
      const auto p = element_centroid(e);
      throw std::invalid_argument(fmt::format(
          "element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm has a non-positive reference "
          "Jacobian ({:.3g}): inverted or degenerate, or its nodes are not in VTK order",
          e, mesh.layer[e], p[0], p[1], p[2], d0));
    }
    m_V0[e] = 8.0 * d0;
    const MaterialSpec& ms = m_spec.materials[m_spec.element_material[e]];
    if (const auto* s = std::get_if<SuspensionParams>(&ms.law)) {
      m_rho_phys[e] = s->density;
      m_kappa[e] = s->kappa;
      const double a[6] = {s->A0.xx, s->A0.yy, s->A0.zz, s->A0.xy, s->A0.xz, s->A0.yz};
      for (int k = 0; k < 6; ++k) m_A[k][e] = a[k];
    } else {
      const auto& o = std::get<OrthotropicParams>(ms.law);
      m_rho_phys[e] = o.density;
      const Mat3<double> j0i = hex8::inverse(j0, d0);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m_J0inv[3 * i + j][e] = j0i.m[i][j];
      double X[8], Y[8], Z[8];
      gather_hex_nodes(mesh, e, X, Y, Z);
      double hX[4][3], c0[4][3];
      hex8::hourglass_moments(X, Y, Z, hX);
      hex8::hourglass_c(j0i, hX, c0);
      for (int al = 0; al < 4; ++al)
        for (int k = 0; k < 3; ++k) m_c0[3 * al + k][e] = c0[al][k];
      // Physical hourglass stiffness (core/README.md "Hourglass control"): per mode alpha = xi_i xi_j
      // and element axis k, the energy of the trilinear mode without its parasitic shear:
      // k == i or j: bending, C = 4/3 E_k V / L_k^2; otherwise twist,
      // C = 4/3 V (G_ki / L_i^2 + G_kj / L_j^2); mode xi eta zeta: 4/9 V sum of both kinds.
      const Mat3<double> r0 = gram_schmidt(j0);
      double L[3], n[3][3];
      for (int k = 0; k < 3; ++k) {
        L[k] = 2.0 * std::sqrt(j0.m[0][k] * j0.m[0][k] + j0.m[1][k] * j0.m[1][k] + j0.m[2][k] * j0.m[2][k]);
        for (int i = 0; i < 3; ++i) n[k][i] = r0.m[i][k];
      }
      const std::array<double, 36> comp = compliance_global(o);
      double Ek[3], G[3][3];
      for (int k = 0; k < 3; ++k) {
        Ek[k] = 1.0 / quad_form(comp, voigt_dyad(n[k], n[k], false));
        for (int l = 0; l < 3; ++l)
          G[k][l] = k == l ? 0.0 : 1.0 / quad_form(comp, voigt_dyad(n[k], n[l], true));
      }
      const int modes[3][2] = {{0, 1}, {1, 2}, {2, 0}};
      const double V = m_V0[e], ch = o.hourglass;
      // bending_ratio b: the terms whose strain varies through the thickness t (the element's
      // thinnest axis) while the displacement is in the plane (k != t) are the element's
      // bending and twisting; they get b. Transverse shear (varying with t, G_kt / L_t^2) and
      // the in-plane and thickness modes are kept, so membrane, shear and thickness response
      // and every homogeneous deformation are unchanged.
      const int t = L[0] <= L[1] && L[0] <= L[2] ? 0 : (L[1] <= L[2] ? 1 : 2);
      const double b = o.bending_ratio;
      for (int al = 0; al < 3; ++al) {
        const int i = modes[al][0], j = modes[al][1];
        const bool through = i == t || j == t;  // the mode varies through the thickness
        for (int k = 0; k < 3; ++k) {
          const bool in_plane = through && k != t;
          double kk;
          if (k == i || k == j) {
            kk = 4.0 / 3.0 * Ek[k] * V / (L[k] * L[k]) * (in_plane ? b : 1.0);  // bending
          } else {
            // twist: in-plane shear varying through the thickness (G_ki, i the mode's in-plane
            // axis) gets b; the transverse shear G_kt does not.
            const double gi = G[k][i] / (L[i] * L[i]) * (in_plane && i != t ? b : 1.0);
            const double gj = G[k][j] / (L[j] * L[j]) * (in_plane && j != t ? b : 1.0);
            kk = 4.0 / 3.0 * V * (gi + gj);
          }
          m_khg[3 * al + k][e] = ch * kk;
        }
      }
      for (int k = 0; k < 3; ++k) {
        // xi eta zeta: every strain of an in-plane displacement varies through the thickness
        // but its transverse shear.
        const double bk = k != t ? b : 1.0;
        double s = bk * Ek[k] / (L[k] * L[k]);
        for (int i = 0; i < 3; ++i)
          if (i != k) s += (i == t ? 1.0 : bk) * G[k][i] / (L[i] * L[i]);
        m_khg[9 + k][e] = ch * 4.0 / 9.0 * V * s;
      }
    }
    m_rho[e] = m_rho_phys[e];
  }
  (void)material_where;
}

void Simulation::setup_chunks() {
  const std::size_t ne = n_elements();
  m_chunks.clear();
  std::size_t b = 0;
  while (b < ne) {
    const int mat = m_spec.element_material[b];
    std::size_t e = b;
    while (e < ne && e - b < CHUNK && m_spec.element_material[e] == mat) ++e;
    m_chunks.push_back({b, e, mat});
    b = e;
  }
  // Greedy colouring of the chunk graph (chunks sharing a node get different colours), in
  // chunk order. The chunks of each node are kept in CSR form, and "seen" stamps replace
  // per-chunk sets, so that setup stays linear in the mesh size.
  const std::size_t nn = n_nodes();
  const std::size_t nc = m_chunks.size();
  std::vector<std::int32_t> stamp(nn, -1), start(nn + 1, 0);
  // Visits every (chunk, node) pair once, in chunk order.
  const auto each_chunk_node = [&](auto&& visit) {
    std::fill(stamp.begin(), stamp.end(), -1);
    for (std::size_t ci = 0; ci < nc; ++ci)
      for (std::size_t e = m_chunks[ci].begin; e < m_chunks[ci].end; ++e)
        for (int a = 0; a < 8; ++a) {
          const std::int32_t n = m_conn[8 * e + a];
          if (stamp[n] != static_cast<std::int32_t>(ci)) {
            stamp[n] = static_cast<std::int32_t>(ci);
            visit(static_cast<std::int32_t>(ci), n);
          }
        }
  };
  each_chunk_node([&](std::int32_t, std::int32_t n) { ++start[n + 1]; });
  for (std::size_t i = 0; i < nn; ++i) start[i + 1] += start[i];
  std::vector<std::int32_t> node_chunks(static_cast<std::size_t>(start[nn]));
  {
    std::vector<std::int32_t> fill(start.begin(), start.end() - 1);
    each_chunk_node([&](std::int32_t ci, std::int32_t n) { node_chunks[fill[n]++] = ci; });
  }
  std::vector<int> color(nc, -1);
  std::vector<std::int32_t> used;  // used[c] == ci: colour c is taken by a neighbour of chunk ci
  int n_colors = 0;
  std::fill(stamp.begin(), stamp.end(), -1);
  for (std::size_t ci = 0; ci < nc; ++ci) {
    const auto me = static_cast<std::int32_t>(ci);
    for (std::size_t e = m_chunks[ci].begin; e < m_chunks[ci].end; ++e)
      for (int a = 0; a < 8; ++a) {
        const std::int32_t n = m_conn[8 * e + a];
        if (stamp[n] == me) continue;
        stamp[n] = me;
        for (std::int32_t k = start[n]; k < start[n + 1]; ++k) {
          const int cj = color[node_chunks[k]];
          if (cj >= 0) used[cj] = me;
        }
      }
    int c = 0;
    while (c < n_colors && used[c] == me) ++c;
    if (c == n_colors) {
      ++n_colors;
      used.push_back(-1);
    }
    color[ci] = c;
  }
  m_colors.assign(n_colors, {});
  for (std::size_t ci = 0; ci < m_chunks.size(); ++ci) m_colors[color[ci]].push_back(ci);
}

void Simulation::setup_bcs() {
  const std::size_t nn = n_nodes();
  m_dof_bc.assign(3 * nn, -1);
  m_bc_nodes.clear();
  m_bc_reaction.assign(m_spec.bcs.size(), 0.0);
  for (std::size_t b = 0; b < m_spec.bcs.size(); ++b) {
    const BoundaryCondition& bc = m_spec.bcs[b];
    const auto it = m_spec.mesh.node_sets.find(bc.node_set);
    if (it == m_spec.mesh.node_sets.end()) {
      std::string names;
      for (const auto& [n, ids] : m_spec.mesh.node_sets) names += (names.empty() ? "" : ", ") + n;
      throw std::invalid_argument(fmt::format(
          "bc[{}]: node set '{}' does not exist; this mesh has: {}", b, bc.node_set, names));
    }
    if (bc.press && !bc.gap_to.empty() && !m_spec.mesh.node_sets.count(bc.gap_to))
      throw std::invalid_argument(
          fmt::format("bc[{}]: gap_to node set '{}' does not exist", b, bc.gap_to));
    m_bc_nodes.push_back(it->second);
    for (std::int32_t n : it->second)
      for (int k = 0; k < 3; ++k)
        if (bc.components[k]) {
          std::int32_t& slot = m_dof_bc[3 * n + k];
          // A prescribed velocity wins over a fixed (or symmetry) condition on the same DOF (models
          // built in code; a case with such a conflict is refused by build_model, core/bc_check.cpp).
          if (slot < 0 || (m_spec.bcs[slot].kind == BcKind::fixed && bc.kind == BcKind::velocity))
            slot = static_cast<std::int32_t>(b);
        }
  }
}

/// P-wave modulus M, viscous modulus E_v and characteristic length L = V / A_max of element e
/// in the current configuration (no bulk viscosity: used for the step estimate and mass scaling).
/// With Lin: also the in-plane limits of selective mass scaling, the length Lin = V / (largest
/// side face) and the viscous modulus Ev_in that adds the viscous hourglass bound to lambda
/// (nu / (rho V) with nu = c_hg 8/3 eta sqrt(A_max) and eta <= 0.6 E_v, E_v = 4/3 1.25 eta_max).

}  // namespace lamiflow
