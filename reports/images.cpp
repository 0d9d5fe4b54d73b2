#include "reports/images.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_set>

#include <fmt/format.h>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCleanPolyData.h>
#include <vtkClipPolyData.h>
#include <vtkCoordinate.h>
#include <vtkCutter.h>
#include <vtkDataSetSurfaceFilter.h>
#include <vtkDoubleArray.h>
#include <vtkFeatureEdges.h>
#include <vtkIntArray.h>
#include <vtkLookupTable.h>
#include <vtkMapper.h>
#include <vtkPNGWriter.h>
#include <vtkPlane.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty.h>
#include <vtkProperty2D.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkTableBasedClipDataSet.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnstructuredGrid.h>
#include <vtkWindowToImageFilter.h>

#include "reports/offscreen_gl.hpp"

namespace lamiflow::reports {
namespace {

using Vec3 = std::array<double, 3>;
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 normalized(Vec3 a) {
  const double n = std::sqrt(dot(a, a));
  if (n > 0)
    for (double& v : a) v /= n;
  return a;
}

/// Axis-aligned box.
struct Box {
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  void add(const double* p) {
    for (int d = 0; d < 3; ++d) lo[d] = std::min(lo[d], p[d]), hi[d] = std::max(hi[d], p[d]);
  }
  void add(const Box& b) {
    if (b.valid()) add(b.lo), add(b.hi);
  }
  bool valid() const { return lo[0] <= hi[0]; }
};

Box box_of(std::span<const double> x) {
  Box b;
  for (std::size_t i = 0; i + 2 < x.size(); i += 3) b.add(&x[i]);
  return b;
}

/// Lookup table interpolated in RGB between control colours.
vtkSmartPointer<vtkLookupTable> ramp(const std::vector<Vec3>& colours, double lo, double hi, int n = 256) {
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(n);
  lut->SetRange(lo, hi);
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / (n - 1) * (colours.size() - 1);
    const std::size_t k = std::min(static_cast<std::size_t>(s), colours.size() - 2);
    const double w = s - static_cast<double>(k);
    lut->SetTableValue(i, colours[k][0] * (1 - w) + colours[k + 1][0] * w, colours[k][1] * (1 - w) + colours[k + 1][1] * w,
                       colours[k][2] * (1 - w) + colours[k + 1][2] * w, 1.0);
  }
  lut->SetNanColor(0.85, 0.85, 0.85, 1.0);
  return lut;
}

vtkSmartPointer<vtkLookupTable> rainbow(double lo, double hi) {
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetHueRange(0.667, 0.0);  // blue (low) to red (high), as the seed's Fig. 11
  lut->SetRange(lo, hi);
  lut->SetNumberOfTableValues(256);
  lut->Build();
  return lut;
}

const std::vector<Vec3> VIRIDIS = {{0.267, 0.005, 0.329}, {0.229, 0.322, 0.546}, {0.128, 0.567, 0.551},
                                   {0.369, 0.789, 0.383}, {0.993, 0.906, 0.144}};
const std::vector<Vec3> COOL_WARM = {{0.230, 0.299, 0.754}, {0.552, 0.690, 0.996}, {0.865, 0.865, 0.865},
                                     {0.958, 0.604, 0.483}, {0.706, 0.016, 0.150}};
const std::vector<Vec3> REDS = {{0.93, 0.93, 0.93}, {0.99, 0.73, 0.63}, {0.98, 0.42, 0.29}, {0.65, 0.06, 0.08}};
const std::vector<Vec3> FILL = {{0.84, 0.30, 0.28}, {0.95, 0.80, 0.30}, {0.33, 0.68, 0.33}};

/// A robust symmetric or upper colour limit: the 99th percentile of |v| (singular corners
/// would otherwise wash the map out).
double percentile_abs(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return 0.0;
  for (double& x : v) x = std::abs(x);
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

vtkSmartPointer<vtkScalarBarActor> scalar_bar(vtkScalarsToColors* lut, const std::string& title, int font) {
  auto bar = vtkSmartPointer<vtkScalarBarActor>::New();
  bar->SetLookupTable(lut);
  bar->SetTitle(title.c_str());
  bar->SetNumberOfLabels(5);
  bar->SetLabelFormat("%-#6.3g");
  bar->SetPosition(0.86, 0.06);
  bar->SetWidth(0.12);
  bar->SetHeight(0.8);
  bar->SetVerticalTitleSeparation(8);
  bar->UnconstrainedFontSizeOn();
  bar->SetBarRatio(0.3);
  for (vtkTextProperty* p : {bar->GetTitleTextProperty(), bar->GetLabelTextProperty()}) {
    p->SetColor(0, 0, 0);
    p->SetFontSize(font);
    p->BoldOff();
    p->ItalicOff();
    p->ShadowOff();
  }
  bar->GetTitleTextProperty()->SetFontSize(font);
  return bar;
}

vtkSmartPointer<vtkTextActor> text(const std::string& s, int font, double x, double y) {
  auto t = vtkSmartPointer<vtkTextActor>::New();
  t->SetInput(s.c_str());
  t->GetTextProperty()->SetColor(0, 0, 0);
  t->GetTextProperty()->SetFontSize(font);
  t->GetTextProperty()->SetVerticalJustificationToTop();
  t->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  t->SetPosition(x, y);
  return t;
}

/// A scale bar at the bottom right: a 1, 2 or 5 x 10^n mm line of about a fifth of the width,
/// for a parallel view of `half_height` mm (the camera's parallel scale) in a w x h image; its
/// right end at `right` (of the width: left of a scalar bar where there is one).
void add_scale_bar(vtkRenderer* r, double half_height, int w, int h, int font, double right = 0.97) {
  const double mm_per_px = 2.0 * half_height / h;
  const double target = 0.2 * w * mm_per_px;
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  double len = p;
  for (const double k : {2.0, 5.0})
    if (k * p <= target) len = k * p;
  const double frac = len / mm_per_px / w;  // of the width
  const double x1 = right, x0 = x1 - frac, y = 0.035;
  auto pts = vtkSmartPointer<vtkPoints>::New();
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  const double tick = 0.012 * w / h;
  const double xy[6][2] = {{x0, y}, {x1, y}, {x0, y - tick / 2}, {x0, y + tick}, {x1, y - tick / 2}, {x1, y + tick}};
  for (const auto& q : xy) pts->InsertNextPoint(q[0], q[1], 0.0);
  for (int k = 0; k < 3; ++k) {
    const vtkIdType ids[2] = {2 * k, 2 * k + 1};
    lines->InsertNextCell(2, ids);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pts);
  pd->SetLines(lines);
  auto coord = vtkSmartPointer<vtkCoordinate>::New();
  coord->SetCoordinateSystemToNormalizedViewport();
  auto map = vtkSmartPointer<vtkPolyDataMapper2D>::New();
  map->SetInputData(pd);
  map->SetTransformCoordinate(coord);
  auto a = vtkSmartPointer<vtkActor2D>::New();
  a->SetMapper(map);
  a->GetProperty()->SetColor(0, 0, 0);
  a->GetProperty()->SetLineWidth(3);
  r->AddActor2D(a);
  auto t = text(fmt::format("{:g} mm", len), font, 0.5 * (x0 + x1), y + tick + 0.045);
  t->GetTextProperty()->SetJustificationToCentered();
  r->AddActor2D(t);
}

}  // namespace

struct ImageRenderer::Impl {
  const RunContext& c;
  ImageOptions o;
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> win;
  std::string why;
  int fibre_layer = -1, wft_layer = -1;
  Vec3 up{0, 0, 1};
  double cut_y = 0.0;
  bool clip = false;
  Box charge_box;               ///< charge, first and last frame
  Box deform_box;               ///< charge_box and the lower mold as drawn, y >= cut_y
  Box plan_box;                 ///< charge at the last frame (fill map fallback)
  vtkSmartPointer<vtkCellArray> hexes;
  vtkSmartPointer<vtkIntArray> layers;
  vtkSmartPointer<vtkPolyData> initial_outline;  ///< deformation view, made once
  int font = 18;

