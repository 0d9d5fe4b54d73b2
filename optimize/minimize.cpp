#include "optimize/minimize.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <stdexcept>

#include <fmt/format.h>
#include <nlopt.hpp>

namespace lamiflow::optimize {
namespace {

struct AlgorithmInfo {
  const char* name;
  nlopt::algorithm id;
  bool native_constraints;
  bool global;
};
const AlgorithmInfo ALGORITHMS[] = {
    {"cobyla", nlopt::LN_COBYLA, true, false},      {"bobyqa", nlopt::LN_BOBYQA, false, false},
    {"neldermead", nlopt::LN_NELDERMEAD, false, false}, {"sbplx", nlopt::LN_SBPLX, false, false},
    {"direct-l", nlopt::GN_DIRECT_L, false, true},  {"crs2", nlopt::GN_CRS2_LM, false, true},
    {"isres", nlopt::GN_ISRES, true, true},
};

const AlgorithmInfo& info(const std::string& name) {
  for (const auto& a : ALGORITHMS)
    if (name == a.name) return a;
  std::string all;
  for (const auto& a : ALGORITHMS) all += (all.empty() ? "" : ", ") + std::string(a.name);
  throw std::invalid_argument(fmt::format("algorithm \"{}\" is not admissible: one of {}", name, all));
}

const char* result_name(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "SUCCESS";
    case nlopt::STOPVAL_REACHED: return "STOPVAL_REACHED";
    case nlopt::FTOL_REACHED: return "FTOL_REACHED";
    case nlopt::XTOL_REACHED: return "XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED: return "MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED: return "MAXTIME_REACHED";
    case nlopt::FORCED_STOP: return "FORCED_STOP";
    case nlopt::ROUNDOFF_LIMITED: return "ROUNDOFF_LIMITED";
    default: return "FAILURE";
  }
}

/// Shared state of one minimization: the evaluation memo (NLopt asks the objective and each
/// constraint at the same point separately) and the best point.
struct State {
  const std::function<Evaluation(const std::vector<double>&)>* evaluate;
  std::vector<double> lo, hi;
  std::size_t nc = 0;
  int max_evals = 0, evals = 0;
  std::map<std::vector<double>, Evaluation> memo;
  double worst = -std::numeric_limits<double>::infinity(), f_ref = 0.0;
  bool have_ref = false;
  std::string mode;  ///< native, auglag, penalty
  double penalty = 100.0;
  MinimizeResult result;
  double best_violation = std::numeric_limits<double>::infinity();
  std::exception_ptr error;  ///< what the evaluator threw (rethrown by minimize)

  std::vector<double> to_x(const std::vector<double>& u) const {
    std::vector<double> x(u.size());
    for (std::size_t i = 0; i < u.size(); ++i) x[i] = lo[i] + std::clamp(u[i], 0.0, 1.0) * (hi[i] - lo[i]);
    return x;
  }
  const Evaluation& at(const std::vector<double>& u) {
    auto it = memo.find(u);
    if (it != memo.end()) return it->second;
    if (evals >= max_evals) throw nlopt::forced_stop();
    ++evals;
    const std::vector<double> x = to_x(u);
    Evaluation e = (*evaluate)(x);
    if (e.ok && std::isfinite(e.f)) {
      worst = std::max(worst, e.f);
      if (!have_ref) f_ref = std::abs(e.f) > 0 ? std::abs(e.f) : 1.0, have_ref = true;
    }
    if (!e.ok || !std::isfinite(e.f)) {
      e.ok = false;
      e.f = std::isfinite(worst) ? worst : 0.0;
      e.g.assign(nc, 1.0);
    }
    e.g.resize(nc, 1.0);
    for (double& g : e.g)
      if (!std::isfinite(g)) g = 1.0;
    double viol = 0.0;
    for (double g : e.g) viol += std::max(0.0, g);
    // Best: feasible with the smallest f, else the least violation.
    const bool feas = e.ok && viol <= 0.0;
    const bool better = feas ? (!result.feasible || e.f < result.best.f)
                             : (!result.feasible && e.ok && (viol < best_violation || result.x.empty()));
    if (better || result.x.empty()) {
      result.x = x;
      result.best = e;
      result.feasible = feas;
      if (!feas) best_violation = viol;
    }
    return memo.emplace(u, std::move(e)).first->second;
  }
  double objective(const std::vector<double>& u) {
    const Evaluation& e = at(u);
    if (mode != "penalty") return e.f;
    double viol = 0.0;
    for (double g : e.g) viol += std::max(0.0, g);
    return e.f + penalty * (have_ref ? f_ref : 1.0) * viol;
  }
};

/// Runs a callback body; any exception but NLopt's own stop is kept in State::error and stops
/// the optimizer, so that minimize() rethrows it with its own message (NLopt's C++ wrapper would
/// turn it into a generic "nlopt failure").
template <class F>
double guarded(State& s, F&& f) {
  try {
    return f();
  } catch (const nlopt::forced_stop&) {
    throw;
  } catch (...) {
    if (!s.error) s.error = std::current_exception();
    throw nlopt::forced_stop();
  }
}

double objective_cb(unsigned n, const double* u, double* grad, void* data) {
  auto& s = *static_cast<State*>(data);
  if (grad) throw std::invalid_argument("gradient-based algorithms are not supported");
  return guarded(s, [&] { return s.objective(std::vector<double>(u, u + n)); });
}

struct ConstraintData {
  State* state;
  std::size_t index;
};
double constraint_cb(unsigned n, const double* u, double*, void* data) {
  auto* c = static_cast<ConstraintData*>(data);
  return guarded(*c->state, [&] { return c->state->at(std::vector<double>(u, u + n)).g[c->index]; });
}

}  // namespace

