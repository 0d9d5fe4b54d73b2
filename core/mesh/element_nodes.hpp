#pragma once
/// \file element_nodes.hpp
/// The gather of an element's corners, written once: x[a] = X[conn[8 e + a]] for the eight
/// nodes a of hexahedron e, in the element's node order (mm). For the passes outside the
/// packed element kernels (setup, step estimates, checks, post-processing).
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/mesh/mesh.hpp"

namespace lamiflow {

inline void gather_hex_nodes(std::span<const std::int32_t> conn, std::span<const double> X, std::span<const double> Y,
                             std::span<const double> Z, std::size_t e, double (&x)[8], double (&y)[8], double (&z)[8]) {
  for (int a = 0; a < 8; ++a) {
    const std::int32_t n = conn[8 * e + static_cast<std::size_t>(a)];
    x[a] = X[static_cast<std::size_t>(n)];
    y[a] = Y[static_cast<std::size_t>(n)];
    z[a] = Z[static_cast<std::size_t>(n)];
  }
}

/// The corners of element e of a mesh in its reference configuration.
inline void gather_hex_nodes(const Mesh& m, std::size_t e, double (&x)[8], double (&y)[8], double (&z)[8]) {
  gather_hex_nodes(m.hex, m.x, m.y, m.z, e, x, y, z);
}

}  // namespace lamiflow
