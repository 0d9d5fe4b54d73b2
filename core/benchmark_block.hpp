#pragma once
/// \file benchmark_block.hpp
/// The kernel-benchmark model shared by `lamiflow bench kernel` and Google Benchmark.
#include <memory>

#include "core/simulation.hpp"

namespace lamiflow {

/// A 2:2:1 block of about n elements of one material, with a homogeneous squeeze-flow velocity
/// field plus a small shear, so that every element does real work (D != 0, W != 0).
std::unique_ptr<Simulation> make_benchmark_block(long n, const MaterialSpec& m);

}  // namespace lamiflow
