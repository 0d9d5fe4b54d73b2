#include "core/simulation.hpp"

#include <algorithm>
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

namespace lamiflow {

double TimeFunction::operator()(double time) const {
  if (t.empty()) return 1.0;
  if (time <= t.front()) return value.front();
  if (time >= t.back()) return value.back();
  const auto it = std::upper_bound(t.begin(), t.end(), time);
  const std::size_t i = static_cast<std::size_t>(it - t.begin());
  const double w = (time - t[i - 1]) / (t[i] - t[i - 1]);
  return (1.0 - w) * value[i - 1] + w * value[i];
}

namespace {
constexpr std::size_t CHUNK = 512;   ///< elements per scheduling chunk
constexpr std::size_t PARALLEL_MIN_ELEMENTS = 4096;
constexpr std::size_t LOCALITY_MIN_ELEMENTS = 20000;  ///< Morton order of the elements from this size on
constexpr std::size_t MAX_TOOLS = 16;  ///< rigid tools per model (contact scratch lives on the stack)
using namespace kernel;
}  // namespace


struct Simulation::StepSums {
  double p_int = 0.0;     ///< internal power -sum f.v (element rates), W
  double p_visc = 0.0;    ///< viscous dissipation rate (suspension + bulk viscosity)
  double p_hg = 0.0;      ///< hourglass power
  double e_stored = 0.0;  ///< stored energy (penalty pressure, elastic), at energy steps
  double e_hg_stored = 0.0; ///< hourglass spring energy (orthotropic), at energy steps
  double dt_min = std::numeric_limits<double>::infinity();
  long dt_elem = -1;
  long bad_elem = -1;
  double max_vol_err = 0.0;
  double ke = 0.0;
};


// ---------------------------------------------------------------------------------------------
// Setup
// ---------------------------------------------------------------------------------------------

namespace {

const char* material_where(const MaterialSpec& m) { return m.name.c_str(); }

/// Reference Jacobian of element e.
Mat3<double> reference_jacobian(const Mesh& mesh, const std::int32_t* c) {
  double x[8], y[8], z[8];
  for (int a = 0; a < 8; ++a) {
    x[a] = mesh.x[c[a]];
    y[a] = mesh.y[c[a]];
    z[a] = mesh.z[c[a]];
  }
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
  setup_elements();
  setup_chunks();
  setup_bcs();
  setup_mass();
  setup_contact();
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
    const std::int32_t* c = m_conn.data() + 8 * e;
    const Mat3<double> j0 = reference_jacobian(mesh, c);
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
      for (int a = 0; a < 8; ++a) {
        X[a] = mesh.x[c[a]];
        Y[a] = mesh.y[c[a]];
        Z[a] = mesh.z[c[a]];
      }
      double hX[4][3], c0[4][3];
      hex8::hourglass_moments(X, Y, Z, hX);
      hex8::hourglass_c(j0i, hX, c0);
      for (int al = 0; al < 4; ++al)
        for (int k = 0; k < 3; ++k) m_c0[3 * al + k][e] = c0[al][k];
      // Physical hourglass stiffness (README "Hourglass control"): per mode alpha = xi_i xi_j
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
      for (int al = 0; al < 3; ++al) {
        const int i = modes[al][0], j = modes[al][1];
        for (int k = 0; k < 3; ++k) {
          double kk;
          if (k == i || k == j)
            kk = 4.0 / 3.0 * Ek[k] * V / (L[k] * L[k]);
          else
            kk = 4.0 / 3.0 * V * (G[k][i] / (L[i] * L[i]) + G[k][j] / (L[j] * L[j]));
          m_khg[3 * al + k][e] = ch * kk;
        }
      }
      for (int k = 0; k < 3; ++k) {
        double s = Ek[k] / (L[k] * L[k]);
        for (int i = 0; i < 3; ++i)
          if (i != k) s += G[k][i] / (L[i] * L[i]);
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
  for (std::size_t ci = 0; ci < nc; ++ci)
    for (std::size_t e = m_chunks[ci].begin; e < m_chunks[ci].end; ++e)
      for (int a = 0; a < 8; ++a) {
        const std::int32_t n = m_conn[8 * e + a];
        if (stamp[n] != static_cast<std::int32_t>(ci)) {
          stamp[n] = static_cast<std::int32_t>(ci);
          ++start[n + 1];
        }
      }
  for (std::size_t i = 0; i < nn; ++i) start[i + 1] += start[i];
  std::vector<std::int32_t> node_chunks(static_cast<std::size_t>(start[nn]));
  {
    std::vector<std::int32_t> fill(start.begin(), start.end() - 1);
    std::fill(stamp.begin(), stamp.end(), -1);
    for (std::size_t ci = 0; ci < nc; ++ci)
      for (std::size_t e = m_chunks[ci].begin; e < m_chunks[ci].end; ++e)
        for (int a = 0; a < 8; ++a) {
          const std::int32_t n = m_conn[8 * e + a];
          if (stamp[n] != static_cast<std::int32_t>(ci)) {
            stamp[n] = static_cast<std::int32_t>(ci);
            node_chunks[fill[n]++] = static_cast<std::int32_t>(ci);
          }
        }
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
          // A prescribed velocity wins over a fixed (or symmetry) condition on the same DOF.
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
static void element_limits(const Simulation& sim, const std::vector<std::int32_t>& conn,
                           const std::vector<double>& wave, const std::vector<double>& kappa,
                           std::size_t e, double& M, double& Ev, double& L, double* Lin = nullptr,
                           double* Ev_in = nullptr) {
  double x[8], y[8], z[8];
  for (int a = 0; a < 8; ++a) {
    x[a] = sim.x()[conn[8 * e + a]];
    y[a] = sim.y()[conn[8 * e + a]];
    z[a] = sim.z()[conn[8 * e + a]];
  }
  const double vol = 8.0 * det(hex8::parametric_gradient(x, y, z));
  double side = 0.0;
  const double amax = std::sqrt(hex8::max_face_area_sq(x, y, z, side));
  L = vol / amax;
  const MaterialSpec& ms = sim.spec().materials[sim.element_material(e)];
  double nu = 0.0;
  if (const auto* s = std::get_if<SuspensionParams>(&ms.law)) {
    M = kappa[e];
    const auto A = [&](int k) { return sim.orientation(k)[e]; };
    Ev = viscous_modulus(*s, Sym3<double>{A(0), A(1), A(2), A(3), A(4), A(5)});
    nu = s->hourglass * (8.0 / 3.0) * 0.6 * Ev * std::sqrt(amax);
  } else {
    M = wave[sim.element_material(e)];
    Ev = 0.0;
  }
  if (Lin) {
    *Lin = vol / std::sqrt(side);
    *Ev_in = Ev + nu * *Lin * *Lin / (4.0 * vol);
  }
}

void Simulation::setup_mass() {
  const std::size_t ne = n_elements();
  const TimeControl& tc = m_spec.time;
  const bool scale = tc.mass_scaling != MassScaling::off && tc.target_dt > 0.0;
  const bool sms = scale && tc.selective_mass;
  if (sms) {
    m_columns = build_mass_columns(m_conn, n_nodes(), m_dof_bc);
    m_rho_in = m_rho_phys;
  }
  m_dt_report = {};
  double wave = 1e300, visc = 1e300, comb = 1e300;
  for (std::size_t e = 0; e < ne; ++e) {
    double M, Ev, L, Lin, Ev_in;
    element_limits(*this, m_conn, m_wave_modulus, m_kappa, e, M, Ev, L, &Lin, &Ev_in);
    const double rho = m_rho_phys[e];
    wave = std::min(wave, L / std::sqrt(M / rho));
    if (Ev > 0.0) visc = std::min(visc, rho * L * L / (2.0 * Ev));
    const double dte = element_stable_dt(M, Ev, rho, L);
    if (dte < comb) {
      comb = dte;
      m_dt_report.limiting_element = static_cast<long>(e);
    }
    if (scale && dte * tc.safety < tc.target_dt)
      m_rho[e] = std::max(rho, density_for_stable_dt(M, Ev, L, tc.target_dt / tc.safety));
    if (sms) {
      // The translational density: what the in-plane modes need; the relative modes get m_rho.
      m_rho_in[e] = std::max(rho, density_for_stable_dt(M, Ev_in, Lin, tc.target_dt / tc.safety));
      m_rho[e] = std::max(m_rho[e], m_rho_in[e]);
    }
  }
  m_dt_report.wave = wave;
  m_dt_report.viscous = visc < 1e299 ? visc : std::numeric_limits<double>::infinity();
  m_dt_report.combined = comb;
  // Lumped nodal masses: an eighth of each element's (scaled) mass.
  std::fill(m_mass.begin(), m_mass.end(), 0.0);
  m_mass_phys = 0.0;
  double phys = 0.0;
  for (std::size_t e = 0; e < ne; ++e) {
    const double me = m_rho[e] * m_V0[e];
    phys += m_rho_phys[e] * m_V0[e];
    for (int a = 0; a < 8; ++a) m_mass[m_conn[8 * e + a]] += 0.125 * me;
  }
  m_mass_phys = phys;
  for (std::size_t i = 0; i < n_nodes(); ++i)
    if (!(m_mass[i] > 0.0))
      throw std::invalid_argument(fmt::format("node {} belongs to no element (zero mass)", i));
  if (sms) {
    // Columns: translational masses from rho_in, relative masses up to the lumped ones.
    m_mass_full = m_mass;
    m_mass_trans.assign(n_nodes(), 0.0);
    for (std::size_t e = 0; e < ne; ++e)
      for (int a = 0; a < 8; ++a) m_mass_trans[m_conn[8 * e + a]] += 0.125 * m_rho_in[e] * m_V0[e];
    update_column_masses();
  }
  for (std::size_t i = 0; i < n_nodes(); ++i) m_inv_mass[i] = 1.0 / m_mass[i];
  double used = 1e300;
  for (std::size_t e = 0; e < ne; ++e) {
    double M, Ev, L, Lin, Ev_in;
    element_limits(*this, m_conn, m_wave_modulus, m_kappa, e, M, Ev, L, &Lin, &Ev_in);
    used = std::min(used, element_stable_dt(M, Ev, m_rho[e], L));
    if (sms) used = std::min(used, element_stable_dt(M, Ev_in, m_rho_in[e], Lin));
  }
  m_dt = tc.dt > 0.0 ? tc.dt : tc.safety * used;
  m_dt_report.used = m_dt;
}

void Simulation::update_column_masses() {
  set_column_masses(m_columns, m_mass_trans, m_mass_full);
  for (std::size_t i = 0; i < n_nodes(); ++i) {
    m_mass[i] = m_columns.coupled(i) ? m_mass_trans[i] : m_mass_full[i];
    m_inv_mass[i] = 1.0 / m_mass[i];
  }
}

double Simulation::kinetic_energy() const {
  double ke = 0.0;
  for (std::size_t i = 0; i < n_nodes(); ++i)
    ke += 0.5 * m_mass[i] * (m_vx[i] * m_vx[i] + m_vy[i] * m_vy[i] + m_vz[i] * m_vz[i]);
  if (!m_rho_in.empty()) {
    const double* v[3] = {m_vx.data(), m_vy.data(), m_vz.data()};
    ke += relative_kinetic_energy(m_columns, v);
  }
  return ke;
}

void Simulation::apply_dynamic_mass_scaling() {
  const TimeControl& tc = m_spec.time;
  const bool sms = !m_rho_in.empty();
  bool changed = false;
  const double target = tc.target_dt / tc.safety * 1.1;  // 10 % margin: rescaled every 100 steps
  const double ke0 = sms ? kinetic_energy() : 0.0;
  for (std::size_t e = 0; e < n_elements(); ++e) {
    if (m_dte[e] >= tc.target_dt / tc.safety) continue;
    double M, Ev, L, Lin, Ev_in;
    element_limits(*this, m_conn, m_wave_modulus, m_kappa, e, M, Ev, L, &Lin, &Ev_in);
    double need = density_for_stable_dt(M, Ev, L, target);
    if (sms) {
      const double need_in = density_for_stable_dt(M, Ev_in, Lin, target);
      need = std::max(need, need_in);
      if (need_in > m_rho_in[e]) {
        const double dm = 0.125 * (need_in - m_rho_in[e]) * m_V0[e];
        for (int a = 0; a < 8; ++a) m_mass_trans[m_conn[8 * e + a]] += dm;
        m_rho_in[e] = need_in;
        changed = true;
      }
    }
    if (need > m_rho[e]) {
      const double dm = 0.125 * (need - m_rho[e]) * m_V0[e];
      for (int a = 0; a < 8; ++a) {
        const std::int32_t n = m_conn[8 * e + a];
        if (sms) {
          m_mass_full[n] += dm;
          continue;
        }
        m_mass[n] += dm;
        // Mass added at the current velocity carries kinetic energy that no force supplied:
        // book it so that the energy balance stays a real check.
        m_e_mass += 0.5 * dm * (m_vx[n] * m_vx[n] + m_vy[n] * m_vy[n] + m_vz[n] * m_vz[n]);
      }
      m_rho[e] = need;
      changed = true;
    }
  }
  if (!changed) return;
  if (sms) {
    update_column_masses();
    m_e_mass += kinetic_energy() - ke0;  // the same booking, for the translational and relative masses
  } else {
    for (std::size_t i = 0; i < n_nodes(); ++i) m_inv_mass[i] = 1.0 / m_mass[i];
  }
}

std::array<double, 3> Simulation::element_centroid(std::size_t e) const {
  std::array<double, 3> c{0, 0, 0};
  for (int a = 0; a < 8; ++a) {
    const std::int32_t n = m_conn[8 * e + a];
    c[0] += 0.125 * (m_x.empty() ? m_spec.mesh.x[n] : m_x[n]);
    c[1] += 0.125 * (m_y.empty() ? m_spec.mesh.y[n] : m_y[n]);
    c[2] += 0.125 * (m_z.empty() ? m_spec.mesh.z[n] : m_z[n]);
  }
  return c;
}

// ---------------------------------------------------------------------------------------------
// Step phases
// ---------------------------------------------------------------------------------------------

Simulation::StepSums Simulation::element_pass(bool store, bool energy) {
  // Eq. (9) every time.orientation_interval steps over the time accumulated since the last
  // update, and on frame steps (stored fields carry the A of their time).
  const long k_orient = m_spec.time.orientation_interval;
  const bool orient_due = k_orient <= 1 || m_step % k_orient == 0 || store;
  const double dt_orient = orient_due ? m_orient_elapsed + m_dt : 0.0;
  m_orient_elapsed = orient_due ? 0.0 : m_orient_elapsed + m_dt;
  const StepIn in{m_x.data(), m_y.data(), m_z.data(), m_vx.data(), m_vy.data(), m_vz.data(),
                  m_conn.data(), m_dt, m_spec.time.bulk_q1, m_spec.time.bulk_q2, store, energy,
                  m_rho_in.empty() ? nullptr : m_rho_in.data(), dt_orient};
  SuspensionData sd{{m_A[0].data(), m_A[1].data(), m_A[2].data(), m_A[3].data(), m_A[4].data(), m_A[5].data()},
                    m_kappa.data(), m_dte.data(), m_V0.data(), m_rho.data(),
                    {m_sig[0].data(), m_sig[1].data(), m_sig[2].data(), m_sig[3].data(), m_sig[4].data(), m_sig[5].data()},
                    m_p.data(), m_jac.data(), m_eta.data()};
  OrthotropicData od{};
  if (!m_J0inv[0].empty()) {
    for (int k = 0; k < 9; ++k) od.J0inv[k] = m_J0inv[k].data();
    for (int k = 0; k < 12; ++k) {
      od.c0[k] = m_c0[k].data();
      od.khg[k] = m_khg[k].data();
    }
  }
  od.dte = m_dte.data();
  od.V0 = m_V0.data();
  od.rho = m_rho.data();
  for (int k = 0; k < 6; ++k) od.sig[k] = m_sig[k].data();
  od.p = m_p.data();
  od.jac = m_jac.data();
  od.eta = m_eta.data();

  StepSums total;
  const kernel::ChunkKernels& kern = kernel::chunk_kernels();
  double* fx = m_fx.data();
  double* fy = m_fy.data();
  double* fz = m_fz.data();
#pragma omp parallel if (m_parallel)
  {
    StepSums loc;
    for (const auto& color : m_colors) {
#pragma omp for schedule(dynamic, 1)
      for (std::size_t k = 0; k < color.size(); ++k) {
        const Chunk& ch = m_chunks[color[k]];
        const MaterialSpec& ms = m_spec.materials[ch.material];
        long bad = -1;
        if (const auto* s = std::get_if<SuspensionParams>(&ms.law)) {
          const bool fast = s->orientation.model == orientation::Model::jeffery &&
                            s->orientation.closure == orientation::Closure::quadratic &&
                            s->scheme == orientation::Scheme::euler;
          const bool tensor = s->viscosity == ViscosityModel::tensor;
          const bool adaptive = s->kappa_mode == KappaMode::adaptive;
          // One dispatch per chunk, outside the element loop (STYLE.md 3).
          kern.suspension[kernel::suspension_index(tensor, adaptive, fast)](
              in, *s, sd, ch.begin, ch.end, fx, fy, fz, loc.p_int, loc.p_visc, loc.p_hg, loc.e_stored,
              loc.max_vol_err, bad);
        } else {
          const auto& C = m_stiffness[ch.material];
          const double mwave = m_wave_modulus[ch.material];
          kern.orthotropic(in, C, mwave, od, ch.begin, ch.end, fx, fy, fz, loc.p_int, loc.p_visc,
                           loc.e_hg_stored, loc.e_stored, loc.max_vol_err, bad);
        }
        for (std::size_t e = ch.begin; e < ch.end; ++e)
          if (m_dte[e] < loc.dt_min) {
            loc.dt_min = m_dte[e];
            loc.dt_elem = static_cast<long>(e);
          }
        if (bad >= 0 && (loc.bad_elem < 0 || bad < loc.bad_elem)) loc.bad_elem = bad;
      }
    }
#pragma omp critical(lamiflow_sums)
    {
      total.p_int += loc.p_int;
      total.p_visc += loc.p_visc;
      total.p_hg += loc.p_hg;
      total.e_stored += loc.e_stored;
      total.e_hg_stored += loc.e_hg_stored;
      total.max_vol_err = std::max(total.max_vol_err, loc.max_vol_err);
      if (loc.dt_min < total.dt_min || (loc.dt_min == total.dt_min && loc.dt_elem < total.dt_elem)) {
        total.dt_min = loc.dt_min;
        total.dt_elem = loc.dt_elem;
      }
      if (loc.bad_elem >= 0 && (total.bad_elem < 0 || loc.bad_elem < total.bad_elem))
        total.bad_elem = loc.bad_elem;
    }
  }
  m_element_cycles += static_cast<long>(n_elements());
  return total;
}

void Simulation::check_failure(const StepSums& s) const {
  if (s.bad_elem >= 0) {
    const auto p = element_centroid(static_cast<std::size_t>(s.bad_elem));
    throw SimulationError(
        fmt::format("step {}, t = {:.6g} s: element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm "
                    "is inverted or non-finite (time step {:.3g} s; unstable: reduce time.safety "
                    "or increase mass scaling)",
                    m_step, m_time, s.bad_elem, m_spec.mesh.layer[s.bad_elem], p[0], p[1], p[2], m_dt),
        m_step, s.bad_elem, m_time, p);
  }
  if (!std::isfinite(s.p_int) || !std::isfinite(s.dt_min)) {
    const long e = s.dt_elem >= 0 ? s.dt_elem : 0;
    const auto p = element_centroid(static_cast<std::size_t>(e));
    throw SimulationError(fmt::format("step {}, t = {:.6g} s: non-finite internal power near element {}",
                                      m_step, m_time, e),
                          m_step, e, m_time, p);
  }
}

void Simulation::node_pass(double dt_old, double dt_new, StepSums& sums) {
  // Two passes, no allocation: the free DOFs of all nodes in parallel and vectorised, then
  // the prescribed DOFs, serially per boundary condition (a small set: the reactions are
  // summed in a fixed order, so they do not depend on the thread count).
  const std::size_t nn = n_nodes();
  const double dt_avg = 0.5 * (dt_old + dt_new);
  const double h_old = 0.5 * dt_old, h_new = 0.5 * dt_new;
  const double t_half = m_time + 0.5 * dt_new;
  double w_int = 0.0, w_ext = 0.0, ke = 0.0;
  int nonfinite = 0;
  double* const X[3] = {m_x.data(), m_y.data(), m_z.data()};
  double* const V[3] = {m_vx.data(), m_vy.data(), m_vz.data()};
  double* const F[3] = {m_fx.data(), m_fy.data(), m_fz.data()};
  const double* const mass = m_mass.data();
  const double* const inv_mass = m_inv_mass.data();
  const std::int32_t* const dof_bc = m_dof_bc.data();
  // Free DOFs: a = f / m, v^(n+1/2) = v^(n-1/2) + dt_avg a, x^(n+1) = x^n + dt v^(n+1/2), the
  // work increments with the mid-step velocity; W nodes at a time (kernel::Pack: GCC does not
  // vectorise this loop by itself, see kernel_common.hpp). Prescribed DOFs keep their values
  // here and are updated below.
  const std::size_t n_packs = (nn + W - 1) / W;
#pragma omp parallel if (m_parallel) reduction(+ : w_int, ke) reduction(| : nonfinite)
  {
    Pack pw = 0.0, pk = 0.0, bad = 0.0;
    // Dynamic blocks of 1024 nodes: on a shared machine a thread that is descheduled does not
    // hold up the others for a whole static share (each DOF is updated by one thread either
    // way, so the state does not depend on the schedule).
#pragma omp for schedule(dynamic, 256)
    for (std::size_t p = 0; p < n_packs; ++p) {
      const std::size_t i = p * W;
      const int n = static_cast<int>(std::min<std::size_t>(W, nn - i));
      const Pack m = load(mass + i, n), im = load(inv_mass + i, n);
#pragma GCC unroll 3
      for (int k = 0; k < 3; ++k) {
        // Lanes past n (the last pack) count as prescribed: they add nothing to the sums.
        const Mask free = negative(dof_bc + 3 * i + k, 3, n);
        const Pack f = load(F[k] + i, n), vo = load(V[k] + i, n), x = load(X[k] + i, n);
        const Pack vn = vo + dt_avg * f * im;
        pw -= select(free, f * (h_old * vo + h_new * vn), 0.0);
        pk += select(free, 0.5 * m * vn * vn, 0.0);
        bad = select(isfinite(vn), bad, select(free, 1.0, bad));
        store(V[k] + i, select(free, vn, vo), n);
        store(X[k] + i, select(free, x + dt_new * vn, x), n);
        store(F[k] + i, select(free, 0.0, f), n);
      }
    }
    for (int l = 0; l < W; ++l) {
      w_int += pw[l];
      ke += pk[l];
      nonfinite |= bad[l] != 0.0 ? 1 : 0;
    }
  }
  // Prescribed DOFs: the velocity of the condition, and the reaction of the support.
  for (std::size_t b = 0; b < m_spec.bcs.size(); ++b) {
    const BoundaryCondition& bc = m_spec.bcs[b];
    const double vn = bc.kind == BcKind::velocity ? bc.value * bc.history(t_half) : 0.0;
    double react = 0.0;
    for (const std::int32_t i : m_bc_nodes[b])
      for (int k = 0; k < 3; ++k) {
        if (dof_bc[3 * i + k] != static_cast<std::int32_t>(b)) continue;
        const double f = F[k][i], vo = V[k][i], m = mass[i];
        const double r = m * (vn - vo) / dt_avg - f;  // reaction of the support on the node
        react += r;
        w_ext += r * (h_old * vo + h_new * vn);
        w_int -= f * (h_old * vo + h_new * vn);
        ke += 0.5 * m * vn * vn;
        nonfinite |= std::isfinite(vn) ? 0 : 1;
        V[k][i] = vn;
        X[k][i] += dt_new * vn;
        F[k][i] = 0.0;
      }
    m_bc_reaction[b] = react;
  }
  const bool finite = nonfinite == 0;
  m_w_int += w_int;
  m_w_ext += w_ext;
  sums.ke = ke;
  if (!finite) {
    std::size_t bad = 0;
    for (std::size_t i = 0; i < nn; ++i)
      if (!std::isfinite(m_vx[i]) || !std::isfinite(m_vy[i]) || !std::isfinite(m_vz[i])) {
        bad = i;
        break;
      }
    throw SimulationError(fmt::format("step {}, t = {:.6g} s: node {} has a non-finite velocity (unstable run)",
                                      m_step, m_time, bad),
                          m_step, -1, m_time, {m_x[bad], m_y[bad], m_z[bad]});
  }
}

double Simulation::gap_of(std::size_t b) const {
  const BoundaryCondition& bc = m_spec.bcs[b];
  int k = 0;
  for (int c = 0; c < 3; ++c)
    if (bc.components[c]) k = c;
  const double* X = k == 0 ? m_x.data() : (k == 1 ? m_y.data() : m_z.data());
  const auto mean = [&](const std::vector<std::int32_t>& ids) {
    double s = 0.0;
    for (std::int32_t n : ids) s += X[n];
    return ids.empty() ? 0.0 : s / static_cast<double>(ids.size());
  };
  const double mine = mean(m_bc_nodes[b]);
  if (bc.gap_to.empty()) return mine;
  return std::abs(mine - mean(m_spec.mesh.node_sets.at(bc.gap_to)));
}

void Simulation::record_history(const StepSums& s) {
  auto& h = m_history;
  h["time"].push_back(m_time);
  h["dt"].push_back(m_dt);
  h["kinetic_energy"].push_back(s.ke);
  h["internal_energy"].push_back(s.e_stored);
  h["viscous_dissipation"].push_back(m_e_visc);
  h["hourglass_energy"].push_back(m_e_hg + s.e_hg_stored);
  h["external_work"].push_back(m_w_ext);
  double mass = 0.0;
  for (std::size_t e = 0; e < n_elements(); ++e) mass += m_rho[e] * m_V0[e];
  if (!m_rho_in.empty()) {
    // Selective: the added mass that moves with the charge is the translational one; the
    // relative modes' mass is reported apart.
    h["selective_mass_ratio"].push_back(mass / m_mass_phys - 1.0);
    mass = 0.0;
    for (const double m : m_mass) mass += m;
  }
  h["added_mass_ratio"].push_back(mass / m_mass_phys - 1.0);
  h["mass_scaling_energy"].push_back(m_e_mass);
  const double bal = m_w_ext + m_e_mass - (s.ke + s.e_stored + m_e_visc + m_e_hg + s.e_hg_stored);
  h["energy_error"].push_back(bal);
  h["max_volume_error"].push_back(s.max_vol_err);
  int n_press = 0;
  if (m_spec.press.enabled) {
    h["gap"].push_back(m_press.gap());
    h["press_force"].push_back(press_force());
    h["press_speed"].push_back(m_press_speed);
    ++n_press;
  }
  if (!m_tools.empty()) {
    h["max_penetration"].push_back(m_max_penetration);
    for (std::size_t k = 0; k < m_tools.size(); ++k) {
      const double* f = &m_tool_force[3 * k];
      h["tool_force_" + m_tools[k].spec().name].push_back(std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
    }
  }
  for (std::size_t b = 0; b < m_spec.bcs.size(); ++b) {
    if (!m_spec.bcs[b].press) continue;
    const std::string suffix = n_press == 0 ? "" : fmt::format("_{}", n_press);
    const double sign = m_spec.bcs[b].value >= 0.0 ? 1.0 : -1.0;
    h["gap" + suffix].push_back(gap_of(b));
    h["press_force" + suffix].push_back(sign * m_bc_reaction[b]);
    ++n_press;
  }
  bool adaptive = false;
  for (const auto& m : m_spec.materials)
    if (const auto* sp = std::get_if<SuspensionParams>(&m.law)) adaptive |= sp->kappa_mode == KappaMode::adaptive;
  if (adaptive) {
    double sum = 0.0;
    long n = 0;
    for (std::size_t e = 0; e < n_elements(); ++e)
      if (std::holds_alternative<SuspensionParams>(m_spec.materials[element_material(e)].law)) {
        sum += m_kappa[e];
        ++n;
      }
    h["kappa_mean"].push_back(n ? sum / n : 0.0);
  }
  m_max_volume_error = std::max(m_max_volume_error, s.max_vol_err);
}

void Simulation::check_energy(const StepSums& s) const {
  // An unstable explicit run creates energy: the balance W_ext = KE + IE + D + E_hg, which
  // holds to a fraction of a percent in a stable run (V8), is off by orders of magnitude.
  const auto& h = m_history;
  const double w = std::abs(h.at("external_work").back());
  const double err = std::abs(h.at("energy_error").back());
  const double scale = std::max({w, s.ke + s.e_stored + m_e_visc, 1e-30});
  if (m_step > 10 && err > m_spec.time.energy_tolerance * scale) {
    const long e = s.dt_elem >= 0 ? s.dt_elem : 0;
    const auto p = element_centroid(static_cast<std::size_t>(e));
    throw SimulationError(
        fmt::format("step {}, t = {:.6g} s: energy balance error {:.3g} % exceeds time.energy_tolerance = {:g} "
                    "(the run is unstable or the step too large); smallest stable step at element {} ({:.4g}, "
                    "{:.4g}, {:.4g}) mm",
                    m_step, m_time, 100.0 * err / scale, m_spec.time.energy_tolerance, e, p[0], p[1], p[2]),
        m_step, e, m_time, p);
  }
  if (s.max_vol_err > m_spec.time.max_volume_change) {
    // Find the element (rare path): J = V / V0 from the current positions.
    long worst = 0;
    double wv = -1.0;
    for (std::size_t e = 0; e < n_elements(); ++e) {
      double x[8], y[8], z[8];
      for (int a = 0; a < 8; ++a) {
        x[a] = m_x[m_conn[8 * e + a]];
        y[a] = m_y[m_conn[8 * e + a]];
        z[a] = m_z[m_conn[8 * e + a]];
      }
      const double j = 8.0 * det(hex8::parametric_gradient(x, y, z)) / m_V0[e];
      if (std::abs(j - 1.0) > wv) {
        wv = std::abs(j - 1.0);
        worst = static_cast<long>(e);
      }
    }
    const auto p = element_centroid(static_cast<std::size_t>(worst));
    throw SimulationError(
        fmt::format("step {}, t = {:.6g} s: element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm changed its volume "
                    "by {:.3g} % (time.max_volume_change = {:g}): unstable, or kappa far too small",
                    m_step, m_time, worst, m_spec.mesh.layer[worst], p[0], p[1], p[2], 100.0 * wv,
                    m_spec.time.max_volume_change),
        m_step, worst, m_time, p);
  }
}

// ---------------------------------------------------------------------------------------------
// Contact with rigid tools (seed Section 4: rigid molds, frictionless hard contact)
// ---------------------------------------------------------------------------------------------

void Simulation::setup_contact() {
  m_contact_force.assign(n_nodes(), 0.0);
  if (m_spec.tools.empty()) {
    if (m_spec.press.enabled) throw std::invalid_argument("[press] needs at least one [[tools]] entry with motion = \"press\"");
    return;
  }
  // Boundary faces: faces of exactly one element. Their nodes are the only ones searched.
  constexpr int F[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  std::map<std::array<std::int32_t, 4>, std::pair<int, std::array<std::int32_t, 4>>> faces;
  for (std::size_t e = 0; e < n_elements(); ++e)
    for (const auto& f : F) {
      std::array<std::int32_t, 4> ids{m_conn[8 * e + f[0]], m_conn[8 * e + f[1]], m_conn[8 * e + f[2]], m_conn[8 * e + f[3]]};
      std::array<std::int32_t, 4> key = ids;
      std::sort(key.begin(), key.end());
      auto& slot = faces[key];
      ++slot.first;
      slot.second = ids;
    }
  std::vector<char> on_surface(n_nodes(), 0);
  for (const auto& [k, v] : faces)
    if (v.first == 1) {
      m_boundary_faces.push_back(v.second);
      for (std::int32_t n : v.second) on_surface[n] = 1;
    }
  for (std::size_t i = 0; i < n_nodes(); ++i)
    if (on_surface[i]) m_surface_nodes.push_back(static_cast<std::int32_t>(i));
  // Search band of mesh tools: a few element sizes (nodes move far less than that per step).
  // Search band of mesh tools: about one element size. A node farther than the band from a
  // tool is not searched again until it (or the tool) has moved by its last known distance
  // (m_contact_margin), so the band only bounds how far a query looks, not the motion.
  double band = m_spec.contact_band;
  if (!(band > 0.0)) {
    double vol = 0.0;
    for (double v : m_V0) vol += v;
    band = std::cbrt(vol / static_cast<double>(n_elements()));
  }
  m_contact_band = band;
  if (m_spec.tools.size() > MAX_TOOLS)
    throw std::invalid_argument(fmt::format("{} tools given; at most {} are supported", m_spec.tools.size(), MAX_TOOLS));
  bool any_moving = false;
  for (const ToolSpec& t : m_spec.tools) {
    if (t.shape == ToolShape::mesh) validate_surface(t.name, t.surface);
    m_tools.emplace_back(t, band);
    any_moving |= t.moving;
  }
  if (any_moving && !m_spec.press.enabled) throw std::invalid_argument("a tool has motion = \"press\" but there is no [press] section");
  m_tool_offset.assign(3 * m_tools.size(), 0.0);
  m_contact_margin.assign(m_surface_nodes.size() * m_tools.size(), 0.0);
  m_contact_tri.assign(m_surface_nodes.size() * m_tools.size(), -1);
  m_tool_velocity.assign(3 * m_tools.size(), 0.0);
  m_tool_force.assign(3 * m_tools.size(), 0.0);
  if (!m_rho_in.empty()) {
    for (const ToolSpec& t : m_spec.tools)
      if (t.friction > 0.0)
        throw std::invalid_argument(fmt::format(
            "tool '{}' has friction = {:g}: time.selective_mass = \"columns\" supports frictionless tools only "
            "(set friction = 0 or time.selective_mass = \"off\")", t.name, t.friction));
    // The surface nodes of each column, for the column contact solve.
    const std::size_t ns = m_surface_nodes.size();
    m_ct_alpha.assign(ns * m_tools.size(), 0.0);
    m_ct_kind.assign(ns * m_tools.size(), 0);
    m_ct_n.assign(3 * ns * m_tools.size(), 0.0);
    std::vector<std::pair<std::int32_t, std::int32_t>> by_col;
    for (std::size_t s = 0; s < ns; ++s)
      if (const std::int32_t c = m_columns.column_of[m_surface_nodes[s]]; c >= 0)
        by_col.emplace_back(c, static_cast<std::int32_t>(s));
    std::sort(by_col.begin(), by_col.end());
    for (std::size_t j = 0; j < by_col.size(); ++j) {
      if (j == 0 || by_col[j].first != by_col[j - 1].first) {
        m_ct_cols.push_back(by_col[j].first);
        m_ct_col_start.push_back(static_cast<std::int32_t>(j));
      }
      m_ct_col_surf.push_back(by_col[j].second);
    }
    m_ct_col_start.push_back(static_cast<std::int32_t>(by_col.size()));
  }
  // A charge that starts inside a tool is an input error (it would be expelled violently).
  const double tol = 1e-6 * std::max(1.0, band);
  for (std::size_t k = 0; k < m_tools.size(); ++k)
    for (std::int32_t i : m_surface_nodes) {
      const double p[3] = {m_x[i], m_y[i], m_z[i]};
      double nrm[3];
      const double d = m_tools[k].signed_distance(p, nrm);
      if (d < -tol)
        throw std::invalid_argument(fmt::format(
            "node {} at ({:.4g}, {:.4g}, {:.4g}) mm starts {:.4g} mm inside tool '{}': move the charge or the tool "
            "(a tool's normal points towards the charge)",
            i, p[0], p[1], p[2], -d, m_tools[k].spec().name));
    }
  if (m_spec.press.enabled) {
    PressSpec ps = m_spec.press;
    const double dn = std::sqrt(ps.direction[0] * ps.direction[0] + ps.direction[1] * ps.direction[1] + ps.direction[2] * ps.direction[2]);
    if (!(dn > 0.0)) throw std::invalid_argument("press.direction must be non-zero");
    for (double& c : ps.direction) c /= dn;
    if (!(ps.initial_gap > 0.0)) {
      // From the tools' reference points along the closing direction.
      const ToolSpec* mov = nullptr;
      const ToolSpec* fix = nullptr;
      for (const ToolSpec& t : m_spec.tools) (t.moving ? mov : fix) = (t.moving ? (mov ? mov : &t) : (fix ? fix : &t));
      if (!mov || !fix || mov->shape == ToolShape::mesh || fix->shape == ToolShape::mesh)
        throw std::invalid_argument("press.initial_gap is 0: give it explicitly (mm) when the tools are meshes");
      double g = 0.0;
      for (int d = 0; d < 3; ++d) g += (fix->point[d] - mov->point[d]) * ps.direction[d];
      ps.initial_gap = g;
    }
    m_spec.press = ps;
    m_press = Press(ps);
  }
}

void Simulation::contact_pass(double dt_old, double dt_new, bool measure) {
  if (m_tools.empty()) return;
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t nt = m_tools.size();
  const double dt_avg = 0.5 * (dt_old + dt_new);
  for (std::size_t k = 0; k < nt; ++k)
    for (int d = 0; d < 3; ++d)
      m_tool_velocity[3 * k + d] = m_tools[k].spec().moving ? m_press_speed * m_spec.press.direction[d] : 0.0;
  // No allocation in the step loop: per-thread force sums on the stack (at most MAX_TOOLS).
  double force[3 * MAX_TOOLS] = {};
  double work = 0.0, pen = 0.0;
  const std::int64_t ns = static_cast<std::int64_t>(m_surface_nodes.size());
#pragma omp parallel if (m_parallel)
  {
    double f_loc[3 * MAX_TOOLS] = {};
    double w_loc = 0.0, pen_loc = 0.0;
#pragma omp for schedule(static)
    for (std::int64_t s = 0; s < ns; ++s) {
      const std::int32_t i = m_surface_nodes[s];
      m_contact_force[i] = 0.0;
      // A node of a coupled column (selective mass) only records its constraints here; they
      // are solved per column below (contact_columns), where the column's masses couple them.
      const bool coupled = !m_rho_in.empty() && m_columns.coupled(static_cast<std::size_t>(i));
      if (coupled)
        for (std::size_t k = 0; k < nt; ++k) m_ct_kind[static_cast<std::size_t>(s) * nt + k] = 0;
      // Components with a prescribed velocity (symmetry planes, supports) keep it: contact
      // acts on the free components only.
      const double free[3] = {m_dof_bc[3 * i] < 0 ? 1.0 : 0.0, m_dof_bc[3 * i + 1] < 0 ? 1.0 : 0.0,
                              m_dof_bc[3 * i + 2] < 0 ? 1.0 : 0.0};
      if (free[0] + free[1] + free[2] == 0.0) continue;
      const double m = m_mass[i], im = m_inv_mass[i];
      const double vo[3] = {m_vx[i], m_vy[i], m_vz[i]};
      double fi[3] = {m_fx[i], m_fy[i], m_fz[i]};
      double v[3], x[3];
      for (int d = 0; d < 3; ++d) v[d] = vo[d] + dt_avg * fi[d] * im;
      const double xo[3] = {m_x[i], m_y[i], m_z[i]};
      for (int d = 0; d < 3; ++d) x[d] = xo[d] + dt_new * v[d];
      for (std::size_t k = 0; k < nt; ++k) {
        const double* u = &m_tool_offset[3 * k];
        const double* vt = &m_tool_velocity[3 * k];
        const bool meshed = m_tools[k].spec().shape == ToolShape::mesh;
        double& margin = m_contact_margin[static_cast<std::size_t>(s) * nt + k];
        if (meshed && !measure) {
          // Relative motion bound of this step; skip the search while the node stays clear.
          const double travel = dt_new * (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
                                          std::sqrt(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]));
          if (margin > travel) {
            margin -= travel;
            if (coupled) {  // clear by at least the margin: a bound the column solve may need to refine
              const std::size_t r = static_cast<std::size_t>(s) * nt + k;
              m_ct_kind[r] = 2;
              m_ct_alpha[r] = -margin / (dt_new * dt_avg);
            }
            continue;
          }
        }
        if (measure) {  // penetration of the current state x^n (reported)
          const double p0[3] = {xo[0] - u[0], xo[1] - u[1], xo[2] - u[2]};
          double n0[3];
          std::int32_t hint0 = m_contact_tri[static_cast<std::size_t>(s) * nt + k];
          const double d0 = m_tools[k].signed_distance(p0, n0, &hint0);
          if (-d0 > pen_loc) pen_loc = -d0;
        }
        // Predicted position relative to the tool at t + dt.
        const double p[3] = {x[0] - u[0] - dt_new * vt[0], x[1] - u[1] - dt_new * vt[1], x[2] - u[2] - dt_new * vt[2]};
        double n[3];
        const double d = m_tools[k].signed_distance(p, n, &m_contact_tri[static_cast<std::size_t>(s) * nt + k]);
        if (meshed) margin = std::isfinite(d) ? std::max(d, 0.0) : m_contact_band;
        if (coupled) {  // recorded for the column solve, penetrating or not
          const std::size_t r = static_cast<std::size_t>(s) * nt + k;
          if (std::isfinite(d)) {
            m_ct_kind[r] = 1;
            m_ct_alpha[r] = -d / (dt_new * dt_avg);
            for (int c = 0; c < 3; ++c) m_ct_n[3 * r + c] = free[c] * n[c];
          }
          continue;
        }
        if (!(d < 0.0)) continue;
        // Hard (kinematic) contact: the normal velocity change that puts the node back on the
        // surface at the end of the step; tension is never applied (only d < 0 acts).
        double dv[3] = {-d / dt_new * n[0], -d / dt_new * n[1], -d / dt_new * n[2]};
        const double mu = m_tools[k].spec().friction;
        if (mu > 0.0) {
          // Coulomb: the tangential velocity relative to the tool drops by at most mu |dv_n|.
          double rel[3];
          for (int c = 0; c < 3; ++c) rel[c] = v[c] + dv[c] - vt[c];
          const double rn = rel[0] * n[0] + rel[1] * n[1] + rel[2] * n[2];
          double tan[3] = {rel[0] - rn * n[0], rel[1] - rn * n[1], rel[2] - rn * n[2]};
          const double tl = std::sqrt(tan[0] * tan[0] + tan[1] * tan[1] + tan[2] * tan[2]);
          const double dvn = -d / dt_new;
          if (tl > 0.0) {
            const double r = std::min(1.0, mu * dvn / tl);
            for (int c = 0; c < 3; ++c) dv[c] -= r * tan[c];
          }
        }
        double fc[3];
        for (int c = 0; c < 3; ++c) {
          dv[c] *= free[c];
          fc[c] = m * dv[c] / dt_avg;  // contact force on the node, N
          v[c] += dv[c];
          x[c] += dt_new * dv[c];
          fi[c] += fc[c];
          f_loc[3 * k + c] -= fc[c];
        }
        m_contact_force[i] += std::abs(fc[0] * n[0] + fc[1] * n[1] + fc[2] * n[2]);
        for (int c = 0; c < 3; ++c) w_loc += fc[c] * (0.5 * dt_old * vo[c] + 0.5 * dt_new * v[c]);
      }
      m_fx[i] = fi[0];
      m_fy[i] = fi[1];
      m_fz[i] = fi[2];
    }
#pragma omp critical(lamiflow_contact)
    {
      for (std::size_t c = 0; c < 3 * nt; ++c) force[c] += f_loc[c];
      work += w_loc;
      pen = std::max(pen, pen_loc);
    }
  }
  if (!m_rho_in.empty()) contact_columns(dt_old, dt_new, force, work);
  std::copy(force, force + 3 * nt, m_tool_force.begin());
  m_w_ext += work;  // the tools' work on the charge is external work
  if (measure) m_max_penetration = pen;
  m_contact_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Simulation::contact_columns(double dt_old, double dt_new, double* tool_force, double& work) {
  // Hard contact of the coupled columns (selective mass scaling): the normal forces that keep
  // every surface node of a column out of the tools, through the column's mass matrix
  // (solve_column_contacts: a push on one node moves its column, and may press another node
  // of the column into a tool, so every surface node of the column takes part). Forces are
  // applied as lumped-equivalent forces m_i Delta a_i.
  const std::size_t nt = m_tools.size();
  const double dt_avg = 0.5 * (dt_old + dt_new);
  const double to_acc = 1.0 / (dt_new * dt_avg);  // a distance (mm) as an acceleration change
  const double tol = 1e-10 * to_acc;              // 1e-10 mm of penetration
  const auto ncols = static_cast<std::int64_t>(m_ct_cols.size());
  constexpr int MAX_C = static_cast<int>(MAX_COLUMN_CONTACTS);
  double* const F[3] = {m_fx.data(), m_fy.data(), m_fz.data()};
#pragma omp parallel if (m_parallel)
  {
    double f_loc[3 * MAX_TOOLS] = {};
    double w_loc = 0.0;
    ColumnContact cs[MAX_C];
    std::size_t pending[MAX_C];
#pragma omp for schedule(static)
    for (std::int64_t j = 0; j < ncols; ++j) {
      const auto col = static_cast<std::size_t>(m_ct_cols[j]);
      if (m_columns.inv_q[col] == 0.0) continue;
      int nc = 0, np = 0;
      bool any = false;
      for (std::int32_t q = m_ct_col_start[j]; q < m_ct_col_start[j + 1]; ++q) {
        const std::int32_t sidx = m_ct_col_surf[q];
        for (std::size_t k = 0; k < nt; ++k) {
          const std::size_t r = static_cast<std::size_t>(sidx) * nt + k;
          if (m_ct_kind[r] == 2 && np < MAX_C) pending[np++] = r;
          if (m_ct_kind[r] != 1 || nc >= MAX_C) continue;
          const double* nn = &m_ct_n[3 * r];
          if (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2] < 1e-12) continue;
          cs[nc++] = ColumnContact{m_columns.slot_of[m_surface_nodes[sidx]], sidx, static_cast<std::int32_t>(k),
                                   {nn[0], nn[1], nn[2]}, m_ct_alpha[r], 0.0, false};
          any = any || m_ct_alpha[r] > 0.0;
        }
      }
      if (!any) continue;  // nothing penetrates: the column moves as predicted
      double sq[3];
      solve_column_contacts(m_columns, col, m_mass, std::span<ColumnContact>(cs, static_cast<std::size_t>(nc)), tol, sq);
      // A node searched only up to its margin: searched now if the column's motion may take it
      // past that margin, and the column solved again with its condition.
      for (bool again = true; again;) {
        again = false;
        for (int q = 0; q < np; ++q) {
          const std::size_t r = pending[q];
          if (r == static_cast<std::size_t>(-1)) continue;
          const auto sidx = static_cast<std::int32_t>(r / nt);
          const std::size_t k = r % nt;
          const std::int32_t i = m_surface_nodes[sidx], p = m_columns.slot_of[i];
          double da[3];
          column_contact_acceleration(m_columns, m_mass, std::span<const ColumnContact>(cs, static_cast<std::size_t>(nc)), sq, p, da);
          if (std::sqrt(da[0] * da[0] + da[1] * da[1] + da[2] * da[2]) <= -m_ct_alpha[r]) continue;
          pending[q] = static_cast<std::size_t>(-1);
          const double* u = &m_tool_offset[3 * k];
          const double* vt = &m_tool_velocity[3 * k];
          const double xo[3] = {m_x[i], m_y[i], m_z[i]}, vo[3] = {m_vx[i], m_vy[i], m_vz[i]};
          double pp[3], n[3];
          for (int c = 0; c < 3; ++c) pp[c] = xo[c] + dt_new * (vo[c] + dt_avg * F[c][i] * m_inv_mass[i]) - u[c] - dt_new * vt[c];
          const double d = m_tools[k].signed_distance(pp, n, &m_contact_tri[r]);
          if (!std::isfinite(d) || nc >= MAX_C) continue;
          const std::uint8_t fd = m_columns.free_dirs[col];
          cs[nc++] = ColumnContact{p, sidx, static_cast<std::int32_t>(k),
                                   {(fd & 1u) ? n[0] : 0.0, (fd & 2u) ? n[1] : 0.0, (fd & 4u) ? n[2] : 0.0},
                                   -d * to_acc, 0.0, false};
          const double* nn = cs[nc - 1].nt;
          if (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2] < 1e-12) {
            --nc;
            continue;
          }
          again = true;
        }
        if (again)
          solve_column_contacts(m_columns, col, m_mass, std::span<ColumnContact>(cs, static_cast<std::size_t>(nc)), tol, sq);
      }
      const std::span<const ColumnContact> sol(cs, static_cast<std::size_t>(nc));
      // Velocities before the forces change (for the work), then the lumped-equivalent forces.
      for (std::int32_t p = m_columns.start[col]; p < m_columns.start[col + 1]; ++p) {
        const std::int32_t i = m_columns.nodes[p];
        double da[3];
        column_contact_acceleration(m_columns, m_mass, sol, sq, p, da);
        for (int c = 0; c < 3; ++c) F[c][i] += m_mass[i] * da[c];
      }
      // Unsearched margins shrink by the extra travel of the column's motion; a node on a tool
      // is searched again next step.
      for (std::int32_t q = m_ct_col_start[j]; q < m_ct_col_start[j + 1]; ++q) {
        const std::int32_t sidx = m_ct_col_surf[q];
        const std::int32_t p = m_columns.slot_of[m_surface_nodes[sidx]];
        double da[3];
        column_contact_acceleration(m_columns, m_mass, sol, sq, p, da);
        const double extra = dt_new * dt_avg * std::sqrt(da[0] * da[0] + da[1] * da[1] + da[2] * da[2]);
        for (std::size_t k = 0; k < nt; ++k) m_contact_margin[static_cast<std::size_t>(sidx) * nt + k] -= extra;
      }
      // Contact force on the tools, the pressure field and the work, with the final velocities.
      for (const ColumnContact& k : sol) {
        if (!k.active || !(k.lambda > 0.0)) continue;
        const std::int32_t i = m_columns.nodes[k.slot];
        const double vo[3] = {m_vx[i], m_vy[i], m_vz[i]};
        double pw = 0.0, nn = 0.0;
        for (int c = 0; c < 3; ++c) {
          const double fc = k.lambda * k.nt[c];
          const double v = vo[c] + dt_avg * F[c][i] * m_inv_mass[i];
          f_loc[3 * k.tool + c] -= fc;
          pw += fc * (0.5 * dt_old * vo[c] + 0.5 * dt_new * v);
          nn += k.nt[c] * k.nt[c];
        }
        w_loc += pw;
        m_contact_force[i] += k.lambda * nn;
      }
    }
#pragma omp critical(lamiflow_contact_columns)
    {
      for (std::size_t c = 0; c < 3 * nt; ++c) tool_force[c] += f_loc[c];
      work += w_loc;
    }
  }
}

std::vector<double> Simulation::contact_pressure() const {
  std::vector<double> area(n_nodes(), 0.0), p(n_nodes(), 0.0);
  for (const auto& f : m_boundary_faces) {
    const double d1[3] = {m_x[f[2]] - m_x[f[0]], m_y[f[2]] - m_y[f[0]], m_z[f[2]] - m_z[f[0]]};
    const double d2[3] = {m_x[f[3]] - m_x[f[1]], m_y[f[3]] - m_y[f[1]], m_z[f[3]] - m_z[f[1]]};
    const double c[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
    const double a = 0.5 * std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    for (std::int32_t n : f) area[n] += 0.25 * a;
  }
  for (std::size_t i = 0; i < n_nodes(); ++i) p[i] = area[i] > 0.0 ? m_contact_force[i] / area[i] : 0.0;
  return p;
}

void Simulation::refresh_fields() {
  // Re-evaluate the element fields for the current state with a zero step: no orientation
  // change and no forces kept.
  const double dt = m_dt;
  const std::vector<double> A[6] = {m_A[0], m_A[1], m_A[2], m_A[3], m_A[4], m_A[5]};
  const std::vector<double> kap = m_kappa;
  const double orient_elapsed = m_orient_elapsed;
  StepSums s = element_pass(true, true);
  for (int k = 0; k < 6; ++k) m_A[k] = A[k];
  m_kappa = kap;
  m_orient_elapsed = orient_elapsed;
  std::fill(m_fx.begin(), m_fx.end(), 0.0);
  std::fill(m_fy.begin(), m_fy.end(), 0.0);
  std::fill(m_fz.begin(), m_fz.end(), 0.0);
  m_dt = dt;
  m_element_cycles -= static_cast<long>(n_elements());
  (void)s;
}

void Simulation::advance_steps(long n) {
  for (long i = 0; i < n; ++i) {
    StepSums s = element_pass(false, false);
    check_failure(s);
    const double dt_new = m_spec.time.dt > 0.0 ? m_spec.time.dt : m_spec.time.safety * s.dt_min;
    contact_pass(m_dt, dt_new, false);
    node_pass(m_dt, dt_new, s);
    advance_tools(dt_new);
    m_e_visc += s.p_visc * m_dt;
    m_e_hg += s.p_hg * m_dt;
    m_time += dt_new;
    m_dt = dt_new;
    ++m_step;
  }
}

double Simulation::press_force() const {
  double f = 0.0;
  for (std::size_t k = 0; k < m_tools.size(); ++k)
    if (m_tools[k].spec().moving)
      for (int d = 0; d < 3; ++d) f -= m_tool_force[3 * k + d] * m_spec.press.direction[d];
  return f;
}

void Simulation::advance_tools(double dt) {
  if (!m_spec.press.enabled) return;
  m_press.advance(dt, m_press_speed);
  for (std::size_t k = 0; k < m_tools.size(); ++k)
    if (m_tools[k].spec().moving)
      for (int d = 0; d < 3; ++d) m_tool_offset[3 * k + d] = m_press.travel() * m_spec.press.direction[d];
}

double Simulation::estimated_end_time() const {
  if (m_spec.time.end_time > 0.0 || !m_spec.press.enabled) return m_spec.time.end_time;
  // Integrate dt = dg / v(g) over the schedule (capacity ignored: an estimate for frames and ETA).
  Press p(m_spec.press);
  double t = 0.0;
  const double span = m_spec.press.initial_gap - m_spec.press.final_gap;
  const int n = 2000;
  for (int i = 0; i < n && !p.closed(); ++i) {
    const double v = std::max(p.speed(0.0, t + 1e-12 + m_spec.press.ramp_time), 1e-300);
    const double dt = span / n / v;
    p.advance(dt, v);
    t += dt;
  }
  return t + m_spec.press.ramp_time / 2.0 + m_spec.press.dwell;
}

QuasiStatic quasi_static(const std::map<std::string, std::vector<double>>& h) {
  QuasiStatic q;
  const auto& ke = h.at("kinetic_energy");
  const auto& ie = h.at("internal_energy");
  const auto& dv = h.at("viscous_dissipation");
  const auto& hg = h.at("hourglass_energy");
  const auto& w = h.at("external_work");
  const auto& th = h.at("time");
  // IE: the internal work (stored + viscous dissipation + hourglass), as an explicit code's
  // ALLIE for a viscous material.
  const auto ratio = [&](std::size_t i) {
    const double e = ie[i] + dv[i] + hg[i];
    return e > 0.0 ? ke[i] / e : std::numeric_limits<double>::infinity();
  };
  const std::size_t n = ke.size();
  if (n == 0) return q;
  q.ke_ie_final = ratio(n - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (th[i] >= 0.5 * th.back()) {
      q.ke_ie_max_late = std::max(q.ke_ie_max_late, ratio(i));
      if (std::abs(w[i]) > 0.0) q.ke_w_max_late = std::max(q.ke_w_max_late, ke[i] / std::abs(w[i]));
    }
  q.gap = std::numeric_limits<double>::quiet_NaN();
  const auto g = h.find("gap");
  if (g != h.end() && g->second.size() == n)
    for (std::size_t i = n; i-- > 0;) {
      if (!(ratio(i) < 0.05)) break;
      q.gap = g->second[i];
    }
  return q;
}

RunSummary Simulation::run(OutputSink* sink) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const TimeControl& tc = m_spec.time;
  const OutputControl& oc = m_spec.output;
  const double t_end = estimated_end_time();
  if (!(t_end > 0.0)) throw std::invalid_argument("time.end_time must be > 0 (or 0 with a [press]: until it has closed)");
  const bool press_ends = tc.end_time <= 0.0 && m_spec.press.enabled;
  const long est_steps = std::max(1L, static_cast<long>(std::ceil(t_end / m_dt)));
  const long hist_every = oc.history_every > 0 ? oc.history_every : std::max(1L, est_steps / 1000);
  const int n_frames = oc.frames_enabled ? std::max(oc.frames, 0) : -1;
  int next_frame = 0;  // frame k at t = k t_end / n_frames
  const auto frame_time = [&](int k) { return n_frames > 0 ? t_end * k / n_frames : (k == 0 ? 0.0 : t_end); };
  auto last_progress = t0;
  if (sink) sink->on_start(*this);
  RunSummary sum;
  const long cycles0 = m_element_cycles;
  double dt_free = m_dt;  // the last step the stability estimate allowed (before any landing)
  double ke_ie_last = 0.0;
  try {
    bool done = false;
    while (!done) {
      const bool last = (press_ends ? m_press.done() : m_time >= t_end * (1.0 - 1e-12)) || m_step >= tc.max_steps;
      const bool frame_due = n_frames >= 0 && (m_time >= frame_time(next_frame) * (1.0 - 1e-12) || (last && next_frame <= std::max(n_frames, 1)));
      const bool hist_due = m_step % hist_every == 0 || last || frame_due;
      const auto te0 = clock::now();
      StepSums s = element_pass(frame_due, hist_due);
      check_failure(s);
      const auto te1 = clock::now();
      sum.element_seconds += std::chrono::duration<double>(te1 - te0).count();
      // Growth limited to 10 % a step from the last step the stability allowed (dt_free), not
      // from a step shortened to land on the end time or the final gap: after such a landing
      // the run goes on at its stable step (a dwell), and the floor check sees the estimate.
      const double dt_stable = tc.safety * s.dt_min;
      const double dt_est = tc.dt > 0.0 ? tc.dt : std::min(dt_stable, 1.1 * dt_free);
      if (tc.dt <= 0.0 && dt_stable < tc.dt_floor * m_dt_report.used) {
        const auto p = element_centroid(static_cast<std::size_t>(s.dt_elem));
        throw SimulationError(
            fmt::format("step {}, t = {:.6g} s: the stable step {:.3g} s fell below time.dt_floor = {:g} "
                        "of the initial step, limited by element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm "
                        "(excessive distortion or an instability)",
                        m_step, m_time, dt_stable, tc.dt_floor, s.dt_elem, m_spec.mesh.layer[s.dt_elem], p[0], p[1], p[2]),
            m_step, s.dt_elem, m_time, p);
      }
      double dt_new = dt_est;
      dt_free = dt_est;
      if (!press_ends && !last && m_time + dt_new > t_end) dt_new = std::max(t_end - m_time, 1e-3 * dt_est);
      if (m_spec.press.enabled) {
        m_press.observe(press_force());
        m_press_speed = m_press.speed(press_force(), m_time);
        const double to_close = m_press.max_step(m_press_speed);  // land exactly on the final gap
        if (to_close < dt_new) dt_new = std::max(to_close, 1e-9 * dt_est);
      }
      if (last) dt_new = m_dt;  // the final pass only evaluates the state
      if (!last) {
        if (!m_rho_in.empty()) {
          // Selective mass: forces to lumped-equivalent ones (a = M^-1 f), before the contact
          // prediction and the node update that use a = f / m.
          double* f[3] = {m_fx.data(), m_fy.data(), m_fz.data()};
          to_lumped_equivalent_forces(m_columns, m_mass, f, m_parallel);
        }
        contact_pass(m_dt, dt_new, hist_due);
        const auto tn0 = clock::now();
        node_pass(m_dt, dt_new, s);
        if (hist_due && !m_rho_in.empty()) {
          const double* v[3] = {m_vx.data(), m_vy.data(), m_vz.data()};
          s.ke += relative_kinetic_energy(m_columns, v);
        }
        advance_tools(dt_new);
        sum.node_seconds += std::chrono::duration<double>(clock::now() - tn0).count();
        m_e_visc += s.p_visc * m_dt;
        m_e_hg += s.p_hg * m_dt;
      } else {
        s.ke = kinetic_energy();
        std::fill(m_fx.begin(), m_fx.end(), 0.0);
        std::fill(m_fy.begin(), m_fy.end(), 0.0);
        std::fill(m_fz.begin(), m_fz.end(), 0.0);
      }
      // Outputs describe the state at m_time (positions x^n; velocities of the half step).
      const auto to0 = clock::now();
      if (hist_due) {
        // KE/IE: kinetic over internal energy (stored + dissipated), the quasi-static check;
        // the stored energies are summed on history steps only, so the progress line shows
        // the last history sample's value.
        const double ie = s.e_stored + m_e_visc + m_e_hg + s.e_hg_stored;
        ke_ie_last = ie > 0 ? s.ke / ie : 0.0;
        record_history(s);
        check_energy(s);
        if (sink) sink->on_history(*this);
      }
      if (frame_due) {
        if (sink) sink->on_frame(*this);
        ++next_frame;
      }
      if (oc.progress_seconds > 0.0) {
        const auto now = clock::now();
        const double since = std::chrono::duration<double>(now - last_progress).count();
        if (since >= oc.progress_seconds || last) {
          last_progress = now;
          const double wall = std::chrono::duration<double>(now - t0).count();
          const double frac = std::min(1.0, m_time / t_end);
          const double eta_s = frac > 0 ? wall * (1.0 - frac) / frac : 0.0;
          std::string press;
          if (m_spec.press.enabled) press = fmt::format("  gap {:.4g} mm  force {:.4g} N", m_press.gap(), press_force());
          for (std::size_t b = 0; b < m_spec.bcs.size() && press.empty(); ++b)
            if (m_spec.bcs[b].press) {
              press = fmt::format("  gap {:.4g} mm  force {:.4g} N", gap_of(b),
                                  (m_spec.bcs[b].value >= 0 ? 1.0 : -1.0) * m_bc_reaction[b]);
              break;
            }
          fmt::print(stderr, "step {:>9}  t {:.5g} s ({:5.1f} %)  dt {:.3g} s{}  KE/IE {:.2e}  ETA {:.0f} s\n",
                     m_step, m_time, 100.0 * frac, m_dt, press, ke_ie_last, eta_s);
        }
      }
      sum.output_seconds += std::chrono::duration<double>(clock::now() - to0).count();
      if (last) break;
      m_time += dt_new;
      m_dt = dt_new;
      ++m_step;
      if (tc.mass_scaling == MassScaling::dynamic && tc.target_dt > 0.0 && m_step % 100 == 0)
        apply_dynamic_mass_scaling();
    }
  } catch (const SimulationError& err) {
    if (sink) sink->on_failure(*this, err);
    throw;
  }
  sum.steps = m_step;
  sum.time = m_time;
  sum.wall_seconds = std::chrono::duration<double>(clock::now() - t0).count();
  const auto& h = m_history;
  sum.added_mass_ratio = h.at("added_mass_ratio").back();
  if (const auto it = h.find("selective_mass_ratio"); it != h.end()) sum.selective_mass_ratio = it->second.back();
  const double w = std::abs(h.at("external_work").back());
  sum.energy_balance_error = std::abs(h.at("energy_error").back()) / std::max(w, 1e-300);
  sum.max_volume_error = m_max_volume_error;
  sum.element_cycles_per_second = static_cast<double>(m_element_cycles - cycles0) / std::max(sum.wall_seconds, 1e-9);
  sum.contact_seconds = m_contact_seconds;
  const QuasiStatic q = quasi_static(h);
  sum.ke_ie_final = q.ke_ie_final;
  sum.ke_ie_max_late = q.ke_ie_max_late;
  sum.quasi_static_gap = q.gap;
  sum.ke_w_max_late = q.ke_w_max_late;
  if (sink) sink->on_finish(*this, sum);
  return sum;
}

std::size_t Simulation::memory_bytes() const {
  std::size_t b = 0;
  const auto add = [&b](const auto& v) { b += v.capacity() * sizeof(v[0]); };
  for (const auto* v : {&m_x, &m_y, &m_z, &m_vx, &m_vy, &m_vz, &m_fx, &m_fy, &m_fz, &m_mass, &m_inv_mass,
                        &m_V0, &m_rho, &m_rho_phys, &m_kappa, &m_dte, &m_p, &m_jac, &m_eta, &m_bc_reaction,
                        &m_tool_offset, &m_tool_velocity, &m_tool_force, &m_contact_force})
    add(*v);
  for (const auto& v : m_A) add(v);
  for (const auto& v : m_J0inv) add(v);
  for (const auto& v : m_c0) add(v);
  for (const auto& v : m_khg) add(v);
  for (const auto& v : m_sig) add(v);
  add(m_conn);
  add(m_dof_bc);
  add(m_surface_nodes);
  add(m_boundary_faces);
  add(m_stiffness);
  add(m_chunks);
  for (const auto& c : m_colors) add(c);
  for (const auto& n : m_bc_nodes) add(n);
  // The model kept with the solver: the mesh (reference coordinates, connectivity, layers,
  // node sets) and the per-element material index.
  const Mesh& mesh = m_spec.mesh;
  add(mesh.x);
  add(mesh.y);
  add(mesh.z);
  add(mesh.hex);
  add(mesh.layer);
  for (const auto& [name, ids] : mesh.node_sets) add(ids);
  add(m_spec.element_material);
  return b;
}

}  // namespace lamiflow
