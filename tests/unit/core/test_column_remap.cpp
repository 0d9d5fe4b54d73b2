/// Column remap of the LFT layers (core/mesh/column_remap.hpp): which columns it takes, that it
/// undoes a column tilt, that it conserves the material volume and the material-weighted
/// orientation exactly, that an element crushed within a column of several freezes it, and that
/// it leaves a rigid motion alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "core/element/hex8.hpp"
#include "core/mesh/column_remap.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/mesh/mesh.hpp"

namespace lamiflow {
namespace {

/// Sums of a few hundred O(1) terms: round-off, 1e-12 relative.
constexpr double TOL_SUM = 1e-12;

/// LFT 1 mm / WFT 2 mm (2 elements) / LFT 1 mm over a 40 x 30 mm patch of 4 x 3 elements,
/// lft_divisions elements through each LFT layer.
struct Laminate {
  Mesh m;
  std::vector<std::uint8_t> susp;
  std::vector<std::int32_t> bc;
  std::vector<double> V0, A[6], kappa;
  explicit Laminate(int lft_divisions = 1) {
    m = make_block({0.0, 0.0, 0.0}, {40.0, 30.0, 4.0}, {4, 3, 2 * lft_divisions + 2}, 2,
                   {{1.0, lft_divisions}, {2.0, 2}, {1.0, lft_divisions}});
    const std::size_t ne = m.n_elements();
    susp.resize(ne);
    for (std::size_t e = 0; e < ne; ++e) susp[e] = m.layer[e] != 1;
    bc.assign(3 * m.n_nodes(), -1);
    V0.assign(ne, 0.0);
    for (std::size_t e = 0; e < ne; ++e) V0[e] = volume(e);
    for (auto& a : A) a.assign(ne, 0.0);
    for (std::size_t e = 0; e < ne; ++e) {  // a field that varies element to element
      const double c = 0.2 + 0.6 * static_cast<double>(e % 7) / 6.0;
      A[0][e] = c;
      A[1][e] = 1.0 - c;
      A[3][e] = 0.1 * (c - 0.5);
    }
    kappa.assign(ne, 88.7);
  }
  double volume(std::size_t e) const {
    double x[8], y[8], z[8];
    gather_hex_nodes(m.hex, m.x, m.y, m.z, e, x, y, z);
    return 8.0 * det(hex8::parametric_gradient(x, y, z));
  }
  double corner_sj(std::size_t e) const {
    double x[8], y[8], z[8];
    gather_hex_nodes(m.hex, m.x, m.y, m.z, e, x, y, z);
    return hex8::corner_scaled_jacobian(x, y, z);
  }
  /// Sum of the LFT elements' material volumes V0; a_sum gets the sums of V0 A.
  double lft_sums(double a_sum[6]) const {
    double v = 0.0;
    for (int k = 0; k < 6; ++k) a_sum[k] = 0.0;
    for (std::size_t e = 0; e < m.n_elements(); ++e) {
      if (!susp[e]) continue;
      v += V0[e];
      for (int k = 0; k < 6; ++k) a_sum[k] += V0[e] * A[k][e];
    }
    return v;
  }
  /// Largest |V / V0 - 1| over the LFT elements (the material each holds against its volume),
  /// each element also expected within tol.
  double volume_misfit(double tol) const {
    double worst = 0.0;
    for (std::size_t e = 0; e < m.n_elements(); ++e) {
      if (!susp[e]) continue;
      EXPECT_NEAR(volume(e) / V0[e], 1.0, tol) << e;
      worst = std::max(worst, std::abs(volume(e) / V0[e] - 1.0));
    }
    return worst;
  }
  ColumnRemapFields fields() {
    return {m.x.data(), m.y.data(), m.z.data(), V0.data(),
            {A[0].data(), A[1].data(), A[2].data(), A[3].data(), A[4].data(), A[5].data()}, kappa.data()};
  }
  /// One remap (move, guard, advection) that the guard must not touch; dV0 gets each element's
  /// change of material volume.
  ColumnRemapStats remap_once(ColumnRemapPlan& p, std::vector<double>& dV0) {
    dV0.assign(m.n_elements(), 0.0);
    std::vector<double> dx(3 * m.n_nodes(), 0.0);
    ColumnRemapStats st = move_column_nodes(p, m.hex, bc, fields(), dx);
    EXPECT_EQ(undo_harmful_moves(p, m.hex, fields(), dx, st), 0u);
    advect_column_fields(p, m.hex, fields(), dV0, dx, st);
    return st;
  }
  /// The LFT's material volume and material-weighted A are those of before (v0, a0), to round-off.
  void expect_conserved(double v0, const double (&a0)[6]) const {
    double a1[6];
    const double v1 = lft_sums(a1);
    EXPECT_NEAR(v1, v0, TOL_SUM * v0);
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(a1[k], a0[k], TOL_SUM * v0) << k;
  }
};

TEST(ColumnRemap, TakesTheInteriorColumnsOfBothLftLayersAndTheirSharedLateralFaces) {
  Laminate l;
  const ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  // 5 x 4 node columns per layer, the free edges left out: 3 x 2 interior ones in each layer.
  EXPECT_EQ(p.n_columns(), 12u);
  // Lateral faces between two LFT elements in a 4 x 3 layer: 3 x 3 + 4 x 2 = 17 per layer.
  EXPECT_EQ(p.faces.size(), 34u);
  for (std::size_t c = 0; c < p.n_columns(); ++c) EXPECT_EQ(p.col_start[c + 1] - p.col_start[c], 2);
}

TEST(ColumnRemap, SymmetryPlanesAreNotFreeEdges) {
  Laminate l;
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i)
    if (l.m.x[i] == 0.0) l.bc[3 * i] = 0;  // x = 0: a symmetry plane
  const ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  EXPECT_EQ(p.n_columns(), 16u);  // 4 x 2 per layer: the x = 0 row joins
}

TEST(ColumnRemap, UndoesATiltOfTheOuterNodesAndConservesMaterialAndOrientation) {
  Laminate l;
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  // Tilt the bottom layer's columns: the outer (z = 0) nodes slide 0.3 mm along x, as the
  // suspension does when it is squeezed out from under the woven layer.
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i)
    if (l.m.z[i] == 0.0) l.m.x[i] += 0.3;
  double a_sum[6];
  const double v0_sum = l.lft_sums(a_sum);
  std::vector<double> dV0;
  ColumnRemapStats st = l.remap_once(p, dV0);
  EXPECT_EQ(st.moved, 12u);
  EXPECT_NEAR(st.max_tilt_before, 0.3, 1e-12);  // 0.3 mm over the 1 mm layer
  // Interior bottom nodes are back under their anchors; the edge columns stay tilted.
  for (std::size_t c = 0; c < p.n_columns(); ++c) {
    const auto a = static_cast<std::size_t>(p.col_nodes[static_cast<std::size_t>(p.col_start[c])]);
    const auto o = static_cast<std::size_t>(p.col_nodes[static_cast<std::size_t>(p.col_start[c]) + 1]);
    EXPECT_NEAR(l.m.x[o], l.m.x[a], 1e-12);
    EXPECT_NEAR(l.m.y[o], l.m.y[a], 1e-12);
  }
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) {
    if (!l.susp[e]) continue;
    EXPECT_NEAR(l.A[0][e] + l.A[1][e] + l.A[2][e], 1.0, 1e-12) << e;  // still trace 1
    // The material each element holds matches its new volume to the swept-volume estimate's
    // second order: (0.3 mm / 10 mm)^2 ~ 1e-3, against the 3e-2 the penalty is asked to hold.
    EXPECT_NEAR(l.volume(e) / l.V0[e], 1.0, 2e-3) << e;
  }
  l.expect_conserved(v0_sum, a_sum);
  // Material moved: the elements next to the edge columns gave or took some.
  double moved = 0.0;
  for (double d : dV0) moved += std::abs(d);
  EXPECT_GT(moved, 1.0);
}

