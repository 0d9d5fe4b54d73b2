#pragma once
/// \file carrier_bench.hpp
/// `lamiflow bench carrier` (issue 8, core/README.md "Run time against error"): work against precision
/// on a reduced battery carrier (a small quarter tray from templates/scenes/battery_carrier.toml
/// with --set overrides). A reference run, fine in every control, is compared with runs that
/// coarsen one control at a time (and, to estimate the reference's own error, runs finer in
/// one control): the mass-scaling target (time.target_dt), the charge's
/// in-plane mesh size, the elements through each layer, the orientation update interval
/// (time.orientation_interval) and the closure (a model change, not a numerical error).
///
/// Errors against the reference, all at common material points so that different meshes
/// compare (the charge is flat at the start, and the solver is Lagrangian):
///  - press force: max and final force relative to the reference's, and the L2 difference over
///    the gap history (both forces interpolated on the reference's gap samples) relative to the
///    L2 norm of the reference force;
///  - fibre orientation at the end: RMS and max over the reference's LFT elements of
///    |A - A_ref| (Frobenius, off-diagonals counted twice), A_ref of the element and A of the
///    run's element that holds the reference element's centroid in the initial configuration
///    (the same element when the mesh is the same);
///  - final shape: RMS and max over the reference's nodes of the distance between the
///    reference's final node position and the run's final position of the same material point
///    (trilinear interpolation in the run's element that holds it initially; the node itself
///    when the mesh is the same).
#include <array>
#include <string>
#include <vector>

#include "core/mesh/mesh.hpp"
#include "optimize/case_reader.hpp"

