/// V1, V2, V3 (a-d), V8 and V9 of tests/verification/VERIFICATION.md for the LFT suspension, run from the
/// scenes in templates/scenes with the platens as prescribed faces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "tests/support/run_case.hpp"

namespace lamiflow::test {
namespace {

// Table 2 of the seed paper.
constexpr double ETA_E = 4.7, ETA_S = 0.094;
/// eta* = eta_S + (eta_E - 3 eta_S)/12 (V1, both viscosity models).
constexpr double ETA_STAR = ETA_S + (ETA_E - 3 * ETA_S) / 12.0;

// Tolerances. The closed forms are those of an incompressible, inertia-free flow; the runs use
// kappa = 1e4 MPa (|J - 1| = p / kappa <= 1e-4) and mass scaling whose inertia term
// rho (v/h) L^2 / eta* is below 1e-4 in V1/V2. Measured errors are quoted beside each bound.
/// sigma22 against -3 eta* v/h: O(|J-1|) + O(inertia) + O(dt v/h) ~ 3e-4; measured 5.8e-4 at the end.
constexpr double TOL_STRESS = 2e-3;
/// p against eta* v/h: picks up the lateral inertia of the expanding element; measured 1.8e-3.
constexpr double TOL_PRESSURE = 5e-3;
/// Lateral stresses relative to sigma22 (zero in the closed form); measured 6.3e-4.
constexpr double TOL_LATERAL_STRESS = 2e-3;
/// Lateral displacement (mm) at 0.5 mm compression: volume error 1e-4 gives 0.7e-4 mm; measured 6e-5.
constexpr double TOL_DISPLACEMENT = 1e-3;
/// V8: energy balance as a fraction of the external work.
constexpr double TOL_ENERGY = 0.01;

/// t_start: frames before it are skipped (the platen starts impulsively; in V2 the lateral
/// velocity field of the 5 mm block needs about 0.05 s to develop under the mass scaling).
/// tol_A: A0 is a fixed point of Eq. (9) in the homogeneous flow; inertia makes the block's
/// flow slightly inhomogeneous (small W), so V2 allows O(inertia term) there.
void expect_v1_frames(const CaseRun& r, std::size_t n_expected_elements, double t_start, double tol_A) {
  const double v = 1.0;
  ASSERT_GE(r.rec.frames.size(), 10u);
  for (const Frame& f : r.rec.frames) {
    if (f.time < t_start) continue;
    const double h = 1.0 - v * f.time;
    const double s22 = -3.0 * ETA_STAR * v / h;
    ASSERT_EQ(f.sig[1].size(), n_expected_elements);
    for (std::size_t e = 0; e < n_expected_elements; ++e) {
      EXPECT_NEAR(f.sig[1][e] / s22, 1.0, TOL_STRESS) << "t = " << f.time << " element " << e;
      EXPECT_NEAR(f.p[e] / (ETA_STAR * v / h), 1.0, TOL_PRESSURE) << "t = " << f.time;
      EXPECT_LE(std::abs(f.sig[0][e]), TOL_LATERAL_STRESS * std::abs(s22));
      EXPECT_LE(std::abs(f.sig[2][e]), TOL_LATERAL_STRESS * std::abs(s22));
      // A0 = diag(0.5, 0, 0.5) is a fixed point of Eq. (9) in this flow.
      EXPECT_NEAR(f.A[0][e], 0.5, tol_A);
      EXPECT_NEAR(f.A[1][e], 0.0, tol_A);
      EXPECT_NEAR(f.A[2][e], 0.5, tol_A);
    }
  }
}

TEST(V1SingleElement, IisoMatchesIncompressibleClosedForm) {
  auto r = run_scene("single_element.toml", {"materials.lft.kappa=1e4"});
  expect_v1_frames(*r, 1, 0.02, 1e-12);
  const Frame& last = r->rec.frames.back();
  EXPECT_NEAR(last.time, 0.5, 1e-12);
  const double xmax = *std::max_element(last.x.begin(), last.x.end());
  const double zmax = *std::max_element(last.z.begin(), last.z.end());
  EXPECT_NEAR(xmax - 1.0, std::sqrt(2.0) - 1.0, TOL_DISPLACEMENT);
  EXPECT_NEAR(zmax - 1.0, std::sqrt(2.0) - 1.0, TOL_DISPLACEMENT);
  EXPECT_LE(std::abs(last_value(*r->sim, "energy_error")) / last_value(*r->sim, "external_work"), TOL_ENERGY);
}

TEST(V1SingleElement, TensorModelGivesTheSameResponse) {
  auto r = run_scene("single_element.toml", {"materials.lft.kappa=1e4", "materials.lft.viscosity=\"tensor\""});
  expect_v1_frames(*r, 1, 0.02, 1e-12);
}

TEST(V1SingleElement, VolumeErrorWithTable2KappaIsPOverKappa) {
  // With the seed's kappa = 88.7 MPa, J - 1 = -p/kappa: at the end p = eta* v / 0.5 = 0.924 MPa,
  // so |J - 1| = 1.04e-2 (the seed reports a 0.85 % density change). Reported, not hidden.
  auto r = run_scene("single_element.toml", {});
  const Frame& last = r->rec.frames.back();
  EXPECT_NEAR(1.0 - last.jac[0], last.p[0] / 88.7, 2e-4);
  EXPECT_NEAR(r->summary.max_volume_error, 2.0 * ETA_STAR / 88.7, 5e-4);
  // The stress still follows the closed form to the volume error.
  EXPECT_NEAR(last.sig[1][0] / (-3.0 * ETA_STAR / 0.5), 1.0, 1.2e-2);
}

TEST(V2Block25, EveryElementMatchesV1AndEdgesMove2071) {
  auto r = run_scene("block25.toml", {"materials.lft.kappa=1e4"});
  expect_v1_frames(*r, 25, 0.1, 1e-3);
  const Frame& last = r->rec.frames.back();
  const double xmax = *std::max_element(last.x.begin(), last.x.end());
  const double zmax = *std::max_element(last.z.begin(), last.z.end());
  EXPECT_NEAR(xmax - 5.0, 5.0 * std::sqrt(2.0) - 5.0, 5 * TOL_DISPLACEMENT);
  EXPECT_NEAR(zmax - 5.0, 5.0 * std::sqrt(2.0) - 5.0, 5 * TOL_DISPLACEMENT);
  EXPECT_LE(std::abs(last_value(*r->sim, "energy_error")) / last_value(*r->sim, "external_work"), TOL_ENERGY);
}

// ---------------------------------------------------------------------------------------------
// V3: squeeze flow of a quarter disk, R0 = 20, h0 = 4 -> 2 mm at v = 1 mm/s.
// ---------------------------------------------------------------------------------------------
constexpr double R0 = 20.0, H0 = 4.0, V = 1.0;

struct SqueezeResult {
  double a1, a2;         ///< semi-axes along x and y at the end (rim nodes on the symmetry planes)
  double h;              ///< final gap
  double force_rel_err;  ///< max over samples after start-up of |F / F_exact - 1|
  double energy_rel_err;
};

/// sigma_zz_exact(h) gives the closed-form platen stress; the exact force uses the meshed
/// (polygonal) area, which is 0.64 % below pi R0^2 for this mesh, and the V10 inertia factor.
template <class Stress, class Area>
SqueezeResult run_squeeze(std::vector<std::string> sets, Stress sigma_zz_exact, Area area_ratio, double eta_inertia) {
  sets.push_back("materials.lft.kappa=1e3");
  auto r = run_scene("squeeze_disk.toml", sets);
  const Simulation& s = *r->sim;
  const Mesh& m = s.mesh();
  // Quarter-disk area of the mesh: the fan of triangles from the centre to the z = 0 rim
  // nodes sorted by angle (shoelace).
  std::vector<std::pair<double, double>> rim;
  for (std::int32_t n : m.node_sets.at("rim"))
    if (m.z[n] == 0.0) rim.emplace_back(m.x[n], m.y[n]);
  std::sort(rim.begin(), rim.end(),
            [](auto a, auto b) { return std::atan2(a.second, a.first) < std::atan2(b.second, b.first); });
  double area0 = 0.0;
  for (std::size_t i = 0; i + 1 < rim.size(); ++i)
    area0 += 0.5 * (rim[i].first * rim[i + 1].second - rim[i + 1].first * rim[i].second);
  const auto& hist = s.history();
  const auto& t = hist.at("time");
  const auto& gap = hist.at("gap");
  const auto& force = hist.at("press_force");
  SqueezeResult res{};
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < 0.2) continue;  // the platen ramps up to speed over 0.1 s
    const double h = gap[i];
    const double R = R0 * std::sqrt(H0 / h);
    // Mean density with the mass scaling of this sample (dynamic mass scaling adds mass as the
    // elements thin); 1.455e-9 t/mm^3 is Table 2's LFT density.
    const double rho = 1.455e-9 * (1.0 + hist.at("added_mass_ratio")[i]);
    const double inertia = 1.0 + rho * (V / h) * R * R / (16.0 * eta_inertia);  // V10
    const double f_exact = -sigma_zz_exact(h) * area0 * area_ratio(h) * inertia;
    res.force_rel_err = std::max(res.force_rel_err, std::abs(force[i] / f_exact - 1.0));
    if (std::getenv("LAMIFLOW_TEST_DEBUG") && std::abs(force[i] / f_exact - 1.0) > 1e-3)
      std::printf("t %g h %g F %g Fex %g\n", t[i], h, force[i], f_exact);
  }
  const Frame& last = r->rec.frames.back();
  res.h = gap.back();
  for (std::int32_t n : m.node_sets.at("y0")) res.a1 = std::max(res.a1, last.x[n]);
  for (std::int32_t n : m.node_sets.at("x0")) res.a2 = std::max(res.a2, last.y[n]);
  res.energy_rel_err = std::abs(hist.at("energy_error").back()) / hist.at("external_work").back();
  return res;
}

