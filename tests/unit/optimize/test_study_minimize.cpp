/// The NLopt minimizer of the studies (optimize/minimize.hpp) on a constrained quadratic with
/// a known optimum, for every algorithm and constraint handling; failed evaluations and the
/// evaluation limit.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "optimize/minimize.hpp"

using namespace lamiflow::optimize;

namespace {

/// min (x - 0.3)^2 + (y - 0.7)^2 subject to x + y >= 1.2 on [0, 2]^2: the projection of
/// (0.3, 0.7) onto x + y = 1.2, i.e. (0.4, 0.8), f = 0.02.
Evaluation quadratic(const std::vector<double>& x) {
  Evaluation e;
  e.f = (x[0] - 0.3) * (x[0] - 0.3) + (x[1] - 0.7) * (x[1] - 0.7);
  e.g = {(1.2 - x[0] - x[1]) / 1.2};
  return e;
}

}  // namespace

TEST(StudyMinimize, EveryAlgorithmFindsTheConstrainedOptimum) {
  struct Case {
    const char* algorithm;
    const char* constraints;
    int evaluations;
    // Tolerance on x: the local algorithms converge to xtol; the global ones stop on their
    // population's spread (crs2, isres) or the budget (direct-l: its thirds of the box approach
    // the penalty's kink along x + y = 1.2 slowly, measured 0.044 after 1500 evaluations).
    double tol;
  };
  const Case cases[] = {{"cobyla", "auto", 200, 2e-3},     {"bobyqa", "auto", 1500, 2e-3}, {"neldermead", "auto", 1500, 2e-3},
                        {"sbplx", "penalty", 800, 2e-3},   {"direct-l", "auto", 1500, 6e-2}, {"crs2", "auto", 3000, 3e-2},
                        {"isres", "auto", 6000, 3e-2}};
  for (const Case& c : cases) {
    MinimizeOptions o;
    o.algorithm = c.algorithm;
    o.constraints = c.constraints;
    o.max_evaluations = c.evaluations;
    o.xtol_rel = 1e-6;
    o.seed = 7;
    const MinimizeResult r = minimize(quadratic, {0, 0}, {2, 2}, {1.5, 1.5}, 1, o);
    EXPECT_TRUE(r.feasible || std::abs(r.best.g[0]) < 1e-3) << c.algorithm << " " << r.method;
    EXPECT_NEAR(r.x[0], 0.4, c.tol) << c.algorithm << " " << r.method << " " << r.status;
    EXPECT_NEAR(r.x[1], 0.8, c.tol) << c.algorithm << " " << r.method << " " << r.status;
    EXPECT_LE(r.evaluations, c.evaluations) << c.algorithm;
  }
}

TEST(StudyMinimize, FailedPointsAreInfeasibleAndTheLimitHolds) {
  int calls = 0, failed = 0;
  // Points with x > 1 "fail" (a run that stopped); the first step from x = 0.9 (0.25 of the
  // range, 0.5) lands there. The search moves away and still finds the optimum.
  const auto f = [&](const std::vector<double>& x) {
    ++calls;
    Evaluation e = quadratic(x);
    if (x[0] > 1.0) e.ok = false, ++failed;
    return e;
  };
  MinimizeOptions o;
  o.max_evaluations = 60;
  const MinimizeResult r = minimize(f, {0, 0}, {2, 2}, {0.9, 1.5}, 1, o);
  EXPECT_EQ(calls, r.evaluations);
  EXPECT_GE(failed, 1);
  EXPECT_NEAR(r.x[0], 0.4, 5e-3);
  EXPECT_NEAR(r.x[1], 0.8, 5e-3);
  o.max_evaluations = 7;
  calls = 0;
  const MinimizeResult r7 = minimize(f, {0, 0}, {2, 2}, {0.9, 1.5}, 1, o);
  EXPECT_EQ(r7.evaluations, 7);
  EXPECT_EQ(calls, 7);
  EXPECT_EQ(r7.status, "MAXEVAL_REACHED");
  EXPECT_THROW(minimize(f, {0, 0}, {2, 2}, {1, 1}, 1, [] { MinimizeOptions b; b.algorithm = "simplex"; return b; }()),
               std::invalid_argument);
  EXPECT_THROW(minimize(f, {1, 0}, {1, 2}, {1, 1}, 1, o), std::invalid_argument);  // empty bounds
}

TEST(StudyMinimize, WhatTheEvaluatorThrowsReachesTheCallerWithItsMessage) {
  // NLopt's C++ wrapper turns an exception in a callback into its generic "nlopt failure";
  // minimize() must hand the caller the evaluator's own error, for every algorithm and
  // constraint handling (the objective and the constraint callbacks both evaluate).
  for (const char* algorithm : {"cobyla", "bobyqa", "neldermead"}) {
    int calls = 0;
    const auto f = [&](const std::vector<double>& x) {
      if (++calls == 3) throw std::runtime_error("point 3: results.h5 is unreadable");
      return quadratic(x);
    };
    MinimizeOptions o;
    o.algorithm = algorithm;
    try {
      minimize(f, {0, 0}, {2, 2}, {0.9, 1.5}, 1, o);
      ADD_FAILURE() << algorithm << ": no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "point 3: results.h5 is unreadable") << algorithm;
    }
    EXPECT_EQ(calls, 3) << algorithm;
  }
}
