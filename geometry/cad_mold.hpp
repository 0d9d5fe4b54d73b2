#pragma once
/// \file cad_mold.hpp
/// Mold surfaces from a user's CAD: STEP or IGES surfaces triangulated with gmsh (OpenCASCADE
/// kernel), oriented towards the charge, for a rigid mesh tool.
#include <array>
#include <string>

#include "core/contact/rigid_tool.hpp"

namespace lamiflow::geometry {

/// True for the extensions gmsh reads through OpenCASCADE: .step .stp .iges .igs (any case).
bool is_cad_file(const std::string& path);

/// Triangulates every surface of the CAD file at about `mesh_size` (mm; refined on curved
/// faces; 0: a 50th of the bounding-box diagonal), merges the nodes the faces share, and
/// orients the triangles consistently so that their area-weighted normal points along
/// `towards` (the tool's working side, its `normal` key). Throws std::invalid_argument naming
/// the file when it cannot be read or holds no surface.
TriangleSurface read_cad_surface(const std::string& path, double mesh_size, const std::array<double, 3>& towards);

}  // namespace lamiflow::geometry
