#include "optimize/designs.hpp"

#include <algorithm>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

namespace lamiflow::optimize {
namespace {

/// Joe and Kuo, new-joe-kuo-6.21201 [JoeKuo2008], dimensions 2..21: degree s of the primitive
/// polynomial, its coefficients a (bits a_1..a_{s-1}), initial direction numbers m_1..m_s.
struct JoeKuo {
  int s;
  unsigned a;
  unsigned m[8];
};
constexpr JoeKuo JOE_KUO[SOBOL_MAX_DIM - 1] = {
    {1, 0, {1}},
    {2, 1, {1, 3}},
    {3, 1, {1, 3, 1}},
    {3, 2, {1, 1, 1}},
    {4, 1, {1, 1, 3, 3}},
    {4, 4, {1, 3, 5, 13}},
    {5, 2, {1, 1, 5, 5, 17}},
    {5, 4, {1, 1, 5, 5, 5}},
    {5, 7, {1, 1, 7, 11, 19}},
    {5, 11, {1, 1, 5, 1, 1}},
    {5, 13, {1, 1, 1, 3, 11}},
    {5, 14, {1, 3, 5, 5, 31}},
    {6, 1, {1, 3, 3, 9, 7, 49}},
    {6, 13, {1, 1, 1, 15, 21, 21}},
    {6, 16, {1, 3, 1, 13, 27, 49}},
    {6, 19, {1, 1, 1, 15, 7, 5}},
    {6, 22, {1, 3, 1, 15, 13, 25}},
    {6, 25, {1, 1, 5, 5, 19, 61}},
    {7, 1, {1, 3, 7, 11, 23, 15, 103}},
    {7, 4, {1, 3, 7, 13, 13, 15, 69}},
};

constexpr int BITS = 32;

/// Direction numbers v_1..v_32 of one dimension, scaled by 2^32 (Bratley and Fox 1988).
std::vector<std::uint32_t> directions(int dim) {
  std::vector<std::uint32_t> v(BITS + 1, 0);
  if (dim == 0) {
    for (int k = 1; k <= BITS; ++k) v[k] = 1u << (BITS - k);
    return v;
  }
  const JoeKuo& jk = JOE_KUO[dim - 1];
  const int s = jk.s;
  for (int k = 1; k <= std::min(s, BITS); ++k) v[k] = jk.m[k - 1] << (BITS - k);
  for (int k = s + 1; k <= BITS; ++k) {
    // v_k = a_1 v_{k-1} ^ a_2 v_{k-2} ^ ... ^ a_{s-1} v_{k-s+1} ^ v_{k-s} ^ (v_{k-s} >> s)
    std::uint32_t x = v[k - s] ^ (v[k - s] >> s);
    for (int i = 1; i < s; ++i)
      if ((jk.a >> (s - 1 - i)) & 1u) x ^= v[k - i];
    v[k] = x;
  }
  return v;
}

}  // namespace

Design full_factorial(const std::vector<int>& levels) {
  std::size_t n = 1;
  for (int l : levels) {
    if (l < 1) throw std::invalid_argument("full factorial: every factor needs at least one level");
    n *= static_cast<std::size_t>(l);
  }
  if (levels.empty()) return {};
  Design out(n, std::vector<double>(levels.size()));
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t rest = i;
    for (std::size_t k = levels.size(); k-- > 0;) {
      out[i][k] = static_cast<double>(rest % static_cast<std::size_t>(levels[k]));
      rest /= static_cast<std::size_t>(levels[k]);
    }
  }
  return out;
}

Design latin_hypercube(int n, int d, std::uint64_t seed) {
  if (n < 1 || d < 1) throw std::invalid_argument("Latin hypercube: n and d must be >= 1");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Design out(static_cast<std::size_t>(n), std::vector<double>(static_cast<std::size_t>(d)));
  std::vector<int> perm(static_cast<std::size_t>(n));
  for (int k = 0; k < d; ++k) {
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    for (int i = 0; i < n; ++i) out[i][k] = (perm[i] + u(rng)) / n;
  }
  return out;
}

Design sobol(int n, int d, int skip) {
  if (d < 1 || d > SOBOL_MAX_DIM)
    throw std::invalid_argument("Sobol sequence: dimension " + std::to_string(d) + " outside [1, " +
                                std::to_string(SOBOL_MAX_DIM) + "]");
  if (n < 0 || skip < 0) throw std::invalid_argument("Sobol sequence: n and skip must be >= 0");
  std::vector<std::vector<std::uint32_t>> v;
  for (int k = 0; k < d; ++k) v.push_back(directions(k));
  std::vector<std::uint32_t> x(static_cast<std::size_t>(d), 0);
  Design out;
  out.reserve(static_cast<std::size_t>(n));
  for (long i = 0; i < static_cast<long>(n) + skip; ++i) {
    if (i > 0) {
      // Gray code: point i differs from point i-1 by the direction of the lowest zero bit of i-1.
      int c = 1;
      for (unsigned long m = static_cast<unsigned long>(i - 1); m & 1ul; m >>= 1) ++c;
      if (c > BITS) throw std::invalid_argument("Sobol sequence: more than 2^32 points");
      for (int k = 0; k < d; ++k) x[k] ^= v[k][c];
    }
    if (i < skip) continue;
    std::vector<double> p(static_cast<std::size_t>(d));
    for (int k = 0; k < d; ++k) p[k] = static_cast<double>(x[k]) / 4294967296.0;
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace lamiflow::optimize
