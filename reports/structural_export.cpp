/// \file structural_export.cpp
/// `lamiflow export`: material axes, stiffness cards and the writers (structural_export.hpp).
#include "reports/structural_export.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <fmt/format.h>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkIntArray.h>
#include <vtkPoints.h>
#include <vtkSmartPointer.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "core/materials/orientation/orientation.hpp"
#include "reports/file_io.hpp"
#include "reports/metrics.hpp"
#include "reports/results_file.hpp"

namespace lamiflow::reports {
namespace fs = std::filesystem;
namespace {

constexpr double DEG = 180.0 / M_PI;

void check_format(const std::string& format) {
  if (format != "abaqus" && format != "vtk" && format != "lsdyna")
    throw std::invalid_argument(fmt::format("export: --format {} is not one of abaqus, vtk, lsdyna", format));
}

using Part = FormedPart;

double frob(const stiffness::Matrix6& a) {
  double s = 0;
  for (double v : a) s += v * v;
  return std::sqrt(s);
}

/// Deformation gradient at the centroid: J(x) J(X)^-1 with the trilinear parametric Jacobians.
Eigen::Matrix3d centroid_F(const std::vector<double>& X, const std::vector<double>& x, const std::int64_t* h) {
  static constexpr int S[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                                  {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
  Eigen::Matrix3d j0 = Eigen::Matrix3d::Zero(), j = Eigen::Matrix3d::Zero();
  for (int a = 0; a < 8; ++a)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        j0(r, c) += X[3 * h[a] + r] * S[a][c] * 0.125;
        j(r, c) += x[3 * h[a] + r] * S[a][c] * 0.125;
      }
  return j * j0.inverse();
}

/// Global stiffness of element e: the card's local matrix rotated from the element's axes.
stiffness::Matrix6 global_stiffness(const Part& p, std::size_t e) {
  // rotate_to_axes(C, R) gives C in the frame of R's columns; the local -> global map is the
  // transpose: R^T has the global basis in local coordinates as its columns.
  double RT[3][3];
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) RT[i][k] = p.axes[9 * e + 3 * i + k];  // RT[i][k] = axis i, component k
  return stiffness::rotate_to_axes(p.card_local[p.card[e]], RT);
}

Part build_part(const ResultsReader& r, const RunContext& c, const StructuralExportOptions& o, int frame) {
  const FrameData f = read_frame(r, c, frame, false);
  Part p;
  p.x = f.positions;
  p.hex = c.hexahedra;
  p.layer = c.layer;
  p.material = c.material;
  p.material_names = c.material_names;
  p.material_types = c.material_types;
  for (double t : column_thickness(c.topo, p.x)) p.max_thickness = std::max(p.max_thickness, t);
  p.min_height = std::numeric_limits<double>::infinity();
  for (std::size_t e = 0; e < c.n_elements(); ++e) {
    double d[3] = {0, 0, 0};
    for (int a = 0; a < 4; ++a)
      for (int k = 0; k < 3; ++k)
        d[k] += 0.25 * (p.x[3 * p.hex[8 * e + HEX_FACES[c.topo.top_face[e]][a]] + k] - p.x[3 * p.hex[8 * e + HEX_FACES[c.topo.bottom_face[e]][a]] + k]);
    p.min_height = std::min(p.min_height, std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
  }
  const std::size_t m = c.n_elements();
  // Layer sets: L<i>_<material> from the case's [[layers]]; a case without them has one layer per material.
  std::int32_t n_layers = 0;
  for (std::int32_t l : c.layer) n_layers = std::max(n_layers, l + 1);
  for (std::int32_t i = 0; i < n_layers; ++i) {
    std::string mat;
    if (static_cast<std::size_t>(i) < c.info.layers.size()) mat = c.info.layers[i].material;
    else
      for (std::size_t e = 0; e < c.layer.size(); ++e)
        if (c.layer[e] == i) { mat = c.material_names[c.material[e]]; break; }
    p.layer_names.push_back(abaqus_safe_name(fmt::format("L{}_{}", i, mat)));
  }
  p.axes.assign(9 * m, 0.0);
  p.card.assign(m, -1);
  p.shear_angle.assign(m, NaN);
  p.orientation.assign(6 * m, NaN);
  p.rel_error.assign(m, 0.0);
  p.E1.assign(m, NaN);
  // One pass per material name: the solver keeps a material id per layer, so one case
  // material (the LFT above and below the fabric) can have several ids; they share their
  // properties, their elements are grouped together and their cards have one set of names.
  std::vector<std::string> names;
  for (const std::string& n : c.material_names)
    if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
  for (const std::string& name : names) {
    std::vector<std::size_t> elems;
    std::string type;
    for (std::size_t e = 0; e < m; ++e)
      if (c.material_names[c.material[e]] == name) {
        elems.push_back(e);
        type = c.material_types[c.material[e]];
      }
    if (elems.empty()) continue;
    if (type == "orthotropic") {
      // Woven layer: warp and weft carried by F (metrics.hpp wft_shear_angle).
      stiffness::Matrix6 C = stiffness_global(OrthotropicParams{o.wft.E1, o.wft.E2, o.wft.E3, o.wft.nu12, o.wft.nu13, o.wft.nu23,
                                                                  o.wft.G12, o.wft.G13, o.wft.G23});
      const int card = static_cast<int>(p.card_local.size());
      p.card_local.push_back(C);
      p.card_density.push_back(material_density(c, c.material[elems[0]]));
      p.card_names.push_back(abaqus_safe_name("M_" + name));
      const double E1 = stiffness::engineering_constants(C).E1;
      for (std::size_t e : elems) {
        p.E1[e] = E1;
        const Eigen::Matrix3d F = centroid_F(c.reference, p.x, &p.hex[8 * e]);
        const double th = c.warp_angle[e] / DEG;
        const Eigen::Vector3d a = F * Eigen::Vector3d(std::cos(th), std::sin(th), 0.0);
        const Eigen::Vector3d b = F * Eigen::Vector3d(-std::sin(th), std::cos(th), 0.0);
        const Eigen::Vector3d e1 = a.normalized(), e3 = a.cross(b).normalized(), e2 = e3.cross(e1);
        for (int k = 0; k < 3; ++k) p.axes[9 * e + k] = e1[k], p.axes[9 * e + 3 + k] = e2[k], p.axes[9 * e + 6 + k] = e3[k];
        p.shear_angle[e] = std::asin(std::clamp(a.dot(b) / (a.norm() * b.norm()), -1.0, 1.0)) * DEG;
        p.card[e] = card;
      }
      continue;
    }
    const auto it = o.lft.find(name);
    if (it == o.lft.end())
      throw std::invalid_argument(fmt::format("export: no fibre and matrix properties for the LFT material '{}'", name));
    const LftMaterialSpec& spec = it->second;
    // Principal axes and eigenvalues of A per element.
    std::vector<double> pts(2 * elems.size());
    for (std::size_t q = 0; q < elems.size(); ++q) {
      const std::size_t e = elems[q];
      const double* a = &f.orientation[6 * e];
      double l[3];
      orientation_axes(a, &p.axes[9 * e], l);
      for (int k = 0; k < 6; ++k) p.orientation[6 * e + k] = a[k];
      pts[2 * q] = l[0];
      pts[2 * q + 1] = l[1];
    }
    std::vector<int> card;
    std::vector<double> rel_error, E1;
    append_lft_cards(pts, spec, o.model, o.max_materials, abaqus_safe_name("M_" + name), material_density(c, c.material[elems[0]]), p.card_local,
                     p.card_names, p.card_density, card, rel_error, &E1);
    for (std::size_t q = 0; q < elems.size(); ++q) {
      const std::size_t e = elems[q];
      p.card[e] = card[q];
      p.rel_error[e] = rel_error[q];
      p.E1[e] = E1[q];
    }
  }
  return p;
}

void write_abaqus(const Part& p, const std::string& path, const std::string& heading) {
  std::ofstream out(path);
  if (!out) throw IoError(fmt::format("{}: cannot be written", path));
  const std::size_t n = p.x.size() / 3, m = p.hex.size() / 8;
  out << "*HEADING\n" << heading << "\n";
  out << "** lamiflow export: units mm, N, MPa; node and element ids = results.h5 index + 1\n";
  out << "*NODE, NSET=NALL\n";
  for (std::size_t i = 0; i < n; ++i) out << fmt::format("{}, {:.9g}, {:.9g}, {:.9g}\n", i + 1, p.x[3 * i], p.x[3 * i + 1], p.x[3 * i + 2]);
  out << "*ELEMENT, TYPE=C3D8I, ELSET=EALL\n";
  for (std::size_t e = 0; e < m; ++e) {
    out << e + 1;
    for (int a = 0; a < 8; ++a) out << ", " << p.hex[8 * e + a] + 1;
    out << "\n";
  }
  out << abaqus_bbox_nsets(p.x);
  auto elset = [&](const std::string& name, auto pred) {
    out << "*ELSET, ELSET=" << name << "\n";
    int k = 0;
    for (std::size_t e = 0; e < m; ++e)
      if (pred(e)) out << e + 1 << (++k % 16 ? ", " : "\n");
    if (k % 16) out << "\n";
  };
  for (std::size_t l = 0; l < p.layer_names.size(); ++l) elset(p.layer_names[l], [&](std::size_t e) { return p.layer[e] == static_cast<int>(l); });
  for (std::size_t k = 0; k < p.card_names.size(); ++k) {
    out << "*MATERIAL, NAME=" << p.card_names[k] << "\n*ELASTIC, TYPE=ANISO\n" << abaqus_aniso_lines(p.card_local[k])
        << fmt::format("*DENSITY\n{:.6g}\n", p.card_density[k]);
  }
  // One orientation and one section per element: the axes vary element by element.
  for (std::size_t e = 0; e < m; ++e) {
    const double* a = &p.axes[9 * e];
    out << fmt::format("*ELSET, ELSET=E{}\n{}\n*ORIENTATION, NAME=O{}, SYSTEM=RECTANGULAR\n{:.12g}, {:.12g}, {:.12g}, {:.12g}, {:.12g}, {:.12g}\n",
                       e + 1, e + 1, e + 1, a[0], a[1], a[2], a[3], a[4], a[5]);
    out << fmt::format("*SOLID SECTION, ELSET=E{}, MATERIAL={}, ORIENTATION=O{}\n", e + 1, p.card_names[p.card[e]], e + 1);
  }
  out.close();
  if (!out) throw IoError(fmt::format("{}: the write failed", path));
}

/// A real in a 10-character field with as many significant digits as fit (LS-DYNA's fixed format).
std::string f10(double v) {
  for (int prec = 6; prec >= 1; --prec) {
    std::string s = fmt::format("{:.{}g}", v, prec);
    if (s.size() <= 10) return fmt::format("{:>10}", s);
  }
  return fmt::format("{:>10}", fmt::format("{:.1e}", v));
}

void write_lsdyna(const Part& p, const std::string& path, const std::string& heading) {
  // LS-DYNA keyword format (LS-DYNA Keyword User's Manual, Vol. I/II): *MAT_ANISOTROPIC_ELASTIC
  // (*MAT_002) takes C_ij in its own Voigt order 11, 22, 33, 12, 23, 31; AOPT = 0 with
  // *ELEMENT_SOLID_ORTHO's vectors a (axis 1) and d (in the 1-2 plane) per element.
  std::ofstream out(path);
  if (!out) throw IoError(fmt::format("{}: cannot be written", path));
  const std::size_t n = p.x.size() / 3, m = p.hex.size() / 8;
  out << "*KEYWORD\n*TITLE\n" << heading.substr(0, 80) << "\n";
  out << "$ lamiflow export: units mm, s, tonne, N, MPa; ids = results.h5 index + 1; part k+1 = card k\n";
  out << "*NODE\n";
  for (std::size_t i = 0; i < n; ++i) out << fmt::format("{:8d}{:16.8e}{:16.8e}{:16.8e}\n", i + 1, p.x[3 * i], p.x[3 * i + 1], p.x[3 * i + 2]);
  static constexpr int DYNA[6] = {0, 1, 2, 3, 5, 4};  // LS-DYNA index -> lamiflow Voigt index
  out << "*SECTION_SOLID\n$    secid    elform\n         1         1\n";
  for (std::size_t k = 0; k < p.card_names.size(); ++k) {
    const auto& C = p.card_local[k];
    auto c = [&](int i, int j) { return C[6 * DYNA[i - 1] + DYNA[j - 1]]; };
    out << fmt::format("*PART\n{}\n{:10d}{:10d}{:10d}\n", p.card_names[k], k + 1, 1, k + 1);
    out << "*MAT_ANISOTROPIC_ELASTIC\n";
    out << fmt::format("{:10d}{}{}{}{}{}{}{}\n", k + 1, f10(p.card_density[k]), f10(c(1, 1)), f10(c(1, 2)), f10(c(2, 2)), f10(c(1, 3)), f10(c(2, 3)), f10(c(3, 3)));
    out << fmt::format("{}{}{}{}{}{}{}{}\n", f10(c(1, 4)), f10(c(2, 4)), f10(c(3, 4)), f10(c(4, 4)), f10(c(1, 5)), f10(c(2, 5)), f10(c(3, 5)), f10(c(4, 5)));
    out << fmt::format("{}{}{}{}{}{}{}{:10.1f}\n", f10(c(5, 5)), f10(c(1, 6)), f10(c(2, 6)), f10(c(3, 6)), f10(c(4, 6)), f10(c(5, 6)), f10(c(6, 6)), 0.0);
    out << fmt::format("{:10.1f}{:10.1f}{:10.1f}{:10.1f}{:10.1f}{:10.1f}{:10.1f}\n", 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0);
    out << fmt::format("{:10.1f}{:10.1f}{:10.1f}{:10.1f}{:10.1f}{:10.1f}{:10.1f}{:10d}\n", 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0);
  }
  out << "*ELEMENT_SOLID_ORTHO\n";
  for (std::size_t e = 0; e < m; ++e) {
    out << fmt::format("{:8d}{:8d}", e + 1, p.card[e] + 1);
    for (int a = 0; a < 8; ++a) out << fmt::format("{:8d}", p.hex[8 * e + a] + 1);
    const double* a = &p.axes[9 * e];
    out << fmt::format("\n{:16.8e}{:16.8e}{:16.8e}\n{:16.8e}{:16.8e}{:16.8e}\n", a[0], a[1], a[2], a[3], a[4], a[5]);
  }
  out << "*END\n";
  out.close();
  if (!out) throw IoError(fmt::format("{}: the write failed", path));
}

void write_vtu(const Part& p, const std::string& path) {
  const std::size_t n = p.x.size() / 3, m = p.hex.size() / 8;
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(static_cast<vtkIdType>(n));
  for (std::size_t i = 0; i < n; ++i) pts->SetPoint(static_cast<vtkIdType>(i), p.x[3 * i], p.x[3 * i + 1], p.x[3 * i + 2]);
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->SetPoints(pts);
  grid->Allocate(static_cast<vtkIdType>(m));
  vtkIdType ids[8];
  for (std::size_t e = 0; e < m; ++e) {
    for (int a = 0; a < 8; ++a) ids[a] = static_cast<vtkIdType>(p.hex[8 * e + a]);
    grid->InsertNextCell(VTK_HEXAHEDRON, 8, ids);
  }
  auto add = [&](const char* name, int comps, auto get) {
    auto a = vtkSmartPointer<vtkDoubleArray>::New();
    a->SetName(name);
    a->SetNumberOfComponents(comps);
    a->SetNumberOfTuples(static_cast<vtkIdType>(m));
    for (std::size_t e = 0; e < m; ++e)
      for (int k = 0; k < comps; ++k) a->SetComponent(static_cast<vtkIdType>(e), k, get(e, k));
    grid->GetCellData()->AddArray(a);
  };
  std::vector<stiffness::Matrix6> Cg(m);
  std::vector<stiffness::Engineering> eng(m);
  for (std::size_t e = 0; e < m; ++e) {
    Cg[e] = global_stiffness(p, e);
    eng[e] = stiffness::engineering_constants(p.card_local[p.card[e]]);
  }
  add("stiffness", 36, [&](std::size_t e, int k) { return Cg[e][k]; });
  add("stiffness_local", 36, [&](std::size_t e, int k) { return p.card_local[p.card[e]][k]; });
  add("axis1", 3, [&](std::size_t e, int k) { return p.axes[9 * e + k]; });
  add("axis2", 3, [&](std::size_t e, int k) { return p.axes[9 * e + 3 + k]; });
  add("axis3", 3, [&](std::size_t e, int k) { return p.axes[9 * e + 6 + k]; });
  add("E1", 1, [&](std::size_t e, int) { return eng[e].E1; });
  add("E2", 1, [&](std::size_t e, int) { return eng[e].E2; });
  add("anisotropy", 1, [&](std::size_t e, int) { return eng[e].E1 / eng[e].E2; });
  add("orientation", 6, [&](std::size_t e, int k) { return p.orientation[6 * e + k]; });
  add("wft_shear_angle", 1, [&](std::size_t e, int) { return p.shear_angle[e]; });
  add("grouping_error", 1, [&](std::size_t e, int) { return p.rel_error[e]; });
  add("card", 1, [&](std::size_t e, int) { return static_cast<double>(p.card[e]); });
  add("layer", 1, [&](std::size_t e, int) { return static_cast<double>(p.layer[e]); });
  auto w = vtkSmartPointer<vtkXMLUnstructuredGridWriter>::New();
  w->SetFileName(path.c_str());
  w->SetInputData(grid);
  w->SetDataModeToAppended();
  if (w->Write() != 1) throw IoError(fmt::format("{}: the VTK writer failed", path));
}

}  // namespace

void orientation_axes(const double* a, double* axes, double (&l)[3]) {
  double v[3][3];
  orientation::eigen_sym(orientation::project_admissible({a[0], a[1], a[2], a[3], a[4], a[5]}), l, v);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) axes[3 * i + k] = v[k][i];
}

std::string abaqus_safe_name(std::string s) {
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_') ch = '_';
  return s;
}

void append_lft_cards(const std::vector<double>& pts, const LftMaterialSpec& spec, stiffness::Model model, long max_cards,
                      const std::string& prefix, double density, std::vector<stiffness::Matrix6>& card_local,
                      std::vector<std::string>& card_names, std::vector<double>& card_density, std::vector<int>& card,
                      std::vector<double>& rel_error, std::vector<double>* E1) {
  const auto stiffness_at = [&](double l1, double l2) {
    return stiffness::averaged_stiffness(spec.constituents, model, spec.closure, {l1, l2, 1.0 - l1 - l2, 0, 0, 0});
  };
  std::vector<double> centres;
  const std::vector<int> group = kmeans_2d(pts, static_cast<int>(max_cards), centres);
  const int first = static_cast<int>(card_local.size());
  for (std::size_t g = 0; g < centres.size() / 2; ++g) {
    card_local.push_back(stiffness_at(centres[2 * g], centres[2 * g + 1]));
    card_names.push_back(fmt::format("{}_{}", prefix, g));
    card_density.push_back(density);
  }
  const std::size_t n = pts.size() / 2;
  card.resize(n);
  rel_error.resize(n);
  if (E1) E1->resize(n);
  for (std::size_t q = 0; q < n; ++q) {
    card[q] = first + group[q];
    const stiffness::Matrix6 exact = stiffness_at(pts[2 * q], pts[2 * q + 1]);
    stiffness::Matrix6 d{};
    for (int k = 0; k < 36; ++k) d[k] = exact[k] - card_local[card[q]][k];
    rel_error[q] = frob(d) / frob(exact);
    if (E1) (*E1)[q] = stiffness::engineering_constants(exact).E1;
  }
}

std::string abaqus_bbox_nsets(const std::vector<double>& x, const std::vector<std::int64_t>& ids) {
  std::string out;
  const std::size_t n = x.size() / 3;
  double lo[3], hi[3];
  for (int d = 0; d < 3; ++d) lo[d] = std::numeric_limits<double>::infinity(), hi[d] = -lo[d];
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) lo[d] = std::min(lo[d], x[3 * i + d]), hi[d] = std::max(hi[d], x[3 * i + d]);
  const char* axis = "XYZ";
  for (int d = 0; d < 3; ++d)
    for (int side = 0; side < 2; ++side) {
      const double v = side ? hi[d] : lo[d], tol = 1e-6 * std::max(1.0, hi[d] - lo[d]);
      out += fmt::format("*NSET, NSET=N{}{}\n", axis[d], side ? "MAX" : "MIN");
      int k = 0;
      for (std::size_t i = 0; i < n; ++i)
        if (std::abs(x[3 * i + d] - v) <= tol) out += fmt::format("{}{}", ids.empty() ? static_cast<std::int64_t>(i + 1) : ids[i], ++k % 16 ? ", " : "\n");
      if (k % 16) out += "\n";
    }
  return out;
}