  Impl(const RunContext& ctx, const ImageOptions& opt) : c(ctx), o(opt) {}

  vtkSmartPointer<vtkPoints> points(std::span<const double> x) const {
    auto arr = vtkSmartPointer<vtkDoubleArray>::New();
    arr->SetNumberOfComponents(3);
    arr->SetArray(const_cast<double*>(x.data()), static_cast<vtkIdType>(x.size()), 1);  // no copy; x outlives the render
    auto pts = vtkSmartPointer<vtkPoints>::New();
    pts->SetData(arr);
    return pts;
  }

  /// Quads of the given (element, local face) pairs; the element ids are returned for cell data.
  vtkSmartPointer<vtkPolyData> faces(std::span<const double> x, const std::vector<std::pair<std::int64_t, int>>& f) const {
    auto cells = vtkSmartPointer<vtkCellArray>::New();
    cells->AllocateExact(static_cast<vtkIdType>(f.size()), static_cast<vtkIdType>(4 * f.size()));
    for (const auto& [e, lf] : f) {
      vtkIdType q[4];
      for (int a = 0; a < 4; ++a) q[a] = c.hexahedra[8 * e + HEX_FACES[lf][a]];
      cells->InsertNextCell(4, q);
    }
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(points(x));
    pd->SetPolys(cells);
    return pd;
  }

  std::vector<std::pair<std::int64_t, int>> skin(int which) const {
    std::vector<std::pair<std::int64_t, int>> f;
    for (std::size_t i = 0; i < c.topo.boundary_element.size(); ++i)
      if (c.topo.boundary_skin[i] == which) f.emplace_back(c.topo.boundary_element[i], c.topo.boundary_face[i]);
    return f;
  }

  /// Top element of `layer` in every stack, with its top face.
  std::vector<std::pair<std::int64_t, int>> layer_top(int layer) const {
    std::vector<std::pair<std::int64_t, int>> f;
    for (std::size_t s = 0; s < c.topo.n_stacks(); ++s)
      for (std::int64_t i = c.topo.stack_offsets[s + 1] - 1; i >= c.topo.stack_offsets[s]; --i) {
        const std::int64_t e = c.topo.stack_elements[i];
        if (c.layer[e] == layer) {
          f.emplace_back(e, c.topo.top_face[e]);
          break;
        }
      }
    return f;
  }

  static vtkSmartPointer<vtkDoubleArray> cell_values(const char* name, const std::vector<std::pair<std::int64_t, int>>& f,
                                                    const auto& value) {
    auto a = vtkSmartPointer<vtkDoubleArray>::New();
    a->SetName(name);
    a->SetNumberOfValues(static_cast<vtkIdType>(f.size()));
    for (std::size_t i = 0; i < f.size(); ++i) a->SetValue(static_cast<vtkIdType>(i), value(f[i].first));
    return a;
  }

  vtkSmartPointer<vtkActor> actor(vtkPolyData* pd, vtkScalarsToColors* lut, bool cell_scalars, const Vec3& colour = {0.8, 0.8, 0.8}) const {
    auto map = vtkSmartPointer<vtkPolyDataMapper>::New();
    map->SetInputData(pd);
    if (lut) {
      map->SetLookupTable(lut);
      map->UseLookupTableScalarRangeOn();
      map->SetColorModeToMapScalars();
      map->ScalarVisibilityOn();
      if (cell_scalars) map->SetScalarModeToUseCellData();
      else map->SetScalarModeToUsePointData();
      map->InterpolateScalarsBeforeMappingOn();
    } else {
      map->ScalarVisibilityOff();
    }
    auto a = vtkSmartPointer<vtkActor>::New();
    a->SetMapper(map);
    a->GetProperty()->SetColor(colour[0], colour[1], colour[2]);
    a->GetProperty()->SetAmbient(0.25);
    a->GetProperty()->SetDiffuse(0.8);
    a->GetProperty()->SetSpecular(0.0);
    return a;
  }

  vtkSmartPointer<vtkRenderer> renderer() const {
    auto r = vtkSmartPointer<vtkRenderer>::New();
    r->SetBackground(1, 1, 1);
    return r;
  }

