/// V4 (rheometer with rigid platens), the anisotropic disk flow of seed Fig. A6 against V3(b)-(d)
/// with rigid molds, and V7 (pressed block, frictionless and Coulomb sliding on an inclined
/// plane) of tests/verification/VERIFICATION.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tests/support/run_case.hpp"

namespace lamiflow::test {
namespace {

constexpr double ETA_E = 4.7, ETA_S = 0.094;
constexpr double ETA_STAR = ETA_S + (ETA_E - 3 * ETA_S) / 12.0;

/// Quarter-disk area of the mesh at z = 0 (fan over the rim nodes sorted by angle).
double meshed_quarter_area(const Mesh& m) {
  std::vector<std::pair<double, double>> rim;
  for (std::int32_t n : m.node_sets.at("rim"))
    if (m.z[n] == 0.0) rim.emplace_back(m.x[n], m.y[n]);
  std::sort(rim.begin(), rim.end(), [](auto a, auto b) { return std::atan2(a.second, a.first) < std::atan2(b.second, b.first); });
  double a = 0.0;
  for (std::size_t i = 0; i + 1 < rim.size(); ++i) a += 0.5 * (rim[i].first * rim[i + 1].second - rim[i + 1].first * rim[i].second);
  return a;
}

// ---------------------------------------------------------------------------------------------
// V4: the rheometer scene, 9.5 -> 6 mm at 0.1 mm/s between frictionless rigid platens.
// ---------------------------------------------------------------------------------------------
/// V4 force against V3(a): the bound. Measured on this mesh: <= 0.6 %, which is the
/// V10 inertia term of the mass scaling (0.1-0.6 %).
constexpr double TOL_RHEOMETER_FORCE = 0.02;
/// Rigid-platen penetration: the contact is a kinematic constraint; measured 1e-15 mm.
constexpr double TOL_PENETRATION = 1e-9;

TEST(V4Rheometer, ForceHistoryAndApparentViscosity) {
  // Two layers through the thickness instead of four: 4x fewer steps, the same homogeneous flow.
  auto r = run_scene("rheometer.toml", {"layers[0].divisions=2"});
  const Simulation& s = *r->sim;
  const auto& h = s.history();
  const double a0 = meshed_quarter_area(s.mesh());
  const double v = 0.1, h0 = 9.5;
  double max_err = 0.0, max_pen = 0.0;
  double sum_sigma = 0.0, sum_rate = 0.0;
  int n_window = 0;
  for (std::size_t i = 0; i < h.at("time").size(); ++i) {
    const double t = h.at("time")[i], gap = h.at("gap")[i], f = h.at("press_force")[i];
    max_pen = std::max(max_pen, h.at("max_penetration")[i]);
    if (t < 2.0) continue;  // the platen ramps up to speed over 1 s
    const double f_exact = 3.0 * ETA_STAR * v / gap * a0 * h0 / gap;
    max_err = std::max(max_err, std::abs(f / f_exact - 1.0));
    // Seed Eqs. (1)-(2): sigma = 4 F h / (pi phi0^2 h0), eps = ln(h0/h), rate = hdot/h; the
    // window eps in [0.2, 1] is clipped to the data (eps reaches ln(9.5/6) = 0.46).
    const double eps = std::log(h0 / gap);
    if (eps >= 0.2 && eps <= 1.0) {
      sum_sigma += 4.0 * (4.0 * f) * gap / (M_PI * 100.0 * 100.0 * h0);
      sum_rate += h.at("press_speed")[i] / gap;
      ++n_window;
    }
  }
  EXPECT_LE(max_err, TOL_RHEOMETER_FORCE);
  EXPECT_LE(max_err, 1e-2) << "measured 0.6 %; more means a regression";
  EXPECT_LE(max_pen, TOL_PENETRATION);
  ASSERT_GT(n_window, 10);
  // Apparent squeeze viscosity: 3 eta* = 1.387 MPa*s for Table 2 (V4), not eta_E = 4.7. The
  // mesh's polygonal area is 0.64 % below pi R0^2 and inertia adds up to 0.6 %: 2 % bound.
  const double eta_apparent = (sum_sigma / n_window) / (sum_rate / n_window);
  EXPECT_NEAR(eta_apparent / (3.0 * ETA_STAR), 1.0, 0.02);
  EXPECT_NEAR(h.at("gap").back(), 6.0, 1e-9);
  EXPECT_LE(std::abs(h.at("energy_error").back()) / h.at("external_work").back(), 0.01);  // V8
}

// ---------------------------------------------------------------------------------------------
// Selective mass scaling (core/README.md "Selective mass scaling"): the rheometer with thin layers
// (4 x 2.4 mm against about 6 mm in plane) at a coarse mass-scaling target, lumped and by
// columns. The V10 inertia term of the squeeze is the radial (in-plane) inertia, which the
// columns carry with their translational mass only.
// ---------------------------------------------------------------------------------------------
struct InertiaRun {
  double max_dev = 0.0;      ///< max over t >= 5 s of |F / F_exact(V10 with the sample's density) - 1|
  double max_err = 0.0;      ///< max over t >= 5 s of |F / F_inertia-free - 1|
  double added = 0.0, relative = 0.0, energy = 0.0, pen = 0.0, ke_w = 0.0;
  long steps = 0;
};
InertiaRun rheometer_inertia(const std::string& mode) {
  auto r = run_scene("rheometer.toml", {"layers[0].divisions=4", "time.target_dt=3e-3",
                                        "time.selective_mass=\"" + mode + "\""});
  const Simulation& s = *r->sim;
  const auto& h = s.history();
  const double a0 = meshed_quarter_area(s.mesh());
  const double v = 0.1, h0 = 9.5, R0 = 50.0;
  InertiaRun out;
  for (std::size_t i = 0; i < h.at("time").size(); ++i) {
    out.pen = std::max(out.pen, h.at("max_penetration")[i]);
    if (h.at("time")[i] < 5.0) continue;  // ramp (1 s) and the decay of its start-up transient
    const double gap = h.at("gap")[i];
    const double rho = 1.455e-9 * (1.0 + h.at("added_mass_ratio")[i]);  // translational with columns
    const double R = R0 * std::sqrt(h0 / gap);
    const double f0 = 3.0 * ETA_STAR * v / gap * a0 * h0 / gap;
    const double v10 = rho * (v / gap) * R * R / (16.0 * ETA_STAR);
    out.max_dev = std::max(out.max_dev, std::abs(h.at("press_force")[i] / (f0 * (1.0 + v10)) - 1.0));
    out.max_err = std::max(out.max_err, std::abs(h.at("press_force")[i] / f0 - 1.0));
  }
  out.added = h.at("added_mass_ratio").back();
  out.relative = r->summary.selective_mass_ratio;
  out.energy = std::abs(h.at("energy_error").back()) / h.at("external_work").back();
  out.ke_w = r->summary.ke_w_max_late;
  out.steps = r->summary.steps;
  return out;
}

/// With columns the force follows V10 with the translational density: the homogeneous squeeze
/// has no other error on this mesh than the volume error and the decaying start-up transient
/// (measured with the viscous hourglass 8e-5 from t = 5 s on, 2.9e-4 at 4.2 s). The physical
/// hourglass (the default) bounds the in-plane hourglass modes' damping in the translational
/// step too, which on this O-grid's distorted elements adds 38 % translational mass (1.8e5 ->
/// 2.5e5) and makes the start-up transient ring longer: measured 5.9e-4; 1e-3.
constexpr double TOL_V10_COLUMNS = 1e-3;

TEST(SelectiveMass, RheometerInertiaFollowsTheTranslationalMass) {
  const InertiaRun lumped = rheometer_inertia("off");
  const InertiaRun cols = rheometer_inertia("columns");
  // The same stable step (the relative modes get the lumped mass) ...
  EXPECT_NEAR(static_cast<double>(cols.steps) / static_cast<double>(lumped.steps), 1.0, 0.05);
  EXPECT_NEAR(cols.relative / lumped.added, 1.0, 0.05);
  // ... with a translational mass the in-plane size sets: measured 11x less (2.0e6 -> 1.8e5).
  EXPECT_LT(cols.added, lumped.added / 5.0);
  // The force is the closed form with the V10 term of that mass; the lumped run rings (its
  // mass is 11x larger) and carries up to 2.4 % of inertia; with columns 0.22 %.
  EXPECT_LE(cols.max_dev, TOL_V10_COLUMNS);
  EXPECT_LT(cols.max_err, 0.004);
  EXPECT_GT(lumped.max_err, 0.015);
  EXPECT_LT(cols.ke_w, lumped.ke_w / 4.0);
  EXPECT_LE(cols.energy, 1e-3);  // V8
  EXPECT_LE(cols.pen, TOL_PENETRATION);
}

TEST(SelectiveMass, StableAtTheEstimateAndStopsCleanlyBeyondIt) {
  // Eight 1.2 mm layers (in-plane 6 mm): measured stable at 1.2 x the estimated step,
  // unstable at 1.4 x. At the default safety (0.9) it runs; at 2 x it stops with an error.
  auto ok = run_scene("rheometer.toml", {"layers[0].divisions=8", "time.target_dt=3e-3", "press.final_gap=8",
                                         "time.selective_mass=\"columns\""});
  EXPECT_LE(std::abs(last_value(*ok->sim, "energy_error")) / last_value(*ok->sim, "external_work"), 1e-3);
  EXPECT_THROW(run_scene("rheometer.toml", {"layers[0].divisions=8", "time.target_dt=3e-3", "press.final_gap=8",
                                            "time.safety=2.0", "time.selective_mass=\"columns\""}),
               SimulationError);
}

// ---------------------------------------------------------------------------------------------
// Seed Fig. A6 with rigid molds: 50 mm disk, 5 -> 2.5 mm.
// ---------------------------------------------------------------------------------------------
struct Front {
  double a1, a2, h, energy;
};
Front disk_flow(std::vector<std::string> sets) {
  auto r = run_scene("disk_flow.toml", std::move(sets));
  const Simulation& s = *r->sim;
  Front f{0, 0, s.history().at("gap").back(), 0};
  for (std::size_t i = 0; i < s.n_nodes(); ++i) {
    f.a1 = std::max(f.a1, s.x()[i]);
    f.a2 = std::max(f.a2, s.y()[i]);
  }
  f.energy = std::abs(s.history().at("energy_error").back()) / s.history().at("external_work").back();
  return f;
}
constexpr double R0 = 25.0, H0 = 5.0;
constexpr double ALPHA = 2.0 * ETA_S / (ETA_E + ETA_S);
/// Semi-axes against the homogeneous closed forms; measured 0.4 % (inertia of the fast flow
/// across the fibres under the mass scaling) and 2e-4 (planar isotropic).
constexpr double TOL_FRONT = 1e-2;

TEST(FigA6DiskFlow, TensorModelXAlignedGivesTheV3cEllipse) {
  const Front f = disk_flow({"materials.lft.viscosity=\"tensor\""});
  EXPECT_NEAR(f.h, 2.5, 1e-9);
  EXPECT_NEAR(f.a1 / (R0 * std::pow(H0 / f.h, ALPHA)), 1.0, TOL_FRONT);
  EXPECT_NEAR(f.a2 / (R0 * std::pow(H0 / f.h, 1.0 - ALPHA)), 1.0, TOL_FRONT);
  EXPECT_LE(f.energy, 0.01);
}

TEST(FigA6DiskFlow, TensorModelYAlignedGivesTheV3dEllipse) {
  const Front f = disk_flow({"materials.lft.viscosity=\"tensor\"", "materials.lft.A0=[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]"});
  EXPECT_NEAR(f.a2 / (R0 * std::pow(H0 / f.h, ALPHA)), 1.0, TOL_FRONT);
  EXPECT_NEAR(f.a1 / (R0 * std::pow(H0 / f.h, 1.0 - ALPHA)), 1.0, TOL_FRONT);
}

TEST(FigA6DiskFlow, PlanarIsotropicGivesACircleWithBothModels) {
  for (const char* model : {"iiso", "tensor"}) {
    const Front f = disk_flow({std::string("materials.lft.viscosity=\"") + model + "\"", "materials.lft.A0=[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]"});
    EXPECT_NEAR(f.a1 / (R0 * std::sqrt(H0 / f.h)), 1.0, 2e-3) << model;
    EXPECT_NEAR(f.a2 / f.a1, 1.0, 1e-6) << model;
  }
}

TEST(FigA6DiskFlow, IisoXAlignedIsElongatedAcrossTheFibres) {
  // V3(b) says a homogeneous IISO flow keeps a circle; the solver's flow is inhomogeneous
  // (core/README.md "Known limitations"), elongated across the fibres as in the seed's Fig. A6:
  // measured a1/a2 = 0.80 with the default step.
  const Front f = disk_flow({});
  EXPECT_LT(f.a1 / f.a2, 0.95);
  EXPECT_GT(f.a1 / f.a2, 0.6);
  EXPECT_LE(f.energy, 0.01);
}

// ---------------------------------------------------------------------------------------------
// V7: a WFT block pressed onto a rigid plane; sliding on an inclined plane.
// ---------------------------------------------------------------------------------------------
ModelSpec wft_block(double angle_about_x) {
  ModelSpec s;
  s.mesh = make_block({0, 0, 0}, {2, 2, 1}, {4, 4, 2}, 2, {});
  const double c = std::cos(angle_about_x), sn = std::sin(angle_about_x);
  for (std::size_t i = 0; i < s.mesh.n_nodes(); ++i) {
    const double y = s.mesh.y[i], z = s.mesh.z[i];
    s.mesh.y[i] = c * y - sn * z;
    s.mesh.z[i] = sn * y + c * z;
  }
  s.materials.push_back({"wft", OrthotropicParams{}});
  s.element_material.assign(s.mesh.n_elements(), 0);
  ToolSpec plane;
  plane.name = "plane";
  plane.normal = {0.0, -sn, c};
  s.tools.push_back(plane);
  s.output.progress_seconds = 0.0;
  s.output.frames_enabled = false;
  return s;
}

BoundaryCondition velocity_bc(const std::string& set, int comp, double v) {
  BoundaryCondition b;
  b.kind = BcKind::velocity;
  b.node_set = set;
  b.components[comp] = true;
  b.value = v;
  b.history.t = {0.0, 2e-3};  // 2 ms ramp: quasi-static against the block's 1e-6 s wave transit
  b.history.value = {0.0, 1.0};
  return b;
}

TEST(V7Contact, PressedBlockReactionEqualsLoadWithoutPenetration) {
  ModelSpec s = wft_block(0.0);
  BoundaryCondition top = velocity_bc("zmax", 2, -0.02);
  top.press = true;
  s.bcs.push_back(top);
  BoundaryCondition sx;  // symmetry planes remove the rigid in-plane modes on the frictionless plane
  sx.node_set = "xmin";
  sx.components = {true, false, false};
  s.bcs.push_back(sx);
  BoundaryCondition sy;
  sy.node_set = "ymin";
  sy.components = {false, true, false};
  s.bcs.push_back(sy);
  s.time.end_time = 0.02;  // 0.02 mm/s for ~0.019 s: 3.8e-4 mm, a strain of 3.8e-4
  Simulation sim(std::move(s));
  sim.run(nullptr);
  const auto& h = sim.history();
  const double load = h.at("press_force").back();        // reaction of the prescribed top face
  const double reaction = h.at("tool_force_plane").back();  // force of the block on the plane
  EXPECT_GT(load, 1.0);
  // Quasi-static: the two differ by the block's inertia (mass 7e-9 t, accelerations ~0).
  EXPECT_NEAR(reaction / load, 1.0, 1e-3);
  double pen = 0.0;
  for (double p : h.at("max_penetration")) pen = std::max(pen, p);
  EXPECT_LE(pen, TOL_PENETRATION);
  EXPECT_LE(std::abs(h.at("energy_error").back()) / h.at("external_work").back(), 0.01);
}

/// Runs the inclined-plane slide: the block is rotated by 30 degrees about x onto the plane,
/// its top face moved along the plane (x) while pressed slightly into it.
std::array<double, 2> slide(double mu) {
  const double th = M_PI / 6.0;
  ModelSpec s = wft_block(th);
  s.tools[0].friction = mu;
  const double press = 0.02;  // mm/s into the plane
  const double n[3] = {0.0, -std::sin(th), std::cos(th)};
  const double v[3] = {1.0 - press * n[0], -press * n[1], -press * n[2]};
  for (int k = 0; k < 3; ++k) s.bcs.push_back(velocity_bc("zmax", k, v[k]));
  s.time.end_time = 0.02;
  Simulation sim(std::move(s));
  sim.run(nullptr);
  // Force of the block on the plane (last step), split into its normal and tangential parts.
  const auto f = sim.tool_force(0);
  const double fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
  const double t[3] = {f[0] - fn * n[0], f[1] - fn * n[1], f[2] - fn * n[2]};
  return {-fn, std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])};
}