bool local_stiffness_maps(const RunContext& c, const std::vector<double>& orientation, std::vector<double>& E1,
                          std::vector<double>& ratio, std::string& why) {
  const auto& st = c.info.structure;
  auto num = [&](const std::string& k, double& v) {
    const auto it = st.find(k);
    if (it == st.end()) return false;
    try {
      v = std::stod(it->second);
    } catch (const std::exception&) {
      return false;
    }
    return true;
  };
  stiffness::Constituents k{};
  if (!num("lft.fibre_modulus", k.fibre_modulus) || !num("lft.fibre_poisson", k.fibre_poisson) ||
      !num("lft.matrix_modulus", k.matrix_modulus) || !num("lft.matrix_poisson", k.matrix_poisson) ||
      !num("lft.fibre_volume_fraction", k.fibre_volume_fraction) || !num("lft.aspect_ratio", k.aspect_ratio)) {
    why = "the case has no [structure.lft]";
    return false;
  }
  const std::size_t m = c.n_elements();
  E1.assign(m, NaN);
  ratio.assign(m, NaN);
  if (orientation.size() != 6 * m) {
    why = "the frame has no orientation";
    return false;
  }
  try {
    const stiffness::Model model = stiffness::parse_model(st.count("model") ? st.at("model") : "mori-tanaka");
    for (std::size_t mat = 0; mat < c.material_names.size(); ++mat) {
      if (c.material_types[mat] != "suspension") continue;
      stiffness::Constituents km = k;
      std::string closure = st.count("closure") ? st.at("closure") : "ibof";
      const auto it = c.info.materials.find(c.material_names[mat]);
      if (it != c.info.materials.end())
        for (const auto& [key, v] : it->second.params) {
          if (key == "aspect_ratio" && !(km.aspect_ratio > 0)) km.aspect_ratio = std::stod(v);
          if (key == "closure" && closure == "material") closure = v;
        }
      stiffness::validate(km, "structure.lft");
      const orientation::Closure cl = orientation::parse_closure(closure == "material" ? "quadratic" : closure);
      for (std::size_t e = 0; e < m; ++e) {
        if (static_cast<std::size_t>(c.material[e]) != mat) continue;
        const double* a = &orientation[6 * e];
        double l[3], v[3][3];
        orientation::eigen_sym(orientation::project_admissible({a[0], a[1], a[2], a[3], a[4], a[5]}), l, v);
        const stiffness::Engineering en = stiffness::engineering_constants(stiffness::averaged_stiffness(km, model, cl, {l[0], l[1], l[2], 0, 0, 0}));
        E1[e] = en.E1;
        ratio[e] = en.E1 / en.E2;
      }
    }
  } catch (const std::exception& ex) {
    why = ex.what();
    return false;
  }
  return true;
}