TEST(ColumnRemap, TakesAColumnTiltedOverBackByTiltMaxPerRemap) {
  // A tilt of 2 mm over the 1 mm layer (a column the remap had left alone, or a fast shear):
  // each remap moves its outer node back by TILT_MAX of the layer's thickness, 0.5 mm (the
  // fraction TILT_MAX / tilt of the way), so the tilt is 1.5, 1.0, 0.5 and then 0 mm, with the
  // material volume and the material-weighted A conserved at every remap.
  Laminate l;
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i)
    if (l.m.z[i] == 0.0) l.m.x[i] += 2.0;
  double a0[6];
  const double v0 = l.lft_sums(a0);
  const double expected[4] = {1.5, 1.0, 0.5, 0.0};
  for (double tilt : expected) {
    std::vector<double> dV0;
    ColumnRemapStats st = l.remap_once(p, dV0);
    EXPECT_EQ(st.skipped, 0u);
    // The bottom layer's 6 interior columns go part of the way while tilted beyond 0.5 mm.
    EXPECT_EQ(st.partial, tilt > 0.0 ? 6u : 0u) << tilt;
    for (std::size_t c = 0; c < p.n_columns(); ++c) {
      const auto a = static_cast<std::size_t>(p.col_nodes[static_cast<std::size_t>(p.col_start[c])]);
      const auto o = static_cast<std::size_t>(p.col_nodes[static_cast<std::size_t>(p.col_start[c]) + 1]);
      if (l.m.z[o] != 0.0) continue;  // the top layer was not tilted
      EXPECT_NEAR(l.m.x[o] - l.m.x[a], tilt, 1e-12) << c;
    }
    l.expect_conserved(v0, a0);
  }
  // The material each element holds matches its volume. Here the outer nodes move in their own
  // plane (z = 0) along parallel columns, for which the swept-volume flux is exact (measured 0);
  // 1e-12 is round-off.
  const double worst = l.volume_misfit(1e-12);
  std::printf("column taken back over 4 remaps: max |V / V0 - 1| %.2e\n", worst);
}