  /// Parallel camera looking along -dir_to_camera, fitted to the box, room at the right for a
  /// scalar bar when `bar`.
  double fit(vtkRenderer* r, const Box& b, Vec3 to_camera, Vec3 view_up, bool bar) const {
    to_camera = normalized(to_camera);
    Vec3 vu = view_up;
    const double k = dot(vu, to_camera);
    for (int d = 0; d < 3; ++d) vu[d] -= k * to_camera[d];
    vu = normalized(vu);
    const Vec3 right = cross(vu, to_camera);
    double rlo = 1e300, rhi = -1e300, ulo = 1e300, uhi = -1e300;
    for (int i = 0; i < 8; ++i) {
      const Vec3 p{(i & 1) ? b.hi[0] : b.lo[0], (i & 2) ? b.hi[1] : b.lo[1], (i & 4) ? b.hi[2] : b.lo[2]};
      rlo = std::min(rlo, dot(p, right)), rhi = std::max(rhi, dot(p, right));
      ulo = std::min(ulo, dot(p, vu)), uhi = std::max(uhi, dot(p, vu));
    }
    const double aspect = static_cast<double>(o.width) / o.height;
    // The part fills the band [0.03, 0.84] of the width (0.97 without a scalar bar) and
    // [0.04, 0.89] of the height (room for the title above and a legend line below).
    const double x0 = 0.03, x1 = bar ? 0.84 : 0.97, y0 = 0.05, y1 = 0.89;
    const double scale = std::max({(uhi - ulo) / (2 * (y1 - y0)), (rhi - rlo) / (2 * aspect * (x1 - x0)), 1e-6}) * 1.02;
    const double width = 2 * scale * aspect;
    const double rc = 0.5 * (rlo + rhi) + (0.5 - 0.5 * (x0 + x1)) * width, uc = 0.5 * (ulo + uhi) + (0.5 - 0.5 * (y0 + y1)) * 2 * scale;
    const double depth = 0.5 * std::sqrt(std::pow(b.hi[0] - b.lo[0], 2) + std::pow(b.hi[1] - b.lo[1], 2) + std::pow(b.hi[2] - b.lo[2], 2)) + 1.0;
    const double cc[3] = {0.5 * (b.lo[0] + b.hi[0]), 0.5 * (b.lo[1] + b.hi[1]), 0.5 * (b.lo[2] + b.hi[2])};
    // The centre of the box, moved in the view plane to (rc, uc).
    const double dr = rc - dot({cc[0], cc[1], cc[2]}, right), du = uc - dot({cc[0], cc[1], cc[2]}, vu);
    double focal[3], pos[3];
    for (int d = 0; d < 3; ++d) {
      focal[d] = cc[d] + dr * right[d] + du * vu[d];
      pos[d] = focal[d] + 4 * depth * to_camera[d];
    }
    vtkCamera* cam = r->GetActiveCamera();
    cam->ParallelProjectionOn();
    cam->SetFocalPoint(focal);
    cam->SetPosition(pos);
    cam->SetViewUp(vu[0], vu[1], vu[2]);
    cam->SetParallelScale(scale);
    cam->SetClippingRange(0.5 * depth, 8 * depth);
    return scale;
  }

  double plan_view(vtkRenderer* r, const Box& b, bool bar) const {
    Vec3 vu{0, 1, 0};
    if (std::abs(dot(vu, up)) > 0.9) vu = {1, 0, 0};
    return fit(r, b, up, vu, bar);
  }

  /// A red line actor (the initial charge's outline), drawn over coincident surfaces.
  /// The fibre lines in black over a map (seed Fig. 12), where the frame has an orientation.
  void add_black_glyphs(vtkRenderer* ren, const FrameData& f, const FrameMetrics& fm) {
    if (fm.fibre.lambda1.empty()) return;
    auto ga = actor(glyphs(f, fm), nullptr, false, {0, 0, 0});
    ga->GetProperty()->SetLineWidth(1.5);
    ga->GetProperty()->LightingOff();
    ren->AddActor(ga);
  }

  vtkSmartPointer<vtkActor> outline_actor(vtkPolyData* pd) const {
    auto map = vtkSmartPointer<vtkPolyDataMapper>::New();
    map->SetInputData(pd);
    map->ScalarVisibilityOff();
    map->SetRelativeCoincidentTopologyLineOffsetParameters(0, -66000);
    auto a = vtkSmartPointer<vtkActor>::New();
    a->SetMapper(map);
    a->GetProperty()->SetColor(0.85, 0.0, 0.0);
    a->GetProperty()->SetLineWidth(2.5);
    a->GetProperty()->LightingOff();
    return a;
  }

  /// The edges that belong to one polygon only (the outline of a surface or a section), as a
  /// polydata of its own (its points may then be moved).
  static vtkSmartPointer<vtkPolyData> boundary_edges(vtkPolyData* surface) {
    auto feat = vtkSmartPointer<vtkFeatureEdges>::New();
    feat->SetInputData(surface);
    feat->BoundaryEdgesOn();
    feat->FeatureEdgesOff();
    feat->NonManifoldEdgesOff();
    feat->ManifoldEdgesOff();
    feat->Update();
    auto edges = vtkSmartPointer<vtkPolyData>::New();
    edges->DeepCopy(feat->GetOutput());
    return edges;
  }

  /// The initial charge's section in the cut plane y = cut_y (the deformation view), moved a
  /// hair towards the viewer (-y) so that the section face does not hide it.
  vtkSmartPointer<vtkPolyData> initial_section() const {
    auto ug = vtkSmartPointer<vtkUnstructuredGrid>::New();
    ug->SetPoints(points(c.reference));
    ug->SetCells(VTK_HEXAHEDRON, hexes);
    auto plane = vtkSmartPointer<vtkPlane>::New();
    // Just inside the charge when the cut is its own face (a y-symmetry plane): a plane
    // through the faces themselves cuts nothing reliably.
    const double extent = c.topo.bbox_max[1] - c.topo.bbox_min[1];
    plane->SetOrigin(0, clip ? cut_y : c.topo.bbox_min[1] + 1e-4 * extent, 0);
    plane->SetNormal(0, 1, 0);
    auto cut = vtkSmartPointer<vtkCutter>::New();
    cut->SetInputData(ug);
    cut->SetCutFunction(plane);
    cut->Update();
    // The cut polygons of neighbouring elements share their edges once merged; the edges
    // left on one polygon only are the section's outline.
    auto clean = vtkSmartPointer<vtkCleanPolyData>::New();
    clean->SetInputConnection(cut->GetOutputPort());
    clean->SetTolerance(1e-6);
    clean->Update();
    auto edges = boundary_edges(clean->GetOutput());
    const double shift = -1e-3 * (c.topo.bbox_max[0] - c.topo.bbox_min[0] + c.topo.bbox_max[1] - c.topo.bbox_min[1]);
    vtkPoints* p = edges->GetPoints();
    if (p)
      for (vtkIdType i = 0; i < p->GetNumberOfPoints(); ++i) {
        double x[3];
        p->GetPoint(i, x);
        x[1] += shift;
        p->SetPoint(i, x);
      }
    return edges;
  }

