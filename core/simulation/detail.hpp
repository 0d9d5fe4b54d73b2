#pragma once
/// \file detail.hpp
/// Private to core/simulation/*.cpp: the sums of one element pass and the execution constants.
#include <cstddef>
#include <limits>

#include "core/simulation.hpp"

namespace lamiflow {

namespace {
constexpr std::size_t CHUNK = 512;   ///< elements per scheduling chunk
constexpr std::size_t PARALLEL_MIN_ELEMENTS = 4096;
constexpr std::size_t LOCALITY_MIN_ELEMENTS = 20000;  ///< Morton order of the elements from this size on
constexpr std::size_t MAX_TOOLS = 16;
constexpr long PENALTY_INTERVAL = 10;        ///< kappa_mode limit: steps between adaptations of kappa
constexpr double KAPPA_GROWTH_MAX = 1000.0;  ///< kappa_mode limit: kappa at most this times its initial value  ///< rigid tools per model (contact scratch lives on the stack)
}  // namespace

struct Simulation::StepSums {
  double p_int = 0.0;     ///< internal power -sum f.v (element rates), W
  double p_visc = 0.0;    ///< viscous dissipation rate (suspension + bulk viscosity)
  double p_hg = 0.0;      ///< hourglass power
  double e_stored = 0.0;  ///< stored energy (penalty pressure, elastic), at energy steps
  double e_hg_stored = 0.0; ///< hourglass spring energy (orthotropic), at energy steps
  double dt_min = std::numeric_limits<double>::infinity();
  long dt_elem = -1;
  long bad_elem = -1;
  double max_vol_err = 0.0;      ///< |J - 1| over all elements (the volume check)
  double max_vol_err_lft = 0.0;  ///< |J - 1| over the suspension (LFT) elements
  double ke = 0.0;
};

}  // namespace lamiflow
