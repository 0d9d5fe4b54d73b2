/// `lamiflow map` (reports/structural_map.hpp, geometry/target_mesh.hpp): the molding result
/// averaged onto a structural mesh. Synthetic results files with a known A per element (the
/// identity, the volume average onto coarser and non-aligned hexahedra, the plies of a shell
/// target), a CalculiX solve of a mapped plate against the direct export, and the bad input
/// of the command.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>

#include <fmt/format.h>

#include "geometry/target_mesh.hpp"
#include "reports/results_file.hpp"
#include "reports/structural_export.hpp"
#include "reports/structural_map.hpp"
#include "tests/support/ccx.hpp"
#include "tests/support/cli.hpp"
#include "tests/support/subprocess.hpp"

namespace lamiflow {
namespace {
namespace fs = std::filesystem;
using reports::FormedPart;
using reports::StructuralMap;

fs::path work_dir(const std::string& name) { return test::scratch_dir("map", name); }

using test::read_text;

/// A structured block of nx x ny x nz hexahedra over [0, L0] x [0, L1] x [0, L2] (node
/// i + (nx+1) (j + (ny+1) k), VTK order).
struct Block {
  int n[3];
  double L[3];
  std::vector<double> X;
  std::vector<std::int64_t> hex;
  Block(int nx, int ny, int nz, double lx, double ly, double lz) : n{nx, ny, nz}, L{lx, ly, lz} {
    for (int k = 0; k <= nz; ++k)
      for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) X.insert(X.end(), {lx * i / nx, ly * j / ny, lz * k / nz});
    auto id = [&](int i, int j, int k) { return static_cast<std::int64_t>(i + (nx + 1) * (j + (ny + 1) * k)); };
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          hex.insert(hex.end(), {id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k), id(i, j, k + 1), id(i + 1, j, k + 1),
                                 id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)});
  }
  std::size_t elements() const { return hex.size() / 8; }
  /// Reference centroid of element e.
  std::array<double, 3> centroid(std::size_t e) const {
    std::array<double, 3> c{0, 0, 0};
    for (int a = 0; a < 8; ++a)
      for (int d = 0; d < 3; ++d) c[d] += 0.125 * X[3 * hex[8 * e + a] + d];
    return c;
  }
  int k_of(std::size_t e) const { return static_cast<int>(e / (n[0] * n[1])); }
};

/// The known field: A linear in the position (trace 1, positive definite on the blocks here).
std::array<double, 6> known_A(const std::array<double, 3>& c, const double L[3]) {
  const double u = c[0] / L[0] - 0.5, v = c[1] / L[1] - 0.5, w = c[2] / L[2] - 0.5;
  return {0.5 + 0.3 * u, 0.4 - 0.3 * u - 0.05 * w, 0.1 + 0.05 * w, 0.1 * v, 0.02 * w, 0.01 * u};
}

const std::string STRUCTURE_KEYS =
    "[structure.lft]\nfibre_modulus = 72000.0\nfibre_poisson = 0.22\nmatrix_modulus = 1500.0\nmatrix_poisson = 0.35\n"
    "fibre_volume_fraction = 0.2\naspect_ratio = 50.0\n";

/// Writes a one-frame results file of block b: layer[e] and material[e] (0 lft, 1 wft) given
/// by `layer_of`, the frame's positions `x` (the block's reference X when empty), A per element.
std::string write_results(const fs::path& dir, const Block& b, const std::function<int(std::size_t)>& layer_of, const std::vector<int>& layer_material,
                          const std::vector<double>& x, const std::vector<double>& A) {
  const std::string path = (dir / "results.h5").string();
  std::vector<std::int32_t> material(b.elements()), layer(b.elements());
  for (std::size_t e = 0; e < b.elements(); ++e) layer[e] = layer_of(e), material[e] = layer_material[layer[e]];
  std::string layers;
  for (int m : layer_material) layers += fmt::format("[[layers]]\nmaterial = \"{}\"\nthickness = 1.0\n", m ? "wft" : "lft");
  reports::ResultsWriter w(path);
  w.write_attribute("title", "synthetic map block");
  w.write_attribute("resolved_case", layers + "[materials.lft]\ntype = \"suspension\"\n[materials.wft]\ntype = \"orthotropic\"\nangle = 30.0\n" + STRUCTURE_KEYS);
  w.write_mesh({b.X, b.hex, material, layer, {"lft", "wft"}});
  reports::FrameView f;
  f.positions = x.empty() ? std::span<const double>(b.X) : std::span<const double>(x);
  f.orientation = A;
  w.write_frame(f);
  w.write_status("completed");
  return path;
}

reports::StructuralMapOptions map_options(int points = 4) {
  reports::StructuralMapOptions o;
  o.structure.lft["lft"] = {{72000.0, 0.22, 1500.0, 0.35, 0.2, 50.0}, orientation::Closure::ibof};
  o.structure.max_materials = 1000;  // one card per distinct A: no grouping error in the checks of A
  o.points = points;
  return o;
}