/// V3 force: inertia-corrected closed form within 0.3 % (volume error 1e-4, start-up decayed,
/// the V10 correction itself 0.1-0.6 % here); measured 1.5e-3.
constexpr double TOL_SQUEEZE_FORCE = 3e-3;
/// Semi-axes: homogeneous deformation, nodes on the rim move exactly radially; measured 5e-5.
constexpr double TOL_SQUEEZE_AXIS = 1e-3;

TEST(V3SqueezeDisk, PlanarIsotropicIiso) {
  const auto r = run_squeeze({}, [](double h) { return -3.0 * ETA_STAR * V / h; },
                             [](double h) { return H0 / h; }, ETA_STAR);
  EXPECT_NEAR(r.h, 2.0, 1e-9);
  EXPECT_LE(r.force_rel_err, TOL_SQUEEZE_FORCE);
  EXPECT_NEAR(r.a1 / (R0 * std::sqrt(H0 / r.h)), 1.0, TOL_SQUEEZE_AXIS);
  EXPECT_NEAR(r.a2 / (R0 * std::sqrt(H0 / r.h)), 1.0, TOL_SQUEEZE_AXIS);
  EXPECT_LE(r.energy_rel_err, TOL_ENERGY);
}

TEST(V3SqueezeDisk, PlanarIsotropicTensor) {
  const auto r = run_squeeze({"materials.lft.viscosity=\"tensor\""}, [](double h) { return -3.0 * ETA_STAR * V / h; },
                             [](double h) { return H0 / h; }, ETA_STAR);
  EXPECT_LE(r.force_rel_err, TOL_SQUEEZE_FORCE);
  EXPECT_NEAR(r.a1 / r.a2, 1.0, TOL_SQUEEZE_AXIS);
}

