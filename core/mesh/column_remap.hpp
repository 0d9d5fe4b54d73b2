#pragma once
/// \file column_remap.hpp
/// Column remap of the suspension (LFT) layers: an arbitrary Lagrangian-Eulerian rezone in
/// the plane of the laminate (core/README.md "Column remap of the LFT layers").
///
/// Why: the LFT layers are bonded to a woven layer (WFT) that does not stretch, so the only way
/// the suspension can be squeezed out of a region (the walls of a tray, pinched first because
/// of their draft) is to shear relative to the WFT. A Lagrangian hexahedron that follows that
/// flow tilts: a relative slip s of its outer face over its thickness h gives a corner scaled
/// Jacobian h / sqrt(h^2 + s^2), below 0.2 at s = 4.9 h, a 5 mm slip of a 1 mm layer. The remap
/// moves the LFT nodes of each through-thickness column back onto the column's line (the
/// direction of the WFT's column through the anchor node the LFT shares with it) and lets the
/// material cross the element faces instead: an Eulerian step of first-order donor-cell
/// advection of the element fields (material volume, orientation A, penalty modulus kappa).
///
/// What moves: the nodes of the LFT columns, except the anchor (the node shared with the WFT,
/// which stays Lagrangian, so the WFT is untouched) and except columns on a free lateral edge
/// of the layer (the flow front stays Lagrangian: moving it would push material into elements
/// that cannot grow). The outermost node (on a mold or a free surface) moves in its surface's
/// tangent plane to where the plane meets the column line, so it neither enters the mold nor
/// leaves it; nodes in between go onto the line at their distance along it. Prescribed DOFs
/// (symmetry planes) keep their coordinates.
///
/// Past the woven layer's edge (mesh.woven_edge_rings: the woven layer's edge elements are LFT)
/// the edge's columns are interior ones and shed their material into the LFT there, which has
/// no anchor: its node chains from mold to mold are free columns. Their middle nodes go to
/// their reference fractions of the chord between the end nodes (material moves between the
/// elements of the chain; the ends stay). A free column on the free edge is the flow front: it
/// is straightened too, and shifted as a whole (ends sliding on the molds) by its polyline's
/// mean deviation from the chord, so that the front sweeps no net area: without that, the LFT
/// in the woven layer's plane, which no face flux reaches, is squeezed into a tongue ahead of
/// the LFT beside it and turns inside out (core/README.md "Column remap of the LFT layers").
///
/// What is conserved: across the faces between two LFT elements (lateral, and between the
/// elements of a column when a layer has several), the material volume
/// (sum of V0) exactly (each face's flux leaves one element and enters the other); A stays a
/// convex combination of admissible orientation tensors (trace 1, positive semidefinite). A
/// boundary face (mold or free side) that the move sweeps, as an outer node slides over a kink
/// of the faceted surface, changes the element's domain: its material changes at the element's
/// own density (J kept), so the penalty is not handed a volume error to push back against each
/// remap. That sweep is second order in the move and cancels between the elements on either
/// side of a kink; its sum is reported (ColumnRemapStats::boundary_volume).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace lamiflow {

/// col_ref of a free column (no anchor: the LFT past the woven layer's edge, mesh.woven_edge_rings).
inline constexpr std::int32_t INTERIOR_COLUMN = -1;
inline constexpr std::int32_t FRONT_COLUMN = -2;  ///< a free column on the free edge: the flow front
/// Most nodes of one column (a chain with more is not a column).
inline constexpr std::size_t MAX_COLUMN_NODES = 64;