  /// The initial charge's outline seen along the press (plan views): the boundary edges of its
  /// top skin at the reference positions, lifted above everything drawn.
  vtkSmartPointer<vtkPolyData> initial_plan_outline(double lift_to) const {
    auto edges = boundary_edges(faces(c.reference, skin(+1)));
    vtkPoints* p = edges->GetPoints();
    if (p)
      for (vtkIdType i = 0; i < p->GetNumberOfPoints(); ++i) {
        double x[3];
        p->GetPoint(i, x);
        const double h = x[0] * up[0] + x[1] * up[1] + x[2] * up[2];
        for (int d = 0; d < 3; ++d) x[d] += (lift_to - h) * up[d];
        p->SetPoint(i, x);
      }
    return edges;
  }

  void save(vtkRenderer* r, const std::string& png) {
    win->AddRenderer(r);
    win->Render();
    auto w2i = vtkSmartPointer<vtkWindowToImageFilter>::New();
    w2i->SetInput(win);
    w2i->ReadFrontBufferOff();
    w2i->ShouldRerenderOff();
    w2i->Update();
    auto w = vtkSmartPointer<vtkPNGWriter>::New();
    w->SetFileName(png.c_str());
    w->SetInputConnection(w2i->GetOutputPort());
    w->Write();
    win->RemoveRenderer(r);
  }

  /// The lower mold as drawn: an infinite plane becomes a rectangle around the charge.
  vtkSmartPointer<vtkPolyData> lower_mold(const FrameData& f, const Box& around) const {
    if (c.lower_tool < 0) return nullptr;
    const auto& v0 = c.tool_vertices[c.lower_tool];
    const auto& tri = c.tool_triangles[c.lower_tool];
    if (v0.empty() || tri.empty()) return nullptr;
    double off[3] = {0, 0, 0};
    if (f.tool_offsets.size() >= 3 * c.tools.size())
      for (int d = 0; d < 3; ++d) off[d] = f.tool_offsets[3 * c.lower_tool + d];
    bool plane = false;
    for (const ToolInfo& t : c.info.tools)
      if (t.name == c.tools[c.lower_tool]) plane = t.shape == "plane";
    auto pts = vtkSmartPointer<vtkPoints>::New();
    auto cells = vtkSmartPointer<vtkCellArray>::New();
    const Vec3 n = normalized(cross({v0[3 * tri[1]] - v0[3 * tri[0]], v0[3 * tri[1] + 1] - v0[3 * tri[0] + 1], v0[3 * tri[1] + 2] - v0[3 * tri[0] + 2]},
                                    {v0[3 * tri[2]] - v0[3 * tri[0]], v0[3 * tri[2] + 1] - v0[3 * tri[0] + 1], v0[3 * tri[2] + 2] - v0[3 * tri[0] + 2]}));
    int axis = -1;
    for (int d = 0; d < 3; ++d)
      if (std::abs(n[d]) > 0.999) axis = d;
    if (plane && axis >= 0 && around.valid()) {
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      const double m1 = 0.08 * (around.hi[a1] - around.lo[a1]), m2 = 0.08 * (around.hi[a2] - around.lo[a2]);
      for (int i = 0; i < 4; ++i) {
        double p[3];
        p[axis] = v0[axis] + off[axis];
        p[a1] = (i == 1 || i == 2) ? around.hi[a1] + m1 : around.lo[a1] - m1;
        p[a2] = (i >= 2) ? around.hi[a2] + m2 : around.lo[a2] - m2;
        pts->InsertNextPoint(p);
      }
      const vtkIdType q[4] = {0, 1, 2, 3};
      cells->InsertNextCell(4, q);
    } else {
      for (std::size_t i = 0; i < v0.size() / 3; ++i) pts->InsertNextPoint(v0[3 * i] + off[0], v0[3 * i + 1] + off[1], v0[3 * i + 2] + off[2]);
      for (std::size_t t = 0; t < tri.size() / 3; ++t) {
        const vtkIdType q[3] = {tri[3 * t], tri[3 * t + 1], tri[3 * t + 2]};
        cells->InsertNextCell(3, q);
      }
    }
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(pts);
    pd->SetPolys(cells);
    return pd;
  }

  /// The lower mold as drawn in the deformation view: cropped to the modelled region
  /// (symmetry planes) and, when `cut`, to the kept side of the section plane.
  vtkSmartPointer<vtkPolyData> drawn_mold(const FrameData& f, bool cut) const {
    vtkSmartPointer<vtkPolyData> pd = lower_mold(f, charge_box);
    if (!pd) return pd;
    std::vector<HalfSpace> planes = c.region;
    if (cut) planes.push_back({1, cut_y, 1});
    for (const HalfSpace& h : planes) {
      auto plane = vtkSmartPointer<vtkPlane>::New();
      double origin[3] = {0, 0, 0}, normal[3] = {0, 0, 0};
      origin[h.axis] = h.value;
      normal[h.axis] = h.side;
      plane->SetOrigin(origin);
      plane->SetNormal(normal);
      auto clip = vtkSmartPointer<vtkClipPolyData>::New();
      clip->SetInputData(pd);
      clip->SetClipFunction(plane);
      clip->Update();
      pd = clip->GetOutput();
    }
    return pd;
  }

