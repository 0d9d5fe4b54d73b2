/// \file column_remap.cpp
/// Column remap of the LFT layers (column_remap.hpp; core/README.md "Column remap of the LFT
/// layers").
#include "core/mesh/column_remap.hpp"

#include <algorithm>
#include <cmath>

#include "core/element/hex8.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/mesh/mesh.hpp"

namespace lamiflow {

namespace {

bool is_lateral(int f) { return f >= 2; }  // hex8::FACES: 0 bottom, 1 top, 2-5 contain the zeta edges

double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// Area vector of the quadrilateral (a, b, c, d): half the cross product of its diagonals.
void area_vector(const double (&p)[4][3], double (&s)[3]) {
  const double d1[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
  const double d2[3] = {p[3][0] - p[1][0], p[3][1] - p[1][1], p[3][2] - p[1][2]};
  s[0] = 0.5 * (d1[1] * d2[2] - d1[2] * d2[1]);
  s[1] = 0.5 * (d1[2] * d2[0] - d1[0] * d2[2]);
  s[2] = 0.5 * (d1[0] * d2[1] - d1[1] * d2[0]);
}

/// A free column (column_remap.hpp): its middle nodes go to their reference fractions of the
/// chord between its end nodes; a front column is first shifted, ends included, by the mean
/// deviation of its polyline from the chord (each segment weighted by its extent along the
/// chord), so that the straightened front sweeps no net area in the column's plane: the
/// material it sweeps out of one element's boundary it sweeps into another's.
void move_free_column(const ColumnRemapPlan& plan, std::size_t c, std::span<const std::int32_t> dof_bc, double* const (&X)[3],
                      std::span<double> dx, ColumnRemapStats& st) {
  const auto b = static_cast<std::size_t>(plan.col_start[c]), e = static_cast<std::size_t>(plan.col_start[c + 1]);
  const std::size_t m = e - b;
  double P[MAX_COLUMN_NODES][3];
  for (std::size_t k = 0; k < m; ++k)
    for (int d = 0; d < 3; ++d) P[k][d] = X[d][static_cast<std::size_t>(plan.col_nodes[b + k])];
  double ch[3] = {P[m - 1][0] - P[0][0], P[m - 1][1] - P[0][1], P[m - 1][2] - P[0][2]};
  const double lc = std::sqrt(dot3(ch, ch));
  if (!(lc > 0.0)) {
    ++st.skipped;
    return;
  }
  for (double& v : ch) v /= lc;
  double shift[3] = {0.0, 0.0, 0.0};
  if (plan.col_ref[c] == FRONT_COLUMN) {
    double wsum = 0.0;
    for (std::size_t k = 0; k + 1 < m; ++k) {
      double dev[2][3];
      for (int q = 0; q < 2; ++q) {
        const double r[3] = {P[k + q][0] - P[0][0], P[k + q][1] - P[0][1], P[k + q][2] - P[0][2]};
        const double t = dot3(r, ch);
        for (int d = 0; d < 3; ++d) dev[q][d] = r[d] - t * ch[d];
      }
      const double seg[3] = {P[k + 1][0] - P[k][0], P[k + 1][1] - P[k][1], P[k + 1][2] - P[k][2]};
      const double w = std::abs(dot3(seg, ch));
      wsum += w;
      for (int d = 0; d < 3; ++d) shift[d] += w * 0.5 * (dev[0][d] + dev[1][d]);
    }
    if (wsum > 0.0)
      for (double& v : shift) v /= wsum;
  }
  double h0 = 0.0, below = 0.0;
  for (std::size_t k = b + 1; k < e; ++k) h0 += plan.seg_h0[k];
  for (std::size_t k = 0; k < m; ++k) {
    const auto n = static_cast<std::size_t>(plan.col_nodes[b + k]);
    if (k > 0) below += plan.seg_h0[b + k];
    const bool end = k == 0 || k + 1 == m;
    if (end && plan.col_ref[c] != FRONT_COLUMN) continue;
    double moved2 = 0.0;
    for (std::size_t d = 0; d < 3; ++d) {
      if (dof_bc[3 * n + d] >= 0) continue;  // prescribed: kept
      // The ends by the shift only (the caller puts a node the move took into a mold back onto it).
      const double u = end ? shift[d] : P[0][d] + below / h0 * (P[m - 1][d] - P[0][d]) + shift[d] - X[d][n];
      moved2 += u * u;
      dx[3 * n + d] = u;
      X[d][n] += u;
    }
    st.max_move = std::max(st.max_move, std::sqrt(moved2));
    ++st.moved;
  }
}

}  // namespace

ColumnRemapPlan build_column_remap(std::span<const std::int32_t> conn, std::span<const std::uint8_t> suspension,
                                   std::size_t n_nodes, std::span<const std::int32_t> dof_bc, std::span<const double> x,
                                   std::span<const double> y, std::span<const double> z) {
  const std::size_t ne = suspension.size();
  ColumnRemapPlan plan;
  std::vector<std::uint8_t> in_solid(n_nodes, 0);  // node of a non-suspension (WFT) element
  constexpr std::int32_t NONE = -1, MANY = -2;
  std::vector<std::int32_t> up(n_nodes, NONE), down(n_nodes, NONE), wup(n_nodes, NONE), wdown(n_nodes, NONE);
  const auto link = [&](std::vector<std::int32_t>& m, std::int32_t from, std::int32_t to) {
    std::int32_t& s = m[static_cast<std::size_t>(from)];
    s = (s == NONE || s == to) ? to : MANY;
  };
  for (std::size_t e = 0; e < ne; ++e) {
    const std::int32_t* c = &conn[8 * e];
    for (int a = 0; a < 4; ++a) {
      if (suspension[e]) {
        link(up, c[a], c[a + 4]);
        link(down, c[a + 4], c[a]);
      } else {
        link(wup, c[a], c[a + 4]);
        link(wdown, c[a + 4], c[a]);
        in_solid[static_cast<std::size_t>(c[a])] = in_solid[static_cast<std::size_t>(c[a + 4])] = 1;
      }
    }
  }
  // Faces of every element, sorted by their node sets: a set met once is a boundary face.
  const std::vector<HexFace> faces = sorted_hex_faces(conn);
  std::vector<std::uint8_t> edge(n_nodes, 0);  // node on a free lateral edge of an LFT layer
  std::vector<std::array<std::int32_t, 4>> outer;
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i + 1;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    const HexFace& a = faces[i];
    const auto e = static_cast<std::size_t>(a.e);
    std::array<std::int32_t, 4> nodes;
    for (int k = 0; k < 4; ++k) nodes[static_cast<std::size_t>(k)] = conn[8 * e + static_cast<std::size_t>(hex8::FACES[a.f][k])];
    if (j - i == 1 && suspension[e]) {
      plan.bound_faces.push_back(nodes);
      plan.bound_face_e.push_back(a.e);
      if (!is_lateral(a.f)) {
        outer.push_back(nodes);
      } else {
        // A symmetry plane is a lateral boundary whose nodes share a prescribed component;
        // anything else is a free edge of the layer (the flow front).
        if (!on_symmetry_plane(nodes, dof_bc))
          for (std::int32_t n : nodes) edge[static_cast<std::size_t>(n)] = 1;
      }
    } else if (j - i == 2 && suspension[e] && suspension[static_cast<std::size_t>(faces[i + 1].e)]) {
      // Every face two LFT elements share: the lateral ones, and with several elements through
      // a layer the faces between a column's elements, which its middle nodes' moves sweep.
      plan.faces.push_back(nodes);
      plan.face_e1.push_back(a.e);
      plan.face_e2.push_back(faces[i + 1].e);
    }
    i = j;
  }
  // Columns: from each anchor (a node the LFT shares with the WFT) outwards through the LFT.
  std::vector<std::int32_t> col_of(n_nodes, -1);
  plan.col_start.push_back(0);
  // A chain of nodes (first to last) becomes column n_columns() with reference ref.
  const auto add_column = [&](const std::vector<std::int32_t>& chain, std::int32_t ref) {
    const std::int32_t c = static_cast<std::int32_t>(plan.n_columns());
    for (std::int32_t k : chain) col_of[static_cast<std::size_t>(k)] = c;
    plan.col_nodes.insert(plan.col_nodes.end(), chain.begin(), chain.end());
    plan.col_start.push_back(static_cast<std::int32_t>(plan.col_nodes.size()));
    plan.col_ref.push_back(ref);
    for (std::size_t k = 0; k < chain.size(); ++k) {
      const auto q = static_cast<std::size_t>(chain[k]), p = static_cast<std::size_t>(chain[k == 0 ? 0 : k - 1]);
      plan.seg_h0.push_back(std::sqrt((x[q] - x[p]) * (x[q] - x[p]) + (y[q] - y[p]) * (y[q] - y[p]) + (z[q] - z[p]) * (z[q] - z[p])));
    }
  };
  for (std::size_t n = 0; n < n_nodes; ++n) {
    if (!in_solid[n]) continue;
    // An LFT link along the WFT's own edge (an LFT element beside the woven layer, past its
    // edge) does not make the node an LFT-LFT node.
    const bool below = down[n] >= 0 && (up[n] == NONE || up[n] == wup[n]) && wup[n] >= 0 && down[n] != wdown[n];
    const bool above = up[n] >= 0 && (down[n] == NONE || down[n] == wdown[n]) && wdown[n] >= 0 && up[n] != wup[n];
    if (below == above) continue;
    const std::vector<std::int32_t>& next = below ? down : up;
    std::vector<std::int32_t> chain{static_cast<std::int32_t>(n)};
    bool ok = !edge[n];
    for (std::int32_t k = next[n]; ok && k != NONE; k = next[static_cast<std::size_t>(k)]) {
      if (k == MANY || in_solid[static_cast<std::size_t>(k)] || edge[static_cast<std::size_t>(k)] || chain.size() >= MAX_COLUMN_NODES) ok = false;
      else chain.push_back(k);
    }
    if (!ok || chain.size() < 2) continue;
    add_column(chain, below ? wup[n] : wdown[n]);
  }
  // Free columns: LFT-only chains from a bottom node (no LFT element below it) to a top node,
  // none of them on the woven layer: the LFT past the woven layer's edge (mesh.woven_edge_rings).
  // FRONT_COLUMN where a node is on the free edge, else INTERIOR_COLUMN. Chains of one element
  // (no middle node) are left out: there is nothing to put back.
  for (std::size_t n = 0; n < n_nodes; ++n) {
    if (in_solid[n] || down[n] != NONE || up[n] < 0 || col_of[n] >= 0) continue;
    std::vector<std::int32_t> chain{static_cast<std::int32_t>(n)};
    bool ok = true, front = edge[n] != 0;
    for (std::int32_t k = up[n]; ok && k != NONE; k = up[static_cast<std::size_t>(k)]) {
      if (k == MANY || in_solid[static_cast<std::size_t>(k)] || chain.size() >= MAX_COLUMN_NODES) ok = false;
      else chain.push_back(k), front = front || edge[static_cast<std::size_t>(k)];
    }
    if (!ok || chain.size() < 3) continue;
    add_column(chain, front ? FRONT_COLUMN : INTERIOR_COLUMN);
  }
  // Outer faces: only the columns' outer nodes take their normals.
  std::vector<std::int32_t> outer_col(n_nodes, -1);
  for (std::size_t c = 0; c < plan.n_columns(); ++c)
    outer_col[static_cast<std::size_t>(plan.col_nodes[static_cast<std::size_t>(plan.col_start[c + 1]) - 1])] = static_cast<std::int32_t>(c);
  for (const auto& q : outer) {
    plan.outer_faces.push_back(q);
    for (std::int32_t n : q) plan.outer_face_cols.push_back(outer_col[static_cast<std::size_t>(n)]);
  }
  // The LFT elements around each column (CSR).
  std::vector<std::vector<std::int32_t>> around(plan.n_columns());
  for (std::size_t e = 0; e < ne; ++e) {
    if (!suspension[e]) continue;
    for (int a = 0; a < 8; ++a) {
      const std::int32_t c = col_of[static_cast<std::size_t>(conn[8 * e + static_cast<std::size_t>(a)])];
      if (c >= 0 && (around[static_cast<std::size_t>(c)].empty() || around[static_cast<std::size_t>(c)].back() != static_cast<std::int32_t>(e)))
        around[static_cast<std::size_t>(c)].push_back(static_cast<std::int32_t>(e));
    }
  }
  plan.col_el_start.push_back(0);
  for (const auto& v : around) {
    plan.col_els.insert(plan.col_els.end(), v.begin(), v.end());
    plan.col_el_start.push_back(static_cast<std::int32_t>(plan.col_els.size()));
  }
  std::vector<std::int32_t> els(plan.face_e1);
  els.insert(els.end(), plan.face_e2.begin(), plan.face_e2.end());
  std::sort(els.begin(), els.end());
  els.erase(std::unique(els.begin(), els.end()), els.end());
  plan.lft_elements = std::move(els);
  plan.normal.assign(3 * plan.n_columns(), 0.0);
  plan.vol.assign(ne, 0.0);
  plan.frozen.assign(ne, 0);
  plan.sj.assign(ne, 1.0);
  plan.node_col = std::move(col_of);
  plan.undone.assign(plan.n_columns(), 0);
  for (auto& a : plan.dA) a.assign(ne, 0.0);
  plan.dK.assign(ne, 0.0);
  return plan;
}

ColumnRemapStats move_column_nodes(ColumnRemapPlan& plan, std::span<const std::int32_t> conn,
                                   std::span<const std::int32_t> dof_bc, ColumnRemapFields f, std::span<double> dx) {
  ColumnRemapStats st;
  const std::size_t nn = dx.size() / 3;
  const std::size_t nc = plan.n_columns();
  double* X[3] = {f.x, f.y, f.z};
  // Normals of the outer surfaces at the columns' outer nodes (area-weighted face normals).
  std::fill(plan.normal.begin(), plan.normal.end(), 0.0);
  for (std::size_t q = 0; q < plan.outer_faces.size(); ++q) {
    double p[4][3], s[3];
    for (int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d) p[k][d] = X[d][plan.outer_faces[q][static_cast<std::size_t>(k)]];
    area_vector(p, s);
    for (int k = 0; k < 4; ++k) {
      const std::int32_t c = plan.outer_face_cols[4 * q + static_cast<std::size_t>(k)];
      if (c < 0) continue;
      double* nrm = &plan.normal[3 * static_cast<std::size_t>(c)];
      // Faces of one surface may be listed with either orientation: align with the first.
      const double sg = (nrm[0] * s[0] + nrm[1] * s[1] + nrm[2] * s[2]) < 0.0 ? -1.0 : 1.0;
      for (int d = 0; d < 3; ++d) nrm[d] += sg * s[d];
    }
  }
  // Element volumes before the move (the donors' material density is V0 / V).
  for (std::int32_t e : plan.lft_elements) {
    const auto ue = static_cast<std::size_t>(e);
    double x[8], y[8], z[8];
    gather_hex_nodes(conn, {f.x, nn}, {f.y, nn}, {f.z, nn}, ue, x, y, z);
    plan.vol[ue] = 8.0 * det(hex8::parametric_gradient(x, y, z));
    plan.sj[ue] = hex8::corner_scaled_jacobian(x, y, z);
    plan.frozen[ue] = plan.sj[ue] < FOLDED_SJ ? 1 : 0;
  }
  // Columns with a crushed element freeze the elements around them (folded elements are frozen
  // above): each segment of the column (one element's extent along it) against its reference.
  for (std::size_t c = 0; c < nc; ++c) {
    const auto b = static_cast<std::size_t>(plan.col_start[c]), e = static_cast<std::size_t>(plan.col_start[c + 1]);
    const auto an = static_cast<std::size_t>(plan.col_nodes[b]);
    // A free column's direction is its chord (bottom to top), an anchored one's the WFT's.
    const bool free_col = plan.col_ref[c] < 0;
    const auto p0 = free_col ? an : static_cast<std::size_t>(plan.col_ref[c]);
    const auto p1 = free_col ? static_cast<std::size_t>(plan.col_nodes[e - 1]) : an;
    const double dir[3] = {X[0][p1] - X[0][p0], X[1][p1] - X[1][p0], X[2][p1] - X[2][p0]};
    const double ld = std::sqrt(dot3(dir, dir));
    bool crushed = !(ld > 0.0);
    for (std::size_t k = b + 1; k < e && !crushed; ++k) {
      const auto n1 = static_cast<std::size_t>(plan.col_nodes[k]), n0 = static_cast<std::size_t>(plan.col_nodes[k - 1]);
      const double seg[3] = {X[0][n1] - X[0][n0], X[1][n1] - X[1][n0], X[2][n1] - X[2][n0]};
      crushed = dot3(seg, dir) / ld <= CRUSH_MIN * plan.seg_h0[k];
    }
    if (!crushed) continue;
    for (auto k = static_cast<std::size_t>(plan.col_el_start[c]); k < static_cast<std::size_t>(plan.col_el_start[c + 1]); ++k)
      plan.frozen[static_cast<std::size_t>(plan.col_els[k])] = 1;
  }
  // Move the column nodes onto their column lines.
  for (std::size_t c = 0; c < nc; ++c) {
    const auto b = static_cast<std::size_t>(plan.col_start[c]), e = static_cast<std::size_t>(plan.col_start[c + 1]);
    const auto an = static_cast<std::size_t>(plan.col_nodes[b]);
    const auto rf = static_cast<std::size_t>(plan.col_ref[c]);
    double dir[3] = {X[0][an] - X[0][rf], X[1][an] - X[1][rf], X[2][an] - X[2][rf]};
    const double ld = std::sqrt(dot3(dir, dir));
    for (std::size_t k = b; k < e; ++k) {
      const auto n = static_cast<std::size_t>(plan.col_nodes[k]);
      for (int d = 0; d < 3; ++d) dx[3 * n + static_cast<std::size_t>(d)] = 0.0;
    }
    bool frozen = false;
    for (auto k = static_cast<std::size_t>(plan.col_el_start[c]); k < static_cast<std::size_t>(plan.col_el_start[c + 1]); ++k)
      frozen = frozen || plan.frozen[static_cast<std::size_t>(plan.col_els[k])];
    if (plan.col_ref[c] < 0) {
      if (frozen) ++st.skipped;
      else move_free_column(plan, c, dof_bc, X, dx, st);
      continue;
    }
    if (!(ld > 0.0) || frozen) {
      ++st.skipped;
      continue;
    }
    for (double& v : dir) v /= ld;
    const double xa[3] = {X[0][an], X[1][an], X[2][an]};
    const auto on = static_cast<std::size_t>(plan.col_nodes[e - 1]);
    const double ro[3] = {X[0][on] - xa[0], X[1][on] - xa[1], X[2][on] - xa[2]};
    const double h = dot3(ro, dir);
    const double tilt = h > 0.0 ? std::sqrt(std::max(0.0, dot3(ro, ro) - h * h)) / h : 0.0;
    // A column tilted by more than TILT_MAX (a shear faster than the interval, or a column that
    // a frozen neighbour held back) goes back the fraction TILT_MAX / tilt of the way: its outer
    // node moves by TILT_MAX h, so the face fluxes stay a small part of the donors, and the
    // column comes back over the next remaps instead of staying Lagrangian for good.
    const double alpha = tilt > TILT_MAX ? TILT_MAX / tilt : 1.0;
    const double* nrm = &plan.normal[3 * c];
    const double ln = std::sqrt(dot3(nrm, nrm));
    // The outer node slides in its surface's tangent plane onto the column line.
    double s_out = h;
    if (ln > 0.0) {
      const double dn = dot3(dir, nrm) / ln;
      if (std::abs(dn) < 0.5) {  // the surface is too oblique to the column: no move
        ++st.skipped;
        continue;
      }
      s_out = dot3(ro, nrm) / ln / dn;
    }
    st.max_tilt_before = std::max(st.max_tilt_before, tilt);
    if (alpha < 1.0) ++st.partial;
    // With several elements through the layer the middle nodes go to their reference fractions
    // of the column (s_out times the reference length below them over the column's): the
    // zig-zag of a middle surface along the layer (one element thicker, the next thinner, the
    // element below the other way round) keeps each element's volume, so only the hourglass
    // control resists it, and a Lagrangian position along the line would keep it.
    double h0 = 0.0;
    for (std::size_t k = b + 1; k < e; ++k) h0 += plan.seg_h0[k];
    double below = 0.0;
    for (std::size_t k = b + 1; k < e; ++k) {
      const auto n = static_cast<std::size_t>(plan.col_nodes[k]);
      below += plan.seg_h0[k];
      const double s = k + 1 == e ? s_out : s_out * below / h0;
      double moved2 = 0.0;
      for (int d = 0; d < 3; ++d) {
        if (dof_bc[3 * n + static_cast<std::size_t>(d)] >= 0) continue;  // prescribed: kept
        const double u = alpha * (xa[d] + s * dir[d] - X[d][n]);
        moved2 += u * u;
        dx[3 * n + static_cast<std::size_t>(d)] = u;
        X[d][n] += u;
      }
      st.max_move = std::max(st.max_move, std::sqrt(moved2));
      ++st.moved;
    }
  }
  return st;
}

std::size_t undo_harmful_moves(ColumnRemapPlan& plan, std::span<const std::int32_t> conn, ColumnRemapFields f,
                               std::span<double> dx, ColumnRemapStats& st) {
  const std::size_t nn = dx.size() / 3;
  double* X[3] = {f.x, f.y, f.z};
  std::fill(plan.undone.begin(), plan.undone.end(), 0);
  std::size_t total = 0;
  // Each pass undoes at least one more column or ends, and an undone column stays undone: at
  // most n_columns passes, so no element the move folded is left (a cap could leave one).
  for (;;) {
    std::size_t now = 0;
    for (std::int32_t e : plan.lft_elements) {
      const auto ue = static_cast<std::size_t>(e);
      bool moved = false;
      for (int a = 0; a < 8 && !moved; ++a) {
        const auto n = static_cast<std::size_t>(conn[8 * ue + static_cast<std::size_t>(a)]);
        moved = dx[3 * n] != 0.0 || dx[3 * n + 1] != 0.0 || dx[3 * n + 2] != 0.0;
      }
      if (!moved) continue;
      double x[8], y[8], z[8];
      gather_hex_nodes(conn, {f.x, nn}, {f.y, nn}, {f.z, nn}, ue, x, y, z);
      if (!(hex8::corner_scaled_jacobian(x, y, z) < std::min(plan.sj[ue], SJ_GUARD))) continue;
      for (int a = 0; a < 8; ++a) {
        const std::int32_t c = plan.node_col[static_cast<std::size_t>(conn[8 * ue + static_cast<std::size_t>(a)])];
        if (c < 0 || plan.undone[static_cast<std::size_t>(c)]) continue;
        plan.undone[static_cast<std::size_t>(c)] = 1;
        ++now;
        for (auto k = static_cast<std::size_t>(plan.col_start[static_cast<std::size_t>(c)]);
             k < static_cast<std::size_t>(plan.col_start[static_cast<std::size_t>(c) + 1]); ++k) {
          const auto n = static_cast<std::size_t>(plan.col_nodes[k]);
          for (std::size_t d = 0; d < 3; ++d) {
            X[d][n] -= dx[3 * n + d];
            dx[3 * n + d] = 0.0;
          }
        }
      }
    }
    total += now;
    if (now == 0) break;
  }
  st.undone += total;
  return total;
}

void advect_column_fields(ColumnRemapPlan& plan, std::span<const std::int32_t> conn, ColumnRemapFields f,
                          std::span<double> dV0, std::span<const double> dx, ColumnRemapStats& st) {
  const double* X[3] = {f.x, f.y, f.z};
  for (std::int32_t e : plan.lft_elements) {
    const auto ue = static_cast<std::size_t>(e);
    dV0[ue] = 0.0;
    plan.dK[ue] = 0.0;
    for (auto& a : plan.dA) a[ue] = 0.0;
  }
  // Donor-cell fluxes through the shared faces: the volume a face sweeps (its mean node
  // displacement times its area vector at the mid configuration, outward of e1) carries the
  // material of the element it moves into, with that element's A and kappa.
  // The volume a face swept (mean node displacement times the area vector at the mid
  // configuration), outward of element e1 (> 0: e1 grew); false when no node of it moved.
  const auto swept_volume = [&](const std::array<std::int32_t, 4>& face, std::size_t e1, double& swept) {
    double pm[4][3], mean[3] = {0.0, 0.0, 0.0};
    bool any = false;
    for (int k = 0; k < 4; ++k) {
      const auto n = static_cast<std::size_t>(face[static_cast<std::size_t>(k)]);
      for (int d = 0; d < 3; ++d) {
        const double u = dx[3 * n + static_cast<std::size_t>(d)];
        any = any || u != 0.0;
        pm[k][d] = X[d][n] - 0.5 * u;
        mean[d] += 0.25 * u;
      }
    }
    if (!any) return false;
    double s[3];
    area_vector(pm, s);
    // Orient S outward of e1: from e1's centroid towards the face's.
    double c1[3] = {0.0, 0.0, 0.0}, cf[3] = {0.0, 0.0, 0.0};
    for (int a = 0; a < 8; ++a)
      for (int d = 0; d < 3; ++d) c1[d] += 0.125 * X[d][static_cast<std::size_t>(conn[8 * e1 + static_cast<std::size_t>(a)])];
    for (int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d) cf[d] += 0.25 * pm[k][d];
    const double out[3] = {cf[0] - c1[0], cf[1] - c1[1], cf[2] - c1[2]};
    swept = dot3(mean, s) * (dot3(out, s) < 0.0 ? -1.0 : 1.0);
    return true;
  };
  for (std::size_t q = 0; q < plan.faces.size(); ++q) {
    const auto e1 = static_cast<std::size_t>(plan.face_e1[q]), e2 = static_cast<std::size_t>(plan.face_e2[q]);
    double swept = 0.0;
    if (!swept_volume(plan.faces[q], e1, swept)) continue;
    // > 0: the face moved into e2, e1 takes e2's material
    const std::size_t donor = swept > 0.0 ? e2 : e1, taker = swept > 0.0 ? e1 : e2;
    const double vd = plan.vol[donor];
    if (!(vd > 0.0)) continue;
    const double frac = std::abs(swept) / vd;
    st.max_courant = std::max(st.max_courant, frac);
    const double m = frac * f.V0[donor];  // material volume carried
    dV0[taker] += m;
    dV0[donor] -= m;
    for (int k = 0; k < 6; ++k) {
      plan.dA[k][taker] += m * f.A[k][donor];
      plan.dA[k][donor] -= m * f.A[k][donor];
    }
    plan.dK[taker] += m * f.kappa[donor];
    plan.dK[donor] -= m * f.kappa[donor];
  }
  // Boundary faces: the element's domain changes; its material at its own density (J kept).
  for (std::size_t q = 0; q < plan.bound_faces.size(); ++q) {
    const auto e = static_cast<std::size_t>(plan.bound_face_e[q]);
    double swept = 0.0;
    if (!swept_volume(plan.bound_faces[q], e, swept) || !(plan.vol[e] > 0.0)) continue;
    const double m = swept / plan.vol[e] * f.V0[e];
    dV0[e] += m;
    for (int k = 0; k < 6; ++k) plan.dA[k][e] += m * f.A[k][e];
    plan.dK[e] += m * f.kappa[e];
    st.boundary_volume += m;
  }
  // New material volumes and the material-volume-weighted means of A and kappa.
  for (std::int32_t e : plan.lft_elements) {
    const auto ue = static_cast<std::size_t>(e);
    if (dV0[ue] == 0.0 && plan.dK[ue] == 0.0) continue;
    const double v0 = f.V0[ue], v1 = v0 + dV0[ue];
    for (int k = 0; k < 6; ++k) f.A[k][ue] = (f.A[k][ue] * v0 + plan.dA[k][ue]) / v1;
    f.kappa[ue] = (f.kappa[ue] * v0 + plan.dK[ue]) / v1;
    f.V0[ue] = v1;
  }
}

}  // namespace lamiflow
