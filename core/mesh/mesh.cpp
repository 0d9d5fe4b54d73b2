#include "core/mesh/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>

#include "core/element/hex8.hpp"

namespace lamiflow {
namespace {

void finish_sets(Mesh& m) {
  for (auto& [name, ids] : m.node_sets) {
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  }
  std::vector<std::int32_t> all(m.n_nodes());
  std::iota(all.begin(), all.end(), 0);
  m.node_sets["all"] = std::move(all);
}

/// Coordinates of the layer interfaces along the stacking axis and the layer of each
/// element row.
void stack_layers(const std::vector<LayerSpec>& layers, double total, int default_div,
                  std::vector<double>& levels, std::vector<int>& row_layer) {
  levels.assign(1, 0.0);
  row_layer.clear();
  if (layers.empty()) {
    for (int k = 0; k < default_div; ++k) {
      levels.push_back(total * (k + 1) / default_div);
      row_layer.push_back(0);
    }
    return;
  }
  double z = 0.0;
  for (std::size_t l = 0; l < layers.size(); ++l) {
    if (layers[l].divisions < 1 || !(layers[l].thickness > 0.0))
      throw std::invalid_argument(fmt::format(
          "layer {}: thickness = {} and divisions = {} must be > 0 and >= 1", l,
          layers[l].thickness, layers[l].divisions));
    for (int k = 0; k < layers[l].divisions; ++k) {
      levels.push_back(z + layers[l].thickness * (k + 1) / layers[l].divisions);
      row_layer.push_back(static_cast<int>(l));
    }
    z += layers[l].thickness;
  }
  if (total > 0.0 && std::abs(z - total) > 1e-9 * std::max(1.0, total))
    throw std::invalid_argument(fmt::format(
        "layer thicknesses add up to {} mm but the block is {} mm thick along the stacking axis",
        z, total));
}

}  // namespace

Mesh make_block(const std::array<double, 3>& origin, const std::array<double, 3>& size,
                const std::array<int, 3>& divisions, int stack_axis,
                const std::vector<LayerSpec>& layers) {
  for (int d = 0; d < 3; ++d) {
    if (!(size[d] > 0.0) || divisions[d] < 1)
      throw std::invalid_argument(fmt::format(
          "block size[{}] = {} must be > 0 and divisions[{}] = {} must be >= 1", d, size[d], d,
          divisions[d]));
  }
  if (stack_axis < 0 || stack_axis > 2) throw std::invalid_argument("stack axis must be 0, 1 or 2");
  std::vector<double> levels;
  std::vector<int> row_layer;
  stack_layers(layers, size[stack_axis], divisions[stack_axis], levels, row_layer);

  std::array<int, 3> n = divisions;
  n[stack_axis] = static_cast<int>(row_layer.size());
  std::array<std::vector<double>, 3> coord;
  for (int d = 0; d < 3; ++d) {
    coord[d].resize(n[d] + 1);
    for (int i = 0; i <= n[d]; ++i)
      coord[d][i] = origin[d] + (d == stack_axis ? levels[i] : size[d] * i / n[d]);
  }
  Mesh m;
  const auto nid = [&](int i, int j, int k) { return (k * (n[1] + 1) + j) * (n[0] + 1) + i; };
  const std::size_t nn = static_cast<std::size_t>(n[0] + 1) * (n[1] + 1) * (n[2] + 1);
  m.x.resize(nn);
  m.y.resize(nn);
  m.z.resize(nn);
  const char* names[3][2] = {{"xmin", "xmax"}, {"ymin", "ymax"}, {"zmin", "zmax"}};
  for (int k = 0; k <= n[2]; ++k)
    for (int j = 0; j <= n[1]; ++j)
      for (int i = 0; i <= n[0]; ++i) {
        const int id = nid(i, j, k);
        m.x[id] = coord[0][i];
        m.y[id] = coord[1][j];
        m.z[id] = coord[2][k];
        const int ijk[3] = {i, j, k};
        for (int d = 0; d < 3; ++d) {
          if (ijk[d] == 0) m.node_sets[names[d][0]].push_back(id);
          if (ijk[d] == n[d]) m.node_sets[names[d][1]].push_back(id);
        }
      }
  const std::size_t ne = static_cast<std::size_t>(n[0]) * n[1] * n[2];
  m.hex.reserve(8 * ne);
  m.layer.reserve(ne);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const int h[8] = {nid(i, j, k),         nid(i + 1, j, k),     nid(i + 1, j + 1, k),
                          nid(i, j + 1, k),     nid(i, j, k + 1),     nid(i + 1, j, k + 1),
                          nid(i + 1, j + 1, k + 1), nid(i, j + 1, k + 1)};
        m.hex.insert(m.hex.end(), h, h + 8);
        const int ijk[3] = {i, j, k};
        m.layer.push_back(row_layer[ijk[stack_axis]]);
      }
  finish_sets(m);
  return m;
}

