#include "optimize/bench/squeeze_bench.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <fmt/format.h>
#include <omp.h>

#include "core/simulation.hpp"
#include "geometry/model_builder.hpp"
#include "optimize/bench/stability.hpp"

namespace lamiflow::optimize {

int bench_squeeze(const SqueezeBenchOptions& o, const std::string& scene, const CaseReader& read_case) {
  if (o.threads > 0) omp_set_num_threads(o.threads);
  constexpr double ETA_STAR = 0.094 + (4.7 - 3 * 0.094) / 12.0, R0 = 20.0, H0 = 4.0, V = 1.0;
  // Meshes: core = ring = 2n, layers = n (--meshes), or the cross product --inplane x --layers.
  std::vector<std::pair<int, int>> meshes;
  if (!o.inplane.empty() || !o.layers.empty()) {
    for (int c : o.inplane.empty() ? std::vector<int>{4} : o.inplane)
      for (int l : o.layers.empty() ? std::vector<int>{2} : o.layers) meshes.emplace_back(c, l);
  } else {
    for (int n : o.meshes) meshes.emplace_back(2 * n, n);
  }
  // Mass scaling: the targets, or the accuracy presets (time.target_dt = 0, time.accuracy).
  std::vector<std::string> targets;
  if (!o.accuracy.empty()) {
    for (const auto& a : o.accuracy) targets.push_back(a);
  } else {
    for (double dt : o.target_dt) targets.push_back(fmt::format("{:g}", dt));
  }
  std::string extra;
  for (const auto& x : o.sets) extra += (extra.empty() ? "" : ", ") + x;
  if (!extra.empty()) fmt::print("Overrides in every row: {}\n\n", extra);
  fmt::print("| mesh (core x ring x layers) | elements | target dt (s) | added mass | steps | wall (s) | "
             "max force error | force error at h = 2 mm | V10 inertia term at h = 2 mm |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [core, layers] : meshes) {
    for (const std::string& target : targets) {
      const bool preset = !o.accuracy.empty();
      std::vector<std::string> sets = {
          "materials.lft.kappa=1e3", fmt::format("mesh.cylinder.core_divisions={}", core),
          fmt::format("mesh.cylinder.ring_divisions={}", core), fmt::format("layers[0].divisions={}", layers),
          preset ? std::string("time.target_dt=0") : "time.target_dt=" + target, "output.progress_seconds=0",
          "output.write_frames=false"};
      if (preset) sets.push_back("time.accuracy=\"" + target + "\"");
      sets.insert(sets.end(), o.sets.begin(), o.sets.end());
      Simulation sim(geometry::make_model(read_case(scene, sets)));
      // Meshed (polygonal) area: the reference volume over h0.
      const double vol = reference_volume(sim.mesh());
      const double area = vol / H0;
      const double target_dt = sim.spec().time.target_dt;
      const RunSummary r = sim.run(nullptr);
      const auto& h = sim.history();
      double max_err = 0.0, end_err = 0.0;
      for (std::size_t i = 0; i < h.at("time").size(); ++i) {
        if (h.at("time")[i] < 0.2) continue;
        const double gap = h.at("gap")[i];
        const double f_exact = 3.0 * ETA_STAR * V / gap * area * H0 / gap;
        const double err = std::abs(h.at("press_force")[i] / f_exact - 1.0);
        max_err = std::max(max_err, err);
        end_err = err;
      }
      const double rho = 1.455e-9 * (1.0 + h.at("added_mass_ratio").back());
      const double inertia = rho * (V / 2.0) * R0 * R0 * 2.0 / (16.0 * ETA_STAR);
      fmt::print("| {}x{}x{} | {} | {}{:.2e} | {:.3g} | {} | {:.2f} | {:.2e} | {:.2e} | {:.2e} |\n", core, core, layers,
                 sim.n_elements(), preset ? target + " " : "", target_dt, h.at("added_mass_ratio").back(), r.steps,
                 r.wall_seconds, max_err, end_err, inertia);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace lamiflow::optimize
