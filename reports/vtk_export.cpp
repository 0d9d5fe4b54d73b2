#include "reports/vtk_export.hpp"

#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkIntArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>

namespace lamiflow::reports {
namespace fs = std::filesystem;
namespace {

/// A double array over `values` (copied: the writer may run after the frame is gone).
vtkSmartPointer<vtkDoubleArray> array(const char* name, const std::vector<double>& values, int components) {
  auto a = vtkSmartPointer<vtkDoubleArray>::New();
  a->SetName(name);
  a->SetNumberOfComponents(components);
  a->SetNumberOfTuples(static_cast<vtkIdType>(values.size() / components));
  std::copy(values.begin(), values.end(), a->GetPointer(0));
  return a;
}

template <class Writer>
void configure(Writer* w) {
  w->SetDataModeToAppended();
  w->EncodeAppendedDataOff();
  w->SetCompressorTypeToLZ4();
  w->SetHeaderTypeToUInt64();
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    if (ch == '&') o += "&amp;";
    else if (ch == '<') o += "&lt;";
    else if (ch == '>') o += "&gt;";
    else if (ch == '"') o += "&quot;";
    else o += ch;
  }
  return o;
}

}  // namespace

void write_mesh_vtu(const std::string& path, std::span<const double> points, std::span<const std::int64_t> cells,
                    int nodes_per_cell, const std::vector<std::pair<std::string, std::vector<std::int32_t>>>& cell_arrays,
                    const std::vector<VtuRealArray>& real_arrays) {
  if (nodes_per_cell != 8 && nodes_per_cell != 3)
    throw std::invalid_argument(fmt::format("write_mesh_vtu({}): {} nodes per cell (8 or 3)", path, nodes_per_cell));
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(static_cast<vtkIdType>(points.size() / 3));
  for (std::size_t i = 0; i < points.size() / 3; ++i) pts->SetPoint(static_cast<vtkIdType>(i), points[3 * i], points[3 * i + 1], points[3 * i + 2]);
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->SetPoints(pts);
  const std::size_t nc = cells.size() / static_cast<std::size_t>(nodes_per_cell);
  grid->Allocate(static_cast<vtkIdType>(nc));
  std::vector<vtkIdType> ids(static_cast<std::size_t>(nodes_per_cell));
  for (std::size_t c = 0; c < nc; ++c) {
    for (int a = 0; a < nodes_per_cell; ++a) ids[a] = static_cast<vtkIdType>(cells[c * nodes_per_cell + a]);
    grid->InsertNextCell(nodes_per_cell == 8 ? VTK_HEXAHEDRON : VTK_TRIANGLE, nodes_per_cell, ids.data());
  }
  for (const auto& [name, values] : cell_arrays) {
    if (values.size() != nc) throw std::invalid_argument(fmt::format("write_mesh_vtu({}): array {} has {} values for {} cells", path, name, values.size(), nc));
    auto a = vtkSmartPointer<vtkIntArray>::New();
    a->SetName(name.c_str());
    a->SetNumberOfTuples(static_cast<vtkIdType>(nc));
    std::copy(values.begin(), values.end(), a->GetPointer(0));
    grid->GetCellData()->AddArray(a);
  }
  for (const VtuRealArray& r : real_arrays) {
    const std::size_t count = r.point ? points.size() / 3 : nc;
    if (r.components < 1 || r.values.size() != count * static_cast<std::size_t>(r.components))
      throw std::invalid_argument(fmt::format("write_mesh_vtu({}): array {} has {} values for {} {} of {} components", path, r.name,
                                              r.values.size(), count, r.point ? "points" : "cells", r.components));
    auto a = array(r.name.c_str(), r.values, r.components);
    if (r.point) grid->GetPointData()->AddArray(a);
    else grid->GetCellData()->AddArray(a);
  }
  auto w = vtkSmartPointer<vtkXMLUnstructuredGridWriter>::New();
  configure(w.Get());
  w->SetFileName(path.c_str());
  w->SetInputData(grid);
  if (w->Write() != 1) throw std::runtime_error(fmt::format("{}: the VTK writer failed", path));
}

