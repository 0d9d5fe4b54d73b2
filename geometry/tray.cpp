#include "geometry/tray.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>

#include <fmt/format.h>
#include <gmsh.h>
#include <omp.h>

#include "geometry/gmsh_util.hpp"

namespace lamiflow::geometry {
namespace {

constexpr double DEG = M_PI / 180.0;

/// Rounded-rectangle wire centred on the z axis at height z.
int rounded_wire(double lx, double ly, double r, double z) {
  const int s = gmsh::model::occ::addRectangle(-lx / 2, -ly / 2, z, lx, ly, -1, r);
  gmsh::vectorpair b;
  gmsh::model::occ::synchronize();
  gmsh::model::getBoundary({{2, s}}, b, false, false, false);
  std::vector<int> curves;
  for (const auto& [d, t] : b) curves.push_back(std::abs(t));
  const int w = gmsh::model::occ::addWire(curves);
  gmsh::model::occ::remove({{2, s}});
  return w;
}

/// Drafted pocket solid: a loft between rounded rectangles (half-sizes growing with the draft),
/// its bottom edges filleted. Returns the volume tag.
int pocket_solid(double lx0, double ly0, double r0, double z0, double z1, double tan_draft, double fillet) {
  const double g = (z1 - z0) * tan_draft;
  const int w0 = rounded_wire(lx0, ly0, r0, z0);
  const int w1 = rounded_wire(lx0 + 2 * g, ly0 + 2 * g, r0 + g, z1);
  gmsh::vectorpair out;
  gmsh::model::occ::addThruSections({w0, w1}, out, -1, true, true);
  int vol = -1;
  for (const auto& [d, t] : out)
    if (d == 3) vol = t;
  if (vol < 0) throw std::runtime_error("gmsh: the pocket loft produced no volume");
  if (fillet > 0.0) {
    gmsh::model::occ::synchronize();
    gmsh::vectorpair edges;
    gmsh::model::getEntitiesInBoundingBox(-1e9, -1e9, z0 - 1e-6, 1e9, 1e9, z0 + 1e-6, edges, 1);
    std::vector<int> c;
    for (const auto& [d, t] : edges) c.push_back(t);
    gmsh::vectorpair res;
    gmsh::model::occ::fillet({vol}, c, {fillet}, res, true);
    vol = -1;
    for (const auto& [d, t] : res)
      if (d == 3) vol = t;
    if (vol < 0) throw std::runtime_error("gmsh: the bottom fillet failed");
  }
  return vol;
}

/// Fillets the edges of `vol` lying in the plane z = z_edge strictly inside |x| < xin, |y| < yin.
int fillet_rim(int vol, double z_edge, double xin, double yin, double radius) {
  if (!(radius > 0.0)) return vol;
  gmsh::model::occ::synchronize();
  gmsh::vectorpair edges;
  gmsh::model::getEntitiesInBoundingBox(-xin, -yin, z_edge - 1e-6, xin, yin, z_edge + 1e-6, edges, 1);
  std::vector<int> c;
  for (const auto& [d, t] : edges) c.push_back(t);
  if (c.empty()) throw std::runtime_error("gmsh: no rim edges found for the flange fillet");
  gmsh::vectorpair res;
  gmsh::model::occ::fillet({vol}, c, {radius}, res, true);
  for (const auto& [d, t] : res)
    if (d == 3) return t;
  throw std::runtime_error("gmsh: the flange fillet failed");
}

/// Cuts the mold solid `vol` to the side of the symmetry planes that a symmetric model keeps
/// (see TraySpec::clip_x) and returns the cut planes {x, y} (a value outside the tray where
/// there is no cut), whose faces are not working faces.
std::array<double, 2> clip_to_symmetry(int vol, const TraySpec& t) {
  const double m = 2.0 * t.mesh_size;
  const std::array<double, 2> cut{t.clip_x ? -m : -t.length, t.clip_y ? -m : -t.width};
  if (!t.clip_x && !t.clip_y) return cut;
  const double z0 = -100.0, z1 = t.depth + 100.0;
  const int box = gmsh::model::occ::addBox(cut[0], cut[1], z0, t.length / 2 + 1.0 - cut[0], t.width / 2 + 1.0 - cut[1], z1 - z0);
  gmsh::vectorpair res;
  std::vector<gmsh::vectorpair> map;
  gmsh::model::occ::intersect({{3, vol}}, {{3, box}}, res, map);
  if (std::none_of(res.begin(), res.end(), [](const auto& e) { return e.first == 3; }))
    throw std::runtime_error("gmsh: cutting the mold to the symmetric model failed");
  return cut;
}

/// The smallest positive radius of a mold's curved faces (plan corner and fillets).
double smallest_radius(std::initializer_list<double> radii) {
  double r = 1e300;
  for (const double x : radii)
    if (x > 0.0) r = std::min(r, x);
  return r;
}

/// Meshes the current model's surfaces that are not on the outer box and returns them as one
/// surface oriented so that the normals have a z component of sign `up` (+1 or -1). Curved
/// faces get `segments` triangles per full circle: the size 2 pi r / segments of the smallest
/// radius r_min is not clipped by the minimum size.
TriangleSurface working_surface(double L, double W, double z_outer, double h, double up, int segments, double r_min,
                                const std::array<double, 2>& cut) {
  gmsh::model::occ::synchronize();
  gmsh::option::setNumber("Mesh.MeshSizeMax", h);
  gmsh::option::setNumber("Mesh.MeshSizeMin", std::min(0.2 * h, 0.9 * 2.0 * M_PI * r_min / segments));
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", segments);  // resolve the fillets
  gmsh::vectorpair faces;
  gmsh::model::getEntities(faces, 2);
  std::vector<int> keep;
  for (const auto& [d, t] : faces) {
    double x0, y0, z0, x1, y1, z1;
    gmsh::model::getBoundingBox(2, t, x0, y0, z0, x1, y1, z1);
    const double tol = 1e-6 * std::max(L, W);
    const bool outer = (std::abs(x0 - x1) < tol && (std::abs(std::abs(x0) - L / 2) < tol || std::abs(x0 - cut[0]) < tol)) ||
                       (std::abs(y0 - y1) < tol && (std::abs(std::abs(y0) - W / 2) < tol || std::abs(y0 - cut[1]) < tol)) ||
                       (std::abs(z0 - z1) < tol && std::abs(z0 - z_outer) < tol);
    if (!outer) keep.push_back(t);
  }
  gmsh::model::mesh::generate(2);
  std::vector<std::size_t> tags;
  std::vector<double> coord, param;
  gmsh::model::mesh::getNodes(tags, coord, param, -1, -1, false, false);
  std::map<std::size_t, std::int32_t> index;
  TriangleSurface s;
  const auto vid = [&](std::size_t tag) {
    auto it = index.find(tag);
    if (it != index.end()) return it->second;
    const auto pos = std::lower_bound(tags.begin(), tags.end(), tag) - tags.begin();
    std::array<double, 3> p{};
    if (static_cast<std::size_t>(pos) < tags.size() && tags[pos] == tag) p = {coord[3 * pos], coord[3 * pos + 1], coord[3 * pos + 2]};
    const auto id = static_cast<std::int32_t>(s.vertices.size());
    s.vertices.push_back(p);
    index.emplace(tag, id);
    return id;
  };
  // getNodes returns unsorted tags: sort them with their coordinates for the lookup above.
  {
    std::vector<std::size_t> order(tags.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return tags[a] < tags[b]; });
    std::vector<std::size_t> t2(tags.size());
    std::vector<double> c2(coord.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
      t2[i] = tags[order[i]];
      for (int d = 0; d < 3; ++d) c2[3 * i + d] = coord[3 * order[i] + d];
    }
    tags.swap(t2);
    coord.swap(c2);
  }
  for (int f : keep) {
    std::vector<std::size_t> et, en;
    gmsh::model::mesh::getElementsByType(2, et, en, f);
    for (std::size_t k = 0; k + 2 < en.size(); k += 3) s.triangles.push_back({vid(en[k]), vid(en[k + 1]), vid(en[k + 2])});
  }
  orient_consistently(s, {0.0, 0.0, up});
  return s;
}

}  // namespace