std::string abaqus_aniso_lines(const stiffness::Matrix6& C) {
  std::string s;
  int k = 0;
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i <= j; ++i) {
      s += fmt::format("{:.10g}", C[6 * i + j]);
      ++k;
      s += (k % 8 == 0 || k == 21) ? "\n" : ", ";
    }
  return s;
}

std::vector<int> kmeans_2d(const std::vector<double>& pts, int k, std::vector<double>& centres) {
  const std::size_t n = pts.size() / 2;
  std::vector<int> g(n, 0);
  centres.clear();
  if (n == 0) return g;
  k = std::max(1, std::min<int>(k, static_cast<int>(n)));
  auto d2 = [&](std::size_t i, const double* c) {
    const double dx = pts[2 * i] - c[0], dy = pts[2 * i + 1] - c[1];
    return dx * dx + dy * dy;
  };
  // Farthest-point start (Gonzalez 1985): the first point, then repeatedly the point farthest
  // from the centres chosen so far; stops early when all points coincide with a centre.
  std::vector<double> c{pts[0], pts[1]};
  std::vector<double> best(n);
  for (std::size_t i = 0; i < n; ++i) best[i] = d2(i, &c[0]);
  while (static_cast<int>(c.size() / 2) < k) {
    const std::size_t far = static_cast<std::size_t>(std::max_element(best.begin(), best.end()) - best.begin());
    if (best[far] <= 1e-24) break;
    c.push_back(pts[2 * far]);
    c.push_back(pts[2 * far + 1]);
    for (std::size_t i = 0; i < n; ++i) best[i] = std::min(best[i], d2(i, &c[c.size() - 2]));
  }
  const int kk = static_cast<int>(c.size() / 2);
  for (int it = 0; it < 100; ++it) {
    bool changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      int b = 0;
      double bd = d2(i, &c[0]);
      for (int q = 1; q < kk; ++q) {
        const double d = d2(i, &c[2 * q]);
        if (d < bd) bd = d, b = q;
      }
      if (b != g[i] || it == 0) changed |= b != g[i], g[i] = b;
    }
    std::vector<double> s(2 * kk, 0.0);
    std::vector<std::size_t> cnt(kk, 0);
    for (std::size_t i = 0; i < n; ++i) s[2 * g[i]] += pts[2 * i], s[2 * g[i] + 1] += pts[2 * i + 1], ++cnt[g[i]];
    for (int q = 0; q < kk; ++q)
      if (cnt[q]) c[2 * q] = s[2 * q] / cnt[q], c[2 * q + 1] = s[2 * q + 1] / cnt[q];
    if (!changed && it > 0) break;
  }
  // Drop empty groups, renumber.
  std::vector<std::size_t> cnt(kk, 0);
  for (int q : g) ++cnt[q];
  std::vector<int> map(kk, -1);
  for (int q = 0; q < kk; ++q)
    if (cnt[q]) {
      map[q] = static_cast<int>(centres.size() / 2);
      centres.push_back(c[2 * q]);
      centres.push_back(c[2 * q + 1]);
    }
  for (int& q : g) q = map[q];
  return g;
}

