/// \file penalty.cpp
/// Penalty adaptation (kappa_mode = "limit"): the near-incompressibility of the LFT held to
/// a tolerance. The penalty pressure p = -kappa (J - 1) of Eq. (17) carries the volumetric
/// part of an incompressible suspension; with a fixed kappa its volume error is p / kappa, so
/// wherever the flow needs more pressure than kappa * tol (a thin layer squeezed between a
/// stiff woven layer and a mold) the material loses volume instead of flowing. Every
/// PENALTY_INTERVAL steps each element whose |J - 1| exceeds half the tolerance gets
/// kappa *= min(4, r^2), r = |J - 1| / (tol / 2) (at most KAPPA_GROWTH_MAX times its initial
/// value): the pressure rises until the material flows out, and the volume error settles near
/// tol / 2 (the square reacts fast enough that a volume error growing at the rate of the
/// compression is caught before it reaches tol: measured on V1's element with kappa = 5 MPa,
/// tests/verification/test_penalty_limit.cpp). The stable step follows kappa (dynamic mass
/// scaling re-masses the element at once), and the stored energy the new kappa gives the
/// current J is booked (energy_kappa in the balance), as the mass-scaling energy is.
#include <algorithm>
#include <cmath>

#include "core/element/hex8.hpp"
#include "core/simulation/detail.hpp"
#include "core/simulation.hpp"

namespace lamiflow {

void Simulation::adapt_penalty() {
  const std::size_t ne = n_elements();
  double de = 0.0;
  for (std::size_t e = 0; e < ne; ++e) {
    const auto* s = std::get_if<SuspensionParams>(&m_spec.materials[element_material(e)].law);
    if (!s || s->kappa_mode != KappaMode::limit) continue;
    const double jm1 = volume_ratio(e) - 1.0;
    const double half = 0.5 * s->volume_tolerance;
    if (!(std::abs(jm1) > half)) continue;
    const double kmax = KAPPA_GROWTH_MAX * s->kappa;
    const double r = std::abs(jm1) / half;
    const double knew = std::min(kmax, m_kappa[e] * std::min(4.0, r * r));
    if (!(knew > m_kappa[e])) continue;
    de += 0.5 * (knew - m_kappa[e]) * jm1 * jm1 * m_V0[e];
    m_kappa[e] = knew;
    m_dte[e] = 0.0;  // re-massed if the dynamic mass scaling runs on this step (the next element pass sets it anew)
  }
  m_e_kappa += de;
}

}  // namespace lamiflow
