#pragma once
/// Selective mass scaling per through-thickness node column (core/README.md "Mass scaling").
///
/// A layered charge is thin: its stable step is set by the through-thickness size of its
/// elements (1 mm LFT layers), while its motion (draping, squeeze flow) lives on the in-plane
/// size. Lumped mass scaling to a target step adds mass to every mode, so the mass that moves
/// with the press grows with 1/h_thickness^2. Selective scaling adds mass only to the relative
/// motion of the nodes of one column (the chain of nodes joined by the zeta edges 0-4, 1-5,
/// 2-6, 3-7 of the extruded hexahedra). Per column and per direction the mass matrix is
///
///     M = D + B - b b^T / sum(b),   D = diag(m_i), B = diag(b_i),
///
/// with m_i the translational (lumped) masses and b_i >= 0 the added relative masses. M 1 = m:
/// a column translating as a whole sees only m (momentum is sum m_i v_i); a relative motion r
/// with sum b_i r_i = 0 sees m_i + b_i. By Sherman-Morrison, a = M^-1 f in O(n):
///
///     a_i = (f_i + b_i lambda) / (m_i + b_i),  lambda = sum_j g_j f_j / Q,
///     g_j = b_j / (m_j + b_j),                 Q = sum_j b_j m_j / (m_j + b_j),
///
/// the lumped acceleration blended with the column's mean. The solver keeps its lumped update
/// (a = f / m) by replacing f_i with the lumped-equivalent force m_i a_i; the contact solve of
/// a column uses the same structure (solve_column_contacts).
///
/// Comparable practice: Olovsson, Simonsson and Unosson, "Selective mass scaling for explicit
/// finite element analyses", IJNME 63 (2005) 1436-1445 (mass on the deformation modes only).

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace lamiflow {

struct MassColumns {
  std::vector<std::int32_t> start;      ///< n_columns + 1 offsets into nodes
  std::vector<std::int32_t> nodes;      ///< node ids, bottom (zeta = -1 side) to top
  std::vector<std::uint8_t> free_dirs;  ///< per column: bit k set when DOF k of every node is free
  std::vector<double> b;                ///< per slot of nodes: relative mass, tonne
  std::vector<double> g;                ///< per slot: b / (m + b)
  std::vector<double> inv_q;            ///< per column: 1 / Q (0: the column has no relative mass)
  std::vector<std::int32_t> column_of;  ///< per node: its column, -1 when the node is lumped only
  std::vector<std::int32_t> slot_of;    ///< per node: its index into nodes (-1: lumped only)
  std::size_t size() const { return start.empty() ? 0 : start.size() - 1; }
  /// True when node i moves with a coupled (selective) mass.
  bool coupled(std::size_t i) const {
    const std::int32_t c = column_of.empty() ? -1 : column_of[i];
    return c >= 0 && inv_q[static_cast<std::size_t>(c)] > 0.0;
  }
};

/// The columns of a hexahedral mesh: chains of nodes joined by the zeta edges. A node that
/// has two different nodes above (or below) it, a chain longer than max_nodes, a cycle, or a
/// column whose DOFs are prescribed on some nodes and free on others in one direction (a
/// support under one face only) is left out (lumped mass only): the column solve needs every
/// node of a direction free or every node prescribed. dof_bc: 3 per node, < 0 when free.
MassColumns build_mass_columns(std::span<const std::int32_t> conn, std::size_t n_nodes,
                               std::span<const std::int32_t> dof_bc, int max_nodes = 32);

/// Sets b_i = m_full_i - m_trans_i (clipped at 0), g and 1/Q of every column. m_trans: the
/// translational masses (the solver's lumped masses), m_full: the masses the relative modes
/// need (the lumped masses of ordinary mass scaling).
void set_column_masses(MassColumns& c, std::span<const double> m_trans, std::span<const double> m_full);

/// Replaces f (3 arrays, per node) in the free directions of every coupled column with the
/// lumped-equivalent force m_i a_i, a = M^-1 f. The column sums of f are unchanged.
void to_lumped_equivalent_forces(const MassColumns& c, std::span<const double> mass, double* const f[3],
                                 bool parallel);

/// Kinetic energy of the relative masses, (1/2) sum_columns sum_dirs [sum b v^2 - (sum b v)^2 / sum b],
/// to be added to (1/2) sum m v^2.
double relative_kinetic_energy(const MassColumns& c, const double* const v[3]);

/// One contact condition on a node of a column: with nt the tool normal without its prescribed
/// components, the acceleration change Delta a of the node must keep it out of the tool,
///     nt . Delta a >= alpha |nt|^2,    alpha = -d / (dt_new dt_avg),
/// d the signed distance of its predicted end-of-step position (d < 0: it would penetrate, the
/// condition pushes it out; d > 0: it may approach by d). lambda >= 0 is the normal force, N;
/// a condition is active (equality) when lambda > 0.
struct ColumnContact {
  std::int32_t slot;  ///< index into MassColumns::nodes
  std::int32_t surface, tool;
  double nt[3];
  double alpha;
  double lambda;
  bool active;
};

/// Most conditions one column solve takes (the rest are ignored).
inline constexpr std::size_t MAX_COLUMN_CONTACTS = 32;

/// Solves the hard contacts of one column, a linear complementarity problem over the column's
/// mass matrix: forces lambda_c nt_c >= 0 with every condition met, and lambda_c = 0 where a
/// node stays clear. With the Delassus matrix G_ij = (M^-1)_{p_i p_j} nt_i . nt_j,
/// (M^-1)_pq = delta_pq / (m_p + b_p) + g_p g_q / Q, the active set solves
/// G_AA lambda_A = (alpha |nt|^2)_A (Cholesky). Active-set iteration: a condition that would
/// pull (lambda < 0) is released, an inactive one that the column's motion would violate by
/// more than tol (mm/s^2) is activated, one at a time, the largest first (at most 4 n + 8
/// rounds). Conditions start active when their node would penetrate (alpha > 0). The
/// acceleration change of slot p is then g_p sq plus lambda nt / (m + b) at its active
/// conditions, sq = sum_c g_c lambda_c nt_c / Q, returned in sq.
void solve_column_contacts(const MassColumns& c, std::size_t col, std::span<const double> mass,
                           std::span<ColumnContact> contacts, double tol, double sq[3]);

/// Acceleration change of the node at `slot` for the solution of solve_column_contacts.
void column_contact_acceleration(const MassColumns& c, std::span<const double> mass,
                                 std::span<const ColumnContact> contacts, const double sq[3],
                                 std::int32_t slot, double da[3]);

}  // namespace lamiflow