void validate(const TraySpec& t) {
  const auto fail = [](const char* key, double v, const std::string& rule) {
    throw std::invalid_argument(fmt::format("tray.{} = {} is not admissible: {}", key, v, rule));
  };
  if (!(t.length > 0)) fail("length", t.length, "must be > 0 mm");
  if (!(t.width > 0)) fail("width", t.width, "must be > 0 mm");
  if (!(t.thickness > 0)) fail("thickness", t.thickness, "must be > 0 mm");
  if (!(t.depth > 2 * t.thickness)) fail("depth", t.depth, fmt::format("must exceed twice the thickness ({} mm)", 2 * t.thickness));
  if (!(t.draft_angle >= 0.5 && t.draft_angle <= 45)) fail("draft_angle", t.draft_angle, "range [0.5, 45] deg (the molds are height fields)");
  if (!(t.flange_width > t.flange_fillet + t.thickness))
    fail("flange_width", t.flange_width, fmt::format("must exceed flange_fillet + thickness = {} mm", t.flange_fillet + t.thickness));
  const double hf = t.depth - t.thickness;
  const double tn = std::tan(t.draft_angle * DEG);
  const double open_x = t.length - 2 * t.flange_width, open_y = t.width - 2 * t.flange_width;
  const double bot_x = open_x - 2 * hf * tn, bot_y = open_y - 2 * hf * tn;
  if (!(std::min(bot_x, bot_y) > 2 * (t.corner_radius + t.thickness)))
    fail("flange_width", t.flange_width,
         fmt::format("leaves a pocket bottom of {:.4g} x {:.4g} mm, too small for the corner radius and the draft", bot_x, bot_y));
  if (!(t.corner_radius > t.thickness / std::cos(t.draft_angle * DEG)))
    fail("corner_radius", t.corner_radius, fmt::format("must exceed the thickness / cos(draft) = {:.4g} mm (inner corner)", t.thickness / std::cos(t.draft_angle * DEG)));
  if (!(t.bottom_fillet > t.thickness)) fail("bottom_fillet", t.bottom_fillet, fmt::format("must exceed the thickness ({} mm): the inner fillet is bottom_fillet - thickness", t.thickness));
  if (!(t.bottom_fillet + t.flange_fillet + t.thickness < hf))
    fail("bottom_fillet", t.bottom_fillet, fmt::format("plus flange_fillet + thickness must be below the wall height {} mm (a fillet larger than the wall)", hf));
  if (!(t.flange_fillet >= 0)) fail("flange_fillet", t.flange_fillet, "must be >= 0");
  if (!(t.mesh_size > 0 && t.mesh_size < 0.5 * std::min(t.length, t.width))) fail("mesh_size", t.mesh_size, "range (0, half the tray width)");
  if (!(t.curvature_segments >= 6 && t.curvature_segments <= 120))
    fail("curvature_segments", t.curvature_segments, "range [6, 120] triangles per full circle");
}