TEST(ColumnRemap, AnElementCrushedInAColumnOfTwoFreezesTheColumnsAroundIt) {
  // Two elements through each LFT layer. At the interior column (10, 10) of the bottom layer the
  // lower element is crushed to 0.04 mm of its 0.5 mm (its middle node pressed down, as against a
  // mold edge), while the column as a whole keeps 0.96 of its 1 mm. The outer nodes are tilted
  // 0.3 mm along x. Moving that column would shear the crushed element by 0.3 mm over 0.04 mm, and
  // turn it inside out: the columns of the elements around the crushed one are left alone (the
  // 4 interior columns at x, y in {10, 20}), the other 2 of the bottom layer and the top
  // layer's 6 are moved.
  Laminate l(2);
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  ASSERT_EQ(p.n_columns(), 12u);
  for (std::size_t c = 0; c < p.n_columns(); ++c) ASSERT_EQ(p.col_start[c + 1] - p.col_start[c], 3);
  std::size_t crushed = 0;
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i) {
    if (l.m.z[i] == 0.0) l.m.x[i] += 0.3;
    if (l.m.z[i] == 0.5 && l.m.x[i] == 10.0 && l.m.y[i] == 10.0) {
      l.m.z[i] = 0.04;
      ++crushed;
    }
  }
  ASSERT_EQ(crushed, 1u);
  const std::vector<double> x0 = l.m.x;
  std::vector<double> dV0;
  ColumnRemapStats st = l.remap_once(p, dV0);
  EXPECT_EQ(st.skipped, 4u);
  for (std::size_t c = 0; c < p.n_columns(); ++c) {
    const auto b = static_cast<std::size_t>(p.col_start[c]);
    const auto a = static_cast<std::size_t>(p.col_nodes[b]);
    const auto o = static_cast<std::size_t>(p.col_nodes[b + 2]);
    if (l.m.z[o] != 0.0) continue;  // the top layer was not tilted
    const bool near = l.m.x[a] <= 20.0 && l.m.y[a] <= 20.0;
    // Skipped columns keep their 0.3 mm tilt; the others are put back under their anchors.
    EXPECT_NEAR(l.m.x[o] - l.m.x[a], near ? 0.3 : 0.0, 1e-12) << c;
    if (near) {
      EXPECT_EQ(l.m.x[o], x0[o]) << c;
    }
  }
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) EXPECT_GT(l.corner_sj(e), 0.0) << e;
}

