#pragma once
/// \file stability.hpp
/// Compatibility name for tests/verification: the sweep is optimize/bench/stability.hpp; here
/// its cases run with the app's case-file reader.
#include "app/case_file.hpp"
#include "optimize/bench/stability.hpp"

namespace lamiflow::app {
using optimize::StabilityCase;
using optimize::StabilityResult;
using optimize::stability_cases;
inline StabilityResult run_stability_case(const StabilityCase& c, const std::string& scenes_dir, bool trace = false) {
  return optimize::run_stability_case(c, scenes_dir, read_case, trace);
}
}  // namespace lamiflow::app
