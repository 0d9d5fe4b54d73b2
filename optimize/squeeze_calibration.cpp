#include "optimize/squeeze_calibration.hpp"

#include <cmath>
#include <exception>
#include <stdexcept>

#include <fmt/format.h>
#include <nlopt.hpp>

namespace lamiflow::optimize {

std::vector<double> squeeze_model_stress(const SqueezeFitOptions& o, double eta_E, double eta_S,
                                         const SqueezeHistory& hist) {
  SuspensionParams p = o.base;
  p.eta_E = eta_E;
  p.eta_S = eta_S;
  return o.response == Response::solver ? solver_squeeze_stress(p, hist, o.solver) : homogeneous_squeeze_stress(p, hist);
}

namespace {

struct Problem {
  const std::vector<SqueezeSpecimen>& specimens;
  const SqueezeFitOptions& o;
  int evaluations = 0;
  std::size_t n_window = 0;

  /// Sum of squared residuals over the windows.
  double sum_sq(double eta_E, double eta_S) {
    ++evaluations;
    double ss = 0.0;
    for (const auto& sp : specimens) {
      const std::vector<double> m = squeeze_model_stress(o, eta_E, eta_S, sp.history);
      for (const std::size_t i : sp.window) {
        const double r = m[i] - sp.stress[i];
        ss += r * r;
      }
    }
    return ss;
  }
  /// Model sensitivities over the window samples (all specimens concatenated).
  std::vector<double> window_response(double eta_E, double eta_S) {
    ++evaluations;
    std::vector<double> v;
    for (const auto& sp : specimens) {
      const std::vector<double> m = squeeze_model_stress(o, eta_E, eta_S, sp.history);
      for (const std::size_t i : sp.window) v.push_back(m[i]);
    }
    return v;
  }
};

std::string nlopt_reason(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached";
    case nlopt::XTOL_REACHED: return "xtol reached";
    case nlopt::MAXEVAL_REACHED: return "maximum evaluations reached";
    case nlopt::MAXTIME_REACHED: return "maximum time reached";
    default: return fmt::format("nlopt result {}", static_cast<int>(r));
  }
}

}  // namespace

