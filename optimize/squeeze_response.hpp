#pragma once
/// \file squeeze_response.hpp
/// The LFT suspension model's response in a lubricated squeeze (the rheometer of seed
/// Section 2.1 and VERIFICATION.md V3/V4): compressive true stress against time for a given
/// gap history. Two evaluations of the same model:
/// - homogeneous_squeeze_stress: the homogeneous solution of the model's equations
///   (incompressible, frictionless platens, traction-free rim), with the orientation
///   integrated from A0 by the core's Eq. (9) and closures. For planar isotropic A0 it is the
///   closed form sigma = 3 eta* (-hdot/h), eta* = eta_S + (eta_E - 3 eta_S) D:A4:D / (2 D:D)
///   of V3(a); V3 shows the solver reproduces it to 4e-4.
/// - solver_squeeze_stress: one explicit-solver element (core Simulation) squeezed with the
///   same gap history between frictionless faces, penalty kappa and (negligible) inertia
///   included.
#include <string>
#include <vector>

#include "core/materials/suspension.hpp"

namespace lamiflow::optimize {

/// A squeeze history: samples of time, gap and true strain rate.
struct SqueezeHistory {
  std::vector<double> t;     ///< time, s, strictly increasing
  std::vector<double> h;     ///< gap (specimen thickness), mm, > 0
  std::vector<double> rate;  ///< true strain rate -hdot/h, 1/s (positive in compression)
};

/// Validates a history: equal lengths, >= 2 samples, increasing t, h > 0, finite values.
/// Throws std::invalid_argument naming the sample.
void validate(const SqueezeHistory& hist);

/// Compressive true stress -sigma_zz (MPa, positive in compression) of the homogeneous
/// lubricated squeeze along `axis` (0, 1, 2 = x, y, z; p.A0 in those axes) at every sample.
/// IISO (Eqs. 12-14): D = r diag(1/2, 1/2, -1) in the platen frame for any A (a scalar
/// viscosity and traction-free lateral faces force D11 = D22) and sigma = 3 eta r.
/// Full tensor (Eq. 11): D = diag(a, r - a, -r) with a from sigma_11 = sigma_22, which needs
/// A's principal axes along the coordinate axes (A12 = A13 = A23 = 0 in the platen frame),
/// else std::invalid_argument. A evolves by Eq. (9) (p.orientation) with W = 0, RK4 over
/// each sample interval at the interval's mean rate.
std::vector<double> homogeneous_squeeze_stress(const SuspensionParams& p, const SqueezeHistory& hist,
                                               int axis = 2);

/// Numerical settings of the single-element solver response.
struct SolverResponseOptions {
  long steps = 20000;   ///< about this many explicit steps: fixed mass scaling to target_dt = duration / steps
  double safety = 0.9;  ///< time.safety of the run
};

/// What the solver run gave besides the stress.
struct SolverResponseInfo {
  long steps = 0;
  double added_mass_ratio = 0.0;
  double max_volume_error = 0.0;  ///< max |J - 1| (penalty kappa)
  double max_gap_error = 0.0;     ///< max |gap(solver) - h(data)| over the samples, mm
};

/// Compressive true stress at every sample from one solver element (a h0 x h0 x h0 cube,
/// h0 = hist.h[0], symmetry planes x = 0 and y = 0, bottom face fixed in z, top face moved
/// in z with the platen speed r h of the history, lateral faces free): press force over the
/// current top-face area, interpolated to the sample times. Compression along z, p.A0 in
/// x, y, z. Throws lamiflow::SimulationError when the run is unstable.
std::vector<double> solver_squeeze_stress(const SuspensionParams& p, const SqueezeHistory& hist,
                                          const SolverResponseOptions& o = {},
                                          SolverResponseInfo* info = nullptr);

}  // namespace lamiflow::optimize
