#pragma once
/// \file kappa_tool.hpp
/// `lamiflow kappa`: the representative penalty bulk modulus of seed Appendix A2.2. Runs the
/// single-element compression model (Fig. A1) under the process conditions of a case with
/// the adaptive kappa of Eq. (19), averages kappa over the run (the seed's 88.7 MPa for its
/// conditions), reruns with that fixed average and compares sigma_22, the volume error and
/// the incompressible closed form.
#include <ostream>
#include <string>
#include <vector>

#include "core/case.hpp"
#include "optimize/case_reader.hpp"

namespace lamiflow::characterize {

struct KappaOptions {
  std::string case_file;
  std::vector<std::string> sets;  ///< --set overrides of the process case
  std::string material;           ///< suspension material (default: the one the layers use)
  long frames = 200;              ///< samples of the stress history per run
  bool json = false;
  std::string plots_dir;
};

/// The single-element model derived from a process case, and how it was derived.
struct KappaModel {
  Case element;                 ///< 1 element, h0 cube, loaded along y, A0 rotated accordingly
  std::string material;         ///< the case's material it uses
  int process_axis = 2;         ///< the case's press axis (0, 1, 2), mapped to y
  double h0 = 0.0;              ///< mm: the element's edge (initial gap or charge thickness)
  double stroke = 0.0;          ///< mm of compression
  std::string source;           ///< "bc[i] (press = true)" or "[press] with tools"
  std::vector<std::string> notes;
};

/// Builds the single-element model from a process case: the press bc (press = true: its
/// velocity, history and the initial gap to gap_to) or the [press] section with a moving tool
/// (speed or schedule over the gap, ramp, final gap; element edge = the charge thickness along
/// the press direction). The element is loaded along y as in the seed's Fig. A1, because
/// Eq. (19) takes tau_11 and tau_33 as the transverse stresses; A0 is permuted cyclically so
/// that the press axis becomes y. std::invalid_argument naming the key when the case has no
/// press, several suspension materials without --material, or a press direction off the axes.
KappaModel kappa_element_model(const Case& process, const std::string& material);

/// Per-frame history of the element (s, mm, MPa, MPa, -, MPa).
struct KappaHistory {
  std::vector<double> t, gap, sigma22, pressure, J, kappa;
  std::vector<double> sigma22_closed_form;  ///< incompressible homogeneous solution (V1)
  double max_volume_error = 0.0;            ///< max |J - 1| (run summary)
  long steps = 0;
};

struct KappaResult {
  KappaModel model;
  KappaHistory adaptive, fixed;
  std::vector<double> history_t, history_kappa;  ///< dense kappa history of the adaptive run
  double kappa_initial = 0.0, kappa_average = 0.0, kappa_sample_mean = 0.0, kappa_min = 0.0, kappa_max = 0.0;
  /// max |sigma22 adaptive - fixed| over the frames after the start-up transient (the first
  /// 5 % of the run, where an impulsively started platen sets the element moving), MPa
  double stress_difference = 0.0;
  double stress_difference_rel = 0.0;  ///< the same / max |sigma22 adaptive|
  double closed_form_error_adaptive = 0.0, closed_form_error_fixed = 0.0;  ///< max |sigma22 - closed form| / max |closed form|, after the start-up
  double final_volume_error_adaptive = 0.0, final_volume_error_fixed = 0.0; ///< 1 - J at the end
};

/// Runs both single-element models. kappa_average is the time average of kappa over the
/// adaptive run (trapezoidal rule over its history samples).
KappaResult analyze_kappa(const KappaOptions& o, const CaseReader& read_case);

/// The command: text report or JSON on `out`, plots with plots_dir. Returns 0.
int run_kappa_tool(const KappaOptions& o, const CaseReader& read_case, std::ostream& out);

}  // namespace lamiflow::characterize