TEST(V3SqueezeDisk, AlignedIisoHomogeneousSolutionIsNotWhatTheSolverGives) {
  // V3(b): with a scalar viscosity sigma_xx = sigma_yy = 0 forces D11 = D22, so the
  // homogeneous solution has a circular front and the force of (a). It is not what the
  // equations produce in a run: the IISO stress tau = 2 eta(D) D has a non-symmetric tangent
  // whose symmetric part is not positive for A = e1 e1, perturbations of the homogeneous
  // flow grow, and the flow becomes inhomogeneous, faster across the fibres (a2 > a1, as in
  // the seed's Fig. A6). The result depends on the time step (core/README.md "Known limitations"):
  // measured a1/a2 = 0.83 (safety 0.9), 0.95 (0.1), 0.96 (0.05) at h = 3 mm and a force
  // 25 %, 10 %, 8 % below the homogeneous closed form. The test pins the qualitative result
  // and that the run stays stable and conservative; it does not claim V3(b).
  auto r = run_scene("squeeze_disk.toml", {"materials.lft.kappa=1e3", "materials.lft.A0=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
                                            "time.end_time=1.05"});
  const Simulation& s = *r->sim;
  const Frame& last = r->rec.frames.back();
  double a1 = 0.0, a2 = 0.0;
  for (std::int32_t n : s.mesh().node_sets.at("y0")) a1 = std::max(a1, last.x[n]);
  for (std::int32_t n : s.mesh().node_sets.at("x0")) a2 = std::max(a2, last.y[n]);
  EXPECT_LT(a1 / a2, 0.99);
  EXPECT_GT(a1 / a2, 0.7);
  EXPECT_LE(std::abs(last_value(s, "energy_error")) / last_value(s, "external_work"), TOL_ENERGY);
  for (std::size_t e = 0; e < s.n_elements(); ++e) {
    EXPECT_GE(last.A[0][e] + last.A[1][e] + last.A[2][e], 1.0 - 1e-12);
    EXPECT_GE(std::min({last.A[0][e], last.A[1][e], last.A[2][e]}), -1e-12);
  }
}