std::string StructuralExportSummary::text() const {
  return fmt::format(
      "export: frame {} (t = {:.6g} s), {} nodes, {} elements, {} material cards\n"
      "grouping error of the LFT stiffness (|C_e - C_card|_F / |C_e|_F): max {:.3e}, rms {:.3e}\n"
      "max |WFT shear angle| {:.2f} deg; smallest corner scaled Jacobian {:.3f}{}\n",
      frame, time, nodes, elements, cards, max_rel_error, rms_rel_error, max_shear_angle, min_quality,
      inverted ? fmt::format("\nwarning: {} elements have an inverted corner in this frame: a solver refuses them "
                             "(export an earlier frame with --frame, or form a sound part)", inverted)
               : std::string());
}

FormedPart read_formed_part(const ResultsReader& r, const RunContext& c, const std::string& file, const StructuralExportOptions& o) {
  if (o.max_materials < 1) throw std::invalid_argument(fmt::format("structure.max_materials = {} (admissible >= 1)", o.max_materials));
  const int nf = r.frame_count();
  if (nf == 0) throw std::invalid_argument(fmt::format("{} has no frames", file));
  const int k = o.frame < 0 ? nf - 1 : o.frame;
  if (k >= nf) throw std::invalid_argument(fmt::format("--frame {} is out of range: {} has frames 0..{}", o.frame, file, nf - 1));
  Part p = build_part(r, c, o, k);
  p.frame = k;
  p.time = r.frame_time(k);
  p.title = r.attribute("title");
  return p;
}

