/// \file main.cpp
/// The lamiflow command line. CLI11 is confined to this translation unit (it costs ~11 s of
/// compile time per file); every command is one call of a plain function: in app/commands.hpp
/// (run, check, geometry, history, export, map, structure, report, bench kernel) or in the libraries.
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "app/case_file.hpp"
#include "app/commands.hpp"
#include "optimize/bench/carrier_bench.hpp"
#include "optimize/bench/squeeze_bench.hpp"
#include "optimize/bench/stability.hpp"
#include "optimize/characterize/kappa_tool.hpp"
#include "optimize/characterize/orientation_fit.hpp"
#include "optimize/characterize/orientation_tool.hpp"
#include "optimize/characterize/rheology_tool.hpp"
#include "optimize/characterize/tensile_tool.hpp"
#include "optimize/characterize/track_tool.hpp"
#include "optimize/study/study.hpp"
#include "reports/file_io.hpp"

int main(int argc, char** argv) {
  using namespace lamiflow::app;
  using namespace lamiflow::characterize;
  using namespace lamiflow::optimize;
  using lamiflow::study::StudyRunOptions;
  CLI::App app{"lamiflow: compression molding of hybrid WFT/LFT thermoplastic laminates\n"
               "(explicit Lagrangian solver; units mm, s, tonne, N, MPa)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "lamiflow 0.1.0");

  RunOptions run;
  auto* c_run = app.add_subcommand("run", "Run a case: writes resolved.toml, results.h5, summary.json and report/ (or continue a stopped run: --restart RUN_DIR)");
  c_run->add_option("case", run.case_file, "Case file (TOML); not with --restart")->check(CLI::ExistingFile);
  c_run->add_option("-o,--output", run.output_dir, "Output folder (default: results/<case name>)");
  c_run->add_option("--set", run.sets, "Override a case key: key.path=value (repeatable)");
  c_run->add_flag("-q,--quiet", run.quiet, "No progress output");
  bool no_report = false;
  c_run->add_flag("--no-report", no_report, "Do not write report/");
  c_run->add_flag("--overwrite", run.overwrite, "Replace the output of another run in the output folder (its files are removed first; without it such a folder is refused)");
  c_run->add_option("--restart", run.restart_dir,
                    "Continue the run in RUN_DIR (interrupted, killed, or stopped by a failed write) from its last complete "
                    "frame: the case comes from RUN_DIR/resolved.toml (no case file, no --set), frames and history after that "
                    "frame are written again, and the run ends as the uninterrupted one would; a completed run, a run that "
                    "failed on an instability, a folder without a restart state or a case that does not match are refused (exit 2)")
      ->option_text("RUN_DIR");

  std::string check_file;
  std::vector<std::string> check_sets;
  auto* c_check = app.add_subcommand("check", "Validate a case and build the model without solving");
  c_check->add_option("case", check_file, "Case file (TOML)")->required()->check(CLI::ExistingFile);
  c_check->add_option("--set", check_sets, "Override a case key: key.path=value (repeatable)");

  std::string help_topic;
  auto* c_help = app.add_subcommand("help", "Reference documentation: `lamiflow help case` lists every case-file key");
  c_help->add_option("topic", help_topic, "Topic: case")->required()->check(CLI::IsMember({"case"}));

  std::string geo_file, geo_dir;
  std::vector<std::string> geo_sets;
  auto* c_geo = app.add_subcommand("geometry", "Build the charge mesh and the molds with gmsh and write them (.msh, .stl, .vtu) without solving");
  c_geo->add_option("case", geo_file, "Case file (TOML)")->required()->check(CLI::ExistingFile);
  c_geo->add_option("-o,--output", geo_dir, "Output folder (default: results/<case name>/geometry)");
  c_geo->add_option("--set", geo_sets, "Override a case key: key.path=value (repeatable)");

  std::string report_dir;
  std::string hist_run;
  std::vector<std::string> hist_cols;
  long hist_every = 1;
  auto* c_hist = app.add_subcommand("history", "Print the histories of a run (results.h5 /history) as CSV");
  c_hist->add_option("run", hist_run, "Run output folder or results.h5")->required()->check(CLI::ExistingPath);
  c_hist->add_option("-c,--columns", hist_cols, "Columns to print, e.g. time,gap,press_force (default: all)")->delimiter(',');
  c_hist->add_option("--every", hist_every, "Print every n-th sample")->capture_default_str()->check(CLI::Range(1L, 1000000000L));

  ExportOptions exo;
  auto* c_export = app.add_subcommand("export", "Write the formed part as a structural model: mesh of a frame, per-element material axes and anisotropic "
                                                "stiffness (LFT from A, Mori-Tanaka or Halpin-Tsai; WFT warp/weft carried by the deformation), "
                                                "grouped into material cards; Abaqus/CalculiX .inp, LS-DYNA .k or VTK .vtu");
  c_export->add_option("run", exo.run, "Run output folder or results.h5")->required()->check(CLI::ExistingPath);
  c_export->add_option("--format", exo.format, "abaqus (C3D8I, *ORIENTATION per element, *ELASTIC TYPE=ANISO), lsdyna (*ELEMENT_SOLID_ORTHO, *MAT_ANISOTROPIC_ELASTIC) or vtk (.vtu with the full tensors)")
      ->capture_default_str()->check(CLI::IsMember({"abaqus", "lsdyna", "vtk"}));
  c_export->add_option("--frame", exo.frame, "Frame index (default: the last)")->check(CLI::Range(0, 100000000));
  c_export->add_option("-o,--output", exo.output, "Output file")->required();
  c_export->add_option("--set", exo.sets, "Override a key of the run's resolved case, e.g. structure.lft.fibre_modulus=72000 (repeatable)");

  MapOptions mpo;
  auto* c_map = app.add_subcommand("map", "Map the formed part onto the structural team's mesh (Abaqus/CalculiX .inp or gmsh .msh; hexahedra, "
                                          "tetrahedra or shells): per target element A averaged over the molding elements it overlaps, "
                                          "the WFT axes, anisotropic cards (solids) or a composite shell section with one ply per layer "
                                          "(shells); writes OUT.inp and the mapping quality as OUT.map.json");
  c_map->add_option("run", mpo.run, "Run output folder or results.h5")->required()->check(CLI::ExistingPath);
  c_map->add_option("target", mpo.target, "Target mesh: .inp (*NODE, *ELEMENT of C3D8, C3D8R, C3D8I, C3D4, C3D10, C3D10M, S4, S4R, S8, S8R, S3, S3R, S6; CalculiX takes composite shells on S8R and S6 only) "
                                          "or .msh (first-order hexahedra, tetrahedra, quadrangles, triangles)")
      ->required()->check(CLI::ExistingFile);
  c_map->add_option("-o,--output", mpo.output, "Output deck (.inp); the quality goes to the same name with .map.json")->required();
  c_map->add_option("--frame", mpo.frame, "Frame index (default: the last)")->check(CLI::Range(0, 100000000));
  c_map->add_option("--points", mpo.points, "Sample points per direction of a target element (hexahedra n^3, tetrahedra n^3 "
                                            "collapsed, shells n^2 lines through the laminate)")->capture_default_str()->check(CLI::Range(2, 12));
  c_map->add_option("--set", mpo.sets, "Override a key of the run's resolved case, e.g. structure.lft.fibre_modulus=72000 (repeatable)");

  StructureOptions sto;
  auto* c_structure = app.add_subcommand("structure", "Solve the case's [structure.load] (clamped and symmetry sets, a force, a pressure) "
                                                      "on the formed part with CalculiX: the export's deck of one frame, one linear static "
                                                      "step; writes OUT_DIR/part.inp, structure.vtu (displacement, von Mises) and "
                                                      "structure.json, which the report draws. `lamiflow run` does it by itself when the case has "
                                                      "a load. Exit 3 when CalculiX refuses the part (e.g. an inverted element)");
  c_structure->add_option("run", sto.run, "Run output folder or results.h5")->required()->check(CLI::ExistingPath);
  c_structure->add_option("-o,--output", sto.output, "Output folder (default: RUN_DIR/structure, where the report looks)");
  c_structure->add_option("--frame", sto.frame, "Frame index (default: the last)")->check(CLI::Range(0, 100000000));
  c_structure->add_option("--set", sto.sets, "Override a key of the run's resolved case, e.g. 'structure.load.clamp=[\"xmin\"]' (repeatable)");

  auto* c_report = app.add_subcommand("report", "Regenerate report/ of a finished run from its results.h5, or the page of a "
                                                "study (a `lamiflow doe` or `lamiflow optimize` folder: plan.json) from its files, running nothing");
  c_report->add_option("dir", report_dir, "Run output folder (results.h5) or study folder (plan.json); the other options are for runs")
      ->required()->check(CLI::ExistingDirectory);
  lamiflow::reports::ReportOptions ro;
  bool ro_no_images = false, ro_no_vtk = false, ro_no_view3d = false;
  c_report->add_flag("--no-images", ro_no_images, "Do not render images");
  c_report->add_flag("--no-vtk", ro_no_vtk, "Do not write results.pvd and vtk/");
  c_report->add_flag("--no-view3d", ro_no_view3d, "Do not write report/view3d/ (the interactive 3D view's data)");
  double ro_view3d_mb = 80.0;
  c_report->add_option("--view3d-budget", ro_view3d_mb, "Most MB of report/view3d/; frames beyond are left out of the 3D view")
      ->capture_default_str()->check(CLI::Range(0.01, 1.0e5));
  c_report->add_option("--gaps", ro.gaps, "Snapshot mold gaps in mm, e.g. 74,38.5,20.75 (default: the seed's Fig. 10 rule)")->delimiter(',');
  c_report->add_option("--width", ro.image.width, "Image width (px)")->capture_default_str()->check(CLI::Range(200, 8000));
  c_report->add_option("--height", ro.image.height, "Image height (px)")->capture_default_str()->check(CLI::Range(150, 8000));
  c_report->add_option("--cut-y", ro.image.cut_y, "y of the xz section plane of the snapshots (mm; default: symmetry plane or centre)");
  c_report->add_option("--fibre-layer", ro.image.fibre_layer, "Layer of the fibre and stress views (default: topmost LFT layer)");
  c_report->add_option("--max-glyphs", ro.image.max_glyphs, "At most this many fibre glyphs")->capture_default_str();
  c_report->add_option("--press-capacity", ro.thresholds.press_capacity, "Press capacity (N) for the verdict (default: press.capacity)");
  c_report->add_option("--locking-angle", ro.thresholds.locking_angle, "WFT shear-locking angle (deg)")->capture_default_str();
  c_report->add_option("--fill-required", ro.thresholds.fill_required, "Share of the lower mold to be covered")->capture_default_str();
  c_report->add_option("--fill-tolerance", ro.thresholds.fill_tolerance, "Covered: within this fraction of the initial thickness")->capture_default_str();
  c_report->add_option("--wrinkling-limit", ro.thresholds.wrinkling_limit, "Wrinkling indicator limit (laminate thicknesses)")->capture_default_str();
  c_report->add_option("--min-quality", ro.thresholds.min_scaled_jacobian, "Smallest admissible scaled Jacobian")->capture_default_str();
  c_report->add_option("--templates", ro.template_dir, "Folder with report templates replacing the built-in ones")->check(CLI::ExistingDirectory);

  OrientationToolOptions ot;
  auto* c_ori = app.add_subcommand("orientation", "Fibre orientation A(t) in a homogeneous flow (Eq. 9); CSV to stdout");
  c_ori->add_option("--L", ot.L, "Velocity gradient \"L11 L12 L13 L21 L22 L23 L31 L32 L33\", L_ij = dv_i/dx_j (1/s)")->required();
  c_ori->add_option("--A0", ot.A0, "Initial orientation \"A11 A22 A33 A12 A13 A23\"")->required();
  c_ori->add_option("--model", ot.model, "jeffery | folgar-tucker | rsc | iard | pard | mrd | ard-rsc | iard-rpr | pard-rpr")->capture_default_str();
  c_ori->add_option("--closure", ot.closure, "linear | quadratic | hybrid | ibof | orf | exact | siq")->capture_default_str();
  c_ori->add_option("--scheme", ot.scheme, "euler | heun | rk4")->capture_default_str();
  c_ori->add_option("--xi", ot.xi, "Shape factor xi (Eq. 4), default 1");
  c_ori->add_option("--aspect-ratio", ot.aspect_ratio, "Fibre aspect ratio a = l/d (sets xi)");
  c_ori->add_option("--ci", ot.ci, "Interaction coefficient C_I (folgar-tucker, rsc, iard, pard, mrd, *-rpr); default: the model's published value (0 for folgar-tucker, rsc)");
  c_ori->add_option("--kappa", ot.kappa, "RSC strain-reduction factor (rsc, ard-rsc); default 1, ard-rsc 1/30");
  c_ori->add_option("--cm", ot.cm, "iARD anisotropy factor C_M (iard, iard-rpr), 0..1");
  c_ori->add_option("--omega", ot.omega, "pARD weight Omega (pard, pard-rpr), 0.5..1");
  c_ori->add_option("--alpha", ot.alpha, "RPR retardance alpha (iard-rpr, pard-rpr), 0 <= alpha < 1");
  c_ori->add_option("--beta", ot.beta, "RPR tuning factor beta (iard-rpr), 0..1");
  c_ori->add_option("--mrd-d", ot.mrd_d, "MRD \"D1 D2 D3\" (default 1 0.8 0.15)");
  c_ori->add_option("--ard-b", ot.ard_b, "ARD-RSC \"b1 b2 b3 b4 b5\" (default Phelps & Tucker 2009)");
  auto* ori_t_end = c_ori->add_option("--t-end", ot.t_end, "End time (s); required unless --fit");
  std::string ori_fit, ori_fit_params = "ci";
  c_ori->add_option("--fit", ori_fit, "Fit the model's parameters to measured A(t) (CSV t,A11,A22,A33,A12,A13,A23; one row at a large t: a steady state) under --L from --A0 (NLopt); prints values and standard errors")->check(CLI::ExistingFile);
  c_ori->add_option("--fit-params", ori_fit_params, "Parameters to fit, comma-separated: ci, cm, omega, alpha, beta, kappa, xi, d1..d3, b1..b5 (start: the model's published values or the options given)")->capture_default_str();
  c_ori->add_option("--samples", ot.samples, "Output intervals (rows - 1)")->capture_default_str();
  c_ori->add_option("--substeps", ot.substeps_per_sample, "Steps per output interval (0: adaptive, error ~1e-9)")->capture_default_str();
  c_ori->add_option("--mirror", ot.mirror_axes, "Filippov mirror average over axes \"i,j\" (ORF sliding modes)");

  // Material characterization (optimize/README.md "Material characterization"): seed Section 2, A1, A2.2.
  RheologyOptions rh;
  std::string rh_thickness;
  auto* c_rh = app.add_subcommand("rheology", "Rheometer data reduction (seed Eqs. 1-2) and the model-consistent eta_E (NLopt)");
  c_rh->add_option("data", rh.files, "CSV files: time (s), displacement (mm, compression positive), force (N)")->required()->check(CLI::ExistingFile);
  c_rh->add_option("--diameter", rh.diameter, "Initial specimen diameter phi0 (mm); default: '# diameter = ...' in each file");
  c_rh->add_option("--thickness", rh_thickness, "Initial thickness h0 (mm): one value, or one per file \"9.4,9.5,9.6\"; default: '# thickness = ...'");
  c_rh->add_option("--window", rh.window, "Plateau window in true strain lo,hi (clipped to the data)")->capture_default_str();
  c_rh->add_option("--ratio", rh.ratio, "eta_E / eta_S")->capture_default_str();
  c_rh->add_option("--calibrate", rh.calibrate, "Fit eta_E so that the model reproduces the curve: iiso | tensor")->check(CLI::IsMember({"iiso", "tensor"}));
  c_rh->add_option("--response", rh.response, "Model response: homogeneous (same equations, closed form) | solver (one explicit element)")->capture_default_str()->check(CLI::IsMember({"homogeneous", "solver"}));
  c_rh->add_flag("--fit-ratio", rh.fit_ratio, "Also fit eta_E / eta_S (kept fixed when the data cannot identify it)");
  c_rh->add_option("--closure", rh.closure, "Closure of the calibration model")->capture_default_str();
  c_rh->add_option("--A0", rh.A0, "Specimen orientation \"A11 A22 A33 A12 A13 A23\" (z through the thickness)")->capture_default_str();
  c_rh->add_option("--kappa", rh.kappa, "Penalty kappa of the solver response (MPa)")->capture_default_str();
  c_rh->add_option("--solver-steps", rh.solver_steps, "Explicit steps per solver response")->capture_default_str();
  c_rh->add_option("--rate-points", rh.rate_points, "Samples of the local line fit giving hdot (odd)")->capture_default_str();
  c_rh->add_flag("--json", rh.json, "Print one JSON object");
  c_rh->add_option("--plots", rh.plots_dir, "Folder for SVG plots and the reduced data (CSV)");

  TensileOptions te;
  auto* c_te = app.add_subcommand("tensile", "WFT tensile data reduction (ASTM D3039, D3518) and the orthotropic material block");
  c_te->add_option("data", te.files, "CSV files: force (N), strain_x, strain_y (45 deg); '# angle = 0|45|90', '# width = ...', '# thickness = ...' (mm)")->required()->check(CLI::ExistingFile);
  c_te->add_option("--angle", te.angle, "Specimen angle (deg) for files without '# angle'");
  c_te->add_option("--width", te.width, "Specimen width (mm) for files without '# width'");
  c_te->add_option("--thickness", te.thickness, "Specimen thickness (mm) for files without '# thickness'");
  c_te->add_option("--axial-range", te.axial_range, "D3039 chord range of axial strain lo,hi")->capture_default_str();
  c_te->add_option("--shear-range", te.shear_range, "D3518 chord range of shear strain lo,hi")->capture_default_str();
  c_te->add_option("--material", te.material, "Name of the [materials.<name>] block")->capture_default_str();
  c_te->add_option("-o,--output", te.output, "Write the material block (TOML) to this file");
  c_te->add_flag("--json", te.json, "Print one JSON object");
  c_te->add_option("--plots", te.plots_dir, "Folder for SVG plots");

  TrackOptions tr;
  auto* c_tr = app.add_subcommand("track", "2-point tracking: axial strain from an image sequence (seed Appendix A1)");
  c_tr->add_option("images", tr.images, "PNG, JPEG or TIFF images, in time order")->required()->check(CLI::ExistingFile);
  c_tr->add_option("--fps", tr.fps, "Frame rate (1/s); default 1 (the seed's one picture a second)");
  c_tr->add_option("--times", tr.times, "File with one time stamp (s) per image, instead of --fps")->check(CLI::ExistingFile);
  c_tr->add_option("--threshold", tr.threshold, "Grey level 0-255 (default: the valley of each image's histogram)");
  c_tr->add_option("--centroid", tr.centroid, "grey (sub-pixel) | binary (regionprops, as the seed)")->capture_default_str()->check(CLI::IsMember({"grey", "binary"}));
  c_tr->add_option("-o,--output", tr.output, "CSV out: frame,time,distance_px,strain")->required();
  c_tr->add_option("--plots", tr.plots_dir, "Folder for the strain plot (SVG)");

  KappaOptions kp;
  auto* c_kp = app.add_subcommand("kappa", "Representative penalty kappa: single element with the adaptive kappa of Eq. 19 (seed A2.2)");
  c_kp->add_option("case", kp.case_file, "Process case file (TOML): its press, LFT material and time settings")->required()->check(CLI::ExistingFile);
  c_kp->add_option("--set", kp.sets, "Override a case key: key.path=value (repeatable)");
  c_kp->add_option("--material", kp.material, "Suspension material (default: the one the layers use)");
  c_kp->add_option("--frames", kp.frames, "Stress samples per run")->capture_default_str();
  c_kp->add_flag("--json", kp.json, "Print one JSON object");
  c_kp->add_option("--plots", kp.plots_dir, "Folder for SVG plots");

  // Studies (optimize/README.md "Studies: optimization and design of experiments").
  const auto study_command = [&](const char* name, const char* what, const char* plan_what, std::string& plan,
                                  StudyRunOptions& so) {
    auto* c = app.add_subcommand(name, what);
    c->add_option("plan", plan, plan_what)->required()->check(CLI::ExistingFile);
    c->add_option("-o,--output", so.output_dir, "Study folder (default: the plan's study.output, else results/studies/<plan name>)");
    c->add_flag("-q,--quiet", so.quiet, "No progress output");
    return c;
  };
  std::string opt_plan, doe_plan;
  StudyRunOptions opt_o, doe_o;
  auto* c_opt = study_command("optimize", "Optimize case keys with NLopt: PLAN.toml names the base case, variables, objective and constraints",
                              "Optimization plan (TOML; keys in optimize/README.md)", opt_plan, opt_o);
  auto* c_doe = study_command("doe", "Design of experiments over case keys: full factorial, Latin hypercube or Sobol; cases in parallel, resumable, MPI under mpirun",
                              "DOE plan (TOML; keys in optimize/README.md)", doe_plan, doe_o);
  c_doe->add_option("-j,--jobs", doe_o.jobs, "Cases run at once (default: the plan's study.jobs; 0 there: the machine's cores, shared by the MPI ranks)");

  auto* c_bench = app.add_subcommand("bench", "Benchmarks");
  c_bench->require_subcommand(1);
  BenchOptions bo;
  auto* c_kernel = c_bench->add_subcommand("kernel", "Time the element + material + hourglass + nodal update on a block");
  c_kernel->add_option("--elements", bo.elements, "Elements (approximately)")->capture_default_str();
  c_kernel->add_option("--steps", bo.steps, "Timed steps")->capture_default_str();
  c_kernel->add_option("--threads", bo.threads, "OpenMP threads (0: default); a comma list (1,2) takes turns step by step and prints a JSON line for each, for the thread scaling")
      ->delimiter(',')->capture_default_str();
  c_kernel->add_option("--material", bo.material, "suspension | orthotropic")->capture_default_str()->check(CLI::IsMember({"suspension", "orthotropic"}));
  c_kernel->add_option("--viscosity", bo.viscosity, "iiso | tensor")->capture_default_str()->check(CLI::IsMember({"iiso", "tensor"}));
  c_kernel->add_option("--hourglass", bo.hourglass, "Suspension hourglass model: physical | viscous")->capture_default_str()->check(CLI::IsMember({"physical", "viscous"}));
  c_kernel->add_option("--closure", bo.closure, "Closure of the suspension")->capture_default_str();
  c_kernel->add_option("--model", bo.model, "Orientation model of the suspension, with its published parameters (jeffery | folgar-tucker | rsc | iard | pard | mrd | ard-rsc | iard-rpr | pard-rpr); all but jeffery + quadratic take the scalar per-element path")->capture_default_str();
  c_kernel->add_option("--isa", bo.isa, "Element kernels: auto (the widest this CPU runs), avx512 or avx2; a comma list (avx2,avx512) takes turns step by step and prints a JSON line for each")
      ->delimiter(',')->capture_default_str();

  SqueezeBenchOptions sq;
  std::string sq_scene = "templates/scenes/squeeze_disk.toml";
  auto* c_sq = c_bench->add_subcommand("squeeze", "Run time against error for V3(a): mass scaling and mesh (Markdown table)");
  c_sq->add_option("--scene", sq_scene, "Squeeze-disk scene")->capture_default_str();
  c_sq->add_option("--target-dt", sq.target_dt, "Mass-scaling targets (s)")->capture_default_str();
  c_sq->add_option("--meshes", sq.meshes, "Refinement levels n (core = ring = 2n, layers = n)")->capture_default_str();
  c_sq->add_option("--threads", sq.threads, "OpenMP threads")->capture_default_str();
  c_sq->add_option("--inplane", sq.inplane, "In-plane divisions (core = ring); with --layers their cross product replaces --meshes")->delimiter(',');
  c_sq->add_option("--layers", sq.layers, "Elements through the thickness")->delimiter(',');
  c_sq->add_option("--accuracy", sq.accuracy, "Accuracy presets (draft, standard, fine) instead of --target-dt")->delimiter(',')->check(CLI::IsMember({"draft", "standard", "fine"}));
  c_sq->add_option("--set", sq.sets, "Override a case key in every row: key.path=value (repeatable)");

  CarrierBenchOptions cb;
  bool cb_no_coarse = false;
  auto* c_cb = c_bench->add_subcommand("carrier", "Run time against error on a reduced battery carrier: a fine reference run and one coarser control at a time (Markdown table)");
  c_cb->add_option("--scene", cb.scene, "Battery-carrier scene")->capture_default_str();
  c_cb->add_option("--ref-target-dt", cb.reference.target_dt, "Reference: time.target_dt (s)")->capture_default_str();
  c_cb->add_option("--ref-mesh-size", cb.reference.mesh_size, "Reference: charge mesh size (mm)")->capture_default_str();
  c_cb->add_option("--ref-layers", cb.reference.layer_divisions, "Reference: elements through each layer")->capture_default_str();
  c_cb->add_option("--ref-interval", cb.reference.orientation_interval, "Reference: time.orientation_interval")->capture_default_str();
  c_cb->add_option("--ref-closure", cb.reference.closure, "Reference: closure")->capture_default_str();
  c_cb->add_option("--target-dt", cb.target_dt, "Variants: mass-scaling targets (s)")->delimiter(',')->capture_default_str();
  c_cb->add_option("--mesh-size", cb.mesh_size, "Variants: charge mesh sizes (mm)")->delimiter(',')->capture_default_str();
  c_cb->add_option("--layers", cb.layer_divisions, "Variants: elements through each layer")->delimiter(',')->capture_default_str();
  c_cb->add_option("--interval", cb.orientation_interval, "Variants: orientation update intervals (steps)")->delimiter(',')->capture_default_str();
  c_cb->add_option("--closure", cb.closure, "Variants: closures")->delimiter(',')->capture_default_str();
  c_cb->add_option("--ref-model", cb.reference.model, "Reference: materials.lft.model (default: the scene's)");
  c_cb->add_option("--model", cb.model, "Variants: orientation models (none by default); a variant equal to the reference is not run")->delimiter(',');
  c_cb->add_flag("--no-all-coarse", cb_no_coarse, "No row with every control at its coarsest value");
  c_cb->add_flag("--quick", cb.quick, "A tiny option set (seconds): the test of the machinery");
  c_cb->add_option("--set", cb.sets, "Override a case key in every run: key.path=value (repeatable)");
  c_cb->add_option("--threads", cb.threads, "OpenMP threads")->capture_default_str();

  ConvergenceOptions cv;
  auto* c_cv = c_bench->add_subcommand("convergence", "Each control of the reduced or the quarter carrier (in-plane mesh, elements per layer, mass-scaling target) at three levels: differences between successive levels and the observed order (Markdown table and a JSON line)");
  c_cv->add_option("--scene", cv.scene, "Battery-carrier scene")->capture_default_str();
  std::string cv_carrier = "reduced";
  c_cv->add_option("--carrier", cv_carrier,
                   "reduced: the small quarter tray of the tables (core/README.md); quarter: the scene as shipped with quarter "
                   "symmetry, at levels 10.8, 7.64, 5.4 mm, 1, 2, 3 elements per LFT layer (twice through the woven layer), "
                   "target_dt 2e-4, 1e-4, 5e-5 s, base 5.4 mm, 1, 1e-4 s, unless the options below are given (several hours "
                   "on 2 threads: the base alone 5.5 min with AVX-512 kernels, about 10 with AVX2)")
      ->check(CLI::IsMember({"reduced", "quarter"}))
      ->capture_default_str();
  c_cv->add_option("--base-target-dt", cv.base.target_dt, "time.target_dt of the other controls' runs (s)")->capture_default_str();
  c_cv->add_option("--base-mesh-size", cv.base.mesh_size, "Charge mesh size of the other controls' runs (mm)")->capture_default_str();
  c_cv->add_option("--base-layers", cv.base.layer_divisions, "Elements per layer of the other controls' runs")->capture_default_str();
  c_cv->add_option("--mesh-size", cv.mesh_size, "Three charge mesh sizes, coarse to fine (mm)")->delimiter(',')->expected(3)->capture_default_str();
  c_cv->add_option("--layers", cv.layer_divisions, "Three element counts per layer, coarse to fine")->delimiter(',')->expected(3)->capture_default_str();
  c_cv->add_option("--target-dt", cv.target_dt, "Three mass-scaling targets, coarse to fine (s)")->delimiter(',')->expected(3)->capture_default_str();
  c_cv->add_flag("--quick", cv.quick, "Coarse levels (seconds): the test of the machinery");
  c_cv->add_option("--set", cv.sets, "Override a case key in every run: key.path=value (repeatable)");
  c_cv->add_option("--threads", cv.threads, "OpenMP threads")->capture_default_str();

  StabilityBenchOptions st;
  auto* c_st = c_bench->add_subcommand("stability", "Stability stress tests: each case ends on its closed form or a clean error (Markdown table; exit 1 on a failure)");
  c_st->add_option("--scenes", st.scenes, "Folder of the scene files")->capture_default_str();
  c_st->add_flag("--quick", st.quick, "Only the coarse cases of the test subset");
  c_st->add_option("--group", st.group, "Only groups whose name contains this");
  c_st->add_option("--parameter", st.parameter, "Only cases whose parameter contains this");
  c_st->add_option("--set", st.sets, "Override a case key in every case: key.path=value (repeatable)");
  c_st->add_flag("--trace", st.trace, "Print force samples against the closed form (stderr)");
  c_st->add_option("--threads", st.threads, "OpenMP threads")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every other parse error is bad input (README "Reliability").
    return app.exit(e) == 0 ? exit_ok : exit_bad_input;
  }
  try {
    if (*c_run) {
      if (run.case_file.empty() && run.restart_dir.empty()) {
        fmt::print(stderr, "error: run: a case file is required (or --restart RUN_DIR)\nRun with --help for more information.\n");
        return exit_bad_input;
      }
      run.report = !no_report;
      return run_case(run);
    }
    if (*c_check) return check_case(check_file, check_sets);
    if (*c_geo) return geometry_case(geo_file, geo_dir, geo_sets);
    if (*c_help) {
      std::cout << case_reference();
      return 0;
    }
    if (*c_hist) return history_csv(hist_run, hist_cols, hist_every);
    if (*c_export) return export_run(exo);
    if (*c_map) return map_run(mpo);
    if (*c_structure) return structure_run(sto);
    if (*c_report) {
      ro.images = !ro_no_images;
      ro.vtk = !ro_no_vtk;
      ro.view3d = !ro_no_view3d;
      ro.view3d_budget = static_cast<std::uintmax_t>(ro_view3d_mb * 1e6);
      if (lamiflow::study::is_study_dir(report_dir)) return lamiflow::study::report_study(report_dir, read_case);
      if (!std::filesystem::exists(std::filesystem::path(report_dir) / "results.h5")) {
        fmt::print(stderr, "error: report: {} is neither a run folder (no results.h5) nor a study folder (no plan.json)\n", report_dir);
        return exit_bad_input;
      }
      return report_run(report_dir, ro);
    }
    if (*c_ori) {
      if (!ori_fit.empty()) return lamiflow::characterize::run_orientation_fit(ot, ori_fit, ori_fit_params, std::cout);
      if (ori_t_end->count() == 0)
        throw std::invalid_argument("orientation: option --t-end is required (or --fit DATA.csv)");
      return run_orientation_tool(ot, std::cout);
    }
    if (*c_rh) {
      if (!rh_thickness.empty()) rh.thickness = parse_number_list(rh_thickness, "--thickness");
      return run_rheology_tool(rh, std::cout);
    }
    if (*c_te) return run_tensile_tool(te, std::cout);
    if (*c_tr) return run_track_tool(tr, std::cout);
    if (*c_kp) return run_kappa_tool(kp, read_case, std::cout);
    if (*c_opt) return lamiflow::study::optimize_study(opt_plan, opt_o, read_case);
    if (*c_doe) return lamiflow::study::doe_study(doe_plan, doe_o, read_case);
    if (*c_kernel) return bench_kernel(bo);
    if (*c_sq) return bench_squeeze(sq, sq_scene, read_case);
    if (*c_st) return bench_stability(st, read_case);
    if (*c_cb) {
      cb.all_coarse = !cb_no_coarse;
      return bench_carrier(cb, read_case);
    }
    if (*c_cv) {
      if (cv_carrier == "quarter") {
        // The quarter carrier's levels for every option not given on the command line.
        const ConvergenceOptions q = quarter_convergence_defaults();
        cv.model = q.model;
        if (c_cv->count("--base-target-dt") == 0) cv.base.target_dt = q.base.target_dt;
        if (c_cv->count("--base-mesh-size") == 0) cv.base.mesh_size = q.base.mesh_size;
        if (c_cv->count("--base-layers") == 0) cv.base.layer_divisions = q.base.layer_divisions;
        if (c_cv->count("--mesh-size") == 0) cv.mesh_size = q.mesh_size;
        if (c_cv->count("--layers") == 0) cv.layer_divisions = q.layer_divisions;
        if (c_cv->count("--target-dt") == 0) cv.target_dt = q.target_dt;
      }
      return bench_convergence(cv, read_case);
    }
  } catch (const lamiflow::reports::IoError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_io_failure;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_bad_input;
  }
  return exit_ok;
}