  /// Fibre glyphs of the fibre layer: line segments along e1 through the top-face centres,
  /// length from lambda1 (a dot at planar random, lambda1 = 0.5; the glyph size when aligned).
  vtkSmartPointer<vtkPolyData> glyphs(const FrameData& f, const FrameMetrics& m) const {
    const auto top = layer_top(fibre_layer);
    std::vector<std::array<double, 3>> centre(top.size()), normal(top.size());
    for (std::size_t i = 0; i < top.size(); ++i) {
      const auto& [e, lf] = top[i];
      Vec3 p{0, 0, 0}, q[4];
      for (int a = 0; a < 4; ++a) {
        const std::int64_t nd = c.hexahedra[8 * e + HEX_FACES[lf][a]];
        q[a] = {f.positions[3 * nd], f.positions[3 * nd + 1], f.positions[3 * nd + 2]};
        for (int d = 0; d < 3; ++d) p[d] += q[a][d] / 4;
      }
      centre[i] = p;
      normal[i] = normalized(cross({q[2][0] - q[0][0], q[2][1] - q[0][1], q[2][2] - q[0][2]},
                                   {q[3][0] - q[1][0], q[3][1] - q[1][1], q[3][2] - q[1][2]}));
    }
    // At most max_glyphs: one glyph per bin of the plan view.
    Vec3 e1{1, 0, 0}, e2{0, 1, 0};
    if (std::abs(dot(e2, up)) > 0.9) e2 = {1, 0, 0}, e1 = {0, 0, 1};
    double bin = 0.0;
    std::vector<std::size_t> keep;
    if (top.size() > o.max_glyphs && o.max_glyphs > 0) {
      double lo1 = 1e300, hi1 = -1e300, lo2 = 1e300, hi2 = -1e300;
      for (const auto& p : centre) {
        lo1 = std::min(lo1, dot(p, e1)), hi1 = std::max(hi1, dot(p, e1));
        lo2 = std::min(lo2, dot(p, e2)), hi2 = std::max(hi2, dot(p, e2));
      }
      bin = std::sqrt(std::max((hi1 - lo1) * (hi2 - lo2), 1e-12) / static_cast<double>(o.max_glyphs));
      std::unordered_set<std::int64_t> used;
      for (std::size_t i = 0; i < top.size(); ++i) {
        const std::int64_t k = static_cast<std::int64_t>(std::floor((dot(centre[i], e1) - lo1) / bin)) * 1000003 +
                               static_cast<std::int64_t>(std::floor((dot(centre[i], e2) - lo2) / bin));
        if (used.insert(k).second) keep.push_back(i);
      }
    } else {
      for (std::size_t i = 0; i < top.size(); ++i) keep.push_back(i);
    }
    const double size = 0.9 * std::max(c.topo.element_size, bin);
    const double lift = 0.1 * c.topo.element_size;
    auto pts = vtkSmartPointer<vtkPoints>::New();
    pts->SetNumberOfPoints(static_cast<vtkIdType>(2 * keep.size()));
    auto lines = vtkSmartPointer<vtkCellArray>::New();
    auto lam = vtkSmartPointer<vtkDoubleArray>::New();
    lam->SetName("lambda1");
    for (std::size_t k = 0; k < keep.size(); ++k) {
      const std::size_t i = keep[k];
      const std::int64_t e = top[i].first;
      const double l1 = m.fibre.lambda1[e];
      const double len = size * std::clamp(0.1 + 1.8 * (l1 - 0.5), 0.1, 1.0);
      double a[3], b[3];
      for (int d = 0; d < 3; ++d) {
        const double mid = centre[i][d] + lift * normal[i][d];
        a[d] = mid - 0.5 * len * m.fibre.direction[3 * e + d];
        b[d] = mid + 0.5 * len * m.fibre.direction[3 * e + d];
      }
      pts->SetPoint(static_cast<vtkIdType>(2 * k), a);
      pts->SetPoint(static_cast<vtkIdType>(2 * k + 1), b);
      const vtkIdType l[2] = {static_cast<vtkIdType>(2 * k), static_cast<vtkIdType>(2 * k + 1)};
      lines->InsertNextCell(2, l);
      lam->InsertNextValue(l1);
    }
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(pts);
    pd->SetLines(lines);
    pd->GetCellData()->SetScalars(lam);
    return pd;
  }

