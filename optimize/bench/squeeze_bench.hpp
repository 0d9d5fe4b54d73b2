#pragma once
/// \file squeeze_bench.hpp
/// Run time against error for V3(a) (`lamiflow bench squeeze`, core/README.md "Run time
/// against error").
#include <string>
#include <vector>

#include "optimize/case_reader.hpp"

namespace lamiflow::optimize {

struct SqueezeBenchOptions {
  std::vector<double> target_dt{1e-5, 2e-5, 4e-5, 8e-5, 1.6e-4};  ///< mass-scaling targets (s)
  std::vector<int> meshes{1, 2, 4};  ///< refinement levels: core = ring = 2 n, layers = n
  std::vector<int> inplane;          ///< core = ring divisions (with `layers`: their cross product replaces `meshes`)
  std::vector<int> layers;           ///< elements through the 4 mm
  std::vector<std::string> accuracy; ///< presets (time.target_dt = 0) instead of `target_dt`
  std::vector<std::string> sets;     ///< overrides in every row (closure, scheme, ...)
  int threads = 1;
};
/// `lamiflow bench squeeze`: run time against error for V3(a) (templates/scenes/squeeze_disk.toml):
/// force error against the inertia-free closed form for several mass scalings and meshes.
int bench_squeeze(const SqueezeBenchOptions& o, const std::string& scene, const CaseReader& read_case);

}  // namespace lamiflow::optimize
