/// Designs of experiments (optimize/designs.hpp): full-factorial count and order, Latin
/// hypercube stratification and seeding, Sobol points against the reference implementation
/// (Joe and Kuo's sobol.cc, the same as scipy.stats.qmc.Sobol(d, scramble=False)) and the
/// net property of the sequence.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "optimize/designs.hpp"

using namespace lamiflow::optimize;

TEST(StudyDesigns, FullFactorialHasEveryCombinationOnce) {
  const Design d = full_factorial({3, 2, 4});
  ASSERT_EQ(d.size(), 24u);
  std::set<std::vector<double>> seen(d.begin(), d.end());
  EXPECT_EQ(seen.size(), 24u);
  // First factor slowest, last fastest.
  EXPECT_EQ(d[0], (std::vector<double>{0, 0, 0}));
  EXPECT_EQ(d[1], (std::vector<double>{0, 0, 1}));
  EXPECT_EQ(d[4], (std::vector<double>{0, 1, 0}));
  EXPECT_EQ(d[23], (std::vector<double>{2, 1, 3}));
  EXPECT_THROW(full_factorial({2, 0}), std::invalid_argument);
}

TEST(StudyDesigns, LatinHypercubeHasOnePointPerStratum) {
  const int n = 17, dims = 5;
  const Design d = latin_hypercube(n, dims, 42);
  ASSERT_EQ(d.size(), static_cast<std::size_t>(n));
  for (int k = 0; k < dims; ++k) {
    std::vector<int> count(n, 0);
    for (const auto& p : d) {
      ASSERT_GE(p[k], 0.0);
      ASSERT_LT(p[k], 1.0);
      ++count[static_cast<int>(p[k] * n)];
    }
    EXPECT_TRUE(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; })) << "dimension " << k;
  }
  EXPECT_EQ(latin_hypercube(n, dims, 42), d);   // reproducible from the seed
  EXPECT_NE(latin_hypercube(n, dims, 43), d);
}

TEST(StudyDesigns, SobolFirstPointsAreTheReferenceOnes) {
  // scipy.stats.qmc.Sobol(d=3, scramble=False).random(8) (Joe-Kuo new-joe-kuo-6.21201).
  const double ref[8][3] = {{0, 0, 0},           {0.5, 0.5, 0.5},     {0.75, 0.25, 0.25},  {0.25, 0.75, 0.75},
                            {0.375, 0.375, 0.625}, {0.875, 0.875, 0.125}, {0.625, 0.125, 0.875}, {0.125, 0.625, 0.375}};
  const Design d = sobol(8, 3);
  ASSERT_EQ(d.size(), 8u);
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(d[i][k], ref[i][k]) << "point " << i << ", dimension " << k;
  // skip drops the leading points.
  EXPECT_EQ(sobol(4, 3, 4)[0], d[4]);
  EXPECT_THROW(sobol(4, SOBOL_MAX_DIM + 1), std::invalid_argument);
}

TEST(StudyDesigns, SobolIsANetInEveryDimension) {
  // The first 2^m points of a Sobol sequence put exactly one point into each interval
  // [i/2^m, (i+1)/2^m) of every coordinate, and (for dimensions 1 and 2, t = 0) into each
  // elementary box of area 2^-m: a wrong direction number breaks it.
  const int m = 7, n = 1 << m;
  const Design d = sobol(n, SOBOL_MAX_DIM);
  for (int k = 0; k < SOBOL_MAX_DIM; ++k) {
    std::vector<int> count(n, 0);
    for (const auto& p : d) ++count[static_cast<int>(p[k] * n)];
    EXPECT_TRUE(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; })) << "dimension " << k + 1;
  }
  for (int a = 0; a <= m; ++a) {
    const int nx = 1 << a, ny = 1 << (m - a);
    std::vector<int> count(n, 0);
    for (const auto& p : d) ++count[static_cast<int>(p[0] * nx) * ny + static_cast<int>(p[1] * ny)];
    EXPECT_TRUE(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; })) << "boxes " << nx << " x " << ny;
  }
}