/// An .inp of a structured hex mesh over [o0, o0 + L0] x ... with ids starting at `first`.
void write_hex_inp(const fs::path& path, int nx, int ny, int nz, const double L[3], const double o[3] = nullptr, const std::string& type = "C3D8I",
                   long first = 1) {
  const double zero[3] = {0, 0, 0};
  if (!o) o = zero;
  std::ofstream f(path);
  f << "** a structured target\n*NODE\n";
  auto id = [&](int i, int j, int k) { return first + i + (nx + 1) * (j + (ny + 1) * k); };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i)
        f << fmt::format("{}, {:.15g}, {:.15g}, {:.15g}\n", id(i, j, k), o[0] + L[0] * i / nx, o[1] + L[1] * j / ny, o[2] + L[2] * k / nz);
  f << "*ELEMENT, TYPE=" << type << ", ELSET=TARGET\n";
  long e = first;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        f << fmt::format("{}, {}, {}, {}, {}, {}, {}, {}, {}\n", e++, id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k),
                         id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1));
}

TEST(StructuralMap, IdentityTargetGetsEachElementsOwnA) {
  // (a) A distorted 6 x 3 x 3 block (LFT, its top layer woven) with A varying element by
  // element; the target is the export's own deck of the frame (positions to 9 digits): every
  // Gauss point lies in its own molding element, so each target element gets that element's A
  // and axes, to rounding: 1e-12.
  const fs::path d = work_dir("identity");
  const Block b(6, 3, 3, 30.0, 15.0, 3.0);
  std::vector<double> x = b.X, A(6 * b.elements());
  for (std::size_t i = 0; i < x.size() / 3; ++i) {
    const double X = b.X[3 * i], Y = b.X[3 * i + 1], Z = b.X[3 * i + 2];
    x[3 * i] += 0.8 * std::sin(0.2 * Y + 0.3 * Z) + 0.1 * Y;
    x[3 * i + 1] += 0.6 * std::sin(0.15 * X);
    x[3 * i + 2] += 0.4 * std::sin(0.1 * X + 0.2 * Y) + 0.05 * Z * std::cos(0.1 * X);
  }
  for (std::size_t e = 0; e < b.elements(); ++e) {
    const auto a = known_A(b.centroid(e), b.L);
    for (int k = 0; k < 6; ++k) A[6 * e + k] = a[k] + 0.01 * std::sin(1.7 * e + k);  // not smooth: a neighbour's A is another
    const double tr = A[6 * e] + A[6 * e + 1] + A[6 * e + 2];
    for (int k = 0; k < 3; ++k) A[6 * e + k] /= tr;
  }
  const std::string h5 = write_results(d, b, [&](std::size_t e) { return b.k_of(e); }, {0, 0, 1}, x, A);
  reports::StructuralMapOptions o = map_options();
  reports::export_structure(h5, (d / "target.inp").string(), o.structure);
  const geometry::TargetMesh t = geometry::read_target_mesh((d / "target.inp").string());
  ASSERT_EQ(t.n_elements(), b.elements());
  const FormedPart p = reports::read_formed_part(h5, o.structure);
  const auto t0 = std::chrono::steady_clock::now();
  const StructuralMap m = reports::map_structure(p, t, o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double max_dA = 0, max_daxis = 0;
  for (std::size_t e = 0; e < b.elements(); ++e) {
    EXPECT_NEAR(m.coverage[e], 1.0, 1e-12) << e;
    EXPECT_EQ(m.material[e], p.material[e]) << e;
    if (p.woven(e)) {
      for (int k = 0; k < 9; ++k) max_daxis = std::max(max_daxis, std::abs(m.axes[9 * e + k] - p.axes[9 * e + k]));
      continue;
    }
    for (int k = 0; k < 6; ++k) max_dA = std::max(max_dA, std::abs(m.orientation[6 * e + k] - A[6 * e + k]));
  }
  std::printf("identity: %zu elements, max |A - A_own| %.3e, max |axes - own| (woven) %.3e, %.3f s\n", b.elements(), max_dA, max_daxis, seconds);
  EXPECT_LT(max_dA, 1e-12);
  EXPECT_LT(max_daxis, 1e-12);
  EXPECT_EQ(m.mixed, 0u);
  EXPECT_NEAR(m.covered_fraction, 1.0, 1e-12);
  // the quality table: source and mapped agree
  for (const auto& f : m.fields) {
    EXPECT_LT(f.diff_max, f.field == "E1 (LFT)" ? 1e-6 : 1e-12) << f.field;
    EXPECT_GT(f.samples, 0u) << f.field;
  }
}

TEST(StructuralMap, CoarseTargetGetsTheVolumeAverage) {
  // (b) An 8 x 4 x 4 block (5 x 5 x 1 mm elements), A(centroid) linear in the position. A
  // target of 4 x 2 x 2 hexahedra (2 x 2 x 2 molding elements each): with an even number of
  // Gauss points per direction each octant's points fall in one molding element with an eighth
  // of the weight, so the mapped A is the mean of the 8, exactly (1e-14), and for the linear
  // field that is A at the target's centroid. A target of 4 x 2 x 3 (z cells of 4/3 mm, not
  // aligned with the molding layers): against the exact overlap volumes (products of interval
  // overlaps) a point rule misplaces a material interface by up to one row of points, whose
  // share of the element is w_max/2 <= pi/(2n) for n Gauss-Legendre points: tolerance
  // pi/(2n) x the largest jump of A between neighbouring layers.
  const fs::path d = work_dir("coarse");
  const Block b(8, 4, 4, 40.0, 20.0, 4.0);
  std::vector<double> A(6 * b.elements());
  for (std::size_t e = 0; e < b.elements(); ++e) {
    const auto a = known_A(b.centroid(e), b.L);
    std::copy(a.begin(), a.end(), A.begin() + 6 * e);
  }
  const std::string h5 = write_results(d, b, [](std::size_t) { return 0; }, {0}, {}, A);
  const FormedPart p = reports::read_formed_part(h5, map_options().structure);
  write_hex_inp(d / "coarse.inp", 4, 2, 2, b.L);
  const geometry::TargetMesh t = geometry::read_target_mesh((d / "coarse.inp").string());
  const StructuralMap m = reports::map_structure(p, t, map_options(4));
  double err = 0;
  for (std::size_t e = 0; e < t.n_elements(); ++e) {
    const int i = e % 4, j = (e / 4) % 2, k = static_cast<int>(e / 8);
    std::array<double, 6> mean{};
    for (int di = 0; di < 2; ++di)
      for (int dj = 0; dj < 2; ++dj)
        for (int dk = 0; dk < 2; ++dk) {
          const std::size_t s = (2 * i + di) + 8 * ((2 * j + dj) + 4 * (2 * k + dk));
          for (int c = 0; c < 6; ++c) mean[c] += A[6 * s + c] / 8;
        }
    const auto centre = known_A({10.0 * i + 5, 10.0 * j + 5, 2.0 * k + 1}, b.L);
    for (int c = 0; c < 6; ++c) {
      err = std::max(err, std::abs(m.orientation[6 * e + c] - mean[c]));
      EXPECT_NEAR(mean[c], centre[c], 1e-14);
    }
  }
  std::printf("coarse 2x2x2: max |A_mapped - mean of the 8| %.3e\n", err);
  EXPECT_LT(err, 1e-14);
  // the mapped mean is the source mean (A is averaged linearly); the RMS drops by the smoothing
  for (const auto& f : m.fields)
    if (f.field[0] == 'A') {
      EXPECT_NEAR(f.mapped_mean, f.source_mean, 1e-14) << f.field;
    }

  // Not aligned through the thickness: 3 target cells over the 4 molding layers.
  write_hex_inp(d / "skew.inp", 4, 2, 3, b.L);
  const geometry::TargetMesh ts = geometry::read_target_mesh((d / "skew.inp").string());
  double jump = 0;  // largest difference of A between neighbouring layers
  for (std::size_t e = 0; e + 32 < b.elements(); ++e)
    for (int c = 0; c < 6; ++c) jump = std::max(jump, std::abs(A[6 * (e + 32) + c] - A[6 * e + c]));
  for (int n : {4, 8}) {
    const StructuralMap ms = reports::map_structure(p, ts, map_options(n));
    double worst = 0;
    for (std::size_t e = 0; e < ts.n_elements(); ++e) {
      const int i = e % 4, j = (e / 4) % 2, k = static_cast<int>(e / 8);
      const double z0 = 4.0 * k / 3, z1 = 4.0 * (k + 1) / 3;
      std::array<double, 6> exact{};
      double vol = 0;
      for (int di = 0; di < 2; ++di)
        for (int dj = 0; dj < 2; ++dj)
          for (int l = 0; l < 4; ++l) {
            const double w = std::max(0.0, std::min(z1, l + 1.0) - std::max(z0, 1.0 * l));
            if (w <= 0) continue;
            const std::size_t s = (2 * i + di) + 8 * ((2 * j + dj) + 4 * l);
            vol += w;
            for (int c = 0; c < 6; ++c) exact[c] += w * A[6 * s + c];
          }
      for (int c = 0; c < 6; ++c) worst = std::max(worst, std::abs(ms.orientation[6 * e + c] - exact[c] / vol));
    }
    std::printf("non-aligned target, %d points per direction: max |A_mapped - A_exact| %.3e (%.3f of the largest layer jump %.3e)\n", n,
                worst, worst / jump, jump);
    EXPECT_LT(worst, M_PI / (2 * n) * jump) << n;
  }
}

TEST(StructuralMap, TetrahedralTargetCoversTheBlockWithItsVolume) {
  // Each cell of a 4 x 2 x 2 grid over the coarse block cut into 6 tetrahedra (Kuhn: along the
  // cell's diagonal), as C3D4 (and as C3D10 with mid-side nodes, which the map does not use):
  // every point found (coverage 1), the weights of the collapsed Gauss rule sum to the
  // block's volume (the A11 row's weight, 1e-12 relative), a uniform A maps to itself (1e-14).
  const fs::path d = work_dir("tet");
  const Block b(8, 4, 4, 40.0, 20.0, 4.0);
  std::vector<double> A;
  for (std::size_t e = 0; e < b.elements(); ++e) A.insert(A.end(), {0.6, 0.3, 0.1, 0.05, 0.0, 0.02});
  const std::string h5 = write_results(d, b, [](std::size_t) { return 0; }, {0}, {}, A);
  const FormedPart p = reports::read_formed_part(h5, map_options().structure);
  const Block g(4, 2, 2, 40.0, 20.0, 4.0);
  for (const bool quadratic : {false, true}) {
    std::ofstream f(d / "tet.inp");
    f << "*NODE\n";
    for (std::size_t i = 0; i < g.X.size() / 3; ++i) f << fmt::format("{}, {}, {}, {}\n", i + 1, g.X[3 * i], g.X[3 * i + 1], g.X[3 * i + 2]);
    std::size_t extra = g.X.size() / 3;
    std::vector<std::array<double, 3>> mids;
    f << "*ELEMENT, TYPE=" << (quadratic ? "C3D10" : "C3D4") << "\n";
    // Kuhn's 6 tetrahedra of a cube along the diagonal 0-6 (VTK corners): paths 0-1-2-6, 0-2-3-6, 0-3-7-6, 0-7-4-6, 0-4-5-6, 0-5-1-6
    constexpr int K[6][4] = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
    long id = 1;
    for (std::size_t e = 0; e < g.elements(); ++e)
      for (const auto& k : K) {
        std::int64_t n[4];
        for (int a = 0; a < 4; ++a) n[a] = g.hex[8 * e + k[a]];
        // positive volume: swap two corners when needed
        auto P = [&](int a) { return std::array<double, 3>{g.X[3 * n[a]], g.X[3 * n[a] + 1], g.X[3 * n[a] + 2]}; };
        const auto p0 = P(0), p1 = P(1), p2 = P(2), p3 = P(3);
        const double u[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]}, v[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]},
                     w[3] = {p3[0] - p0[0], p3[1] - p0[1], p3[2] - p0[2]};
        if (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0]) < 0) std::swap(n[1], n[2]);
        f << id++;
        for (int a = 0; a < 4; ++a) f << ", " << n[a] + 1;
        if (quadratic) {
          constexpr int E[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};  // Abaqus C3D10 mid-side order
          for (const auto& ed : E) {
            mids.push_back({0.5 * (g.X[3 * n[ed[0]]] + g.X[3 * n[ed[1]]]), 0.5 * (g.X[3 * n[ed[0]] + 1] + g.X[3 * n[ed[1]] + 1]),
                            0.5 * (g.X[3 * n[ed[0]] + 2] + g.X[3 * n[ed[1]] + 2])});
            f << ", " << ++extra;
          }
        }
        f << "\n";
      }
    f << "*NODE\n";
    for (std::size_t i = 0; i < mids.size(); ++i) f << fmt::format("{}, {}, {}, {}\n", g.X.size() / 3 + i + 1, mids[i][0], mids[i][1], mids[i][2]);
    f.close();
    const geometry::TargetMesh t = geometry::read_target_mesh((d / "tet.inp").string());
    ASSERT_EQ(t.n_elements(), 6 * g.elements());
    const StructuralMap m = reports::map_structure(p, t, map_options());
    double worst = 0;
    for (std::size_t e = 0; e < t.n_elements(); ++e) {
      EXPECT_NEAR(m.coverage[e], 1.0, 1e-12);
      for (int c = 0; c < 6; ++c) worst = std::max(worst, std::abs(m.orientation[6 * e + c] - A[c]));
    }
    EXPECT_LT(worst, 1e-14);
    ASSERT_EQ(m.fields[0].field, "A11");
    EXPECT_NEAR(m.fields[0].weight / (40.0 * 20.0 * 4.0), 1.0, 1e-12) << (quadratic ? "C3D10" : "C3D4");
    if (quadratic) continue;
    // the same tetrahedra as a gmsh file with boundary triangles and a line beside them: the
    // elements of the highest dimension are the target
    std::ofstream g(d / "tet.msh");
    g << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n" << t.n_nodes() << "\n";
    for (std::size_t i = 0; i < t.n_nodes(); ++i) g << fmt::format("{} {} {} {}\n", t.node_ids[i], t.nodes[3 * i], t.nodes[3 * i + 1], t.nodes[3 * i + 2]);
    g << "$EndNodes\n$Elements\n" << t.n_elements() + 3 << "\n";
    g << fmt::format("1 1 2 1 1 {} {}\n2 2 2 1 1 {} {} {}\n3 2 2 1 1 {} {} {}\n", t.node_ids[0], t.node_ids[1], t.node_ids[0], t.node_ids[1], t.node_ids[5],
                     t.node_ids[1], t.node_ids[6], t.node_ids[5]);
    for (std::size_t e = 0; e < t.n_elements(); ++e) {
      g << e + 4 << " 4 2 1 1";
      for (int a = 0; a < 4; ++a) g << " " << t.node_ids[t.connectivity[t.offsets[e] + a]];
      g << "\n";
    }
    g << "$EndElements\n";
    g.close();
    const geometry::TargetMesh tg = geometry::read_target_mesh((d / "tet.msh").string());
    EXPECT_FALSE(tg.shells);
    ASSERT_EQ(tg.n_elements(), t.n_elements());
    EXPECT_EQ(tg.types[0], "C3D4");
    const StructuralMap mg = reports::map_structure(p, tg, map_options());
    EXPECT_NEAR(mg.fields[0].weight / (40.0 * 20.0 * 4.0), 1.0, 1e-12) << "tet.msh";
  }
}

