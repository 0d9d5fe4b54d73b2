/// Study metrics (reports::add_part_metrics, metric_list) on a block built here: charge area,
/// volume and mass, the symmetry factor, overflow beyond the trim line, mean fibre alignment
/// in boxes (with mirror images), unfilled regions, and the named list.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>

#include "reports/metrics.hpp"

using namespace lamiflow::reports;

namespace {

/// A 4 x 2 x 1 block of 40 x 20 x 4 mm as a run context (one suspension material).
RunContext block_context() {
  RunContext c;
  const int nx = 4, ny = 2, nz = 1;
  const double lx = 40, ly = 20, lz = 4;
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) c.reference.insert(c.reference.end(), {lx * i / nx, ly * j / ny, lz * k / nz});
  const auto id = [&](int i, int j, int k) { return static_cast<std::int64_t>(i + (nx + 1) * (j + (ny + 1) * k)); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      c.hexahedra.insert(c.hexahedra.end(), {id(i, j, 0), id(i + 1, j, 0), id(i + 1, j + 1, 0), id(i, j + 1, 0), id(i, j, 1),
                                             id(i + 1, j, 1), id(i + 1, j + 1, 1), id(i, j + 1, 1)});
  c.material.assign(c.n_elements(), 0);
  c.layer.assign(c.n_elements(), 0);
  c.material_names = {"lft"};
  c.material_types = {"suspension"};
  c.info.materials["lft"].type = "suspension";
  c.topo = build_topology(c.reference, c.hexahedra);
  return c;
}

}  // namespace

TEST(StudyMetrics, ChargeOverflowAndAlignmentOfABlock) {
  RunContext c = block_context();
  FrameData last;
  last.positions = c.reference;
  for (std::size_t i = 0; i < last.positions.size() / 3; ++i) last.positions[3 * i] += 10.0;  // moved to x in [10, 50]
  // Element e = i + 4 j: A = diag(a, 1 - a, 0), lambda1 = max(a, 1 - a).
  const double a[8] = {0.5, 0.6, 0.9, 0.2, 0.7, 0.55, 0.5, 1.0};
  for (double v : a) last.orientation.insert(last.orientation.end(), {v, 1 - v, 0, 0, 0, 0});
  Thresholds t;
  t.trim = {-100.0, 40.0, -100.0, 100.0};
  t.regions = {{"left", {10.0, 30.0, -1.0, 30.0}}, {"row1", {0.0, 100.0, 10.0, 20.0, 0.0, 4.0}}};
  RunMetrics m;
  add_part_metrics(m, c, last, FillResult{}, t);
  EXPECT_DOUBLE_EQ(m.symmetry_factor, 1.0);
  EXPECT_NEAR(m.charge_area, 800.0, 1e-9);
  EXPECT_NEAR(m.charge_volume, 3200.0, 1e-9);
  EXPECT_NEAR(m.charge_mass, 3200.0 * 1.455e-9, 1e-18);  // the solver's default LFT density (Table 2)
  // x in [40, 50] of [10, 50] lies outside the trim line: a quarter.
  EXPECT_NEAR(m.overflow_fraction, 0.25, 1e-12);
  EXPECT_NEAR(m.overflow_volume, 800.0, 1e-9);
  EXPECT_NEAR(m.overflow_mass, 800.0 * 1.455e-9, 1e-18);
  double all = 0;
  for (double v : a) all += std::max(v, 1 - v);
  EXPECT_NEAR(m.mean_alignment, all / 8, 1e-12);
  ASSERT_EQ(m.region_alignment.size(), 2u);
  // "left": centres x = 15, 25 (columns 0, 1) of both rows.
  EXPECT_NEAR(m.region_alignment[0].second, (0.5 + 0.6 + 0.7 + 0.55) / 4, 1e-12);
  // "row1": centres y = 15 (elements 4..7).
  EXPECT_NEAR(m.region_alignment[1].second, (0.7 + 0.55 + 0.5 + 1.0) / 4, 1e-12);
  EXPECT_TRUE(std::isnan(m.unfilled_area));  // no fill evaluated

  // A half model (modelled y >= 0): extensive quantities double; a box in y < 0 sees the
  // mirror images (row 0 at y = -5, row 1 at y = -15).
  c.region = {{1, 0.0, 1}};
  t.regions = {{"mirror_row1", {0.0, 100.0, -20.0, -10.0}}};
  RunMetrics h;
  add_part_metrics(h, c, last, FillResult{}, t);
  EXPECT_DOUBLE_EQ(h.symmetry_factor, 2.0);
  EXPECT_NEAR(h.charge_area, 1600.0, 1e-9);
  EXPECT_NEAR(h.overflow_volume, 1600.0, 1e-9);
  EXPECT_NEAR(h.overflow_fraction, 0.25, 1e-12);
  EXPECT_NEAR(h.region_alignment[0].second, (0.7 + 0.55 + 0.5 + 1.0) / 4, 1e-12);
}

