#pragma once
/// \file gmsh_util.hpp
/// Shared by the gmsh-based builders (tray molds, charges, CAD molds): the gmsh session and
/// the orientation of triangulated surfaces.
#include <array>

#include <gmsh.h>
#include <omp.h>

#include "core/contact/rigid_tool.hpp"

namespace lamiflow::geometry {

/// A gmsh session that meshes on one thread, so that a model is triangulated the same way in
/// every process: gmsh 4.8 meshes the curves and surfaces of a model in an OpenMP loop over
/// entities with as many threads as omp_get_max_threads() gives, and its node and element
/// numbers (which break ties in the Frontal-Delaunay insertion) then depend on the threads'
/// timing: with 2 threads the small tray's molds differed in every run. General.NumThreads is
/// only omp_set_num_threads() in 4.8, so OpenMP stays at one thread while the session lives and
/// the caller's thread count (gmsh::initialize sets it to 1, DEPENDENCIES.md) comes back in the
/// destructor; Mesh.MaxNumThreads1D/2D/3D = 1 also hold if someone raises it in between.
class GmshSession {
 public:
  GmshSession() : m_threads(omp_get_max_threads()) {
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.NumThreads", 1);
    for (const char* o : {"Mesh.MaxNumThreads1D", "Mesh.MaxNumThreads2D", "Mesh.MaxNumThreads3D"}) gmsh::option::setNumber(o, 1);
    gmsh::option::setNumber("Geometry.OCCUnionUnify", 0);  // fuse with coincident faces hangs otherwise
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