  Box faces_box(std::span<const double> x, const std::vector<std::pair<std::int64_t, int>>& f) const {
    Box b;
    for (const auto& [e, lf] : f)
      for (int a = 0; a < 4; ++a) b.add(&x[3 * c.hexahedra[8 * e + HEX_FACES[lf][a]]]);
    return b;
  }
};

ImageRenderer::ImageRenderer(const RunContext& c, const ImageOptions& o, const FrameData& first, const FrameData& last)
    : m_impl(std::make_unique<Impl>(c, o)) {
  Impl& m = *m_impl;
  m.font = std::max(12, o.height / 38);
  m.win = gl::offscreen_window(o.width, o.height, &m.why);
  if (!m.win) return;
  vtkMapper::SetResolveCoincidentTopologyToPolygonOffset();
  if (c.info.press_direction.size() == 3)
    m.up = normalized({-c.info.press_direction[0], -c.info.press_direction[1], -c.info.press_direction[2]});
  // Layers of the fibre view (topmost suspension layer) and the shear view (topmost woven).
  int top_susp = -1, top_wft = -1;
  for (std::size_t s = 0; s < c.topo.n_stacks(); ++s)
    for (std::int64_t i = c.topo.stack_offsets[s]; i < c.topo.stack_offsets[s + 1]; ++i) {
      const std::int64_t e = c.topo.stack_elements[i];
      if (c.is_suspension(static_cast<std::size_t>(e))) top_susp = std::max(top_susp, c.layer[e]);
      else if (c.material_types[c.material[e]] == "orthotropic") top_wft = std::max(top_wft, c.layer[e]);
    }
  m.fibre_layer = o.fibre_layer >= 0 ? o.fibre_layer : top_susp;
  m.wft_layer = top_wft;
  // Section plane.
  bool sym_y = false;
  double sym_value = 0.0;
  for (const HalfSpace& h : c.region)
    if (h.axis == 1) sym_y = true, sym_value = h.value;
  m.cut_y = !std::isnan(o.cut_y) ? o.cut_y : (sym_y ? sym_value : 0.5 * (c.topo.bbox_min[1] + c.topo.bbox_max[1]));
  m.clip = m.cut_y > c.topo.bbox_min[1] + 1e-9 * (1 + std::abs(c.topo.bbox_min[1]));
  Box charge = box_of(first.positions);
  charge.add(box_of(last.positions));
  m.charge_box = charge;
  m.deform_box = charge;
  if (auto mold = m.drawn_mold(first, true); mold && mold->GetNumberOfPoints() > 0) {
    double b[6];
    mold->GetBounds(b);
    const double lo[3] = {b[0], b[2], b[4]}, hi[3] = {b[1], b[3], b[5]};
    m.deform_box.add(lo);
    m.deform_box.add(hi);
  }
  m.deform_box.lo[1] = std::max(m.deform_box.lo[1], m.cut_y);
  m.plan_box = box_of(last.positions);
  // Connectivity and layer ids of the deformation view, once.
  m.hexes = vtkSmartPointer<vtkCellArray>::New();
  m.hexes->AllocateExact(static_cast<vtkIdType>(c.n_elements()), static_cast<vtkIdType>(8 * c.n_elements()));
  for (std::size_t e = 0; e < c.n_elements(); ++e) {
    vtkIdType h[8];
    for (int a = 0; a < 8; ++a) h[a] = c.hexahedra[8 * e + a];
    m.hexes->InsertNextCell(8, h);
  }
  m.layers = vtkSmartPointer<vtkIntArray>::New();
  m.layers->SetName("layer");
  m.layers->SetNumberOfValues(static_cast<vtkIdType>(c.n_elements()));
  for (std::size_t e = 0; e < c.n_elements(); ++e) m.layers->SetValue(static_cast<vtkIdType>(e), c.layer[e]);
}

ImageRenderer::~ImageRenderer() = default;
bool ImageRenderer::available() const { return m_impl->win != nullptr; }
const std::string& ImageRenderer::why_not() const { return m_impl->why; }
int ImageRenderer::fibre_layer() const { return m_impl->fibre_layer; }

void ImageRenderer::deformation(const FrameData& f, const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  if (!m.win) return;
  const RunContext& c = m.c;
  auto ren = m.renderer();
  // Layer colours: suspension layers in blues, woven layers in oranges.
  int n_layers = 1;
  for (auto l : c.layer) n_layers = std::max(n_layers, l + 1);
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(n_layers);
  lut->SetRange(-0.5, n_layers - 0.5);
  std::vector<std::string> type_of_layer(static_cast<std::size_t>(n_layers), "suspension");
  for (std::size_t e = 0; e < c.n_elements(); ++e) type_of_layer[c.layer[e]] = c.material_types[c.material[e]];
  for (int l = 0; l < n_layers; ++l) {
    const bool woven = type_of_layer[l] == "orthotropic";
    const bool odd = l % 2 == 1;
    if (woven) lut->SetTableValue(l, odd ? 0.96 : 0.90, odd ? 0.70 : 0.57, odd ? 0.42 : 0.22, 1.0);
    else lut->SetTableValue(l, odd ? 0.44 : 0.24, odd ? 0.66 : 0.52, odd ? 0.86 : 0.78, 1.0);
  }
  auto ug = vtkSmartPointer<vtkUnstructuredGrid>::New();
  ug->SetPoints(m.points(f.positions));
  ug->SetCells(VTK_HEXAHEDRON, m.hexes);
  ug->GetCellData()->SetScalars(m.layers);
  auto plane = vtkSmartPointer<vtkPlane>::New();
  plane->SetOrigin(0, m.cut_y, 0);
  plane->SetNormal(0, 1, 0);
  auto surface = vtkSmartPointer<vtkDataSetSurfaceFilter>::New();
  vtkSmartPointer<vtkTableBasedClipDataSet> clipper;
  if (m.clip) {
    clipper = vtkSmartPointer<vtkTableBasedClipDataSet>::New();
    clipper->SetInputData(ug);
    clipper->SetClipFunction(plane);
    surface->SetInputConnection(clipper->GetOutputPort());
  } else {
    surface->SetInputData(ug);
  }
  surface->Update();
  auto charge = m.actor(surface->GetOutput(), lut, true);
  if (c.n_elements() <= 6000) {
    charge->GetProperty()->EdgeVisibilityOn();
    charge->GetProperty()->SetEdgeColor(0.15, 0.15, 0.15);
  }
  ren->AddActor(charge);
  if (auto mold = m.drawn_mold(f, true)) ren->AddActor(m.actor(mold, nullptr, false, {0.72, 0.72, 0.72}));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  std::string legend;
  for (int l = 0; l < n_layers; ++l) {
    std::string name = "layer " + std::to_string(l);
    for (std::size_t e = 0; e < c.n_elements(); ++e)
      if (c.layer[e] == l) {
        name += " " + c.material_names[c.material[e]];
        break;
      }
    legend += (l ? ", " : "") + name;
  }
  ren->AddActor2D(text(legend + " (bottom to top); upper mold hidden, cut at y = " + fmt::format("{:.4g}", m.cut_y) +
                           " mm; red line: the initial charge's section",
                       m.font - 2, 0.02, 0.06));
  if (!m.initial_outline) m.initial_outline = m.initial_section();
  ren->AddActor(m.outline_actor(m.initial_outline));
  // From the -y side (the section faces the viewer), a little from +x, 37 deg above the plane.
  // One camera for every snapshot (deform_box: the first and last frames with the mold).
  Vec3 to_cam{0.45, -1.0, 0.0};
  for (int d = 0; d < 3; ++d) to_cam[d] += 0.82 * m.up[d];
  const double scale = m.fit(ren, m.deform_box, to_cam, m.up, false);
  add_scale_bar(ren, scale, m.o.width, m.o.height, m.font);
  m.save(ren, png);
}

void ImageRenderer::fibre(const FrameData& f, const FrameMetrics& fm, const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  if (!m.win || m.fibre_layer < 0 || fm.fibre.lambda1.empty()) return;
  auto ren = m.renderer();
  const auto top = m.layer_top(m.fibre_layer);
  auto surf = m.faces(f.positions, top);
  ren->AddActor(m.actor(surf, nullptr, false, {0.86, 0.86, 0.86}));
  auto lut = rainbow(0.5, 1.0);
  auto g = m.glyphs(f, fm);
  auto ga = m.actor(g, lut, true);
  ga->GetProperty()->SetLineWidth(2.0);
  ga->GetProperty()->LightingOff();
  ren->AddActor(ga);
  ren->AddActor2D(scalar_bar(lut, "lambda1", m.font));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  double highest = -1e300;  // the highest point of the charge along the press over the first and last frames
  for (int i = 0; i < 8; ++i)
    highest = std::max(highest, ((i & 1) ? m.charge_box.hi[0] : m.charge_box.lo[0]) * m.up[0] + ((i & 2) ? m.charge_box.hi[1] : m.charge_box.lo[1]) * m.up[1] +
                            ((i & 4) ? m.charge_box.hi[2] : m.charge_box.lo[2]) * m.up[2]);
  ren->AddActor(m.outline_actor(m.initial_plan_outline(highest + 1e-3 * m.c.topo.initial_thickness)));
  ren->AddActor2D(text("red line: the initial charge", m.font - 2, 0.02, 0.06));
  // The same view for every snapshot: the charge's extent over the first and last frames.
  const double scale = m.plan_view(ren, m.charge_box, true);
  add_scale_bar(ren, scale, m.o.width, m.o.height, m.font, 0.82);
  m.save(ren, png);
}

void ImageRenderer::stress(const FrameData& f, const FrameMetrics& fm, int comp, const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  if (!m.win || m.fibre_layer < 0 || f.stress.size() != 6 * m.c.n_elements()) return;
  auto ren = m.renderer();
  const auto top = m.layer_top(m.fibre_layer);
  auto surf = m.faces(f.positions, top);
  auto vals = Impl::cell_values("stress", top, [&](std::int64_t e) { return f.stress[6 * e + comp]; });
  std::vector<double> v(static_cast<std::size_t>(vals->GetNumberOfValues()));
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = vals->GetValue(static_cast<vtkIdType>(i));
  double a = percentile_abs(v, 0.99);
  if (!(a > 0)) a = 1e-12;
  surf->GetCellData()->SetScalars(vals);
  auto lut = ramp(COOL_WARM, -a, a);
  ren->AddActor(m.actor(surf, lut, true));
  m.add_black_glyphs(ren, f, fm);
  ren->AddActor2D(scalar_bar(lut, "MPa", m.font));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  m.plan_view(ren, m.faces_box(f.positions, top), true);
  m.save(ren, png);
}

void ImageRenderer::element_map(const FrameData& f, const FrameMetrics& fm, const std::vector<double>& values, const std::string& unit,
                                const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  if (!m.win || m.fibre_layer < 0 || values.size() != m.c.n_elements()) return;
  auto ren = m.renderer();
  const auto top = m.layer_top(m.fibre_layer);
  auto surf = m.faces(f.positions, top);
  auto vals = Impl::cell_values("value", top, [&](std::int64_t e) { return values[static_cast<std::size_t>(e)]; });
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (vtkIdType i = 0; i < vals->GetNumberOfValues(); ++i) {
    const double v = vals->GetValue(i);
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  if (!(hi >= lo)) return;
  // At least 2 % of the value wide: differences below that (round-off of a uniform field) show one colour.
  const double span = 0.02 * std::max({std::abs(lo), std::abs(hi), 1e-12});
  if (hi - lo < span) {
    const double mid = 0.5 * (lo + hi);
    lo = mid - 0.5 * span, hi = mid + 0.5 * span;
  }
  surf->GetCellData()->SetScalars(vals);
  auto lut = ramp(VIRIDIS, lo, hi);
  ren->AddActor(m.actor(surf, lut, true));
  m.add_black_glyphs(ren, f, fm);
  ren->AddActor2D(scalar_bar(lut, unit, m.font));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  m.plan_view(ren, m.faces_box(f.positions, top), true);
  m.save(ren, png);
}

void ImageRenderer::skin_map(const FrameData& f, const std::vector<double>& values, bool clip99, const std::string& unit,
                             const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  const RunContext& c = m.c;
  const bool per_node = values.size() == c.n_nodes();
  if (!m.win || (!per_node && values.size() != c.n_elements())) return;
  auto ren = m.renderer();
  const auto top = m.skin(1);
  auto surf = m.faces(f.positions, top);
  double lo = 0.0, hi = 0.0;
  for (double v : values)
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  if (clip99) hi = std::max(1e-300, percentile_abs(values, 0.99));
  if (!(hi > lo)) hi = lo + 1e-12;
  if (per_node) {
    auto a = vtkSmartPointer<vtkDoubleArray>::New();
    a->SetName("value");
    a->SetNumberOfValues(static_cast<vtkIdType>(values.size()));
    for (std::size_t i = 0; i < values.size(); ++i) a->SetValue(static_cast<vtkIdType>(i), values[i]);
    surf->GetPointData()->SetScalars(a);
  } else {
    surf->GetCellData()->SetScalars(Impl::cell_values("value", top, [&](std::int64_t e) { return values[static_cast<std::size_t>(e)]; }));
  }
  auto lut = ramp(VIRIDIS, lo, hi);
  ren->AddActor(m.actor(surf, lut, !per_node));
  ren->AddActor2D(scalar_bar(lut, unit, m.font));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  m.plan_view(ren, m.faces_box(f.positions, top), true);
  m.save(ren, png);
}

void ImageRenderer::thickness(const FrameData& f, const FrameMetrics& fm, const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  if (!m.win) return;
  const RunContext& c = m.c;
  auto ren = m.renderer();
  const auto top = m.skin(1);
  auto surf = m.faces(f.positions, top);
  auto th = vtkSmartPointer<vtkDoubleArray>::New();
  th->SetName("thickness");
  th->SetNumberOfValues(static_cast<vtkIdType>(c.n_nodes()));
  for (std::size_t i = 0; i < c.n_nodes(); ++i) th->SetValue(static_cast<vtkIdType>(i), fm.thickness[c.topo.node_column[i]]);
  surf->GetPointData()->SetScalars(th);
  // The colour range ends at twice the charge's thickness (a laminate folded onto itself) or the
  // 99.5th percentile of the columns, the lower of the two: a column's thickness is the length
  // of its edges, which a fold at a flow front stretches to tens of mm, and a few such columns
  // would otherwise paint the whole part in the lowest colour. Columns beyond take the top
  // colour; a second line gives the range, how many columns are beyond it and the extremes.
  double lo = fm.min_thickness, hi = fm.max_thickness;
  const double t0 = c.topo.initial_thickness > 0 ? c.topo.initial_thickness : hi;
  const double cap = std::min(2.0 * t0, percentile_abs(fm.thickness, 0.995));  // thicknesses are >= 0
  std::string range;
  if (cap > lo && cap < hi) {
    const auto beyond = std::count_if(fm.thickness.begin(), fm.thickness.end(), [cap](double v) { return v > cap; });
    range = fmt::format("colours to {:.3g} mm; {} of {} columns thicker (folded), up to {:.3g} mm", cap, beyond,
                        fm.thickness.size(), hi);
    hi = cap;
  }
  if (!(hi - lo > 1e-6 * std::max(1.0, hi))) lo -= 0.01 * std::max(1e-3, lo), hi += 0.01 * std::max(1e-3, hi);
  auto lut = ramp(VIRIDIS, lo, hi);
  ren->AddActor(m.actor(surf, lut, false));
  ren->AddActor2D(scalar_bar(lut, "mm", m.font));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  if (!range.empty()) ren->AddActor2D(text(range, m.font, 0.02, 0.92));
  m.plan_view(ren, m.faces_box(f.positions, top), true);
  m.save(ren, png);
}

void ImageRenderer::contact(const FrameData& f, const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  if (!m.win || f.contact_pressure.size() != m.c.n_nodes()) return;
  auto ren = m.renderer();
  const auto bottom = m.skin(-1);
  auto surf = m.faces(f.positions, bottom);
  auto cp = vtkSmartPointer<vtkDoubleArray>::New();
  cp->SetName("contact_pressure");
  cp->SetArray(const_cast<double*>(f.contact_pressure.data()), static_cast<vtkIdType>(f.contact_pressure.size()), 1);
  surf->GetPointData()->SetScalars(cp);
  double hi = percentile_abs(f.contact_pressure, 0.99);
  if (!(hi > 0)) hi = 1e-9;
  auto lut = ramp(REDS, 0.0, hi);
  ren->AddActor(m.actor(surf, lut, false));
  ren->AddActor2D(scalar_bar(lut, "MPa", m.font));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  m.plan_view(ren, m.faces_box(f.positions, bottom), true);
  m.save(ren, png);
}

void ImageRenderer::fill(const FrameData& f, const FillResult& fr, const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  const RunContext& c = m.c;
  if (!m.win || c.lower_tool < 0 || fr.triangle_covered.size() != c.tool_triangles[c.lower_tool].size() / 3) return;
  auto ren = m.renderer();
  const auto& v0 = c.tool_vertices[c.lower_tool];
  const auto& tri = c.tool_triangles[c.lower_tool];
  double off[3] = {0, 0, 0};
  if (f.tool_offsets.size() >= 3 * c.tools.size())
    for (int d = 0; d < 3; ++d) off[d] = f.tool_offsets[3 * c.lower_tool + d];
  auto pts = vtkSmartPointer<vtkPoints>::New();
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  auto cov = vtkSmartPointer<vtkDoubleArray>::New();
  cov->SetName("covered");
  Box b;
  const std::size_t nt = tri.size() / 3;
  const bool fine = fr.sample_offsets.size() == nt + 1 && fr.sample_offsets.back() <= 600000;
  for (std::size_t t = 0; t < nt; ++t) {
    double p[3][3];
    for (int a = 0; a < 3; ++a)
      for (int d = 0; d < 3; ++d) p[a][d] = v0[3 * tri[3 * t + a] + d] + off[d];
    if (!std::isnan(fr.triangle_covered[t]))
      for (const auto& q : p) b.add(q);
    if (!fine) {
      vtkIdType q[3];
      for (int a = 0; a < 3; ++a) q[a] = pts->InsertNextPoint(p[a]);
      cells->InsertNextCell(3, q);
      cov->InsertNextValue(fr.triangle_covered[t]);
      continue;
    }
    // The sub-triangles of the fill sampling, each covered (1) or open (0).
    const int ns = fr.subdivisions[t];
    const auto at = [&](double u, double v) {
      double x[3];
      for (int d = 0; d < 3; ++d) x[d] = p[0][d] + (u * (p[1][d] - p[0][d]) + v * (p[2][d] - p[0][d])) / ns;
      return pts->InsertNextPoint(x);
    };
    std::int64_t sample = fr.sample_offsets[t];
    for (int i = 0; i < ns; ++i)
      for (int j = 0; i + j < ns; ++j)
        for (int up = 0; up < 2; ++up) {
          if (up == 1 && i + j + 1 >= ns) continue;
          const std::uint8_t st = fr.sample_state[sample++];
          vtkIdType q[3];
          if (up == 0) q[0] = at(i, j), q[1] = at(i + 1, j), q[2] = at(i, j + 1);
          else q[0] = at(i + 1, j), q[1] = at(i + 1, j + 1), q[2] = at(i, j + 1);
          cells->InsertNextCell(3, q);
          cov->InsertNextValue(st == 2 ? NaN : static_cast<double>(st));
        }
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pts);
  pd->SetPolys(cells);
  pd->GetCellData()->SetScalars(cov);
  auto lut = ramp(FILL, 0.0, 1.0);
  ren->AddActor(m.actor(pd, lut, true));
  ren->AddActor2D(scalar_bar(lut, "covered", m.font));
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  m.plan_view(ren, b.valid() ? b : m.plan_box, true);
  m.save(ren, png);
}

void ImageRenderer::shear(const FrameData& f, const FrameMetrics& fm, double locking, const std::string& title, const std::string& png) {
  Impl& m = *m_impl;
  if (!m.win || m.wft_layer < 0 || fm.shear_angle.size() != m.c.n_elements()) return;
  auto ren = m.renderer();
  const auto top = m.layer_top(m.wft_layer);
  auto surf = m.faces(f.positions, top);
  surf->GetCellData()->SetScalars(Impl::cell_values("shear", top, [&](std::int64_t e) { return std::abs(fm.shear_angle[e]); }));
  auto lut = ramp(VIRIDIS, 0.0, locking);
  lut->SetAboveRangeColor(0.85, 0.1, 0.75, 1.0);
  lut->UseAboveRangeColorOn();
  ren->AddActor(m.actor(surf, lut, true));
  auto bar = scalar_bar(lut, "deg", m.font);
  bar->DrawAboveRangeSwatchOn();
  bar->SetAboveRangeAnnotation("locked");
  bar->GetAnnotationTextProperty()->SetColor(0, 0, 0);
  bar->GetAnnotationTextProperty()->ShadowOff();
  bar->GetAnnotationTextProperty()->ItalicOff();
  bar->GetAnnotationTextProperty()->SetFontSize(m.font - 2);
  ren->AddActor2D(bar);
  ren->AddActor2D(text(title, m.font + 2, 0.02, 0.97));
  m.plan_view(ren, m.faces_box(f.positions, top), true);
  m.save(ren, png);
}

}  // namespace lamiflow::reports
