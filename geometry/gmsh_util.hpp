#pragma once
/// \file gmsh_util.hpp
/// Shared by the gmsh-based builders (tray molds, charges, CAD molds): the gmsh session and
/// the orientation of triangulated surfaces.
#include <array>

#include <gmsh.h>
#include <omp.h>

#include "core/contact/rigid_tool.hpp"

namespace lamiflow::geometry {

/// gmsh sets OpenMP to one thread in initialize() (DEPENDENCIES.md); restore it afterwards.
class GmshSession {
 public:
  GmshSession() : m_threads(omp_get_max_threads()) {
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.NumThreads", 1);
    gmsh::option::setNumber("Geometry.OCCUnionUnify", 0);  // fuse with coincident faces hangs otherwise
    omp_set_num_threads(m_threads);
  }
  ~GmshSession() {
    gmsh::finalize();
    omp_set_num_threads(m_threads);
  }
  GmshSession(const GmshSession&) = delete;
  GmshSession& operator=(const GmshSession&) = delete;

 private:
  int m_threads;
};

/// Makes the triangle orientation of `s` consistent by propagation over shared edges, then
/// flips every triangle if the area-weighted normal points away from `towards`.
void orient_consistently(TriangleSurface& s, const std::array<double, 3>& towards);

}  // namespace lamiflow::geometry
