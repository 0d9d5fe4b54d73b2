#pragma once
/// \file designs.hpp
/// Designs of experiments on the unit cube [0, 1]^d (optimize/README.md "Design of experiments"): full
/// factorial, Latin hypercube (seeded) and the Sobol sequence with the Joe-Kuo direction
/// numbers [JoeKuo2008]. Points are rows; a study maps each coordinate onto a factor's range
/// or levels.
#include <cstdint>
#include <vector>

namespace lamiflow::optimize {

using Design = std::vector<std::vector<double>>;  ///< n points x d coordinates

/// Full factorial over the level counts: every combination of level indices, the first
/// factor varying slowest. Entry [i][k] is the level index of factor k (0 .. levels[k] - 1),
/// stored as a double. Size: the product of the level counts.
Design full_factorial(const std::vector<int>& levels);

/// Latin hypercube: n points in [0, 1)^d, each coordinate taking exactly one value in each of
/// the n strata [i/n, (i+1)/n) (McKay, Beckman and Conover 1979), the position inside the
/// stratum uniform; reproducible from `seed` (std::mt19937_64).
Design latin_hypercube(int n, int d, std::uint64_t seed);

/// The largest dimension sobol() supports (direction numbers of dimensions 2..21 of Joe and
/// Kuo's new-joe-kuo-6.21201 table; dimension 1 is the van der Corput sequence).
inline constexpr int SOBOL_MAX_DIM = 21;

/// The first n points of the d-dimensional Sobol sequence in Gray-code order (Antonov and
/// Saleev 1979), starting with the origin, 32-bit; unscrambled (the same points as
/// scipy.stats.qmc.Sobol(d, scramble=False)). `skip` leading points are dropped.
Design sobol(int n, int d, int skip = 0);

}  // namespace lamiflow::optimize