struct VtkSeriesWriter::Impl {
  const RunContext& c;
  fs::path dir;
  vtkSmartPointer<vtkUnstructuredGrid> grid;
  vtkSmartPointer<vtkIntArray> material, layer;
  struct Entry {
    double time;
    int part;
    std::string name, file;
  };
  std::vector<Entry> entries;
  Impl(const RunContext& ctx, const std::string& run_dir) : c(ctx), dir(run_dir) {}
};

VtkSeriesWriter::VtkSeriesWriter(const RunContext& c, const std::string& run_dir) : m_impl(std::make_unique<Impl>(c, run_dir)) {
  Impl& m = *m_impl;
  fs::create_directories(m.dir / "vtk");
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  cells->AllocateExact(static_cast<vtkIdType>(c.n_elements()), static_cast<vtkIdType>(8 * c.n_elements()));
  for (std::size_t e = 0; e < c.n_elements(); ++e) {
    vtkIdType h[8];
    for (int a = 0; a < 8; ++a) h[a] = c.hexahedra[8 * e + a];
    cells->InsertNextCell(8, h);
  }
  m.grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  m.grid->SetCells(VTK_HEXAHEDRON, cells);
  m.material = vtkSmartPointer<vtkIntArray>::New();
  m.material->SetName("material");
  m.layer = vtkSmartPointer<vtkIntArray>::New();
  m.layer->SetName("layer");
  m.material->SetNumberOfValues(static_cast<vtkIdType>(c.n_elements()));
  m.layer->SetNumberOfValues(static_cast<vtkIdType>(c.n_elements()));
  for (std::size_t e = 0; e < c.n_elements(); ++e) {
    m.material->SetValue(static_cast<vtkIdType>(e), c.material[e]);
    m.layer->SetValue(static_cast<vtkIdType>(e), c.layer[e]);
  }
}

VtkSeriesWriter::~VtkSeriesWriter() = default;