TEST(StudyMetrics, UnfilledRegionsAreEdgeConnectedOpenPatches) {
  RunContext c = block_context();
  FrameData last;
  last.positions = c.reference;
  // A strip of 4 unit squares, 2 triangles each; squares 1 and 3 (partly) open, 0 and 2
  // covered: two separate regions.
  FillResult f;
  std::vector<std::int64_t> tri;
  for (std::int64_t i = 0; i < 4; ++i) tri.insert(tri.end(), {i, i + 1, i + 6, i, i + 6, i + 5});
  f.triangles = tri;
  f.triangle_covered = {1, 1, 0, 0.2, 1, 1, 0.9, 0};
  f.area = 4.0;
  f.covered_area = 2.0 + 0.1 + 0.45;
  f.fraction = f.covered_area / f.area;
  RunMetrics m;
  add_part_metrics(m, c, last, f, Thresholds{});
  EXPECT_EQ(m.unfilled_regions, 2);
  EXPECT_NEAR(m.unfilled_area, 1.45, 1e-12);
  EXPECT_NEAR(m.mold_area, 4.0, 1e-12);
  // Square 2 with open samples joins them: one region.
  f.triangle_covered = {1, 1, 0, 0.2, 0.99, 0.95, 0.9, 0};
  RunMetrics m2;
  add_part_metrics(m2, c, last, f, Thresholds{});
  EXPECT_EQ(m2.unfilled_regions, 1);
}

TEST(StudyMetrics, TheNamedListHasUniqueDocumentedNames) {
  Thresholds t;
  t.regions = {{"rib", {0, 1, 0, 1}}};
  const auto l = metric_catalog(t);
  std::set<std::string> names;
  for (const auto& m : l) {
    EXPECT_FALSE(m.unit.empty()) << m.name;
    EXPECT_FALSE(m.doc.empty()) << m.name;
    names.insert(m.name);
  }
  EXPECT_EQ(names.size(), l.size());
  for (const char* n : {"fill", "unfilled_regions", "charge_area", "charge_mass", "max_press_force", "max_shear", "wrinkling",
                        "overflow_fraction", "alignment", "alignment.rib", "feasible"})
    EXPECT_TRUE(names.count(n)) << n;
  RunMetrics m;
  m.fill = 0.97;
  m.max_press_force = 12.5;
  for (const auto& x : metric_list(m, t)) {
    if (x.name == "fill") {
      EXPECT_EQ(x.value, 0.97);
    }
    if (x.name == "max_press_force") {
      EXPECT_EQ(x.value, 12.5);
    }
  }
}

TEST(StudyMetrics, EveryMetricIsDocumentedInTheReadme) {  // optimize/README.md "Metrics"
  std::ifstream in(std::string(LAMIFLOW_SOURCE_DIR) + "/optimize/README.md");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto b = text.find("<!-- STUDY_METRICS_BEGIN -->"), e = text.find("<!-- STUDY_METRICS_END -->");
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  const std::string block = text.substr(b, e - b);
  for (const auto& m : metric_catalog()) EXPECT_NE(block.find("`" + m.name + "`"), std::string::npos) << m.name;
}