TEST(ColumnRemap, UndoesAMoveThatWouldTurnAnElementInsideOut) {
  // The first element row of the bottom layer squeezed to 0.5 mm wide (the x = 10 nodes at
  // x = 0.5), as on the inside of a bend. The free-edge column at x = 0 stays Lagrangian with its
  // outer node tilted to x = 0.8; the interior column at x = 0.5 is tilted 0.4 mm (under TILT_MAX,
  // so it is moved all the way back). That move puts its outer node at x = 0.5, behind the edge
  // column's 0.8: the three elements between turn inside out. The guard undoes exactly the two
  // interior columns at x = 0.5 (y = 10, 20); the rest of the bottom layer is moved.
  Laminate l;
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i) {
    if (l.m.x[i] == 10.0) l.m.x[i] = 0.5;
    if (l.m.z[i] == 0.0 && l.m.x[i] == 0.0) l.m.x[i] = 0.8;
    if (l.m.z[i] == 0.0 && l.m.x[i] == 0.5) l.m.x[i] = 0.9;
  }
  std::vector<double> sj0(l.m.n_elements());
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) {
    sj0[e] = l.corner_sj(e);
    ASSERT_GT(sj0[e], 0.0) << e;  // nothing is folded before the remap
  }
  const std::vector<double> x0 = l.m.x;
  double a0[6];
  const double v0 = l.lft_sums(a0);
  std::vector<double> dV0(l.m.n_elements(), 0.0), dx(3 * l.m.n_nodes(), 0.0);
  ColumnRemapStats st = move_column_nodes(p, l.m.hex, l.bc, l.fields(), dx);
  std::size_t inverted = 0;
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) inverted += l.corner_sj(e) < 0.0 ? 1 : 0;
  EXPECT_EQ(inverted, 3u);  // the move alone: the first row's three elements, between x = 0.8 and 0.5
  const std::size_t undone = undo_harmful_moves(p, l.m.hex, l.fields(), dx, st);
  EXPECT_EQ(undone, st.undone);
  EXPECT_EQ(undone, 2u);
  advect_column_fields(p, l.m.hex, l.fields(), dV0, dx, st);
  for (std::size_t e = 0; e < l.m.n_elements(); ++e)
    EXPECT_GE(l.corner_sj(e), std::min(sj0[e], SJ_GUARD)) << e;
  for (std::size_t c = 0; c < p.n_columns(); ++c) {
    const auto b = static_cast<std::size_t>(p.col_start[c]);
    const auto a = static_cast<std::size_t>(p.col_nodes[b]), o = static_cast<std::size_t>(p.col_nodes[b + 1]);
    if (l.m.z[o] != 0.0 || x0[a] != 0.5) continue;
    EXPECT_NEAR(l.m.x[o], 0.9, 1e-12) << c;  // the harmful moves are undone
  }
  l.expect_conserved(v0, a0);
  std::printf("guard: %zu columns undone, the move alone inverted %zu elements\n", undone, inverted);
}