constexpr double ALPHA = 2.0 * ETA_S / (ETA_E + ETA_S);          // 0.03922
constexpr double ETA_2233 = 4.0 * ETA_E * ETA_S / (ETA_E + ETA_S);  // transverse extensional viscosity

/// V3(c)/(d) use 4x less added mass and stop at h = 3 mm: the transverse extensional viscosity
/// is 4x lower and the flow along the long axis faster, so the inertia term of V10 (which is
/// derived for the isotropic flow and not applied here) is estimated at <= 0.6 %.
const std::vector<std::string> ALIGNED_RUN = {"time.target_dt=1e-5", "time.end_time=1.05"};
constexpr double TOL_ALIGNED_FORCE = 1e-2;

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(V3SqueezeDisk, AlignedXTensorGivesEllipse) {
  const auto r = run_squeeze(with({"materials.lft.A0=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "materials.lft.viscosity=\"tensor\""}, ALIGNED_RUN),
                             [](double h) { return -ETA_2233 * V / h; }, [](double h) { return H0 / h; }, INFINITY);
  EXPECT_NEAR(r.h, 3.0, 1e-9);
  EXPECT_LE(r.force_rel_err, TOL_ALIGNED_FORCE);
  EXPECT_NEAR(r.a1 / (R0 * std::pow(H0 / r.h, ALPHA)), 1.0, TOL_SQUEEZE_AXIS);
  EXPECT_NEAR(r.a2 / (R0 * std::pow(H0 / r.h, 1.0 - ALPHA)), 1.0, TOL_SQUEEZE_AXIS);
}