/// S4R shells over [0, L0] x [0, L1] at height z (node order reversed: normal -z).
void write_shell_inp(const fs::path& path, int nx, int ny, const double L[2], double z, bool reversed = false) {
  std::ofstream f(path);
  f << "*NODE\n";
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) f << fmt::format("{}, {:.15g}, {:.15g}, {:.15g}\n", 1 + i + (nx + 1) * j, L[0] * i / nx, L[1] * j / ny, z);
  f << "*ELEMENT, TYPE=S4R, ELSET=SHELLS\n";
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = 1 + i + (nx + 1) * j, b = a + 1, c = b + nx + 1, e = a + nx + 1;
      if (reversed) f << fmt::format("{}, {}, {}, {}, {}\n", 1 + i + nx * j, a, e, c, b);
      else f << fmt::format("{}, {}, {}, {}, {}\n", 1 + i + nx * j, a, b, c, e);
    }
}

/// The same as a gmsh MSH 2.2 file (quadrangles, type 3).
void write_shell_msh(const fs::path& path, int nx, int ny, const double L[2], double z) {
  std::ofstream f(path);
  f << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n" << (nx + 1) * (ny + 1) << "\n";
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) f << fmt::format("{} {:.15g} {:.15g} {:.15g}\n", 1 + i + (nx + 1) * j, L[0] * i / nx, L[1] * j / ny, z);
  f << "$EndNodes\n$Elements\n" << nx * ny << "\n";
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = 1 + i + (nx + 1) * j;
      f << fmt::format("{} 3 2 1 1 {} {} {} {}\n", 1 + i + nx * j, a, a + 1, a + nx + 2, a + nx + 1);
    }
  f << "$EndElements\n";
}