TEST(ColumnRemap, MaterialCrossesTheFaceBetweenTheElementsOfAColumn) {
  // Two elements through each LFT layer. In the bottom layer the middle nodes alternate
  // 0.15 mm above and below mid-thickness from one node column to the next along x (the
  // thickness checkerboard of a pinched wall), so the face between a column's two elements is
  // inclined by 0.3 mm over 10 mm; the middle and outer nodes are tilted 0.4 mm along x. Moving
  // the middle nodes back along x sweeps that inclined face: 0.4 mm x 0.03 x 100 mm^2 = 1.2 mm^3,
  // 3.4 % of a 35 mm^3 element. The material that crosses it must be carried, as across the
  // lateral faces, or the one-point volumes and their material part by that much (the penalty
  // then pushes it back, and the booked remap energy grows with every remap). Each element's
  // J stays within the swept-volume estimate's second order, (0.4 mm / 10 mm)^2 = 1.6e-3.
  Laminate l(2);
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i) {
    if (l.m.z[i] == 0.5) {
      const int ix = static_cast<int>(std::lround(l.m.x[i] / 10.0));
      l.m.z[i] += ix % 2 == 0 ? 0.15 : -0.15;
    }
    if (l.m.z[i] < 0.9) l.m.x[i] += 0.4;
  }
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) l.V0[e] = l.volume(e);  // the material as it lies
  double a0[6];
  const double v0 = l.lft_sums(a0);
  std::vector<double> dV0;
  ColumnRemapStats st = l.remap_once(p, dV0);
  EXPECT_EQ(st.moved, 24u);  // 6 interior columns per layer, 2 nodes each; the top layer's do not move
  const double worst = l.volume_misfit(2e-3);
  l.expect_conserved(v0, a0);
  std::printf("inclined face between a column's elements: max |J - 1| after the remap %.2e\n", worst);
}

TEST(ColumnRemap, PutsTheMiddleNodesOfAColumnBackAtTheirReferenceFractions) {
  // Two elements through each LFT layer, the bottom layer's middle nodes 0.15 mm above and below
  // mid-thickness from one node column to the next along x, no tilt: a zig-zag of the middle
  // surface that keeps every element's one-point volume (each is thicker at one end and
  // thinner at the other), so nothing but the hourglass control resists it. The remap puts each
  // interior column's middle node back at half the column (its reference fraction), carries the
  // material across the faces it swept and conserves it; the free-edge columns stay. Before
  // 2026-12-21 the middle nodes kept their place along the line and the zig-zag stayed.
  Laminate l(2);
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  std::vector<std::size_t> interior, edge;
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i) {
    if (l.m.z[i] != 0.5) continue;
    const int ix = static_cast<int>(std::lround(l.m.x[i] / 10.0));
    l.m.z[i] += ix % 2 == 0 ? 0.15 : -0.15;
    const bool free_edge = l.m.x[i] == 0.0 || l.m.x[i] == 40.0 || l.m.y[i] == 0.0 || l.m.y[i] == 30.0;
    (free_edge ? edge : interior).push_back(i);
  }
  ASSERT_EQ(interior.size(), 6u);
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) l.V0[e] = l.volume(e);  // the material as it lies
  double a0[6];
  const double v0 = l.lft_sums(a0);
  std::vector<double> dV0;
  l.remap_once(p, dV0);
  for (std::size_t i : interior) EXPECT_NEAR(l.m.z[i], 0.5, 1e-12) << i;
  for (std::size_t i : edge) EXPECT_NE(l.m.z[i], 0.5) << i;  // the flow front stays Lagrangian
  l.expect_conserved(v0, a0);
  // Each element's J after the remap, against the volume its material had. The zig-zag keeps
  // the one-point volumes and the middle faces' mean move is zero, so nothing crosses them and
  // J stays 1 (measured 0 to round-off); 2e-3 is the swept-volume bound of the test above, for
  // a move that is not so symmetric.
  const double worst = l.volume_misfit(2e-3);
  std::printf("middle surface zig-zag put back: max |J - 1| after the remap %.2e\n", worst);
}

