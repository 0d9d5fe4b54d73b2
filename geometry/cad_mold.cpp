#include "geometry/cad_mold.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "geometry/gmsh_util.hpp"

namespace lamiflow::geometry {

bool is_cad_file(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".step" || ext == ".stp" || ext == ".iges" || ext == ".igs";
}

TriangleSurface read_cad_surface(const std::string& path, double mesh_size, const std::array<double, 3>& towards) {
  if (!std::filesystem::is_regular_file(path)) throw std::invalid_argument(fmt::format("{}: no such CAD file", path));
  if (!(mesh_size >= 0.0)) throw std::invalid_argument(fmt::format("{}: mesh_size = {} must be >= 0 mm", path, mesh_size));
  GmshSession session;
  gmsh::model::add("cad_mold");
  gmsh::option::setNumber("Geometry.OCCSewFaces", 1);  // faces exported one by one share their edges again
  gmsh::vectorpair shapes;
  try {
    gmsh::model::occ::importShapes(path, shapes, false);
    gmsh::model::occ::synchronize();
  } catch (const std::exception& e) {
    throw std::invalid_argument(fmt::format("{}: cannot be read as STEP or IGES ({})", path, e.what()));
  } catch (const std::string& e) {  // gmsh 4.8's API throws its messages as std::string
    throw std::invalid_argument(fmt::format("{}: cannot be read as STEP or IGES ({})", path, e));
  } catch (...) {
    throw std::invalid_argument(fmt::format("{}: cannot be read as STEP or IGES", path));
  }
  gmsh::vectorpair faces;
  gmsh::model::getEntities(faces, 2);
  if (faces.empty()) throw std::invalid_argument(fmt::format("{}: the CAD file holds no surface", path));
  double x0, y0, z0, x1, y1, z1;
  gmsh::model::getBoundingBox(-1, -1, x0, y0, z0, x1, y1, z1);
  const double h = mesh_size > 0.0 ? mesh_size : std::hypot(x1 - x0, y1 - y0, z1 - z0) / 50.0;
  gmsh::option::setNumber("Mesh.MeshSizeMax", h);
  gmsh::option::setNumber("Mesh.MeshSizeMin", 0.2 * h);
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 12);  // resolve fillets
  try {
    gmsh::model::mesh::generate(2);
    gmsh::model::mesh::removeDuplicateNodes();
  } catch (const std::string& e) {
    throw std::invalid_argument(fmt::format("{}: gmsh could not triangulate its surfaces ({})", path, e));
  }
  std::vector<std::size_t> tags;
  std::vector<double> coord, param;
  gmsh::model::mesh::getNodes(tags, coord, param, -1, -1, false, false);
  std::map<std::size_t, std::size_t> position;
  for (std::size_t i = 0; i < tags.size(); ++i) position.emplace(tags[i], i);
  TriangleSurface s;
  std::map<std::size_t, std::int32_t> index;
  const auto vid = [&](std::size_t tag) {
    auto it = index.find(tag);
    if (it != index.end()) return it->second;
    const std::size_t p = position.at(tag);
    const auto id = static_cast<std::int32_t>(s.vertices.size());
    s.vertices.push_back({coord[3 * p], coord[3 * p + 1], coord[3 * p + 2]});
    index.emplace(tag, id);
    return id;
  };
  for (const auto& [d, t] : faces) {
    std::vector<std::size_t> et, en;
    gmsh::model::mesh::getElementsByType(2, et, en, t);
    for (std::size_t k = 0; k + 2 < en.size(); k += 3) s.triangles.push_back({vid(en[k]), vid(en[k + 1]), vid(en[k + 2])});
  }
  if (s.triangles.empty()) throw std::invalid_argument(fmt::format("{}: gmsh made no triangles from its surfaces", path));
  orient_consistently(s, towards);
  return s;
}

}  // namespace lamiflow::geometry