std::vector<std::string> algorithm_names() {
  std::vector<std::string> v;
  for (const auto& a : ALGORITHMS) v.emplace_back(a.name);
  return v;
}
bool is_algorithm(const std::string& name) {
  return std::any_of(std::begin(ALGORITHMS), std::end(ALGORITHMS), [&](const AlgorithmInfo& a) { return name == a.name; });
}
bool has_native_constraints(const std::string& a) { return info(a).native_constraints; }
bool is_global(const std::string& a) { return info(a).global; }

MinimizeResult minimize(const std::function<Evaluation(const std::vector<double>&)>& evaluate,
                        const std::vector<double>& lower, const std::vector<double>& upper,
                        const std::vector<double>& x0, std::size_t n_constraints, const MinimizeOptions& o) {
  const AlgorithmInfo& a = info(o.algorithm);
  const std::size_t n = lower.size();
  if (n == 0 || upper.size() != n || x0.size() != n) throw std::invalid_argument("minimize: bounds and start need one value per variable");
  for (std::size_t i = 0; i < n; ++i)
    if (!(lower[i] < upper[i])) throw std::invalid_argument(fmt::format("minimize: variable {} has empty bounds [{}, {}]", i, lower[i], upper[i]));
  State s;
  s.evaluate = &evaluate;
  s.lo = lower;
  s.hi = upper;
  s.nc = n_constraints;
  s.max_evals = std::max(1, o.max_evaluations);
  s.penalty = o.penalty;
  std::string mode = o.constraints;
  if (mode == "auto") mode = a.native_constraints ? "native" : (a.global ? "penalty" : "auglag");
  if (mode == "native" && !a.native_constraints && n_constraints > 0)
    throw std::invalid_argument(fmt::format("algorithm \"{}\" has no native constraints: constraints = \"auglag\" or \"penalty\"", o.algorithm));
  if (mode != "native" && mode != "auglag" && mode != "penalty")
    throw std::invalid_argument(fmt::format("constraints = \"{}\" is not admissible: one of \"auto\", \"native\", \"auglag\", \"penalty\"", mode));
  if (n_constraints == 0) mode = "native";
  s.mode = mode;
  s.result.method = n_constraints == 0 ? o.algorithm : fmt::format("{} ({} constraints)", o.algorithm, mode);

  const auto configure = [&](nlopt::opt& opt) {
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_xtol_rel(o.xtol_rel);
    if (o.ftol_rel > 0) opt.set_ftol_rel(o.ftol_rel);
    opt.set_initial_step(std::vector<double>(n, o.initial_step));
    if (o.population > 0 && (a.id == nlopt::GN_CRS2_LM || a.id == nlopt::GN_ISRES)) opt.set_population(static_cast<unsigned>(o.population));
  };
  nlopt::srand(o.seed);
  std::vector<ConstraintData> cdata(n_constraints);
  std::unique_ptr<nlopt::opt> opt;
  if (mode == "auglag") {
    opt = std::make_unique<nlopt::opt>(nlopt::AUGLAG, static_cast<unsigned>(n));
    nlopt::opt local(a.id, static_cast<unsigned>(n));
    configure(local);
    opt->set_local_optimizer(local);
  } else {
    opt = std::make_unique<nlopt::opt>(a.id, static_cast<unsigned>(n));
  }
  configure(*opt);
  opt->set_maxeval(s.max_evals + 1);
  opt->set_min_objective(objective_cb, &s);
  if (mode == "native" || mode == "auglag")
    for (std::size_t i = 0; i < n_constraints; ++i) {
      cdata[i] = {&s, i};
      opt->add_inequality_constraint(constraint_cb, &cdata[i], 0.0);
    }
  std::vector<double> u(n);
  for (std::size_t i = 0; i < n; ++i) u[i] = std::clamp((x0[i] - lower[i]) / (upper[i] - lower[i]), 0.0, 1.0);
  double fmin = 0.0;
  try {
    s.result.status = result_name(opt->optimize(u, fmin));
  } catch (const nlopt::forced_stop&) {
    s.result.status = "MAXEVAL_REACHED";
  } catch (const nlopt::roundoff_limited&) {
    s.result.status = "ROUNDOFF_LIMITED";
  } catch (const std::runtime_error& e) {
    // NLopt's generic failure (NLOPT_FAILURE, e.g. COBYLA's linear program breaking down where
    // no point meets a constraint): the evaluations so far stand, and the best of them is reported
    // (an exception of the evaluator is rethrown below).
    s.result.status = fmt::format("FAILURE ({})", e.what());
  }
  if (s.error) std::rethrow_exception(s.error);
  if (s.result.status == "FORCED_STOP") s.result.status = "MAXEVAL_REACHED";
  s.result.evaluations = s.evals;
  return s.result;
}

}  // namespace lamiflow::optimize