SqueezeFitResult fit_squeeze_viscosity(const std::vector<SqueezeSpecimen>& specimens, const SqueezeFitOptions& o) {
  if (specimens.empty()) throw std::invalid_argument("squeeze fit: no specimens");
  if (!(o.ratio > 0.0)) throw std::invalid_argument(fmt::format("squeeze fit: ratio = {} must be > 0", o.ratio));
  Problem pb{specimens, o};
  double sum_sigma = 0.0, sum_rate = 0.0;
  for (const auto& sp : specimens) {
    validate(sp.history);
    if (sp.stress.size() != sp.history.t.size())
      throw std::invalid_argument(fmt::format("squeeze fit: {}: {} stresses for {} samples", sp.name, sp.stress.size(),
                                              sp.history.t.size()));
    if (sp.window.empty()) throw std::invalid_argument(fmt::format("squeeze fit: {}: no samples in the window", sp.name));
    for (const std::size_t i : sp.window) {
      if (i >= sp.stress.size())
        throw std::invalid_argument(fmt::format("squeeze fit: {}: window index {} out of range", sp.name, i));
      sum_sigma += sp.stress[i];
      sum_rate += sp.history.rate[i];
    }
    pb.n_window += sp.window.size();
  }
  const double apparent = sum_rate > 0.0 ? sum_sigma / sum_rate : 1.0;
  const double start = o.eta_E_start > 0.0 ? o.eta_E_start : (apparent > 0.0 ? apparent : 1.0);

  SqueezeFitResult res;
  // Fit in log space: positive viscosities, and the scale of the problem does not matter.
  const auto run = [&](std::vector<double> x, const std::vector<double>& lo, const std::vector<double>& hi,
                       bool with_ratio) {
    nlopt::opt opt(nlopt::LN_BOBYQA, static_cast<unsigned>(x.size()));
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    opt.set_xtol_rel(o.xtol_rel);
    opt.set_maxeval(o.max_evaluations);
    opt.set_initial_step(std::vector<double>(x.size(), 0.5));
    struct Ctx {
      Problem* pb;
      const SqueezeFitOptions* o;
      bool with_ratio;
      std::exception_ptr error;  ///< an exception of the model, rethrown after NLopt returns
    } ctx{&pb, &o, with_ratio, nullptr};
    opt.set_min_objective(
        [](const std::vector<double>& v, std::vector<double>&, void* data) -> double {
          auto* c = static_cast<Ctx*>(data);
          try {
            const double eta_E = std::exp(v[0]);
            const double ratio = c->with_ratio ? std::exp(v[1]) : c->o->ratio;
            return c->pb->sum_sq(eta_E, eta_E / ratio);
          } catch (...) {
            c->error = std::current_exception();
            throw nlopt::forced_stop();
          }
        },
        &ctx);
    double f = 0.0;
    nlopt::result r = nlopt::FAILURE;
    try {
      r = opt.optimize(x, f);
    } catch (const std::exception& e) {
      if (ctx.error) std::rethrow_exception(ctx.error);
      throw std::runtime_error(fmt::format("squeeze fit: NLopt LN_BOBYQA failed: {}", e.what()));
    }
    if (ctx.error) std::rethrow_exception(ctx.error);
    res.algorithm = "NLopt LN_BOBYQA";
    res.stop_reason = nlopt_reason(r);
    return x;
  };

  const double span = std::log(1e3);
  std::vector<double> x = run({std::log(start)}, {std::log(start) - span}, {std::log(start) + span}, false);
  res.eta_E = std::exp(x[0]);
  res.ratio = o.ratio;
  if (o.fit_ratio) {
    // Identifiability: the window response must depend on eta_E and eta_S separately.
    const double d = 1e-4;
    const double eS = res.eta_E / o.ratio;
    const std::vector<double> m0 = pb.window_response(res.eta_E, eS);
    const std::vector<double> mE = pb.window_response(res.eta_E * (1 + d), eS);
    const std::vector<double> mS = pb.window_response(res.eta_E, eS * (1 + d));
    double se = 0.0, ss = 0.0, sx = 0.0;
    for (std::size_t i = 0; i < m0.size(); ++i) {
      const double a = (mE[i] - m0[i]) / (d * res.eta_E), b = (mS[i] - m0[i]) / (d * eS);
      se += a * a;
      ss += b * b;
      sx += a * b;
    }
    res.sensitivity_cosine = (se > 0 && ss > 0) ? std::abs(sx) / std::sqrt(se * ss) : 1.0;
    res.ratio_identifiable = 1.0 - res.sensitivity_cosine > o.collinearity_tol;
    if (res.ratio_identifiable) {
      x = run({x[0], std::log(o.ratio)}, {x[0] - span, std::log(o.ratio_min)}, {x[0] + span, std::log(o.ratio_max)},
              true);
      res.eta_E = std::exp(x[0]);
      res.ratio = std::exp(x[1]);
      res.ratio_fitted = true;
    } else {
      res.note = fmt::format(
          "eta_E / eta_S is not identifiable from these data: the sensitivities of the window stress to eta_E and "
          "eta_S are collinear (1 - |cos| = {:.2g} <= {:.2g}; the response depends on one combination of the two), "
          "so the ratio is kept at {:g}",
          1.0 - res.sensitivity_cosine, o.collinearity_tol, o.ratio);
    }
  }
  res.eta_S = res.eta_E / res.ratio;
  double ss = 0.0, sig = 0.0;
  for (const auto& sp : specimens) {
    res.model_stress.push_back(squeeze_model_stress(o, res.eta_E, res.eta_S, sp.history));
    ++pb.evaluations;
    for (const std::size_t i : sp.window) {
      const double r = res.model_stress.back()[i] - sp.stress[i];
      ss += r * r;
      sig += sp.stress[i];
    }
  }
  res.rms = std::sqrt(ss / static_cast<double>(pb.n_window));
  const double mean = sig / static_cast<double>(pb.n_window);
  res.rms_relative = mean != 0.0 ? res.rms / std::abs(mean) : 0.0;
  res.evaluations = pb.evaluations;
  return res;
}

}  // namespace lamiflow::optimize