TEST(StructuralMap, ShellTargetGetsOnePlyPerLayerWithItsThickness) {
  // (c) A flat laminate LFT 1 mm / WFT 2 mm / LFT 1 mm (10 x 2 x 4 elements, 100 x 20 mm),
  // then the same tapered: every z scaled by 1 + 0.5 x/L, so each layer's thickness varies
  // linearly along x. A shell target of 5 x 2 S4R: three plies per element in the order of the
  // normal, each ply's thickness the layer's mean over the element (exact for the linear taper
  // with the Gauss rule) and the crossings found by bisection: 1e-8 mm (the inside test's
  // tolerance, 1e-9 of the element's parametric coordinates).
  const fs::path d = work_dir("shell");
  const Block b(10, 2, 4, 100.0, 20.0, 4.0);
  auto layer_of = [&](std::size_t e) { const int k = b.k_of(e); return k == 0 ? 0 : k == 3 ? 2 : 1; };
  std::vector<double> A(6 * b.elements());
  for (std::size_t e = 0; e < b.elements(); ++e) {
    const auto a = known_A(b.centroid(e), b.L);
    std::copy(a.begin(), a.end(), A.begin() + 6 * e);
  }
  const double L2[2] = {100.0, 20.0};
  for (const bool tapered : {false, true}) {
    const fs::path dd = d / (tapered ? "tapered" : "flat");
    fs::create_directories(dd);
    std::vector<double> x = b.X;
    if (tapered)
      for (std::size_t i = 0; i < x.size() / 3; ++i) x[3 * i + 2] *= 1 + 0.5 * x[3 * i] / 100.0;
    const std::string h5 = write_results(dd, b, layer_of, {0, 1, 0}, x, A);
    const FormedPart p = reports::read_formed_part(h5, map_options().structure);
    struct Case {
      std::string name;
      double z;
      bool reversed, msh;
    };
    for (const Case& c : {Case{"mid", 2.0, false, false}, Case{"bottom", 0.0, false, false}, Case{"reversed", 2.0, true, false},
                          Case{"msh", 2.0, false, true}}) {
      const fs::path f = dd / (c.name + (c.msh ? ".msh" : ".inp"));
      if (c.msh) write_shell_msh(f, 5, 2, L2, c.z);
      else write_shell_inp(f, 5, 2, L2, c.z, c.reversed);
      const geometry::TargetMesh t = geometry::read_target_mesh(f.string());
      ASSERT_TRUE(t.shells);
      const StructuralMap m = reports::map_structure(p, t, map_options());
      double worst = 0, worst_offset = 0;
      for (std::size_t e = 0; e < t.n_elements(); ++e) {
        ASSERT_EQ(m.ply_offsets[e + 1] - m.ply_offsets[e], 3) << c.name << " element " << e;
        const double xc = 20.0 * (e % 5) + 10.0, s = tapered ? 1 + 0.5 * xc / 100.0 : 1.0;
        const double expect[3] = {1.0 * s, 2.0 * s, 1.0 * s};
        for (int k = 0; k < 3; ++k) {
          const std::int64_t q = m.ply_offsets[e] + k;
          EXPECT_EQ(m.ply_layer[q], c.reversed ? 2 - k : k) << c.name;
          worst = std::max(worst, std::abs(m.ply_thickness[q] - expect[k]));
        }
        // OFFSET: the reference surface at z relative to the laminate [0, 4 s]: -(2 s - z)/(4 s)
        // (for the taper only where the element's mean is that of its centre: flat targets)
        if (!tapered) worst_offset = std::max(worst_offset, std::abs(m.offset[e] - (c.reversed ? -1 : 1) * -(2.0 - c.z) / 4.0));
        // the woven ply's warp: the material angle 30 deg (flat: F = I)
        const std::int64_t w = m.ply_offsets[e] + 1;
        if (!tapered) {
          EXPECT_NEAR(std::abs(m.ply_axes[9 * w] * std::cos(M_PI / 6) + m.ply_axes[9 * w + 1] * std::sin(M_PI / 6)), 1.0, 1e-9) << c.name;
        }
      }
      std::printf("shell %s%s: max |ply thickness - layer thickness| %.3e mm, max |offset - expected| %.3e\n", tapered ? "tapered " : "",
                  c.name.c_str(), worst, worst_offset);
      EXPECT_LT(worst, 1e-8) << c.name;  // a point is inside within 1e-9 in the element's parametric coordinates
      EXPECT_LT(worst_offset, 1e-8) << c.name;
      EXPECT_NEAR(m.covered_fraction, 1.0, 1e-12);
    }
  }
}