TEST(V7Contact, FrictionlessSlidingHasNoTangentialForce) {
  const auto f = slide(0.0);
  EXPECT_GT(f[0], 0.1);
  EXPECT_LE(f[1], 1e-9 * f[0]);
}

TEST(V7Contact, CoulombFrictionGivesMuTimesNormalForceWhileSliding) {
  const auto f = slide(0.3);
  EXPECT_GT(f[0], 0.1);
  EXPECT_NEAR(f[1] / f[0], 0.3, 0.3 * 1e-2);
}

}  // namespace
}  // namespace lamiflow::test

namespace lamiflow::test {
namespace {

TEST(Press, CapacityIsHeldBySlowingDown) {
  // Without a capacity the rheometer's quarter model force rises to ~50 N at 6 mm (35.5 s). A
  // 160 N press holds the whole disk, four quarters (the capacity is the press's: it is compared
  // with the whole part's force, PressSpec::force_scale = 4 here), at 160 N, so the model at 40 N:
  // the speed drops once 40 N is reached (at about 8 mm) and the force stays at the capacity:
  // measured peak 40.006 N after the first crossing. 2 % allows the inertia of the mass scaling.
  auto r = run_scene("rheometer.toml", {"layers[0].divisions=2", "press.capacity=160", "time.end_time=60"});
  const auto& h = r->sim->history();
  const auto& f = h.at("press_force");
  std::size_t first = 0;
  while (first < f.size() && f[first] <= 40.0) ++first;
  ASSERT_LT(first, f.size()) << "the capacity was never reached";
  double peak = 0.0;
  for (std::size_t i = first; i < f.size(); ++i) peak = std::max(peak, f[i]);
  EXPECT_LE(peak, 40.0 * 1.02);
  EXPECT_NEAR(h.at("gap").back(), 6.0, 1e-9);
  // Slower than the 0.1 mm/s schedule: the last 2 mm take longer than 20 s.
  double t_cross = h.at("time")[first], t_close = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i)
    if (h.at("gap")[i] <= 6.0 + 1e-9) {
      t_close = h.at("time")[i];
      break;
    }
  EXPECT_GT(t_close - t_cross, 25.0);
}

}  // namespace
}  // namespace lamiflow::test

namespace lamiflow::test {
namespace {

TEST(Press, StallsAtCapacityShortOfTheFinalGapAndSaysSo) {
  // A 0.3 N press cannot push the rheometer's charge at even 1 % of its 0.1 mm/s schedule
  // (40 N at 8 mm at full speed, viscous: force ~ speed), so its speed factor falls below
  // STALL_FACTOR and stays there: after press.stall_time the run ends, the press reports the
  // stall and the gap it reached, short of the 6 mm final gap.
  auto r = run_scene("rheometer.toml", {"layers[0].divisions=2", "press.capacity=0.3", "time.end_time=0", "press.stall_time=0.2"});
  EXPECT_TRUE(r->summary.press_stalled);
  EXPECT_GT(r->summary.gap_reached, 6.0 + 0.1);
  EXPECT_TRUE(r->sim->press().stalled());
  EXPECT_LE(4.0 * r->sim->history().at("press_force").back(), 0.3 * 1.05);  // the whole disk's force
}

}  // namespace
}  // namespace lamiflow::test