TEST(StudyMetrics, TheTrimLineRestrictsTheFill) {
  // The 40 x 20 mm block on a fixed 80 x 40 mm plate mold (mesh tool, 4 triangles): fill is
  // the covered share, 1/4 of the plate; with the trim line on the block's footprint, 1.
  RunContext c = block_context();
  c.tools = {"lower_mold"};
  c.tool_moving = {false};
  c.tool_vertices = {{-20, -10, 0, 60, -10, 0, 60, 30, 0, -20, 30, 0, 20, 10, 0}};
  c.tool_triangles = {{0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4}};
  c.lower_tool = 0;
  c.info.tools = {{"lower_mold", "mesh", false, 0.0, ""}};
  FrameData f;
  f.positions = c.reference;
  Thresholds t;
  t.fill_spacing = 0.5;
  const FillResult all = frame_fill(c, f, t);
  EXPECT_NEAR(all.fraction, 0.25, 0.01);
  EXPECT_NEAR(all.area, 3200.0, 1e-6);
  t.trim = {0.0, 40.0, 0.0, 20.0};
  const FillResult part = frame_fill(c, f, t);
  EXPECT_NEAR(part.area, 800.0, 16.0);  // the samples' sub-triangles inside the trim line
  EXPECT_GT(part.fraction, 0.99);
  EXPECT_EQ(trim_line(c, t), t.trim);
  t.trim.clear();
  EXPECT_EQ(trim_line(c, t), (std::vector<double>{-20.0, 60.0, -10.0, 30.0}));  // the mesh mold's plan extent
}

TEST(StudyMetrics, OverflowOfDistortedElementsMatchesFineSampling) {
  // The block deformed by a non-affine map (shear, a bulge and a twist), so that element edges
  // are neither straight nor axis-aligned, against 400 x 400 x 4 midpoint samples of each element.
  RunContext c = block_context();
  FrameData last;
  last.positions = c.reference;
  for (std::size_t i = 0; i < last.positions.size() / 3; ++i) {
    double& x = last.positions[3 * i];
    double& y = last.positions[3 * i + 1];
    const double z = last.positions[3 * i + 2], x0 = x, y0 = y;
    x = x0 + 0.3 * y0 + 0.002 * y0 * y0 + 0.1 * z;
    y = y0 + 0.15 * x0 - 0.001 * x0 * x0;
  }
  Thresholds t;
  t.trim = {2.0, 37.0, 3.0, 21.0};
  RunMetrics m;
  add_part_metrics(m, c, last, FillResult{}, t);
  // Reference: midpoint sampling of the same trilinear elements.
  constexpr int S[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1}, {-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1}};
  const int n = 400, nz = 4;
  double out = 0.0, total = 0.0;
  for (std::size_t e = 0; e < c.n_elements(); ++e) {
    const std::int64_t* h = &c.hexahedra[8 * e];
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < nz; ++k) {
          const double q[3] = {-1 + (2 * i + 1.0) / n, -1 + (2 * j + 1.0) / n, -1 + (2 * k + 1.0) / nz};
          double x[3] = {0, 0, 0}, J[3][3] = {};
          for (int a = 0; a < 8; ++a) {
            const double N = 0.125 * (1 + S[a][0] * q[0]) * (1 + S[a][1] * q[1]) * (1 + S[a][2] * q[2]);
            for (int r = 0; r < 3; ++r) {
              const double xa = last.positions[3 * h[a] + r];
              x[r] += N * xa;
              for (int d = 0; d < 3; ++d) {
                double dn = 0.125 * S[a][d];
                for (int o = 0; o < 3; ++o)
                  if (o != d) dn *= 1 + S[a][o] * q[o];
                J[r][d] += dn * xa;
              }
            }
          }
          const double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                             J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
          const double dv = det * 8.0 / (static_cast<double>(n) * n * nz);
          total += dv;
          if (x[0] < t.trim[0] || x[0] > t.trim[1] || x[1] < t.trim[2] || x[1] > t.trim[3]) out += dv;
        }
  }
  ASSERT_GT(out, 0.1 * total);
  std::printf("overflow %.6g mm^3 (lines), %.6g mm^3 (samples), %+.2e relative\n", m.overflow_volume, out, m.overflow_volume / out - 1);
  // Tolerance 5e-4: the sampling's own error (a fraction of a 0.05 mm sample along the trim
  // line) and the 64 lines across of the metric; measured 6e-5.
  EXPECT_NEAR(m.overflow_volume, out, 5e-4 * out);
  EXPECT_NEAR(m.overflow_fraction, out / total, 5e-4 * out / total);
}
