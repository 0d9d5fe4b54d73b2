#pragma once
/// \file accuracy.hpp
/// Accuracy presets (`time.accuracy`): the mass-scaling target step from a budget on the V10
/// inertia term (tests/verification/VERIFICATION.md V10; core/README.md "Accuracy presets"), used when a case
/// turns mass scaling on and leaves time.target_dt at 0.
#include <string>

#include "core/model.hpp"

namespace lamiflow {

/// Budget on the V10 inertia term rho (v/h) R^2 / (16 eta*) at the final gap, per preset:
/// draft 5e-2, standard 1e-2, fine 2e-3. Throws std::invalid_argument for another name.
double accuracy_inertia_budget(const std::string& preset);

/// What the rule used (printed by `lamiflow check` and the benches).
struct InertiaTarget {
  double target_dt = 0.0;   ///< s
  double rho = 0.0;         ///< allowed (scaled) density of the thinnest element, tonne/mm^3
  double eta_star = 0.0;    ///< squeeze viscosity eta_S + (eta_E - 3 eta_S)/12 (smallest over the materials), MPa s
  double speed = 0.0;       ///< press speed where the inertia term is largest, mm/s
  double h0 = 0.0, h_end = 0.0, r0 = 0.0;  ///< charge thickness, final gap, flow radius (mm)
};

/// The target step for which the inertia term of the lubricated squeeze (V10), with the
/// charge's flow radius R0 (largest in-plane distance from the flow centre: a symmetry plane,
/// else the middle of the charge), its thickness h0, the press speed v(g) (schedule) and the
/// gap g, stays below `budget` for every g from h0 to the final gap. With dynamic mass scaling
/// the density of a thinning element grows as (h0/g)^2, which the bound includes. The thinnest
/// suspension element (L = V / A_max) gets that density. Throws std::invalid_argument naming
/// the keys when the model has no press (tools or a press bc) or no suspension material.
InertiaTarget inertia_target_dt(const ModelSpec& s, double budget);

}  // namespace lamiflow