namespace lamiflow::optimize {

/// Which carrier a benchmark run forms: the reduced tray of the tables (reduced_carrier_sets)
/// or the scene itself with quarter symmetry (quarter_carrier_sets).
enum class CarrierModel { reduced, quarter };

/// The controls one run of the benchmark varies.
struct CarrierControls {
  double target_dt = 2.5e-5;          ///< time.target_dt (s), dynamic mass scaling
  double mesh_size = 10.0;            ///< charges[0].mesh_size (mm)
  long layer_divisions = 2;           ///< elements through each of the three layers
  long orientation_interval = 1;      ///< time.orientation_interval
  std::string closure = "quadratic";  ///< materials.lft.closure
  std::string model;                  ///< materials.lft.model; empty: the scene's
  bool operator==(const CarrierControls&) const = default;
};

struct CarrierBenchOptions {
  std::string scene = "templates/scenes/battery_carrier.toml";
  CarrierControls reference;          ///< the finest run, compared against
  /// Values finer than the reference's estimate the reference's own error in that control.
  std::vector<double> target_dt{1.25e-5, 5e-5, 1e-4, 2e-4};
  std::vector<double> mesh_size{7.5, 15.0, 20.0, 30.0};
  std::vector<long> layer_divisions{1, 3};
  std::vector<long> orientation_interval{10, 100, 1000};
  std::vector<std::string> closure{"linear", "hybrid", "ibof", "orf"};
  /// Orientation models (a model change, as the closures); none by default (issue 20's rows
  /// are measured with --model, core/README.md "Run time against error").
  std::vector<std::string> model;
  /// Also a row with every control at its coarsest value (the small-tray test's charge).
  bool all_coarse = true;
  /// A tiny option set that runs in seconds (the ctest of the machinery).
  bool quick = false;
  std::vector<std::string> sets;      ///< --set overrides appended to every run
  int threads = 1;
};

/// What is kept of one run for the comparison.
struct CarrierRun {
  CarrierControls controls;
  bool ok = false;
  std::string message;                   ///< the error of a failed run
  long steps = 0;
  double wall = 0.0;                     ///< solver wall time (s), model building excluded
  double added_mass = 0.0, energy_error = 0.0;
  double ke_w_late = 0.0;                ///< max KE / W_ext over the second half (quasi-static check)
  long poor = 0, inverted = 0;           ///< most elements below the corner scaled Jacobian limit / inverted in one sample
  long poor_behind_front = 0;            ///< the same behind the flow front's band
  double lft_volume_error = 0.0;         ///< LFT max |J - 1| over the run
  double gap_reached = 0.0;              ///< mm
  std::size_t n_elements = 0;
  Mesh mesh;                             ///< initial configuration
  std::vector<double> x, y, z;           ///< final node positions (mm)
  std::vector<std::array<double, 6>> A;  ///< final orientation per element (11,22,33,12,13,23)
  std::vector<char> lft;                 ///< per element: a suspension (LFT) element
  std::vector<double> gap, force;        ///< history: gap (mm), press force (N)
};

/// Errors of a run against the reference (see the file comment).
struct CarrierErrors {
  double f_max = 0.0, f_end = 0.0, f_l2 = 0.0;  ///< relative
  double a_rms = 0.0, a_max = 0.0;              ///< |A - A_ref| (-)
  double x_rms = 0.0, x_max = 0.0;              ///< mm
  std::size_t a_points = 0, x_points = 0;       ///< material points compared
};

/// Runs the carrier (the reduced one unless `model` says otherwise) with the controls and extra
/// overrides; a failed run has ok = false and its message.
CarrierRun run_carrier(const std::string& scene, const CarrierControls& c, const std::vector<std::string>& sets,
                       const CaseReader& read_case, CarrierModel model = CarrierModel::reduced);

/// r against ref at the reference's material points (LFT centroids, nodes).
CarrierErrors compare_carrier_runs(const CarrierRun& ref, const CarrierRun& r);

/// Observed order p of three levels of sizes h1 > h2 > h3 (a mesh size, a step, or 1/n for n
/// elements through a layer) from the differences between successive levels, d12 and d23, for
/// an error C h^p: (h1^p - h2^p) / (h2^p - h3^p) = d12 / d23, solved by bisection on
/// [-20, 20]. With one ratio r = h1/h2 = h2/h3 that is ln(d12/d23) / ln r, which is returned
/// as such; with two (1, 2, 3 elements per layer: 2 and 1.5) the equation is what defines it.
/// NaN where the sizes do not decrease, a difference is not positive, or no p in the range fits.
double observed_order(double h1, double h2, double h3, double d12, double d23);

/// The --set overrides of the reduced carrier: a 500 x 400 x 40 mm tray (quarter model) whose
/// molds are meshed at 15 mm in every run, a 420 x 320 mm charge, closing from 41 mm at
/// 20 mm/s, slowing from 5 mm to 2 mm/s until the 3 mm final gap (the small-tray test's scene).
std::vector<std::string> reduced_carrier_sets(const CarrierControls& c);

/// The --set overrides of the quarter carrier: the scene as shipped (its tray, charge, press,
/// penalty, remap, closure) with quarter symmetry and the three controls of `bench convergence`:
/// c.mesh_size, c.target_dt, and c.layer_divisions elements through each 1 mm LFT layer with
/// twice as many through the 2 mm woven layer (the scene's 1 mm elements at 1); no frames
/// written. The orientation interval and closure of c are not used (the scene's are kept).
std::vector<std::string> quarter_carrier_sets(const CarrierControls& c);

/// `lamiflow bench carrier`: the Markdown table on stdout; exit 0, or 1 when the reference
/// run fails (a failed variant is reported in its row).
int bench_carrier(const CarrierBenchOptions& o, const CaseReader& read_case);

/// `lamiflow bench convergence` (issue 16, item 3): each control at three levels, coarse to
/// fine (the others at the base's values), and between successive levels the errors of
/// compare_carrier_runs (the finer run as the reference), with the observed order
/// p = ln(d_12 / d_23) / ln(r) for the refinement ratio r = level_1 / level_2 (level_2 /
/// level_1 for the elements per layer) where it is the same for both steps.
struct ConvergenceOptions {
  std::string scene = "templates/scenes/battery_carrier.toml";
  CarrierModel model = CarrierModel::reduced;               ///< the reduced tray or the scene's quarter
  CarrierControls base{5e-5, 10.0, 2, 1, "quadratic", ""};
  std::vector<double> mesh_size{20.0, 10.0, 5.0};          ///< charges[0].mesh_size, coarse to fine (mm)
  std::vector<long> layer_divisions{1, 2, 4};              ///< elements through each layer
  std::vector<double> target_dt{2e-4, 1e-4, 5e-5};         ///< time.target_dt, coarse to fine (s)
  bool quick = false;                                      ///< coarse levels (seconds): the test of the machinery
  std::vector<std::string> sets;                           ///< --set overrides appended to every run
  int threads = 1;
};

/// The levels of the quarter carrier: the scene's own resolution (5.4 mm, one element per LFT
/// layer, target_dt 1e-4 s) as the finest in-plane and mass-scaling level and the coarsest
/// layer level; in-plane 10.8, 7.64, 5.4 mm (ratio sqrt 2), 1, 2, 3 elements per LFT layer,
/// target_dt 2e-4, 1e-4, 5e-5 s.
ConvergenceOptions quarter_convergence_defaults();

/// Prints the Markdown table and one line "json: {...}"; exit 0, or 1 when a run fails.
int bench_convergence(const ConvergenceOptions& o, const CaseReader& read_case);

}  // namespace lamiflow::optimize