TEST(ColumnRemap, StraightensAFrontPastTheWovenEdgeWithoutChangingItsVolume) {
  // The woven layer's edge ring made LFT (mesh.woven_edge_rings = 1): its inner 2 x 1 elements
  // stay woven, so the LFT fills the gap around them. The node chains that do not touch the
  // woven layer (14 of the 5 x 4, all on the free edge) are free front columns from mold to mold;
  // the woven layer's 6 node columns anchor 12 columns (6 below, 6 above). The front at x = 40
  // mm is bowed into a tongue (its middle nodes 0.3 mm ahead): the remap puts its five nodes on
  // one line, shifted by the tongue's mean (0.225 mm), and the swept volumes cancel: the
  // material volume is conserved to round-off, and every element keeps J (the tongue's material
  // goes to the elements the straightened front sweeps into).
  Laminate l;
  std::size_t ring = 0;
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) {
    if (l.susp[e]) continue;
    bool edge = false;
    for (int a = 0; a < 8; ++a) {
      const auto n = static_cast<std::size_t>(l.m.hex[8 * e + static_cast<std::size_t>(a)]);
      edge = edge || l.m.x[n] == 0.0 || l.m.x[n] == 40.0 || l.m.y[n] == 0.0 || l.m.y[n] == 30.0;
    }
    if (edge) l.susp[e] = 1, ++ring;
  }
  ASSERT_EQ(ring, 2u * (12u - 2u));  // the outer ring of the 4 x 3 elements, 2 through the woven layer
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  std::size_t anchored = 0, front = 0, interior = 0;
  for (std::size_t c = 0; c < p.n_columns(); ++c) {
    const std::int32_t r = p.col_ref[c];
    (r >= 0 ? anchored : r == FRONT_COLUMN ? front : interior)++;
  }
  EXPECT_EQ(anchored, 12u);
  EXPECT_EQ(front, 14u);
  EXPECT_EQ(interior, 0u);
  std::vector<std::size_t> tongue;
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i)
    if (l.m.x[i] == 40.0) {
      if (l.m.z[i] > 0.0 && l.m.z[i] < 4.0) l.m.x[i] += 0.3;
      tongue.push_back(i);
    }
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) l.V0[e] = l.volume(e);  // the material as it lies
  double a0[6];
  const double v0 = l.lft_sums(a0);
  std::vector<double> dV0;
  const ColumnRemapStats st = l.remap_once(p, dV0);
  for (std::size_t i : tongue) EXPECT_NEAR(l.m.x[i], 40.225, 1e-12) << i;
  double a1[6];
  EXPECT_NEAR(l.lft_sums(a1), v0, TOL_SUM * v0);
  EXPECT_NEAR(st.boundary_volume, 0.0, TOL_SUM * v0);
  // J after the remap against each element's material: the sweeps keep J (at its own density)
  // and the face fluxes between elements carry theirs, so only the faces' first-order swept
  // volumes differ from the exact ones: 2e-3 as above (measured 1e-16: these sweeps are exact).
  const double worst = l.volume_misfit(2e-3);
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) EXPECT_GT(l.corner_sj(e), 0.999) << e;
  std::printf("front tongue straightened: max |J - 1| after the remap %.2e\n", worst);
}

TEST(ColumnRemap, LeavesARigidRotationAlone) {
  Laminate l;
  ColumnRemapPlan p = build_column_remap(l.m.hex, l.susp, l.m.n_nodes(), l.bc, l.m.x, l.m.y, l.m.z);
  const double c = std::cos(0.7), s = std::sin(0.7);
  for (std::size_t i = 0; i < l.m.n_nodes(); ++i) {  // about the y axis: the layers tilt too
    const double x = l.m.x[i], z = l.m.z[i];
    l.m.x[i] = c * x + s * z + 5.0;
    l.m.z[i] = -s * x + c * z - 2.0;
  }
  const std::vector<double> v0 = l.V0, a0 = l.A[0];
  std::vector<double> dV0;
  ColumnRemapStats st = l.remap_once(p, dV0);
  EXPECT_LT(st.max_move, 1e-12);
  for (std::size_t e = 0; e < l.m.n_elements(); ++e) {
    EXPECT_NEAR(l.V0[e], v0[e], 1e-12 * v0[e]);
    EXPECT_NEAR(l.A[0][e], a0[e], 1e-12);
  }
}

}  // namespace
}  // namespace lamiflow
