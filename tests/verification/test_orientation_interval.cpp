/// Orientation update interval (time.orientation_interval = k, core/README.md "Run time against
/// error"): the solver's element kernel integrates Eq. (9) once every k steps over the
/// accumulated time k dt with the velocity gradient of the update step. One element in simple
/// shear (v1 = gdot x2, every node prescribed: L12 = gdot exactly, constant) is compared
/// with the V5 reference curves of tests/data/fiber_orientation at each of their rows.
/// Explicit Euler over the step h = k dt has a global error c h: the error must stay within
/// its first-order bound for k = 1, 10, 100, and grow as k (order 1 in k dt).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "app/case_file.hpp"
#include "app/model_builder.hpp"
#include "core/simulation.hpp"

namespace lamiflow::test {
namespace {

/// Solver step (s) at shear rate 1/s: a strain increment of 1e-3 a step, that of the battery
/// carrier's LFT at 20 mm/s over a 4 mm charge and dt = 1e-4 s (v/h dt = 5e-4) within 2x.
constexpr double DT = 1e-3;

/// First-order bound of explicit Euler: max |A - A_ref| <= C_EULER h, h = k dt the update step
/// (s at gdot = 1/s: a strain increment). The leading global error of Euler is (h/2) times
/// the integral of d2A/dt2 over the time before the flow contracts errors onto the aligned
/// state. Here (quadratic closure, xi = 1, planar isotropic A0)
/// A12 = gdot t / (2 + (gdot t)^2) (the reference rows follow it to 1e-10), whose second
/// derivative peaks at 0.52 gdot^2 (gdot t = 0.6), and alignment takes about 2/gdot: the bound
/// (h/2) 0.52 gdot^2 (2/gdot) = 0.52 h, so C_EULER = 0.5 (per unit shear rate). Measured
/// 0.16 (both cases below, the largest error at t = 1 s).
constexpr double C_EULER = 0.5;
/// Order of the error in h between k = 10 and k = 100: 1 for Euler; 0.8-1.2 allows the O(h^2)
/// term of the largest step (h = 0.1: 10 % of the leading term). Measured 1.02.
constexpr double ORDER_MIN = 0.8, ORDER_MAX = 1.2;

std::filesystem::path reference_file(const std::string& name) {
  return std::filesystem::path(LAMIFLOW_TEST_DATA) / "fiber_orientation" / name;
}

/// Reference rows in our order t, A11, A22, A33, A12, A13, A23 (files: t, A11, A12, A13,
/// A22, A23, A33; README of the reference folder).
std::vector<std::array<double, 7>> read_reference(const std::string& name) {
  std::ifstream in(reference_file(name));
  std::vector<std::array<double, 7>> rows;
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,A11,A12,A13,A22,A23,A33") << name;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() != 7) {
      ADD_FAILURE() << name << ": row with " << v.size() << " columns";
      continue;
    }
    rows.push_back({v[0], v[1], v[4], v[6], v[2], v[3], v[5]});
  }
  return rows;
}

/// A of element 0 at every history sample (history_every = 1: every step).
class OrientationSamples final : public OutputSink {
 public:
  void on_history(const Simulation& s) override {
    samples.push_back({s.time(), s.orientation(0)[0], s.orientation(1)[0], s.orientation(2)[0],
                       s.orientation(3)[0], s.orientation(4)[0], s.orientation(5)[0]});
  }
  std::vector<std::array<double, 7>> samples;
};

/// One 1 mm cube in simple shear v1 = x2 (gdot = 1/s), all nodes prescribed, fixed step DT.
std::string shear_case(double t_end, const std::string& material) {
  return fmt::format(R"(
[mesh]
type = "block"
[mesh.block]
size = [1.0, 1.0, 1.0]
divisions = [1, 1, 1]
[materials.lft]
type = "suspension"
A0 = [0.5, 0.5, 0.0, 0.0, 0.0, 0.0]
{}
[[bc]]
type = "velocity"
nodes = "ymax"
components = ["x"]
velocity = 1.0
[[bc]]
type = "fixed"
nodes = "ymin"
components = ["x"]
[[bc]]
type = "fixed"
nodes = "all"
components = ["y", "z"]
[time]
end_time = {}
dt = {}
[output]
write_frames = false
history_every = 1
progress_seconds = 0
)", material, t_end, DT);
}

struct IntervalError {
  double max_error = 0.0;  ///< max over reference rows and components of |A - A_ref|
  double at_time = 0.0;
  std::size_t rows = 0;    ///< reference rows compared
};