// ------------------------------------------------------------------------------------------
// The command on lamiflow runs

const std::string LFT_SETS =
    " --set structure.lft.fibre_modulus=72000 --set structure.lft.fibre_poisson=0.22"
    " --set structure.lft.matrix_modulus=1500 --set structure.lft.matrix_poisson=0.35"
    " --set structure.lft.fibre_volume_fraction=0.2";

/// A lamiflow run of the unmoved 100 x 5 x 5 mm LFT bar (tests/support/ccx.hpp), planar random A0.
fs::path plate_run(const std::string& name) {
  const fs::path d = work_dir(name);
  test::run_unmoved_bar(d, "[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]");
  return d;
}

/// Clamps NXMIN, loads NXMAX with P = 10 N along -z spread over its nodes, solves DECK and
/// returns the mean z deflection of NXMAX.
double cantilever_tip(const fs::path& d, const std::string& deck, const std::string& job, const std::string& dofs = "1, 3") {
  return test::cantilever_tip_of_deck(d, deck, job, 10.0, dofs).w;
}

TEST(StructuralMapCcx, MappedPlateSolvesAndDeflectsAsTheDirectExport) {
  // (d) The cantilever of test_structural_ccx.cpp (planar random GF/PP, uniform A): the direct
  // export (40 x 2 x 4 C3D8I) against the map onto another mesh of the same plate (20 x 2 x 4
  // C3D8I, ids from 1001): CalculiX solves both; the uniform A maps to the same stiffness, so
  // only the discretisation differs (C3D8I is exact in the pure bending of rectangles, not in
  // the shear and the clamp's 3-D zone): tolerance 0.5 %. Mapped onto a 40 x 2 x 4 mesh (the
  // molding mesh with other ids): 1e-6, the digits of ccx's print.
  const fs::path d = plate_run("ccx_plate");
  auto r = test::run_cli("export " + (d / "run").string() + " --format abaqus -o " + (d / "direct.inp").string() + LFT_SETS);
  ASSERT_EQ(r.rc, 0) << r.out;
  const double L[3] = {100.0, 5.0, 5.0};
  write_hex_inp(d / "target.inp", 20, 2, 4, L, nullptr, "C3D8I", 1001);
  const auto t0 = std::chrono::steady_clock::now();
  r = test::run_cli("map " + (d / "run").string() + " " + (d / "target.inp").string() + " -o " + (d / "mapped.inp").string() + LFT_SETS);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("mapping quality"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(d / "mapped.map.json"));
  EXPECT_NE(read_text(d / "mapped.map.json").find("\"target\": \"target.inp\""), std::string::npos) << read_text(d / "mapped.map.json");
  EXPECT_NE(read_text(d / "mapped.map.json").find("\"covered_fraction\": 1"), std::string::npos) << read_text(d / "mapped.map.json");
  EXPECT_EQ(read_text(d / "mapped.inp").rfind("*HEADING\n", 0), 0u);
  EXPECT_NE(read_text(d / "mapped.inp").find("** mapping quality"), std::string::npos);
  // and onto the molding mesh itself with other ids (1001 on): only the mapping differs
  write_hex_inp(d / "same.inp", 40, 2, 4, L, nullptr, "C3D8I", 1001);
  r = test::run_cli("map " + (d / "run").string() + " " + (d / "same.inp").string() + " -o " + (d / "same_out.inp").string() + LFT_SETS);
  ASSERT_EQ(r.rc, 0) << r.out;
  const double w_direct = cantilever_tip(d, "direct.inp", "direct_job");
  const double w_mapped = cantilever_tip(d, "mapped.inp", "mapped_job");
  const double w_same = cantilever_tip(d, "same_out.inp", "same_job");
  std::printf("mapped plate: direct export %.6f mm, mapped onto 20 x 2 x 4 %.6f mm (%.3f %%), onto 40 x 2 x 4 %.6f mm (%.2e %%) (map %.2f s)\n",
              w_direct, w_mapped, 100 * (w_mapped / w_direct - 1), w_same, 100 * (w_same / w_direct - 1), seconds);
  EXPECT_NEAR(w_mapped / w_direct, 1.0, 0.005);
  EXPECT_NEAR(w_same / w_direct, 1.0, 1e-6);  // ccx prints 7 digits
  // Each map is recorded in RUN_DIR/maps/ and the run's report shows its quality table.
  EXPECT_TRUE(fs::exists(d / "run" / "maps" / "mapped.map.json"));
  r = test::run_cli("report " + (d / "run").string() + " --no-vtk --no-view3d --no-images");
  ASSERT_EQ(r.rc, 0) << r.out;
  const std::string html = read_text(d / "run" / "report" / "index.html");
  EXPECT_NE(html.find("<h3>Map onto target.inp (160 solid elements"), std::string::npos);
  EXPECT_NE(html.find("<h3>Map onto same.inp (320 solid elements"), std::string::npos);
  EXPECT_NE(html.find("Covered 100 % of the target"), std::string::npos);
  EXPECT_NE(html.find("<td>A11</td>"), std::string::npos);
}