TrayMolds make_tray_molds(const TraySpec& t) {
  validate(t);
  const auto t0 = std::chrono::steady_clock::now();
  GmshSession session;
  TrayMolds out;
  const double tn = std::tan(t.draft_angle * DEG), hf = t.depth - t.thickness;
  const double open_x = t.length - 2 * t.flange_width, open_y = t.width - 2 * t.flange_width;
  const double base = 10.0, extra = 5.0;
  {
    // Lower (female) mold: a block with the pocket cut out; its rim filleted.
    gmsh::model::add("lower");
    const double bx = open_x - 2 * hf * tn, by = open_y - 2 * hf * tn;
    const int pocket = pocket_solid(bx, by, t.corner_radius, 0.0, hf + extra, tn, t.bottom_fillet);
    const int block = gmsh::model::occ::addBox(-t.length / 2, -t.width / 2, -base, t.length, t.width, hf + base);
    gmsh::vectorpair res;
    std::vector<gmsh::vectorpair> map;
    gmsh::model::occ::cut({{3, block}}, {{3, pocket}}, res, map);
    int vol = res.at(0).second;
    vol = fillet_rim(vol, hf, t.length / 2 - 1e-3, t.width / 2 - 1e-3, t.flange_fillet);
    const auto cut = clip_to_symmetry(vol, t);
    out.lower = working_surface(t.length, t.width, -base, t.mesh_size, +1.0, t.curvature_segments,
                                smallest_radius({t.corner_radius, t.bottom_fillet, t.flange_fillet}), cut);
    gmsh::model::remove();
  }
  {
    // Upper (male) mold: the inner surface, offset by the thickness: pocket shrunk by
    // thickness / cos(draft) in plan, bottom raised by the thickness, inner fillets adjusted.
    gmsh::model::add("upper");
    const double d = t.thickness / std::cos(t.draft_angle * DEG);
    const double z0 = t.thickness;
    const double bx = open_x - 2 * hf * tn + 2 * z0 * tn - 2 * d, by = open_y - 2 * hf * tn + 2 * z0 * tn - 2 * d;
    const double r0 = t.corner_radius + z0 * tn - d;
    const int punch = pocket_solid(bx, by, r0, z0, t.depth + extra, tn, t.bottom_fillet - t.thickness);
    const int plate = gmsh::model::occ::addBox(-t.length / 2, -t.width / 2, t.depth, t.length, t.width, base);
    gmsh::vectorpair res;
    std::vector<gmsh::vectorpair> map;
    gmsh::model::occ::fuse({{3, plate}}, {{3, punch}}, res, map);
    int vol = res.at(0).second;
    vol = fillet_rim(vol, t.depth, t.length / 2 - 1e-3, t.width / 2 - 1e-3, t.flange_fillet + t.thickness);
    const auto cut = clip_to_symmetry(vol, t);
    out.upper = working_surface(t.length, t.width, t.depth + base, t.mesh_size, -1.0, t.curvature_segments,
                                smallest_radius({r0, t.bottom_fillet - t.thickness, t.flange_fillet + t.thickness}), cut);
    gmsh::model::remove();
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

namespace {
/// True when the polygon's vertex set is its own mirror image across the axis-k coordinate
/// plane (k = 0: x = 0, k = 1: y = 0), to 1e-9 of its size.
bool mirror_symmetric(const std::vector<std::array<double, 2>>& p, int k) {
  double size = 0.0;
  for (const auto& q : p) size = std::max({size, std::abs(q[0]), std::abs(q[1])});
  for (const auto& q : p) {
    bool found = false;
    for (const auto& r : p)
      found = found || (std::abs(r[k] + q[k]) <= 1e-9 * size && std::abs(r[1 - k] - q[1 - k]) <= 1e-9 * size);
    if (!found) return false;
  }
  return true;
}
/// The part of a polygon with coordinate k >= 0 (Sutherland-Hodgman), counter-clockwise kept.
std::vector<std::array<double, 2>> clip_half_plane(const std::vector<std::array<double, 2>>& p, int k) {
  std::vector<std::array<double, 2>> out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& a = p[i];
    const auto& b = p[(i + 1) % p.size()];
    const bool ina = a[k] >= 0.0, inb = b[k] >= 0.0;
    if (ina) out.push_back(a);
    if (ina != inb) {
      const double t = a[k] / (a[k] - b[k]);
      std::array<double, 2> c{a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])};
      c[k] = 0.0;
      out.push_back(c);
    }
  }
  // Drop repeated points (a vertex on the cut line).
  std::vector<std::array<double, 2>> u;
  for (const auto& q : out)
    if (u.empty() || std::hypot(q[0] - u.back()[0], q[1] - u.back()[1]) > 1e-9) u.push_back(q);
  while (u.size() > 1 && std::hypot(u.front()[0] - u.back()[0], u.front()[1] - u.back()[1]) <= 1e-9) u.pop_back();
  return u;
}
}  // namespace