/// Runs the shear case with orientation_interval = k and compares A at every reference row.
IntervalError run_interval(long k, const std::string& reference, const std::string& material) {
  const auto ref = read_reference(reference);
  EXPECT_GE(ref.size(), 2u);
  if (ref.size() < 2) return {};
  const Case c = app::parse_case(shear_case(ref.back()[0], material), "shear.toml",
                                 {fmt::format("time.orientation_interval={}", k)});
  Simulation sim(app::make_model(c));
  OrientationSamples rec;
  sim.run(&rec);
  IntervalError r;
  std::size_t j = 0;
  for (const auto& row : ref) {
    // The sample at the step that lands on the row's time (to round-off in the summed steps).
    while (j + 1 < rec.samples.size() && rec.samples[j][0] < row[0] - 0.25 * DT) ++j;
    if (std::abs(rec.samples[j][0] - row[0]) > 0.25 * DT) {
      ADD_FAILURE() << "no step at t = " << row[0];
      continue;
    }
    ++r.rows;
    for (int i = 1; i < 7; ++i) {
      const double e = std::abs(rec.samples[j][i] - row[i]);
      if (e > r.max_error) {
        r.max_error = e;
        r.at_time = row[0];
      }
    }
  }
  return r;
}

void expect_first_order(const std::string& reference, const std::string& material) {
  std::array<IntervalError, 3> e;
  const long ks[3] = {1, 10, 100};
  for (int i = 0; i < 3; ++i) {
    e[i] = run_interval(ks[i], reference, material);
    std::printf("%s, k = %ld (h = %g s): max |A - A_ref| = %.3e at t = %g s over %zu rows\n", reference.c_str(),
                ks[i], ks[i] * DT, e[i].max_error, e[i].at_time, e[i].rows);
    EXPECT_EQ(e[i].rows, 201u);
    EXPECT_LE(e[i].max_error, C_EULER * ks[i] * DT) << "k = " << ks[i];
  }
  const double order = std::log10(e[2].max_error / e[1].max_error);
  std::printf("%s: order in k dt between k = 10 and 100: %.3f; error ratio k = 10 / k = 1: %.2f\n", reference.c_str(),
              order, e[1].max_error / e[0].max_error);
  EXPECT_GE(order, ORDER_MIN);
  EXPECT_LE(order, ORDER_MAX);
  // Between k = 1 and 10 the error grows too (by more than half the factor 10 of the step;
  // measured 10.05).
  EXPECT_GE(e[1].max_error / e[0].max_error, 5.0);
}

TEST(OrientationInterval, JefferyQuadraticFastPathIsFirstOrderInTheUpdateStep) {
  // The solver's default: Jeffery, quadratic closure, Euler (the fast pack path), xi = 1.
  expect_first_order("fo_shear_planiso_xi1_jeffery_quadratic.csv", "");
}

TEST(OrientationInterval, FolgarTuckerHybridGeneralPathIsFirstOrderInTheUpdateStep) {
  // The lane-by-lane path (orientation::advance), Folgar-Tucker C_I = 0.01, hybrid closure.
  expect_first_order("fo_shear_planiso_xi1_ft_hybrid.csv", "model = \"folgar-tucker\"\nC_I = 0.01\nclosure = \"hybrid\"");
}

TEST(OrientationInterval, IntervalOneIsTheEveryStepUpdate) {
  // k = 1 is the seed's A2.1 update, bit for bit: the key's default changes nothing.
  const auto ref = read_reference("fo_shear_planiso_xi1_jeffery_quadratic.csv");
  ASSERT_FALSE(ref.empty());
  OrientationSamples a, b;
  {
    Simulation sim(app::make_model(app::parse_case(shear_case(2.0, ""), "shear.toml")));
    sim.run(&a);
  }
  {
    Simulation sim(app::make_model(app::parse_case(shear_case(2.0, ""), "shear.toml", {"time.orientation_interval=1"})));
    sim.run(&b);
  }
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i)
    for (int c = 0; c < 7; ++c) ASSERT_EQ(a.samples[i][c], b.samples[i][c]) << i;
  // Between updates A is held: with k = 7 it changes only at steps 0, 7, 14, ...
  OrientationSamples h;
  Simulation sim(app::make_model(app::parse_case(shear_case(0.1, ""), "shear.toml", {"time.orientation_interval=7"})));
  sim.run(&h);
  ASSERT_GT(h.samples.size(), 50u);
  for (std::size_t i = 1; i + 1 < h.samples.size(); ++i) {
    const bool changed = h.samples[i][4] != h.samples[i - 1][4];
    EXPECT_EQ(changed, i % 7 == 0) << "step " << i;
  }
}

}  // namespace
}  // namespace lamiflow::test