FormedPart read_formed_part(const std::string& run, const StructuralExportOptions& o) {
  const fs::path file = fs::is_directory(run) ? fs::path(run) / "results.h5" : fs::path(run);
  if (!fs::exists(file)) throw std::invalid_argument(fmt::format("{} does not exist", file.string()));
  const ResultsReader r(file.string());
  return read_formed_part(r, make_run_context(r), file.string(), o);
}

StructuralExportSummary export_structure(const std::string& run, const std::string& output, const StructuralExportOptions& o) {
  check_format(o.format);  // before the part is read
  return write_formed_part(read_formed_part(run, o), output, o.format);
}

StructuralExportSummary write_formed_part(const FormedPart& p, const std::string& output, const std::string& format) {
  check_format(format);
  StructuralExportSummary s;
  s.frame = p.frame;
  s.time = p.time;
  s.nodes = p.x.size() / 3;
  s.elements = p.hex.size() / 8;
  s.cards = p.card_local.size();
  double sum = 0;
  std::size_t nl = 0;
  for (std::size_t e = 0; e < s.elements; ++e) {
    if (std::isnan(p.shear_angle[e])) {
      s.max_rel_error = std::max(s.max_rel_error, p.rel_error[e]);
      sum += p.rel_error[e] * p.rel_error[e];
      ++nl;
    } else {
      s.max_shear_angle = std::max(s.max_shear_angle, std::abs(p.shear_angle[e]));
    }
  }
  s.rms_rel_error = nl ? std::sqrt(sum / nl) : 0.0;
  for (double q : scaled_jacobian(p.hex, p.x)) {
    s.min_quality = std::min(s.min_quality, q);
    s.inverted += q <= 0.0;
  }
  const std::string heading = fmt::format("{} (lamiflow export, frame {}, t = {:.6g} s)", p.title, p.frame, s.time);
  if (format == "abaqus") write_abaqus(p, output, heading);
  else if (format == "lsdyna") write_lsdyna(p, output, heading);
  else write_vtu(p, output);
  return s;
}

}  // namespace lamiflow::reports
