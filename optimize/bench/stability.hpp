#pragma once
/// \file stability.hpp
/// Stability stress tests (issue 8): cases that push one solver input to the edge of its
/// range, each with what "correct" means: a closed form within a named tolerance (V3(a) and
/// its variants, with the compressibility and V10 inertia terms), or a clean SimulationError
/// (step, element, finite position). A NaN in any output, or a finished run that misses its
/// closed form, is a failure. `lamiflow bench stability` runs the full sweep;
/// tests/verification/test_stability.cpp runs the quick variant of every group.
#include <string>
#include <vector>

#include "optimize/case_reader.hpp"

namespace lamiflow {
class Simulation;
struct Mesh;
}

namespace lamiflow::optimize {

/// What a finished run is checked against.
enum class StabilityCheck {
  /// Homogeneous axisymmetric squeeze (V3(a) family) along the press: |sigma| = coeff v / h,
  /// force = |sigma| (V0 / h0) (h0 / h) J (1 + V10 inertia), J = 1 - |sigma| / (3 kappa).
  squeeze,
  /// A charge pressed onto a sharp convex ridge (STL): no contact force before the charge can
  /// geometrically reach the ridge, never a tensile contact, penetration at round-off.
  ridge,
  /// No closed form (V3(b), a known limitation): A stays admissible, energy balance holds.
  admissible,
};

struct StabilityCase {
  std::string group;      ///< e.g. "time step factor"
  std::string parameter;  ///< the value swept, as printed
  std::string scene;      ///< file in the scenes folder (templates/scenes; stability/ holds the sweep's own)
  std::vector<std::string> sets;
  StabilityCheck check = StabilityCheck::squeeze;
  double coeff = 0.0;     ///< |sigma_press| = coeff * v / h (MPa s)
  double v = 1.0;         ///< press speed (mm/s)
  double h0 = 4.0;        ///< initial gap (mm)
  double r0 = 0.0;        ///< disk radius for the V10 inertia term (0: none)
  double kappa = 1e3;     ///< penalty modulus of the run (MPa), for J = 1 - p / kappa
  double t_start = 0.2;   ///< samples before this time are start-up (ramp) and skipped
  double ramp = 0.1;      ///< ramp time of the press (s); samples also wait 5 eta/kappa after it
  double tol = 3e-3;      ///< relative force tolerance before the inertia allowance
  /// r0 gives only an estimate of the inertia term (square blocks, no closed form): the
  /// closed form leaves it out and the tolerance takes all of it.
  bool inertia_bound = false;
  bool error_ok = false;  ///< a clean SimulationError is an accepted outcome
  /// The run is inertia-dominated by construction: correct means flagged (KE/W above
  /// QUASI_STATIC_KE_RATIO), whatever the force.
  bool flag_inertia = false;
  /// Non-empty: a documented limitation (core/README.md "Known limitations"); a miss is reported as
  /// such and not counted as a failure of the sweep.
  std::string limitation;
  std::string note;       ///< what is expected, for the table
};

struct StabilityResult {
  std::string outcome;    ///< "ok", "clean error", "WRONG", "NaN", "bad input"
  bool pass = false;
  double error = -1.0;    ///< max relative error against the closed form (-1: none)
  double tol = 0.0;       ///< tolerance applied (with the inertia allowance)
  long steps = 0;
  double wall_seconds = 0.0;
  std::string detail;     ///< the error message, or what was measured
};

/// Volume of a mesh in its reference configuration (mm^3): the sum of the one-point element
/// volumes 8 det(dx/dxi), as the element pass measures them.
double reference_volume(const Mesh& m);

/// Largest kinetic energy over external work in the second half of a run (history samples):
/// the quasi-static check. `lamiflow run` warns above QUASI_STATIC_KE_RATIO.
double kinetic_ratio(const Simulation& s);
/// KE / W_ext above which a run is inertia-dominated (core/README.md "Stability stress tests").
inline constexpr double QUASI_STATIC_KE_RATIO = 0.05;

/// The sweep. quick = true: the coarse variant of each group (the test subset, ~1 s a case).
std::vector<StabilityCase> stability_cases(bool quick);

/// Runs one case (scenes_dir: templates/scenes).
/// trace: print every 50th force sample against the closed form to stderr.
StabilityResult run_stability_case(const StabilityCase& c, const std::string& scenes_dir, const CaseReader& read_case,
                                   bool trace = false);

struct StabilityBenchOptions {
  std::string scenes = "templates/scenes";
  bool quick = false;
  int threads = 1;
  std::string group;  ///< only cases whose group contains this (empty: all)
  std::string parameter;  ///< only cases whose parameter contains this (empty: all)
  bool trace = false;     ///< force samples against the closed form on stderr
  std::vector<std::string> sets;  ///< --set overrides appended to every case (studies)
};
/// `lamiflow bench stability`: the sweep as a Markdown table; exit code 1 when a case fails.
int bench_stability(const StabilityBenchOptions& o, const CaseReader& read_case);

}  // namespace lamiflow::optimize