void VtkSeriesWriter::write_frame(const FrameData& f, const FrameMetrics& fm, const FillResult* fill) {
  Impl& m = *m_impl;
  const RunContext& c = m.c;
  const std::size_t n = c.n_nodes(), ne = c.n_elements();
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetData(array("positions", f.positions, 3));
  m.grid->SetPoints(pts);
  vtkPointData* pd = m.grid->GetPointData();
  vtkCellData* cd = m.grid->GetCellData();
  pd->Initialize();
  cd->Initialize();
  std::vector<double> disp(3 * n);
  for (std::size_t i = 0; i < 3 * n; ++i) disp[i] = f.positions[i] - c.reference[i];
  pd->AddArray(array("displacement", disp, 3));
  if (f.velocities.size() == 3 * n) pd->AddArray(array("velocity", f.velocities, 3));
  if (f.contact_pressure.size() == n) pd->AddArray(array("contact_pressure", f.contact_pressure, 1));
  std::vector<double> per_node(n);
  for (std::size_t i = 0; i < n; ++i) per_node[i] = fm.thickness[c.topo.node_column[i]];
  pd->AddArray(array("thickness", per_node, 1));
  for (std::size_t i = 0; i < n; ++i) per_node[i] = fm.wrinkling[c.topo.node_column[i]];
  pd->AddArray(array("wrinkling", per_node, 1));
  static const char* A_NAMES[6] = {"A11", "A22", "A33", "A12", "A13", "A23"};
  static const char* S_NAMES[6] = {"xx", "yy", "zz", "xy", "xz", "yz"};
  if (f.orientation.size() == 6 * ne) {
    auto a = array("orientation", f.orientation, 6);
    for (int k = 0; k < 6; ++k) a->SetComponentName(k, A_NAMES[k]);
    cd->AddArray(a);
  }
  if (f.stress.size() == 6 * ne) {
    auto a = array("stress", f.stress, 6);
    for (int k = 0; k < 6; ++k) a->SetComponentName(k, S_NAMES[k]);
    cd->AddArray(a);
  }
  if (f.pressure.size() == ne) cd->AddArray(array("pressure", f.pressure, 1));
  if (f.jacobian.size() == ne) cd->AddArray(array("jacobian", f.jacobian, 1));
  if (f.viscosity.size() == ne) cd->AddArray(array("viscosity", f.viscosity, 1));
  if (fm.fibre.lambda1.size() == ne) {
    std::vector<double> v(3 * ne);
    for (std::size_t e = 0; e < ne; ++e)
      for (int d = 0; d < 3; ++d) v[3 * e + d] = fm.fibre.lambda1[e] * fm.fibre.direction[3 * e + d];
    cd->AddArray(array("fibre_direction", v, 3));
    cd->AddArray(array("fibre_lambda1", fm.fibre.lambda1, 1));
  }
  cd->AddArray(m.material);
  cd->AddArray(m.layer);
  cd->AddArray(array("scaled_jacobian", fm.scaled_jacobian, 1));
  if (fm.shear_angle.size() == ne) cd->AddArray(array("wft_shear_angle", fm.shear_angle, 1));
  const std::string charge = fmt::format("charge_{:06d}.vtu", f.index);
  {
    auto w = vtkSmartPointer<vtkXMLUnstructuredGridWriter>::New();
    configure(w.GetPointer());
    w->SetInputData(m.grid);
    w->SetFileName((m.dir / "vtk" / charge).string().c_str());
    if (!w->Write()) throw std::runtime_error("cannot write " + (m.dir / "vtk" / charge).string());
  }
  m.entries.push_back({f.time, 0, "charge", "vtk/" + charge});
  for (std::size_t k = 0; k < c.tools.size(); ++k) {
    const auto& v0 = c.tool_vertices[k];
    const auto& tri = c.tool_triangles[k];
    std::vector<double> v(v0);
    if (f.tool_offsets.size() >= 3 * c.tools.size())
      for (std::size_t i = 0; i < v.size() / 3; ++i)
        for (int d = 0; d < 3; ++d) v[3 * i + d] += f.tool_offsets[3 * k + d];
    auto tp = vtkSmartPointer<vtkPoints>::New();
    tp->SetData(array("positions", v, 3));
    auto cells = vtkSmartPointer<vtkCellArray>::New();
    for (std::size_t t = 0; t < tri.size() / 3; ++t) {
      const vtkIdType q[3] = {tri[3 * t], tri[3 * t + 1], tri[3 * t + 2]};
      cells->InsertNextCell(3, q);
    }
    auto poly = vtkSmartPointer<vtkPolyData>::New();
    poly->SetPoints(tp);
    poly->SetPolys(cells);
    if (fill && static_cast<int>(k) == c.lower_tool && fill->triangle_covered.size() == tri.size() / 3)
      poly->GetCellData()->AddArray(array("covered", fill->triangle_covered, 1));
    const std::string file = fmt::format("{}_{:06d}.vtp", c.tools[k], f.index);
    auto w = vtkSmartPointer<vtkXMLPolyDataWriter>::New();
    configure(w.GetPointer());
    w->SetInputData(poly);
    w->SetFileName((m.dir / "vtk" / file).string().c_str());
    if (!w->Write()) throw std::runtime_error("cannot write " + (m.dir / "vtk" / file).string());
    m.entries.push_back({f.time, static_cast<int>(k) + 1, c.tools[k], "vtk/" + file});
  }
}

void VtkSeriesWriter::finish() {
  Impl& m = *m_impl;
  std::ofstream out(m.dir / "results.pvd");
  out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\" "
         "header_type=\"UInt64\">\n  <Collection>\n";
  for (const auto& e : m.entries)
    out << fmt::format("    <DataSet timestep=\"{:.17g}\" group=\"\" part=\"{}\" name=\"{}\" file=\"{}\"/>\n", e.time, e.part,
                       xml_escape(e.name), xml_escape(e.file));
  out << "  </Collection>\n</VTKFile>\n";
  if (!out) throw std::runtime_error("cannot write " + (m.dir / "results.pvd").string());
}

}  // namespace lamiflow::reports
