#pragma once
/// \file tensile_tool.hpp
/// `lamiflow tensile`: WFT tensile data reduction after seed Section 2.2: the 0-degree chord
/// modulus per ASTM D3039 and, from +/-45-degree specimens, the in-plane shear response per
/// ASTM D3518 (tau12 = P / 2A, gamma12 = eps_x - eps_y) with the shear chord modulus, and
/// nu12; mean and scatter over specimens; the orthotropic material block for a case file.
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "optimize/characterize/csv_table.hpp"

namespace lamiflow::characterize {

struct TensileOptions {
  /// CSV per specimen with columns force (N), strain_x (axial, -) and, for 45-degree
  /// specimens, strain_y (transverse, -); metadata `# angle = 0|45|90` (deg),
  /// `# width = ...`, `# thickness = ...` (mm) or `# area = ...` (mm^2).
  std::vector<std::string> files;
  std::optional<double> angle, width, thickness;  ///< for files without that metadata
  std::string axial_range = "0.001,0.003";  ///< D3039 chord range, axial strain (1000-3000 microstrain)
  std::string shear_range = "0.002,0.006";  ///< D3518 chord range, engineering shear strain (2000-6000)
  std::string material = "wft";             ///< name of the [materials.<name>] block
  std::string output;                       ///< write the block to this file (else printed)
  bool json = false;
  std::string plots_dir;
};

/// One reduced specimen.
struct TensileSpecimen {
  std::string file;
  double angle = 0.0, area = 0.0;   ///< deg, mm^2
  std::vector<double> stress, strain;  ///< 0/90: sigma_x, eps_x; 45: tau12, gamma12 (MPa, -)
  std::vector<double> eps_x, eps_y, sigma_x;  ///< raw axial stress and strains (up to the peak load)
  double range_lo = 0.0, range_hi = 0.0;  ///< chord range used
  std::size_t range_samples = 0;
  double modulus = 0.0;             ///< E (0/90) or G12 (45), MPa, chord (least-squares line in the range)
  double modulus_std_error = 0.0;   ///< standard error of the slope, MPa
  double nu = 0.0;                  ///< 0/90 with strain_y: -d eps_y / d eps_x; 45: nu12 (needs E1)
  bool has_nu = false;
  double sum_slope = 0.0;           ///< 45: d(eps_x + eps_y) / d sigma_x, 1/MPa
  double strength = 0.0;            ///< peak stress (sigma_x or tau12), MPa
};

struct TensileResult {
  std::vector<TensileSpecimen> specimens;
  double E1 = 0.0, E1_std = 0.0, E2 = 0.0, E2_std = 0.0, G12 = 0.0, G12_std = 0.0, nu12 = 0.0, nu12_std = 0.0;
  int n0 = 0, n90 = 0, n45 = 0;
  bool has_E1 = false, has_E2 = false, has_G12 = false, has_nu12 = false;
  std::string nu12_source;  ///< how nu12 was obtained
  std::string block;        ///< the TOML material block
  std::vector<std::string> notes;
};

/// Reduces one table (angle and area known). DataError naming file and line for missing
/// columns, too few samples in the chord range, or non-positive area.
TensileSpecimen reduce_tensile(const CsvTable& table, double angle, double area, double lo, double hi);

TensileResult analyze_tensile(const TensileOptions& o);

/// The command: text report (or JSON), the material block printed or written. Returns 0.
int run_tensile_tool(const TensileOptions& o, std::ostream& out);

}  // namespace lamiflow::characterize