TEST(StructuralMapCcx, CompositeShellOfTheLaminateDeflectsAsTheSolidExport) {
  // (c) through a solver: the flat laminate LFT 1 / WFT 2 / LFT 1 mm, 100 x 20 mm (20 x 2 x 4
  // elements, uniform planar random A, warp at 30 deg), as the direct solid export (C3D8I) and
  // mapped onto 10 x 2 S8R shells at its mid-plane (a composite section of 3 plies; CalculiX
  // takes composites on S8R and S6 only, and expands them into C3D20R through the plies).
  // Clamped at x = 0, 10 N at x = 100: the tip deflections within 2 %.
  const fs::path d = work_dir("shell_ccx");
  const Block b(20, 2, 4, 100.0, 20.0, 4.0);
  std::vector<double> A;
  for (std::size_t e = 0; e < b.elements(); ++e) A.insert(A.end(), {0.5, 0.5, 0.0, 0.0, 0.0, 0.0});
  const std::string h5 = write_results(d, b, [&](std::size_t e) { const int k = b.k_of(e); return k == 0 ? 0 : k == 3 ? 2 : 1; }, {0, 1, 0}, {}, A);
  reports::StructuralMapOptions o = map_options();
  reports::export_structure(h5, (d / "solid.inp").string(), o.structure);
  {
    const int nx = 10, ny = 2;
    std::ofstream f(d / "s8r.inp");
    f << "*NODE\n";
    auto node = [&](int i, int j) { return 1 + i + (2 * nx + 1) * j; };  // on a grid of half elements
    for (int j = 0; j <= 2 * ny; ++j)
      for (int i = 0; i <= 2 * nx; ++i)
        if (i % 2 == 0 || j % 2 == 0) f << fmt::format("{}, {}, {}, 2.0\n", node(i, j), 100.0 * i / (2 * nx), 20.0 * j / (2 * ny));
    f << "*ELEMENT, TYPE=S8R\n";
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int I = 2 * i, J = 2 * j;
        f << fmt::format("{}, {}, {}, {}, {}, {}, {}, {}, {}\n", 1 + i + nx * j, node(I, J), node(I + 2, J), node(I + 2, J + 2), node(I, J + 2),
                         node(I + 1, J), node(I + 2, J + 1), node(I + 1, J + 2), node(I, J + 1));
      }
  }
  const geometry::TargetMesh t = geometry::read_target_mesh((d / "s8r.inp").string());
  const StructuralMap m = reports::map_run(h5, t, (d / "shell.inp").string(), o);
  for (std::size_t e = 0; e < t.n_elements(); ++e) ASSERT_EQ(m.ply_offsets[e + 1] - m.ply_offsets[e], 3);
  EXPECT_TRUE(fs::exists(d / "shell.map.json"));
  const double w_solid = cantilever_tip(d, "solid.inp", "solid_job");
  const double w_shell = cantilever_tip(d, "shell.inp", "shell_job", "1, 6");
  std::printf("laminate cantilever: solid export (C3D8I) %.6f mm, mapped composite S8R %.6f mm, difference %.3f %%\n", w_solid, w_shell,
              100 * (w_shell / w_solid - 1));
  EXPECT_NEAR(w_shell / w_solid, 1.0, 0.02);
}