Mesh make_charge_mesh(const std::vector<ChargeSpec>& charges, const std::vector<LayerSpec>& stack, double z0,
                      Symmetry symmetry) {
  if (charges.empty()) throw std::invalid_argument("[[charges]]: at least one charge is needed");
  if (stack.empty()) throw std::invalid_argument("[[layers]]: the charge needs a laminate stack");
  double total = 0.0;
  std::vector<int> nel;
  std::vector<double> heights;
  for (const auto& l : stack) total += l.thickness;
  double acc = 0.0;
  for (const auto& l : stack) {
    acc += l.thickness;
    nel.push_back(l.divisions);
    heights.push_back(acc / total);
  }
  GmshSession session;
  gmsh::model::add("charge");
  gmsh::option::setNumber("Mesh.RecombineAll", 1);
  gmsh::option::setNumber("Mesh.Algorithm", 6);  // Frontal-Delaunay; 8 (quads) crashes in gmsh 4.8 here
  std::vector<int> surfaces;
  double hmin = 1e300;
  for (std::size_t i = 0; i < charges.size(); ++i) {
    ChargeSpec c = charges[i];
    if (c.shape == "rectangle" && c.corner_chamfer > 0.0) {
      // A chamfered rectangle is the octagon of its corners cut by corner_chamfer along both
      // edges, centred and rotated like the rectangle, meshed as a polygon.
      const double a = 0.5 * c.length, b = 0.5 * c.width, k = c.corner_chamfer;
      if (!(k < std::min(a, b)))
        throw std::invalid_argument(fmt::format("charges[{}].corner_chamfer = {} mm: admissible range [0, {}) (half the shorter side)",
                                                i, k, std::min(a, b)));
      const double r = c.rotation * DEG, cr = std::cos(r), sr = std::sin(r);
      const double loc[8][2] = {{a, -b + k}, {a, b - k}, {a - k, b}, {-a + k, b}, {-a, b - k}, {-a, -b + k}, {-a + k, -b}, {a - k, -b}};
      c.points.clear();
      for (const auto& p : loc)
        c.points.push_back({c.center[0] + cr * p[0] - sr * p[1], c.center[1] + sr * p[0] + cr * p[1]});
      c.shape = "polygon";
    }
    if (!(c.mesh_size > 0)) throw std::invalid_argument(fmt::format("charges[{}].mesh_size = {} must be > 0", i, c.mesh_size));
    hmin = std::min(hmin, c.mesh_size);
    if (c.shape == "rectangle") {
      if (!(c.length > 0 && c.width > 0))
        throw std::invalid_argument(fmt::format("charges[{}]: length = {} and width = {} must be > 0", i, c.length, c.width));
      double x0 = c.center[0] - c.length / 2, y0 = c.center[1] - c.width / 2, lx = c.length, ly = c.width;
      const bool sym = std::abs(c.center[0]) < 1e-9 && std::abs(c.center[1]) < 1e-9 &&
                       (std::abs(std::remainder(c.rotation, 180.0)) < 1e-9 || std::abs(std::remainder(c.rotation, 180.0) - 90.0) < 1e-9 ||
                        std::abs(std::remainder(c.rotation, 180.0) + 90.0) < 1e-9);
      if (symmetry != Symmetry::none && !sym)
        throw std::invalid_argument(fmt::format(
            "charges[{}]: a symmetric model (symmetry = half/quarter) needs charges centred at the origin and rotated by 0 or 90 deg", i));
      double rot = c.rotation;
      if (symmetry != Symmetry::none && std::abs(std::remainder(rot, 180.0)) > 1e-9) {
        std::swap(lx, ly);  // a 90-degree rotation of a centred rectangle
        x0 = -lx / 2;
        y0 = -ly / 2;
        rot = 0.0;
      }
      if (symmetry == Symmetry::half) {
        y0 = 0.0;
        ly /= 2;
      } else if (symmetry == Symmetry::quarter) {
        x0 = y0 = 0.0;
        lx /= 2;
        ly /= 2;
      }
      const int s = gmsh::model::occ::addRectangle(x0, y0, z0, lx, ly);
      if (std::abs(rot) > 0.0) gmsh::model::occ::rotate({{2, s}}, c.center[0], c.center[1], z0, 0, 0, 1, rot * DEG);
      gmsh::model::occ::synchronize();
      gmsh::vectorpair b;
      gmsh::model::getBoundary({{2, s}}, b, false, false, false);
      // Transfinite: structured in plane; the curves alternate along x and y (addRectangle).
      for (std::size_t k = 0; k < b.size(); ++k) {
        const double len = (k % 2 == 0) ? lx : ly;
        gmsh::model::mesh::setTransfiniteCurve(std::abs(b[k].second), std::max(2, static_cast<int>(std::lround(len / c.mesh_size)) + 1));
      }
      gmsh::model::mesh::setTransfiniteSurface(s);
      gmsh::model::mesh::setRecombine(2, s);
      surfaces.push_back(s);
    } else if (c.shape == "polygon") {
      if (c.points.size() < 3) throw std::invalid_argument(fmt::format("charges[{}].points: a polygon needs at least 3 points", i));
      std::vector<std::array<double, 2>> poly = c.points;
      if (symmetry != Symmetry::none) {
        // A symmetric model meshes the part of a mirror-symmetric polygon in y >= 0 (and x >= 0).
        if (!mirror_symmetric(poly, 1) || (symmetry == Symmetry::quarter && !mirror_symmetric(poly, 0)))
          throw std::invalid_argument(fmt::format(
              "charges[{}].points: a symmetric model (symmetry = {}) needs a polygon symmetric about {}", i,
              symmetry == Symmetry::half ? "half" : "quarter", symmetry == Symmetry::half ? "y = 0" : "x = 0 and y = 0"));
        poly = clip_half_plane(poly, 1);
        if (symmetry == Symmetry::quarter) poly = clip_half_plane(poly, 0);
        if (poly.size() < 3) throw std::invalid_argument(fmt::format("charges[{}].points: nothing of the polygon lies in the symmetric part", i));
      }
      std::vector<int> pts, lines;
      for (const auto& p : poly) pts.push_back(gmsh::model::occ::addPoint(p[0], p[1], z0, c.mesh_size));
      for (std::size_t k = 0; k < pts.size(); ++k) lines.push_back(gmsh::model::occ::addLine(pts[k], pts[(k + 1) % pts.size()]));
      const int loop = gmsh::model::occ::addCurveLoop(lines);
      const int s = gmsh::model::occ::addPlaneSurface({loop});
      gmsh::model::occ::synchronize();
      gmsh::model::mesh::setRecombine(2, s);
      surfaces.push_back(s);
    } else {
      throw std::invalid_argument(fmt::format("charges[{}].shape = \"{}\": one of \"rectangle\", \"polygon\"", i, c.shape));
    }
  }
  gmsh::model::occ::synchronize();
  gmsh::option::setNumber("Mesh.MeshSizeMax", hmin);
  bool polygons = false;
  for (const auto& c : charges) polygons |= c.shape == "polygon";
  if (polygons) gmsh::option::setNumber("Mesh.RecombinationAlgorithm", 3);  // blossom full-quad: all hexahedra
  gmsh::vectorpair base;
  for (int s : surfaces) base.emplace_back(2, s);
  gmsh::vectorpair ext;
  gmsh::model::occ::extrude(base, 0, 0, total, ext, nel, heights, true);
  gmsh::model::occ::synchronize();
  gmsh::model::mesh::generate(3);
  std::vector<std::size_t> tags;
  std::vector<double> coord, param;
  gmsh::model::mesh::getNodes(tags, coord, param, -1, -1, false, false);
  std::vector<std::size_t> et, en;
  gmsh::model::mesh::getElementsByType(5, et, en, -1);
  if (en.empty()) throw std::runtime_error("gmsh produced no hexahedra for the charge");
  std::vector<int> other;
  for (int type : {6, 7, 4}) {  // prisms, pyramids, tetrahedra: not allowed
    std::vector<std::size_t> a, b;
    gmsh::model::mesh::getElementsByType(type, a, b, -1);
    if (!a.empty()) throw std::runtime_error(fmt::format("gmsh produced {} non-hexahedral elements (type {}) for the charge", a.size(), type));
  }
  std::map<std::size_t, std::int32_t> id;
  Mesh m;
  std::map<std::size_t, std::size_t> pos;
  for (std::size_t i = 0; i < tags.size(); ++i) pos[tags[i]] = i;
  const auto node = [&](std::size_t tag) {
    auto it = id.find(tag);
    if (it != id.end()) return it->second;
    const std::size_t p = pos.at(tag);
    const auto n = static_cast<std::int32_t>(m.x.size());
    m.x.push_back(coord[3 * p]);
    m.y.push_back(coord[3 * p + 1]);
    m.z.push_back(coord[3 * p + 2]);
    id.emplace(tag, n);
    return n;
  };
  std::vector<double> bounds{0.0};
  for (const auto& l : stack) bounds.push_back(bounds.back() + l.thickness);
  for (std::size_t e = 0; e < en.size() / 8; ++e) {
    double zc = 0.0;
    for (int a = 0; a < 8; ++a) {
      const std::int32_t n = node(en[8 * e + a]);
      m.hex.push_back(n);
      zc += 0.125 * m.z[n];
    }
    int layer = 0;
    while (layer + 1 < static_cast<int>(stack.size()) && zc - z0 > bounds[layer + 1]) ++layer;
    m.layer.push_back(layer);
  }
  const double tol = 1e-6 * hmin;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const auto n = static_cast<std::int32_t>(i);
    if (symmetry == Symmetry::quarter && std::abs(m.x[i]) < tol) m.node_sets["x0"].push_back(n);
    if (symmetry != Symmetry::none && std::abs(m.y[i]) < tol) m.node_sets["y0"].push_back(n);
    if (std::abs(m.z[i] - z0) < tol) m.node_sets["bottom"].push_back(n);
    if (std::abs(m.z[i] - z0 - total) < tol) m.node_sets["top"].push_back(n);
    m.node_sets["all"].push_back(n);
  }
  return m;
}

