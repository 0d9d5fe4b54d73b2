#pragma once
/// \file squeeze_calibration.hpp
/// Model-consistent calibration of the LFT viscosities from rheometer (lubricated squeeze)
/// data with NLopt: find eta_E (and optionally eta_E / eta_S) such that the model's squeeze
/// response (squeeze_response.hpp) under the chosen viscosity model and closure reproduces the
/// measured stress in the plateau window. The apparent viscosity of Eq. (2) is not eta_E:
/// under IISO with planar isotropic A it is 3 eta* = 3 eta_S + (eta_E - 3 eta_S) / 4
/// (VERIFICATION.md V4).
#include <string>
#include <vector>

#include "core/materials/suspension.hpp"
#include "optimize/squeeze_response.hpp"

namespace lamiflow::optimize {

/// One reduced specimen: its squeeze history, measured true stress per sample and the
/// indices of the samples inside the plateau window (the fit uses only those).
struct SqueezeSpecimen {
  std::string name;
  SqueezeHistory history;
  std::vector<double> stress;        ///< measured compressive true stress, MPa
  std::vector<std::size_t> window;   ///< sample indices used in the residual
};

enum class Response { homogeneous, solver };

struct SqueezeFitOptions {
  /// Viscosity model, closure, orientation model, A0, kappa, density; eta_E and eta_S are
  /// the fitted quantities (ignored on input).
  SuspensionParams base;
  double ratio = 50.0;            ///< eta_E / eta_S, kept fixed unless fit_ratio
  bool fit_ratio = false;         ///< also fit the ratio (bounds [ratio_min, ratio_max])
  double ratio_min = 3.0, ratio_max = 1e4;
  Response response = Response::homogeneous;
  SolverResponseOptions solver;   ///< for Response::solver
  double eta_E_start = 0.0;       ///< MPa*s; 0: the apparent viscosity of the data
  double xtol_rel = 1e-9;         ///< NLopt relative tolerance on log(eta_E) (and log ratio)
  int max_evaluations = 300;
  /// fit_ratio: the two sensitivities d(sigma)/d(eta_E) and d(sigma)/d(eta_S) over the window
  /// count as collinear (ratio not identifiable) when 1 - |cos| falls below this.
  double collinearity_tol = 1e-6;
};

struct SqueezeFitResult {
  double eta_E = 0.0, eta_S = 0.0, ratio = 0.0;  ///< MPa*s, MPa*s, -
  double rms = 0.0;           ///< root mean square stress residual over the windows, MPa
  double rms_relative = 0.0;  ///< rms / mean measured stress in the windows
  int evaluations = 0;        ///< model evaluations (NLopt + the identifiability check)
  std::string algorithm;      ///< NLopt algorithm name
  std::string stop_reason;
  bool ratio_fitted = false;
  bool ratio_identifiable = true;
  double sensitivity_cosine = 0.0;  ///< |cos| between the eta_E and eta_S sensitivities (fit_ratio)
  std::string note;           ///< why the ratio was kept, if it was
  /// Model stress at every sample of every specimen at the fitted parameters.
  std::vector<std::vector<double>> model_stress;
};

/// Model squeeze stress for one specimen with the given viscosities.
std::vector<double> squeeze_model_stress(const SqueezeFitOptions& o, double eta_E, double eta_S,
                                         const SqueezeHistory& hist);

/// Least-squares fit over the window samples of all specimens (NLopt LN_BOBYQA on
/// log eta_E, and log ratio with fit_ratio). Throws std::invalid_argument on empty windows
/// and std::runtime_error when NLopt fails.
SqueezeFitResult fit_squeeze_viscosity(const std::vector<SqueezeSpecimen>& specimens, const SqueezeFitOptions& o);

}  // namespace lamiflow::optimize
