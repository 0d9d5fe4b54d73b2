#include "core/benchmark_block.hpp"

#include <algorithm>
#include <cmath>

namespace lamiflow {

std::unique_ptr<Simulation> make_benchmark_block(long n, const MaterialSpec& m) {
  const double n1 = std::cbrt(static_cast<double>(n) / 4.0);
  const int nx = std::max(1, static_cast<int>(std::round(2 * n1)));
  const int nz = std::max(1, static_cast<int>(std::round(static_cast<double>(n) / (nx * nx))));
  ModelSpec spec;
  spec.title = "kernel benchmark";
  spec.mesh = make_block({0, 0, 0}, {double(nx), double(nx), double(nz)}, {nx, nx, nz}, 2, {});
  spec.materials.push_back(m);
  spec.element_material.assign(spec.mesh.n_elements(), 0);
  spec.time.end_time = 1.0;
  spec.time.mass_scaling = MassScaling::fixed;
  spec.time.target_dt = 1e-4;
  spec.output.progress_seconds = 0.0;
  auto sim = std::make_unique<Simulation>(std::move(spec));
  const double rate = 1e-3;
  for (std::size_t i = 0; i < sim->n_nodes(); ++i) {
    const double x = sim->x()[i], y = sim->y()[i], z = sim->z()[i];
    sim->set_node_velocity(i, rate * (x + 0.1 * z), rate * y, -2.0 * rate * z);
  }
  return sim;
}

}  // namespace lamiflow