Mesh make_cylinder(double radius, int n_core, int n_ring, bool quarter,
                   const std::vector<LayerSpec>& layers) {
  if (!(radius > 0.0) || n_core < 1 || n_ring < 1)
    throw std::invalid_argument(fmt::format(
        "cylinder radius = {} must be > 0, core and ring divisions ({}, {}) >= 1", radius,
        n_core, n_ring));
  if (layers.empty()) throw std::invalid_argument("cylinder needs at least one layer");
  std::vector<double> levels;
  std::vector<int> row_layer;
  stack_layers(layers, 0.0, 1, levels, row_layer);
  const int nz = static_cast<int>(row_layer.size());

  // Quarter-disk O-grid in the plane: a square core [0,a]^2 (a = 0.5 R) of n_core x n_core
  // cells, and two ring blocks between the core edges x = a and y = a and the arc.
  // Planar node ids are assigned in a map from (block, i, j) to keep it simple.
  const double a = 0.5 * radius;
  std::vector<std::array<double, 2>> pts;
  std::map<std::pair<long, long>, int> key_to_id;  // key: quantised coordinates
  const auto add_pt = [&](double px, double py) {
    const std::pair<long, long> key{std::lround(px * 1e7 / radius), std::lround(py * 1e7 / radius)};
    auto it = key_to_id.find(key);
    if (it != key_to_id.end()) return it->second;
    const int id = static_cast<int>(pts.size());
    pts.push_back({px, py});
    key_to_id.emplace(key, id);
    return id;
  };
  std::vector<std::array<int, 4>> quads;  // counter-clockwise seen from +z
  // core
  std::vector<std::vector<int>> core(n_core + 1, std::vector<int>(n_core + 1));
  for (int j = 0; j <= n_core; ++j)
    for (int i = 0; i <= n_core; ++i) core[i][j] = add_pt(a * i / n_core, a * j / n_core);
  for (int j = 0; j < n_core; ++j)
    for (int i = 0; i < n_core; ++i)
      quads.push_back({core[i][j], core[i + 1][j], core[i + 1][j + 1], core[i][j + 1]});
  // ring: parameter s along the core edge (0..1 over n_core segments), r from core edge to arc.
  // The core boundary point (x = a, y = a s) maps to the arc angle theta = s * pi/4, the
  // other block mirrors it about the diagonal.
  for (int blk = 0; blk < 2; ++blk) {
    std::vector<std::vector<int>> g(n_core + 1, std::vector<int>(n_ring + 1));
    for (int i = 0; i <= n_core; ++i) {
      const double s = static_cast<double>(i) / n_core;
      const double th = s * M_PI / 4.0;
      double inner[2] = {a, a * s};
      double outer[2] = {radius * std::cos(th), radius * std::sin(th)};
      if (blk == 1) {
        std::swap(inner[0], inner[1]);
        std::swap(outer[0], outer[1]);
      }
      for (int r = 0; r <= n_ring; ++r) {
        const double t = static_cast<double>(r) / n_ring;
        g[i][r] = add_pt(inner[0] + t * (outer[0] - inner[0]), inner[1] + t * (outer[1] - inner[1]));
      }
    }
    for (int i = 0; i < n_core; ++i)
      for (int r = 0; r < n_ring; ++r) {
        if (blk == 0)
          quads.push_back({g[i][r], g[i][r + 1], g[i + 1][r + 1], g[i + 1][r]});
        else
          quads.push_back({g[i][r], g[i + 1][r], g[i + 1][r + 1], g[i][r + 1]});
      }
  }
  // A full disk is the quarter rotated into the four quadrants, with coincident points merged.
  std::vector<std::array<double, 2>> plane = pts;
  std::vector<std::array<int, 4>> pquads = quads;
  if (!quarter) {
    const std::vector<std::array<double, 2>> qp = pts;
    const std::vector<std::array<int, 4>> qq = quads;
    pts.clear();
    key_to_id.clear();
    pquads.clear();
    for (int qd = 0; qd < 4; ++qd) {
      const double c = std::round(std::cos(qd * M_PI / 2)), s = std::round(std::sin(qd * M_PI / 2));
      std::vector<int> map(qp.size());
      for (std::size_t i = 0; i < qp.size(); ++i)
        map[i] = add_pt(c * qp[i][0] - s * qp[i][1], s * qp[i][0] + c * qp[i][1]);
      for (const auto& q : qq) pquads.push_back({map[q[0]], map[q[1]], map[q[2]], map[q[3]]});
    }
    plane = pts;
  }

  Mesh m;
  const std::size_t np = plane.size();
  for (int k = 0; k <= nz; ++k)
    for (std::size_t i = 0; i < np; ++i) {
      const int id = static_cast<int>(k * np + i);
      m.x.push_back(plane[i][0]);
      m.y.push_back(plane[i][1]);
      m.z.push_back(levels[k]);
      const double r = std::hypot(plane[i][0], plane[i][1]);
      if (k == 0) m.node_sets["zmin"].push_back(id);
      if (k == nz) m.node_sets["zmax"].push_back(id);
      if (std::abs(r - radius) < 1e-9 * radius) m.node_sets["rim"].push_back(id);
      if (quarter && std::abs(plane[i][0]) < 1e-12 * radius) m.node_sets["x0"].push_back(id);
      if (quarter && std::abs(plane[i][1]) < 1e-12 * radius) m.node_sets["y0"].push_back(id);
    }
  for (int k = 0; k < nz; ++k)
    for (const auto& q : pquads) {
      for (int v = 0; v < 4; ++v) m.hex.push_back(static_cast<int>(k * np + q[v]));
      for (int v = 0; v < 4; ++v) m.hex.push_back(static_cast<int>((k + 1) * np + q[v]));
      m.layer.push_back(row_layer[k]);
    }
  finish_sets(m);
  return m;
}

