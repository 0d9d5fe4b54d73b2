#pragma once
/// \file tray.hpp
/// Parametric tray molds and laminate charges meshed with gmsh (OpenCASCADE kernel).
///
/// The part is a shell tray (seed Section 4, Fig. 8: EV battery carrier, 1736 x 1240 x 73 mm,
/// 3 mm thick): a drafted pocket with rounded plan corners, a bottom fillet and a flange
/// with its fillet. The lower (female) mold surface is the part's outer surface, the upper
/// (male) one its inner surface, `thickness` apart. Coordinates: z up, the pocket bottom at
/// z = 0, the lower mold's flange face at z = depth - thickness, the part's top at z = depth.
#include <array>
#include <string>
#include <vector>

#include "core/contact/rigid_tool.hpp"
#include "core/mesh/mesh.hpp"

namespace lamiflow::geometry {

struct TraySpec {
  double length = 1736.0;        ///< overall, x (mm)
  double width = 1240.0;         ///< overall, y (mm)
  double depth = 73.0;           ///< overall height, pocket bottom to flange top (mm)
  double draft_angle = 3.0;      ///< wall draft from the vertical (deg), > 0
  double corner_radius = 60.0;   ///< plan-view corner radius of the pocket at its bottom (mm)
  double bottom_fillet = 15.0;   ///< bottom-to-wall fillet, outer surface (mm)
  double flange_width = 200.0;   ///< flange around the pocket (mm)
  double flange_fillet = 10.0;   ///< wall-to-flange fillet, outer surface (mm)
  double thickness = 3.0;        ///< part thickness = final mold gap (mm)
  double mesh_size = 20.0;       ///< mold triangle size (mm)
  /// Triangles per full circle on the curved faces (fillets, plan corners): 24 keeps the
  /// chordal deviation of a 10 mm fillet at 0.09 mm, a tenth of a 1 mm layer.
  int curvature_segments = 24;
  /// Symmetric models (half: y >= 0; quarter: also x >= 0) need the molds on their side of the
  /// symmetry planes only: they are cut at y = -2 mesh_size (and x = -2 mesh_size), so that the
  /// contact search near a plane still finds the surface just beyond it.
  bool clip_x = false, clip_y = false;
};

/// Checks the parameters for a constructible tray; throws std::invalid_argument naming the
/// key (tray.<key>), its value and the bound it violates.
void validate(const TraySpec& t);

/// The two mold surfaces, triangulated by gmsh, normals towards the charge: lower mold facing
/// +z, upper mold facing -z, the upper one at its closed position (gap = thickness).
struct TrayMolds {
  TriangleSurface lower, upper;
  double seconds = 0.0;  ///< gmsh time
};
TrayMolds make_tray_molds(const TraySpec& t);

/// A flat charge outline in the xy-plane.
struct ChargeSpec {
  std::string shape = "rectangle";                ///< rectangle | polygon
  double length = 1400.0, width = 900.0;          ///< rectangle size (mm)
  std::array<double, 2> center{0.0, 0.0};         ///< rectangle centre (mm)
  double rotation = 0.0;                          ///< rectangle rotation about z (deg)
  double corner_chamfer = 0.0;                    ///< rectangle corners cut by this length along each edge (mm)
  std::vector<std::array<double, 2>> points;      ///< polygon, counter-clockwise (mm)
  double mesh_size = 5.0;                         ///< in-plane element size (mm)
};

enum class Symmetry { none, half, quarter };

/// Hexahedral laminate mesh of the charges: structured (transfinite) in plane for rectangles,
/// all-quad (recombined and subdivided) for polygons, extruded through the stack with
/// interfaces sharing nodes; z from z0. Half: y >= 0; quarter: x >= 0, y >= 0 (the charges
/// must then be symmetric: rectangles centred on the planes, not rotated except by 90 deg).
/// Node sets: x0 and y0 (symmetry planes), bottom, top, all. mesh.layer holds the stack index.
Mesh make_charge_mesh(const std::vector<ChargeSpec>& charges, const std::vector<LayerSpec>& stack, double z0,
                      Symmetry symmetry);

/// Writes a mesh to gmsh .msh (version 4.1) through the gmsh API.
void write_msh(const Mesh& mesh, const std::string& path);
void write_surface_msh(const TriangleSurface& s, const std::string& path);

}  // namespace lamiflow::geometry