struct ColumnRemapPlan {
  std::vector<std::int32_t> col_start;  ///< n_columns + 1 offsets into col_nodes
  std::vector<std::int32_t> col_nodes;  ///< per column: anchor first, then outwards to the outer node (free: bottom to top)
  std::vector<std::int32_t> col_ref;    ///< per column: the WFT node on the other side of the anchor (its direction); < 0: free
  std::vector<double> seg_h0;           ///< per col_nodes entry: its reference distance from the node before (anchor: 0), mm
  std::vector<std::int32_t> col_el_start, col_els;  ///< per column: the LFT elements that hold its nodes (CSR)
  std::vector<std::array<std::int32_t, 4>> faces;  ///< faces shared by two LFT elements (lateral, and between a column's elements)
  std::vector<std::int32_t> face_e1, face_e2;      ///< their elements
  std::vector<std::array<std::int32_t, 4>> outer_faces;  ///< LFT boundary faces that are not lateral (mold or free side)
  std::vector<std::int32_t> outer_face_cols;       ///< per outer face node: its column (-1: not a remapped column's outer node)
  std::vector<std::array<std::int32_t, 4>> bound_faces;  ///< every boundary face of an LFT element (outer, symmetry, edge)
  std::vector<std::int32_t> bound_face_e;                ///< their elements
  std::vector<std::int32_t> lft_elements;           ///< elements of the faces
  // Scratch of apply_column_remap, sized once here: the step loop allocates nothing.
  std::vector<double> normal;   ///< 3 per column: the outer surface's normal at its outer node
  std::vector<double> vol;      ///< per element: volume before the move (LFT elements of the faces)
  std::vector<std::uint8_t> frozen;  ///< per element: crushed or folded, none of its columns moves
  std::vector<double> sj;       ///< per element: corner scaled Jacobian before the move
  std::vector<std::int32_t> node_col;  ///< per node: its column (-1: none)
  std::vector<std::uint8_t> undone;    ///< per column: its move was undone in this remap
  std::vector<double> dA[6], dK;  ///< per element: A and kappa times the material volume received
  std::size_t n_columns() const { return col_start.empty() ? 0 : col_start.size() - 1; }
};

/// Builds the plan. conn: 8 per element (VTK order, zeta edges 0-4, 1-5, 2-6, 3-7 through the
/// layer); suspension[e]: element e is LFT; dof_bc: 3 per node, >= 0 where prescribed; x, y, z:
/// the reference coordinates.
ColumnRemapPlan build_column_remap(std::span<const std::int32_t> conn, std::span<const std::uint8_t> suspension,
                                   std::size_t n_nodes, std::span<const std::int32_t> dof_bc, std::span<const double> x,
                                   std::span<const double> y, std::span<const double> z);

/// A column is moved only while no column of the LFT elements around it has an element crushed
/// to less than CRUSH_MIN of its reference length along the column (each element of the column:
/// with two elements through a layer, one can be crushed flat against a mold edge while the
/// column as a whole keeps half its length; a test of the whole column let the move turn such
/// an element inside out, J = 1.005 to -107 in one remap of the reduced carrier, core/README.md)
/// and none of those elements has a corner folded over
/// (corner scaled Jacobian below FOLDED_SJ): the remap's first-order face fluxes do not describe
/// such an element (moving its other corners drains it of material). CRUSH_MIN is well below
/// the thinning the press gives a sound layer: a tray wall's LFT goes to about half its
/// thickness at the final gap (its 3 degree draft: a normal gap of 3.05 mm for the 4 mm
/// laminate), and at 0.5, the former value, that uniform squeeze froze the walls' columns, and
/// with them every element around them, just when the LFT had to shear out from under the WFT
/// (the quarter carrier: 1,921 LFT elements with a column below 0.5 mm at the end; below 0.2
/// at most 2,091 elements with 0.5, 725 with 0.3, 492 with 0.15, 504 with no crush test at all,
/// core/README.md "Column remap of the LFT layers"). A column that tilted by more than TILT_MAX
/// (tilt = in-plane slip of its outer node / its length) goes back only TILT_MAX / tilt of the
/// way per remap, so that no remap moves an outer node by more than TILT_MAX of the layer's
/// thickness; it was left alone before, and since its tilt only grew, it stayed Lagrangian for
/// good once a frozen neighbour had held it back for one interval.
inline constexpr double CRUSH_MIN = 0.15;
inline constexpr double TILT_MAX = 0.5;
/// Not higher: an element that is merely tilted (the flow front's, which stays Lagrangian) would
/// freeze its neighbours' columns, and the freeze would spread inwards column by column
/// (measured on tests/data/cases/laminate_strip.toml with 0.5: 12 poor elements instead of 4).
inline constexpr double FOLDED_SJ = 0.0;