void write_msh(const Mesh& mesh, const std::string& path) {
  GmshSession session;
  gmsh::model::add("mesh");
  const int tag = gmsh::model::addDiscreteEntity(3);
  std::vector<std::size_t> ntags(mesh.n_nodes());
  std::vector<double> coord(3 * mesh.n_nodes());
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    ntags[i] = i + 1;
    coord[3 * i] = mesh.x[i];
    coord[3 * i + 1] = mesh.y[i];
    coord[3 * i + 2] = mesh.z[i];
  }
  gmsh::model::mesh::addNodes(3, tag, ntags, coord);
  std::vector<std::size_t> etags(mesh.n_elements()), enodes(mesh.hex.size());
  for (std::size_t e = 0; e < mesh.n_elements(); ++e) etags[e] = e + 1;
  for (std::size_t k = 0; k < mesh.hex.size(); ++k) enodes[k] = static_cast<std::size_t>(mesh.hex[k]) + 1;
  gmsh::model::mesh::addElementsByType(tag, 5, etags, enodes);
  gmsh::write(path);
}

void write_surface_msh(const TriangleSurface& s, const std::string& path) {
  GmshSession session;
  gmsh::model::add("surface");
  const int tag = gmsh::model::addDiscreteEntity(2);
  std::vector<std::size_t> ntags(s.vertices.size());
  std::vector<double> coord;
  for (std::size_t i = 0; i < s.vertices.size(); ++i) {
    ntags[i] = i + 1;
    coord.insert(coord.end(), s.vertices[i].begin(), s.vertices[i].end());
  }
  gmsh::model::mesh::addNodes(2, tag, ntags, coord);
  std::vector<std::size_t> etags(s.triangles.size()), enodes;
  for (std::size_t k = 0; k < s.triangles.size(); ++k) {
    etags[k] = k + 1;
    for (int a = 0; a < 3; ++a) enodes.push_back(static_cast<std::size_t>(s.triangles[k][a]) + 1);
  }
  gmsh::model::mesh::addElementsByType(tag, 2, etags, enodes);
  gmsh::write(path);
}

}  // namespace lamiflow::geometry
