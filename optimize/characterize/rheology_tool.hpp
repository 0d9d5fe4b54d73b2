#pragma once
/// \file rheology_tool.hpp
/// `lamiflow rheology`: rheometer (lubricated squeeze) data reduction after seed Section 2.1,
/// Eqs. (1)-(2), and the model-consistent calibration of eta_E (optimize/squeeze_calibration).
/// CLI11 parsing lives in main.cpp; these are the functions it calls.
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "optimize/characterize/csv_table.hpp"
#include "optimize/squeeze_calibration.hpp"

namespace lamiflow::characterize {

struct RheologyOptions {
  std::vector<std::string> files;   ///< CSV with columns time (s), displacement (mm, compression positive), force (N)
  std::optional<double> diameter;   ///< initial specimen diameter phi0, mm (else each file's `# diameter = ...`)
  std::vector<double> thickness;    ///< h0, mm: one for all files or one per file (else `# thickness = ...`)
  std::string window = "0.2,1";     ///< plateau window in true strain "lo,hi" (seed: 0.2 to 1)
  double ratio = 50.0;              ///< eta_E / eta_S (seed: 50, after its reference [20])
  std::string calibrate;            ///< "" (off), "iiso" or "tensor": model-consistent fit of eta_E
  std::string response = "homogeneous";  ///< homogeneous | solver (single explicit element)
  bool fit_ratio = false;           ///< also fit eta_E / eta_S (only if the data identify it)
  std::string closure = "quadratic";
  std::string A0 = "0.5 0.5 0 0 0 0";  ///< specimen orientation, z through the thickness (Eq. 15)
  double kappa = 88.7;              ///< penalty kappa of the solver response, MPa
  long solver_steps = 20000;        ///< explicit steps per solver response
  int rate_points = 7;              ///< samples of the local linear fit of h(t) giving hdot (odd, >= 3)
  bool json = false;                ///< one JSON object on the output instead of the text report
  std::string plots_dir;            ///< if set: SVG plots and reduced CSVs there
};

/// One reduced specimen (Eq. 1 per sample, Eq. 2 over its window).
struct RheologySpecimen {
  std::string file;
  double diameter = 0.0, h0 = 0.0;  ///< mm
  std::vector<double> t, h, strain, rate, stress;  ///< s, mm, -, 1/s, MPa per sample
  double window_lo = 0.0, window_hi = 0.0;  ///< window used (clipped to the data)
  bool clipped = false;
  std::vector<std::size_t> window;  ///< sample indices in the window
  double sigma_avg = 0.0, rate_avg = 0.0, eta_E_apparent = 0.0;
  double eta_E_model = 0.0;         ///< this specimen alone (with --calibrate)
  std::vector<double> model_stress; ///< model at the joint fit (with --calibrate)
};

struct RheologyResult {
  std::vector<RheologySpecimen> specimens;
  double window_lo = 0.2, window_hi = 1.0;  ///< requested
  double used_hi = 1.0;                     ///< largest window end used by a specimen
  bool clipped = false;
  double eta_E_apparent = 0.0, eta_E_apparent_std = 0.0;  ///< mean and sample standard deviation
  double ratio = 50.0, eta_S = 0.0;         ///< eta_S = eta_E_apparent / ratio (the seed's Table 2 path)
  bool calibrated = false;
  std::string model;                        ///< e.g. "iiso, quadratic closure, A0 = [...], homogeneous squeeze"
  optimize::SqueezeFitResult fit;           ///< joint fit over all specimens
  double eta_E_model_std = 0.0;             ///< scatter of the per-specimen fits
};

/// Eq. (1) per sample and Eq. (2) over the window for one table. DataError naming file and
/// line for missing columns, non-increasing time, decreasing displacement, h <= 0, or a
/// window with no samples.
RheologySpecimen reduce_rheometer(const CsvTable& table, double diameter, double h0, double window_lo,
                                  double window_hi, int rate_points);

/// Everything the command computes (reads the files).
RheologyResult analyze_rheology(const RheologyOptions& o);

/// The command: text report (or JSON) on `out`, plots with plots_dir. Returns 0.
int run_rheology_tool(const RheologyOptions& o, std::ostream& out);

}  // namespace lamiflow::characterize
