#include "geometry/model_builder.hpp"

#include <cmath>
#include <set>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "geometry/cad_mold.hpp"
#include "geometry/tray.hpp"

namespace lamiflow::geometry {

namespace {

geometry::TraySpec tray_spec(const TraySection& t) {
  geometry::TraySpec s;
  s.length = t.length;
  s.width = t.width;
  s.depth = t.depth;
  s.draft_angle = t.draft_angle;
  s.corner_radius = t.corner_radius;
  s.bottom_fillet = t.bottom_fillet;
  s.flange_width = t.flange_width;
  s.flange_fillet = t.flange_fillet;
  s.thickness = t.thickness;
  s.mesh_size = t.mesh_size;
  s.curvature_segments = static_cast<int>(t.curvature_segments);
  return s;
}

}  // namespace

ModelSpec make_model(const Case& in) {
  const bool cad = std::any_of(in.tools.begin(), in.tools.end(), [](const ToolSection& t) { return t.shape == "mesh" && geometry::is_cad_file(t.file); });
  if (in.mesh.type != "charge" && in.tray.mold == "none" && !cad) return build_model(in);
  Case c = in;
  std::vector<ToolSpec> tools;
  // Molds from a user's CAD (STEP/IGES): triangulated here with gmsh, then tools like the others.
  for (std::size_t i = 0; i < c.tools.size();) {
    const ToolSection& t = c.tools[i];
    if (t.shape != "mesh" || !geometry::is_cad_file(t.file)) {
      ++i;
      continue;
    }
    ToolSpec ts;
    ts.name = t.name;
    ts.shape = ToolShape::mesh;
    ts.point = {t.point[0], t.point[1], t.point[2]};
    ts.normal = {t.normal[0], t.normal[1], t.normal[2]};
    ts.moving = t.motion == "press";
    ts.friction = t.friction;
    try {
      ts.surface = geometry::read_cad_surface(t.file, t.mesh_size, ts.normal);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("tools[{}] ('{}').file: {}", i, t.name, e.what()));
    }
    tools.push_back(std::move(ts));
    c.tools.erase(c.tools.begin() + static_cast<std::ptrdiff_t>(i));
  }
  const bool tray = c.tray.mold == "tray";
  if (tray) {
    geometry::TraySpec ts = tray_spec(c.tray);
    if (c.mesh.type == "charge") {  // a symmetric charge model needs its side of the molds only
      ts.clip_y = c.mesh.charge.symmetry != "none";
      ts.clip_x = c.mesh.charge.symmetry == "quarter";
    }
    const geometry::TrayMolds molds = geometry::make_tray_molds(ts);
    ToolSpec lower;
    lower.name = "lower_mold";
    lower.shape = ToolShape::mesh;
    lower.surface = molds.lower;
    ToolSpec upper;
    upper.name = "upper_mold";
    upper.shape = ToolShape::mesh;
    upper.surface = molds.upper;
    upper.moving = true;
    // The upper mold is built closed (its bottom at z = thickness): open it to the initial gap.
    double stack = 0.0;
    for (const auto& l : c.layers) stack += l.thickness;
    const double flange = c.tray.depth - c.tray.thickness;
    const double z0 = c.mesh.charge.z0 >= 0.0 ? c.mesh.charge.z0 : flange;
    if (!(c.press.initial_gap > 0.0)) c.press.initial_gap = z0 + stack;
    if (!(c.press.final_gap > 0.0)) c.press.final_gap = c.tray.thickness;
    const double opening = c.press.initial_gap - c.tray.thickness;
    for (auto& v : upper.surface.vertices) v[2] += opening;
    tools.push_back(std::move(lower));
    tools.push_back(std::move(upper));
  }
  Mesh mesh;
  if (c.mesh.type == "charge") {
    if (c.layers.empty()) throw std::invalid_argument("mesh.type = \"charge\" needs the laminate stack [[layers]]");
    std::vector<LayerSpec> stack;
    for (const auto& l : c.layers) stack.push_back({l.thickness, static_cast<int>(l.divisions)});
    std::vector<geometry::ChargeSpec> charges;
    for (std::size_t i = 0; i < c.charges.size(); ++i) {
      const ChargeSection& cs = c.charges[i];
      geometry::ChargeSpec g;
      g.shape = cs.shape;
      g.length = cs.length;
      g.width = cs.width;
      g.center = {cs.center[0], cs.center[1]};
      g.rotation = cs.rotation;
      g.corner_chamfer = cs.corner_chamfer;
      g.mesh_size = cs.mesh_size;
      for (std::size_t k = 0; k < cs.points.size(); ++k) {
        if (cs.points[k].size() != 2) throw std::invalid_argument(fmt::format("charges[{}].points[{}] must be [x, y]", i, k));
        g.points.push_back({cs.points[k][0], cs.points[k][1]});
      }
      if (tray) {
        // A charge outside the mold cannot be formed.
        const double hx = c.tray.length / 2, hy = c.tray.width / 2;
        const double r = g.shape == "rectangle" ? 0.5 * std::hypot(g.length, g.width) : 0.0;
        if (std::abs(g.center[0]) + (g.shape == "rectangle" ? 0.5 * g.length : 0.0) > hx + 1e-9 ||
            std::abs(g.center[1]) + (g.shape == "rectangle" ? 0.5 * g.width : 0.0) > hy + 1e-9)
          throw std::invalid_argument(fmt::format(
              "charges[{}] ({} x {} mm at [{}, {}]) reaches outside the tray ({} x {} mm)", i, g.length, g.width, g.center[0],
              g.center[1], c.tray.length, c.tray.width));
        (void)r;
        for (const auto& p : g.points)
          if (std::abs(p[0]) > hx || std::abs(p[1]) > hy)
            throw std::invalid_argument(fmt::format("charges[{}]: point [{}, {}] lies outside the tray", i, p[0], p[1]));
      }
      charges.push_back(std::move(g));
    }
    const geometry::Symmetry sym = c.mesh.charge.symmetry == "quarter" ? geometry::Symmetry::quarter
                                   : c.mesh.charge.symmetry == "half"  ? geometry::Symmetry::half
                                                                       : geometry::Symmetry::none;
    const double z0 = c.mesh.charge.z0 >= 0.0 ? c.mesh.charge.z0 : (tray ? c.tray.depth - c.tray.thickness : 0.0);
    mesh = geometry::make_charge_mesh(charges, stack, z0, sym);
  }
  return build_model(c, std::move(mesh), std::move(tools));
}

}  // namespace lamiflow::geometry