TEST(V3SqueezeDisk, AlignedYTensorGivesEllipse) {
  const auto r = run_squeeze(with({"materials.lft.A0=[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]", "materials.lft.viscosity=\"tensor\""}, ALIGNED_RUN),
                             [](double h) { return -ETA_2233 * V / h; }, [](double h) { return H0 / h; }, INFINITY);
  EXPECT_NEAR(r.h, 3.0, 1e-9);
  EXPECT_LE(r.force_rel_err, TOL_ALIGNED_FORCE);
  EXPECT_NEAR(r.a2 / (R0 * std::pow(H0 / r.h, ALPHA)), 1.0, TOL_SQUEEZE_AXIS);
  EXPECT_NEAR(r.a1 / (R0 * std::pow(H0 / r.h, 1.0 - ALPHA)), 1.0, TOL_SQUEEZE_AXIS);
}

// ---------------------------------------------------------------------------------------------
// V9: stable at the estimate, a clean error far above the critical step.
// ---------------------------------------------------------------------------------------------
TEST(V9Stability, StableAtTheEstimatedStep) {
  // No mass scaling: the physical viscous limit rho L^2 / (2 E_v) = 3.5e-10 s governs.
  for (const char* safety : {"0.9", "1.0"}) {
    auto r = run_scene("block25.toml", {"time.mass_scaling=\"off\"", "time.end_time=2e-6", std::string("time.safety=") + safety});
    EXPECT_LE(std::abs(last_value(*r->sim, "energy_error")) / last_value(*r->sim, "external_work"), TOL_ENERGY) << safety;
    EXPECT_LT(r->summary.max_volume_error, 1e-4);
  }
}

TEST(V9Stability, StableAtTheOrientationDependentStepForEveryOrientation) {
  // The viscous modulus of the step (and of mass scaling) depends on A through |dev A|^2
  // (quadratic closure; suspension.hpp viscous_modulus): isotropic A gives eta_S, aligned
  // fibres eta_E/3. At the estimate the run must stay stable for any orientation, both
  // viscosity models, and fibres that rotate during the run (the off-axis A0).
  for (const char* a0 : {"[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]", "[0.3333333333333333, 0.3333333333333333, 0.3333333333333334, 0.0, 0.0, 0.0]",
                         "[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]", "[0.5, 0.0, 0.5, 0.0, 0.5, 0.0]", "[0.6, 0.3, 0.1, 0.2, 0.05, 0.1]"})
    for (const char* visc : {"iiso", "tensor"}) {
      // 2e-5 s (thousands of steps): an estimate 5 % too large diverged here by step 732.
      auto r = run_scene("block25.toml", {"time.mass_scaling=\"off\"", "time.end_time=2e-5", "time.safety=1.0",
                                          std::string("materials.lft.A0=") + a0, std::string("materials.lft.viscosity=\"") + visc + "\""});
      EXPECT_LE(std::abs(last_value(*r->sim, "energy_error")) / last_value(*r->sim, "external_work"), TOL_ENERGY) << a0 << " " << visc;
      EXPECT_LT(r->summary.max_volume_error, 1e-3) << a0 << " " << visc;
    }
}

TEST(V9Stability, FailsCleanlyAboveTheCriticalStep) {
  // Measured on this block: runs stay bounded up to about 8x the estimate (the estimate uses the
  // largest IISO viscosity eta_E/3 and the single-element frequency), diverge at 10x. At 30x the
  // run must stop with a SimulationError naming step, element and position, never run on.
  for (const char* safety : {"10", "30"}) {
    try {
      run_scene("block25.toml", {"time.mass_scaling=\"off\"", "time.end_time=2e-6", std::string("time.safety=") + safety});
      ADD_FAILURE() << "no error at time.safety = " << safety;
    } catch (const SimulationError& e) {
      EXPECT_GE(e.step, 0);
      EXPECT_GE(e.element, 0);
      EXPECT_TRUE(std::isfinite(e.position[0]) && std::isfinite(e.position[1]) && std::isfinite(e.position[2]));
      EXPECT_NE(std::string(e.what()).find("step"), std::string::npos);
    }
  }
}

}  // namespace
}  // namespace lamiflow::test