TEST(StructuralMapCli, BadInputNamesElementsKeysAndLines) {
  // (e) and the rest of the bad input: exit 2 with the elements and their positions, the keys,
  // the file and line; an output that cannot be written exit 4.
  const fs::path d = plate_run("bad_input");
  const std::string run = (d / "run").string();
  const double L[3] = {100.0, 5.0, 5.0}, far[3] = {1000.0, 0.0, 0.0};
  write_hex_inp(d / "far.inp", 20, 1, 1, L, far);
  auto r = test::run_cli("map " + run + " " + (d / "far.inp").string() + " -o " + (d / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("20 of 20 target elements do not overlap the formed part"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("element 1 at (1002.5, 2.5, 2.5) mm"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("element 10 at (1047.5, 2.5, 2.5) mm"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("element 11 at"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("and 10 more"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(d / "x.inp"));
  // half outside: only those named
  const double half[3] = {50.0, 0.0, 0.0};
  write_hex_inp(d / "half.inp", 4, 1, 1, L, half);
  r = test::run_cli("map " + run + " " + (d / "half.inp").string() + " -o " + (d / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("2 of 4 target elements"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("element 3 at (112.5, 2.5, 2.5) mm; element 4 at (137.5, 2.5, 2.5) mm"), std::string::npos) << r.out;
  // missing fibre and matrix properties: the keys (as the export)
  write_hex_inp(d / "ok.inp", 10, 1, 1, L);
  r = test::run_cli("map " + run + " " + (d / "ok.inp").string() + " -o " + (d / "x.inp").string());
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("the map needs the LFT's fibre and matrix properties"), std::string::npos) << r.out;
  for (const char* key : {"structure.lft.fibre_modulus", "structure.lft.matrix_poisson", "structure.lft.fibre_volume_fraction"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key << ": " << r.out;
  // an unsupported element type: file, line and what is admissible
  {
    std::ofstream f(d / "c3d20.inp");
    f << "*HEADING\nquadratic bricks\n*NODE\n1, 0, 0, 0\n*ELEMENT, TYPE=C3D20R, ELSET=E\n1, 1, 1, 1\n";
  }
  r = test::run_cli("map " + run + " " + (d / "c3d20.inp").string() + " -o " + (d / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("c3d20.inp:5: *ELEMENT, TYPE=C3D20R is not supported (admissible: C3D8, C3D8R"), std::string::npos) << r.out;
  // a node that no *NODE defines, and a malformed coordinate
  {
    std::ofstream f(d / "dangling.inp");
    f << "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 1, 1, 0\n*ELEMENT, TYPE=S3\n7, 1, 2, 9\n";
    std::ofstream g(d / "garbled.inp");
    g << "*NODE\n1, 0, zero, 0\n";
  }
  r = test::run_cli("map " + run + " " + (d / "dangling.inp").string() + " -o " + (d / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("dangling.inp:6: element 7 uses node 9, which no *NODE defines"), std::string::npos) << r.out;
  r = test::run_cli("map " + run + " " + (d / "garbled.inp").string() + " -o " + (d / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("garbled.inp:2: 'zero' is not a number"), std::string::npos) << r.out;
  // a .msh with second-order elements (gmsh type 17, 20-node hexahedron): not admissible
  {
    std::ofstream f(d / "hex20.msh");
    f << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n20\n";
    for (int i = 1; i <= 20; ++i) f << i << " " << i << " 0 0\n";
    f << "$EndNodes\n$Elements\n1\n1 17 2 1 1";
    for (int i = 1; i <= 20; ++i) f << " " << i;
    f << "\n$EndElements\n";
  }
  r = test::run_cli("map " + run + " " + (d / "hex20.msh").string() + " -o " + (d / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("gmsh element type 17"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("admissible: 8-node hexahedra"), std::string::npos) << r.out;
  // a collapsed hexahedron (its top on its bottom): no volume
  {
    std::ofstream f(d / "flat.inp");
    f << "*NODE\n1, 0, 0, 1\n2, 5, 0, 1\n3, 5, 5, 1\n4, 0, 5, 1\n*ELEMENT, TYPE=C3D8R\n1, 1, 2, 3, 4, 1, 2, 3, 4\n";
  }
  r = test::run_cli("map " + run + " " + (d / "flat.inp").string() + " -o " + (d / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("flat.inp: 1 target elements have no volume (degenerate): 1"), std::string::npos) << r.out;
  // an output that cannot be written: exit 4
  r = test::run_cli("map " + run + " " + (d / "ok.inp").string() + " -o " + (d / "no_such_folder" / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 4) << r.out;
  EXPECT_NE(r.out.find("cannot be written"), std::string::npos) << r.out;
  // and the good one
  r = test::run_cli("map " + run + " " + (d / "ok.inp").string() + " -o " + (d / "ok_out.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 0) << r.out;
}

}  // namespace
}  // namespace lamiflow
