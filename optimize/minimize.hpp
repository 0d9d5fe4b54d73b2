#pragma once
/// \file minimize.hpp
/// Bound-constrained minimization with inequality constraints through NLopt, for expensive
/// black-box functions (one evaluation = one simulation): the objective and every constraint
/// come from one call of `evaluate`. NLopt stays inside minimize.cpp (STYLE.md 1).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace lamiflow::optimize {

/// One evaluation: the objective (minimized) and the constraints, feasible where g_i <= 0.
/// ok = false: the point could not be evaluated (a failed run); see Minimizer.
struct Evaluation {
  double f = 0.0;
  std::vector<double> g;
  bool ok = true;
};

/// Algorithms by name (optimize/README.md "Algorithms and the acceptance case"): local derivative-free cobyla, bobyqa,
/// neldermead, sbplx; global direct-l, crs2, isres.
std::vector<std::string> algorithm_names();
bool is_algorithm(const std::string& name);
/// Whether the NLopt algorithm handles inequality constraints itself (COBYLA, ISRES).
bool has_native_constraints(const std::string& algorithm);
bool is_global(const std::string& algorithm);

struct MinimizeOptions {
  std::string algorithm = "cobyla";
  /// auto: native where the algorithm has it (cobyla, isres), else auglag for the local
  /// algorithms and penalty for the global ones; or one of native, auglag, penalty.
  std::string constraints = "auto";
  /// Exact (L1) penalty weight: F = f + penalty * |f_ref| * sum max(0, g_i), f_ref the first
  /// finite objective (1 when it is 0). With g scaled by its limit a weight well above the
  /// objective's relative sensitivity makes the penalized minimum the constrained one.
  double penalty = 100.0;
  int max_evaluations = 40;     ///< hard limit on evaluate() calls (a cached point counts too)
  double xtol_rel = 1e-3;       ///< on the unit-cube coordinates
  double ftol_rel = 0.0;        ///< 0: not used
  double initial_step = 0.25;   ///< first trust radius / simplex size, as a share of each range
  std::uint64_t seed = 1;       ///< for the stochastic global algorithms (crs2, isres)
  int population = 0;           ///< crs2 / isres population (0: NLopt's default)
};

struct MinimizeResult {
  std::vector<double> x;        ///< best feasible point (the least infeasible when none is)
  Evaluation best;
  bool feasible = false;
  int evaluations = 0;
  std::string status;           ///< NLopt's result, e.g. "XTOL_REACHED"
  std::string method;           ///< algorithm and constraint handling used
};

/// Minimizes over lower <= x <= upper starting from x0. The optimizer works on the unit cube
/// (x = lower + u (upper - lower)). A failed evaluation (ok = false) is treated as infeasible
/// (every g_i = +1) with the worst objective seen so far, so that the search moves away.
MinimizeResult minimize(const std::function<Evaluation(const std::vector<double>&)>& evaluate,
                        const std::vector<double>& lower, const std::vector<double>& upper,
                        const std::vector<double>& x0, std::size_t n_constraints, const MinimizeOptions& o);

}  // namespace lamiflow::optimize