/// What one remap did.
struct ColumnRemapStats {
  std::size_t moved = 0;           ///< nodes moved
  double max_move = 0.0;           ///< largest node displacement, mm
  double max_courant = 0.0;        ///< largest |flux| / donor volume over the faces
  double max_tilt_before = 0.0;    ///< largest column tilt |s| / h before the remap
  std::size_t skipped = 0;         ///< columns left as they are: crushed, folded or oblique to their surface
  std::size_t partial = 0;         ///< columns tilted by more than TILT_MAX, moved TILT_MAX / tilt of the way
  std::size_t undone = 0;          ///< moved columns put back by undo_harmful_moves
  double boundary_volume = 0.0;    ///< material volume the boundary faces' sweeps added (+) or removed, mm^3
};

/// Field pointers the remap updates (element arrays of the whole mesh).
struct ColumnRemapFields {
  double* x;
  double* y;
  double* z;
  double* V0;        ///< material (reference) volume per element, mm^3
  double* A[6];      ///< orientation tensor per element (11, 22, 33, 12, 13, 23)
  double* kappa;     ///< penalty modulus per element, MPa
};

/// One remap, first half: moves the column nodes (x, y, z) onto their column lines (the outer
/// node in its surface's tangent plane, the middle nodes of a layer of several elements to
/// their reference fractions of the column's length) and records the element volumes before
/// the move. dx (3 per node, zero where nodes are not column
/// nodes: the caller zeroes it once) receives each column node's displacement, mm; the caller
/// may move the nodes further (back onto a mold) and add that to dx before the second half.
ColumnRemapStats move_column_nodes(ColumnRemapPlan& plan, std::span<const std::int32_t> conn,
                                   std::span<const std::int32_t> dof_bc, ColumnRemapFields f, std::span<double> dx);

/// Between the halves: the move must do no harm. An element whose corner scaled Jacobian the
/// move took below min(its value before, SJ_GUARD) has the moves of all its columns undone
/// (nodes put back, dx zeroed), repeated until no element is left so (undoing a column can harm
/// the element beside it). The rules above judge a column by its own tilt and length; an element
/// squeezed in its plane (a layer piled up on the inside of a bend, 0.9 mm wide of its 5 mm) or
/// sheared against a column that stays (a free edge, a frozen neighbour) can still be turned
/// inside out by a move shorter than the layer's thickness: J = 0.99 to -0.28 in one remap of the
/// reduced carrier at a 5 mm mesh (core/README.md "Column remap of the LFT layers").
/// Returns the number of columns undone (also added to st.undone).
std::size_t undo_harmful_moves(ColumnRemapPlan& plan, std::span<const std::int32_t> conn, ColumnRemapFields f,
                               std::span<double> dx, ColumnRemapStats& st);
/// 0: a move may lower an element's quality (the next remaps straighten it), not fold it. At 0.2
/// the guard held back columns that then only tilted further: the quarter carrier ended with 649
/// elements below 0.2 at most (309 inverted), against 493 (217) at 0 and 492 (217) with no guard.
inline constexpr double SJ_GUARD = 0.0;

/// Second half: advects V0, A and kappa across the shared faces (donor cell with the volumes
/// the faces swept, from dx). dV0 (per element) receives each element's change of V0, for the
/// caller's masses; st.max_courant is updated.
void advect_column_fields(ColumnRemapPlan& plan, std::span<const std::int32_t> conn, ColumnRemapFields f,
                          std::span<double> dV0, std::span<const double> dx, ColumnRemapStats& st);

}  // namespace lamiflow
