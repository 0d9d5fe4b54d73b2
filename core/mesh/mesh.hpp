#pragma once
/// \file mesh.hpp
/// Hexahedral mesh: reference coordinates (SoA), connectivity, materials, layers, node sets.
#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace lamiflow {

/// Hexahedral mesh in VTK/gmsh node order: nodes 0-3 the bottom face counter-clockwise seen
/// from +zeta, 4-7 the top face above them. Units: mm.
struct Mesh {
  std::vector<double> x, y, z;               ///< reference coordinates, size n_nodes
  std::vector<std::int32_t> hex;             ///< 8 node ids per element, size 8 * n_elements
  std::vector<std::int32_t> layer;           ///< layer index per element (index into the case's layers)
  std::map<std::string, std::vector<std::int32_t>> node_sets;  ///< sorted, unique node ids

  std::size_t n_nodes() const { return x.size(); }
  std::size_t n_elements() const { return layer.size(); }
};

/// One layer of a laminate stacked along the thickness axis.
struct LayerSpec {
  double thickness = 1.0;  ///< mm
  int divisions = 1;       ///< elements through the layer thickness
};

/// Structured block [origin, origin + size] with divisions along x, y, z. The layers stack
/// along `stack_axis` (0, 1 or 2) and their thicknesses must add up to size[stack_axis]
/// (a single layer when `layers` is empty, with divisions[stack_axis] elements).
/// Node sets: xmin, xmax, ymin, ymax, zmin, zmax, all.
Mesh make_block(const std::array<double, 3>& origin, const std::array<double, 3>& size,
                const std::array<int, 3>& divisions, int stack_axis,
                const std::vector<LayerSpec>& layers);

/// Disk of radius R in the xy-plane, z from 0 to the sum of the layer thicknesses, meshed
/// with a butterfly (O-grid): a square core of n_core x n_core elements and an outer ring of
/// n_ring elements radially. `quarter` meshes x >= 0, y >= 0 only (symmetry planes x0, y0).
/// Node sets: zmin, zmax, rim, x0, y0 (quarter only), all.
Mesh make_cylinder(double radius, int n_core, int n_ring, bool quarter,
                   const std::vector<LayerSpec>& layers);

/// One face of one hexahedron: its node ids sorted (the key), the element and the face index
/// (hex8::FACES).
struct HexFace {
  std::array<std::int32_t, 4> key;
  std::int32_t e;
  std::int8_t f;
};

/// The 6 faces of every element, sorted by key, then element: a key met once is a boundary face,
/// twice a face shared by two elements.
std::vector<HexFace> sorted_hex_faces(std::span<const std::int32_t> conn);

/// Whether all the nodes share a prescribed component in dof_bc (3 per node, < 0 free): a face on
/// a symmetry plane.
bool on_symmetry_plane(std::span<const std::int32_t> nodes, std::span<const std::int32_t> dof_bc);

/// Elements of the flow front's band: ring 0 holds the elements with a node on a free lateral
/// boundary face (a face met by one element that contains zeta edges, hex8::FACES 2-5, as the
/// laminate charges are meshed with zeta through the thickness, and whose nodes do not all share
/// a prescribed component: not a symmetry plane), ring r the elements that share a node with
/// ring r - 1. Returns per element 1 in rings 0 .. rings - 1, else 0. The band is where a
/// Lagrangian mesh cannot follow material extruded from the charge's edge (core/README.md
/// "Forming quality of the tray scenes"); element quality is also counted behind it.
std::vector<std::uint8_t> flow_front_band(std::span<const std::int32_t> conn, std::size_t n_nodes,
                                          std::span<const std::int32_t> dof_bc, int rings);

}  // namespace lamiflow
