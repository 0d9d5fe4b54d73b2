#pragma once
/// \file rigid_tool.hpp
/// Rigid tools (molds, platens) and their signed distance. Seed Section 4 and A2.3: rigid
/// molds, the lower one fixed, the upper one closing along -z; frictionless hard contact.
#include <array>
#include <memory>
#include <string>
#include <vector>

namespace lamiflow {

/// Triangulated surface in the tool frame (mm). Triangles are counter-clockwise seen from
/// the tool's working side (their normals point towards the charge).
struct TriangleSurface {
  std::vector<std::array<double, 3>> vertices;
  std::vector<std::array<std::int32_t, 3>> triangles;
};

enum class ToolShape { plane, disk, mesh };

/// A tool as given in the case. `normal` points from the tool towards the charge (its
/// working side); a point is inside the tool when its signed distance is negative.
struct ToolSpec {
  std::string name;
  ToolShape shape = ToolShape::plane;
  std::array<double, 3> point{0, 0, 0};    ///< plane point or disk centre, mm
  std::array<double, 3> normal{0, 0, 1};   ///< unit normal towards the charge
  double radius = 0.0;                     ///< disk radius, mm
  TriangleSurface surface;                 ///< shape = mesh
  bool moving = false;                     ///< moves with the press
  double friction = 0.0;                   ///< Coulomb coefficient (0: frictionless)
};

/// Signed distance of a point to a tool at rest (tool frame): d > 0 on the working side.
/// `n` receives the outward unit normal at the closest point. Points that cannot be in
/// contact (beyond a disk's rim, or farther than `band` behind a mesh surface) return +inf.
class ToolGeometry {
 public:
  explicit ToolGeometry(const ToolSpec& spec, double band);
  ~ToolGeometry();
  ToolGeometry(ToolGeometry&&) noexcept;
  ToolGeometry& operator=(ToolGeometry&&) noexcept;

  /// `hint` (mesh tools, optional): in, the triangle found closest by the previous query of
  /// the same point (or -1); out, the closest triangle of this query. Checking it first lets
  /// the bounding-sphere test skip most other triangles of the cell; the result is the same.
  double signed_distance(const double p[3], double n[3], std::int32_t* hint = nullptr) const;
  const ToolSpec& spec() const { return m_spec; }
  /// Time spent building the search structure (mesh tools), s.
  double build_seconds() const { return m_build_seconds; }
  std::size_t n_triangles() const { return m_spec.surface.triangles.size(); }

 private:
  struct Grid;
  ToolSpec m_spec;
  double m_band;
  double m_build_seconds = 0.0;
  std::unique_ptr<Grid> m_grid;
};

/// Reads an STL file (ASCII or binary) into a surface; throws naming the file on errors.
TriangleSurface read_stl(const std::string& path);

/// Writes a surface as binary STL.
void write_stl(const TriangleSurface& s, const std::string& path);

/// Checks a tool surface: consistent orientation of neighbouring triangles, no degenerate
/// triangles; holes (boundary edges inside the surface) are reported with their position.
/// Throws std::invalid_argument naming the tool, the triangle and where it is.
void validate_surface(const std::string& tool, const TriangleSurface& s);

}  // namespace lamiflow