std::vector<HexFace> sorted_hex_faces(std::span<const std::int32_t> conn) {
  const std::size_t ne = conn.size() / 8;
  std::vector<HexFace> faces;
  faces.reserve(6 * ne);
  for (std::size_t e = 0; e < ne; ++e)
    for (int f = 0; f < 6; ++f) {
      HexFace r{};
      for (int k = 0; k < 4; ++k) r.key[static_cast<std::size_t>(k)] = conn[8 * e + static_cast<std::size_t>(hex8::FACES[f][k])];
      std::sort(r.key.begin(), r.key.end());
      r.e = static_cast<std::int32_t>(e);
      r.f = static_cast<std::int8_t>(f);
      faces.push_back(r);
    }
  std::sort(faces.begin(), faces.end(),
            [](const HexFace& a, const HexFace& b) { return a.key != b.key ? a.key < b.key : a.e < b.e; });
  return faces;
}

bool on_symmetry_plane(std::span<const std::int32_t> nodes, std::span<const std::int32_t> dof_bc) {
  for (std::size_t d = 0; d < 3; ++d) {
    bool all = true;
    for (const std::int32_t n : nodes) all = all && dof_bc[3 * static_cast<std::size_t>(n) + d] >= 0;
    if (all) return true;
  }
  return false;
}

std::vector<std::uint8_t> flow_front_band(std::span<const std::int32_t> conn, std::size_t n_nodes,
                                          std::span<const std::int32_t> dof_bc, int rings) {
  const std::size_t ne = conn.size() / 8;
  std::vector<std::uint8_t> band(ne, 0);
  if (rings <= 0 || ne == 0) return band;
  const std::vector<HexFace> faces = sorted_hex_faces(conn);
  std::vector<std::uint8_t> edge(n_nodes, 0);
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i + 1;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    // A boundary face containing zeta edges (faces 2-5) off the symmetry planes: the free edge.
    if (j - i == 1 && faces[i].f >= 2 && !on_symmetry_plane(faces[i].key, dof_bc))
      for (const std::int32_t n : faces[i].key) edge[static_cast<std::size_t>(n)] = 1;
    i = j;
  }
  // Rings: an element joins when one of its nodes is marked; its nodes are marked for the next.
  for (int r = 0; r < rings; ++r) {
    std::vector<std::size_t> joined;
    for (std::size_t e = 0; e < ne; ++e) {
      if (band[e]) continue;
      for (int a = 0; a < 8; ++a)
        if (edge[static_cast<std::size_t>(conn[8 * e + static_cast<std::size_t>(a)])]) {
          joined.push_back(e);
          break;
        }
    }
    for (const std::size_t e : joined) {
      band[e] = 1;
      for (int a = 0; a < 8; ++a) edge[static_cast<std::size_t>(conn[8 * e + static_cast<std::size_t>(a)])] = 1;
    }
  }
  return band;
}

}  // namespace lamiflow
