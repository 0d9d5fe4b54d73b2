#pragma once
/// \file simulation.hpp
/// The explicit Lagrangian solver: one step primitive built from phase-named free-function
/// kernels. Its implementation is split by phase (see core/README.md, "Source by phase"):
/// setup.cpp (element order, chunks, colours, boundary conditions), mass.cpp (lumped,
/// selective and dynamic mass scaling), element_pass.cpp, contact_pass.cpp, node_pass.cpp,
/// history.cpp (history samples and checks) and run.cpp (the step and the run loop).
///
/// Time integration is central difference with lumped masses (velocities at half steps).
/// Simulation::step(), the only way the state advances (run(), advance_steps(), the
/// benchmarks and every test go through it), calls in this order:
///  1. element_pass (per colour of element chunks, OpenMP over chunks): kinematics at the
///     mid-step configuration (L, D, W, seed A2.1), material update (stress, orientation),
///     hourglass forces, nodal forces gathered into the node arrays, stable step per element;
///  2. check_elements: inverted element, non-finite values: a SimulationError naming step,
///     element and position;
///  3. next_step_size: the stable step with its growth cap and floor check, landing on the
///     end time or the press's final gap;
///  4. contact_pass (after the selective-mass force conversion), node_pass (accelerations,
///     boundary conditions, velocity and position update, work increments), advance_tools;
///  5. outputs: history sample with the energy and volume checks, frames (OutputSink), at
///     their intervals; the progress report goes to the callback set by the app;
///  6. advance_clock: time and step count, dynamic mass scaling if enabled.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/mesh/column_remap.hpp"
#include "core/time/selective_mass.hpp"

namespace lamiflow {

/// An unstable or invalid run: names the step, the element and where it is.
class SimulationError : public std::runtime_error {
 public:
  SimulationError(const std::string& what, long step, long element, double time,
                  std::array<double, 3> position)
      : std::runtime_error(what), step(step), element(element), time(time), position(position) {}
  long step;
  long element;
  double time;
  std::array<double, 3> position;
};

/// Element rings of the flow front's band (flow_front_band): the free edge's own element
/// column and the next, where the quarter carrier's poor elements are (core/README.md
/// "Forming quality of the tray scenes").
inline constexpr int FRONT_BAND_RINGS = 2;

struct RunSummary {
  long steps = 0;
  double time = 0.0;
  double wall_seconds = 0.0;
  double added_mass_ratio = 0.0;     ///< (scaled mass - physical mass) / physical mass; selective: the translational mass
  double selective_mass_ratio = 0.0; ///< selective mass scaling: (mass of the relative modes - physical) / physical (0: off)
  double energy_balance_error = 0.0; ///< |W_ext - (KE + IE + D_visc + E_hg)| / max(|W_ext|, tiny)
  double max_volume_error = 0.0;     ///< max over elements and history samples of |J - 1|
  double max_volume_error_lft = 0.0; ///< the same over the suspension (LFT) elements only
  /// Element quality over the history samples: the corner scaled Jacobian (1 for a cube, <= 0
  /// where a corner is inverted) and how many elements fell below time.min_corner_jacobian.
  double min_corner_jacobian = 1.0;
  long min_corner_jacobian_element = -1;
  double min_corner_jacobian_time = 0.0;
  std::array<double, 3> min_corner_jacobian_position{0, 0, 0};  ///< that element's centroid then (mm)
  long poor_elements_max = 0;        ///< most elements below the limit in one sample
  long inverted_elements_max = 0;    ///< most elements with an inverted corner in one sample
  /// The same two counts for the elements behind the flow front's band (the charge's outer
  /// FRONT_BAND_RINGS element rings, flow_front_band in core/mesh/mesh.hpp): poor elements
  /// there are not the free edge's extrusion, which a Lagrangian mesh cannot follow.
  long poor_elements_behind_front_max = 0;
  long inverted_elements_behind_front_max = 0;
  double first_poor_time = -1.0;     ///< first sample with an element below the limit (-1: none)
  long first_poor_element = -1;      ///< the worst element of that sample
  std::array<double, 3> first_poor_position{0, 0, 0};  ///< its centroid then (mm)
  bool press_stalled = false;        ///< the press stopped at its capacity short of the final gap
  double gap_reached = 0.0;          ///< with a press: the gap at the end (mm)
  double element_cycles_per_second = 0.0;
  double contact_seconds = 0.0;      ///< wall time in the contact passes
  double element_seconds = 0.0;      ///< wall time in the element passes (materials, forces, checks)
  double node_seconds = 0.0;         ///< wall time in the node passes (integration, BCs) and tool motion
  double output_seconds = 0.0;       ///< wall time in history, frames and progress output
  /// Quasi-static check: kinetic energy over internal energy IE = stored + viscous dissipation
  /// + hourglass work (the internal work, as an explicit code's ALLIE for a viscous material).
  double ke_ie_final = 0.0;          ///< at the end of the run
  double ke_ie_max_late = 0.0;       ///< max over the second half of the run (by time)
  /// With a press: the largest gap from which KE/IE stays below 5 % to the end (mm; NaN: never).
  double quasi_static_gap = 0.0;
  double ke_w_max_late = 0.0;        ///< max kinetic energy / external work over the second half
  /// Hourglass share: hourglass energy / internal energy (IE as for KE/IE), at the end and the
  /// largest over the samples whose IE is at least 1 % of the final IE (before that both are
  /// round-off sized); the common explicit-code guideline is below 0.1.
  double hg_ie_final = 0.0, hg_ie_max = 0.0;
  /// Of it, the woven layer's stored hourglass energy (its physical bending stiffness), the same
  /// measures; the rest is the suspension's hourglass dissipation.
  double hg_woven_ie_final = 0.0, hg_woven_ie_max = 0.0;
  /// Column remap of the LFT layers (time.remap_interval): remaps done, of them the remaps in
  /// which undo_harmful_moves put a move back, and the column moves it put back in all.
  long remaps = 0, remaps_with_undo = 0, remap_columns_undone = 0;
  /// The run ended early on a stop request (set_stop_request): the last pass evaluated the
  /// state where it stood, wrote its frame and the run returned normally.
  bool interrupted = false;
};

/// The state of a run between two steps as named arrays (Simulation::state and restore): what a
/// restart needs to go on bit for bit. Counters, flags and int32 caches are stored as int64.
/// core/simulation/state.cpp lists every member of Simulation as saved or rebuilt.
struct SimulationState {
  std::map<std::string, std::vector<double>> reals;
  std::map<std::string, std::vector<std::int64_t>> ints;
};

/// The quasi-static figures of RunSummary (ke_ie_final, ke_ie_max_late, quasi_static_gap,
/// ke_w_max_late) from a run's history samples; "second half" is by time.
struct QuasiStatic {
  double ke_ie_final = 0.0, ke_ie_max_late = 0.0, gap = 0.0, ke_w_max_late = 0.0;
  double hg_ie_final = 0.0, hg_ie_max = 0.0;
  /// the same share for the woven layer's stored hourglass energy alone (history
  /// hourglass_energy_woven; its physical bending stiffness, core/README.md "Hourglass control")
  double hg_woven_ie_final = 0.0, hg_woven_ie_max = 0.0;
};
QuasiStatic quasi_static(const std::map<std::string, std::vector<double>>& history);

/// Stable-step limits of the initial mesh (documented in the README, "Time step").
struct StableStepReport {
  double wave = 0.0;      ///< L / c with c from the bulk (kappa) and elastic moduli, physical density
  double viscous = 0.0;   ///< rho L^2 / (2 E_v) with E_v = viscous_modulus(A) (4/3 eta_max of the initial orientation)
  double combined = 0.0;  ///< exact limit of the damped central-difference scheme, physical density
  double used = 0.0;      ///< the step the run starts with (safety factor, mass scaling)
  long limiting_element = -1;
};

class Simulation;

/// One progress report of a run: core measures, the app prints (set_progress).
struct Progress {
  long step = 0;
  double time = 0.0;         ///< s
  double fraction = 0.0;     ///< of the (estimated) end time
  double dt = 0.0;           ///< s
  double ke_ie = 0.0;        ///< kinetic over internal energy at the last history sample
  double eta_seconds = 0.0;  ///< wall-time estimate to the end
  bool has_press = false;    ///< gap and force are set
  double gap = 0.0;          ///< mm
  double force = 0.0;        ///< N
};

/// What one step does besides advancing the state (Simulation::step).
struct StepPlan {
  bool store = false;    ///< element fields stored for a frame; the sink's on_frame is called
  bool history = false;  ///< energies summed, a history sample recorded, energy and volume checked
  bool last = false;     ///< the final pass: evaluates the state at the end time, does not advance
};

/// Receives results at their intervals; the app writes them to results.h5.
class OutputSink {
 public:
  virtual ~OutputSink() = default;
  virtual void on_start(const Simulation&) {}
  virtual void on_frame(const Simulation&) {}
  virtual void on_history(const Simulation&) {}
  /// Between two steps, where a restart may continue from (Simulation::state): after every
  /// frame but the run's last one, and before the last pass of a stop request.
  virtual void on_checkpoint(const Simulation&) {}
  virtual void on_failure(const Simulation&, const SimulationError&) {}
  virtual void on_finish(const Simulation&, const RunSummary&) {}
};

class Simulation {
 public:
  explicit Simulation(ModelSpec spec);

  /// Runs to the end time. Throws SimulationError on instability (after telling the sink).
  RunSummary run(OutputSink* sink = nullptr);

  /// Set the velocity of node i (initial conditions, benchmarks), mm/s.
  void set_node_velocity(std::size_t i, double vx, double vy, double vz) {
    m_vx[i] = vx;
    m_vy[i] = vy;
    m_vz[i] = vz;
  }

  /// One explicit step (the phases listed at the top of this file). Every path that advances
  /// the state calls it, so no production check is skipped by a test or benchmark.
  void step(const StepPlan& plan, OutputSink* sink = nullptr);

  /// Advance n steps with the production step (history samples and checks at the run's
  /// history interval, no frames; used by the kernel benchmark and tests).
  void advance_steps(long n);

  /// The state between two steps (SimulationState); see core/simulation/state.cpp.
  SimulationState state() const;
  /// Continues from a saved state: `this` is built from the same model and not yet stepped;
  /// `history` holds the run's history samples up to that state. The next run() goes on from
  /// there (its frames numbered on). Throws std::invalid_argument naming a missing field, a
  /// field whose size does not fit the model, or a model that is not the state's.
  void restore(const SimulationState& state, std::map<std::string, std::vector<double>> history);
  /// Frames the run has stored so far (the index of its next frame).
  long frames_stored() const { return m_frames; }

  /// Progress reports at output.progress_seconds intervals go to fn (the app prints them).
  void set_progress(std::function<void(const Progress&)> fn) { m_progress = std::move(fn); }

  /// A flag the run loop reads between steps (the app's SIGINT/SIGTERM handler sets it): once
  /// true, the next step is the run's last pass (state evaluated, last frame and history
  /// written) and run() returns with RunSummary::interrupted. nullptr: no stop requests.
  void set_stop_request(const std::atomic<bool>* flag) { m_stop = flag; }

  const ModelSpec& spec() const { return m_spec; }
  const Mesh& mesh() const { return m_spec.mesh; }
  /// Per element: 1 in the flow front's band (flow_front_band, FRONT_BAND_RINGS rings).
  std::span<const std::uint8_t> front_band() const { return m_front_band; }
  std::size_t n_nodes() const { return m_x.size(); }
  std::size_t n_elements() const { return m_V0.size(); }
  /// Heap bytes held by the solver's arrays (nodes, elements, mesh copy, plan, boundary
  /// conditions, contact node arrays; tool geometry excluded), for the memory-per-element figure.
  std::size_t memory_bytes() const;
  double time() const { return m_time; }
  long step() const { return m_step; }
  double dt() const { return m_dt; }
  const StableStepReport& stable_step_report() const { return m_dt_report; }

  // Node fields (SoA, current configuration, mm and mm/s).
  std::span<const double> x() const { return m_x; }
  std::span<const double> y() const { return m_y; }
  std::span<const double> z() const { return m_z; }
  std::span<const double> vx() const { return m_vx; }
  std::span<const double> vy() const { return m_vy; }
  std::span<const double> vz() const { return m_vz; }
  std::span<const double> nodal_mass() const { return m_mass; }

  /// Element fields, valid at frame steps (they are only stored when asked for).
  /// orientation(k) / stress(k): component k in the order 11,22,33,12,13,23.
  std::span<const double> orientation(int k) const { return m_A[k]; }
  std::span<const double> stress(int k) const { return m_sig[k]; }
  std::span<const double> pressure() const { return m_p; }
  std::span<const double> jacobian() const { return m_jac; }
  std::span<const double> viscosity() const { return m_eta; }
  std::span<const double> kappa() const { return m_kappa; }
  std::int32_t element_material(std::size_t e) const { return m_spec.element_material[e]; }

  /// History samples so far: time, dt, energies, added_mass_ratio, gap, press_force, ...
  const std::map<std::string, std::vector<double>>& history() const { return m_history; }

  /// Recompute all element fields for the current state without advancing (for outputs).
  void refresh_fields();

  /// Contact pressure per node (MPa): normal contact force over the node's share of the
  /// boundary-face area; 0 off contact. Computed on demand (frames).
  std::vector<double> contact_pressure() const;
  /// Press force (N, positive in compression): the charge's force on the moving tools along
  /// the closing direction, last step.
  double press_force() const;
  /// End time: time.end_time, or with a press and end_time = 0 an estimate from its schedule.
  double estimated_end_time() const;
  const Press& press() const { return m_press; }

  /// Number of boundary (contact-searched) nodes and tools.
  std::size_t n_surface_nodes() const { return m_surface_nodes.size(); }
  std::size_t n_tools() const { return m_tools.size(); }
  double contact_seconds() const { return m_contact_seconds; }
  const ToolGeometry& tool(std::size_t k) const { return m_tools[k]; }
  /// Force of the charge on tool k (N), last step.
  std::array<double, 3> tool_force(std::size_t k) const {
    return {m_tool_force[3 * k], m_tool_force[3 * k + 1], m_tool_force[3 * k + 2]};
  }
  std::array<double, 3> tool_offset(std::size_t k) const {
    return {m_tool_offset[3 * k], m_tool_offset[3 * k + 1], m_tool_offset[3 * k + 2]};
  }

  /// J = V / V0 of element e at its centroid, current configuration.
  double volume_ratio(std::size_t e) const;

  /// Centroid of element e in the current configuration.
  std::array<double, 3> element_centroid(std::size_t e) const;

 private:
  struct Chunk {
    std::size_t begin, end;
    int material;
  };
  struct StepSums;
  struct ElementQuality {
    double min_sj = 2.0;
    long element = -1;
    long n_poor = 0, n_inverted = 0;
    long n_poor_behind = 0, n_inverted_behind = 0;  ///< of them, outside the flow front's band
  };
  struct QualityRecord {
    double min_sj = 2.0, time = 0.0, first_poor_time = -1.0;
    long element = -1, n_poor_max = 0, n_inverted_max = 0;
    long n_poor_behind_max = 0, n_inverted_behind_max = 0;  ///< the same behind the flow front's band
    std::array<double, 3> position{0, 0, 0};  ///< centroid of `element` at `time`
    long first_poor_element = -1;             ///< the worst element at first_poor_time
    std::array<double, 3> first_poor_position{0, 0, 0};
  };
  ElementQuality element_quality() const;

  void setup_elements();
  void setup_chunks();
  void setup_mass();
  void setup_bcs();
  void setup_contact();
  void contact_pass(double dt_old, double dt_new, bool measure);
  void contact_columns(double dt_old, double dt_new, double* tool_force, double& work);
  double kinetic_energy() const;
  void update_column_masses();
  void advance_tools(double dt);
  StepSums element_pass(bool store, bool energy);
  void node_pass(double dt_old, double dt_new, StepSums& sums);
  void record_history(const StepSums& sums);
  void check_elements(const StepSums& sums) const;
  double next_step_size(const StepSums& sums, bool last);
  void write_outputs(const StepPlan& plan, StepSums& sums, OutputSink* sink);
  void advance_clock(double dt_new);
  void checkpoint(OutputSink* sink);  ///< on_checkpoint, timed as output
  void prepare_run();
  void check_energy(const StepSums& sums) const;
  void apply_dynamic_mass_scaling();
  void adapt_penalty();
  void setup_remap();
  void remap_lft();
  double gap_of(std::size_t bc) const;

  ModelSpec m_spec;
  // Nodes (SoA).
  std::vector<double> m_x, m_y, m_z, m_vx, m_vy, m_vz, m_fx, m_fy, m_fz, m_mass, m_inv_mass;
  // Elements (SoA; all sized n_elements, material-specific arrays used by their elements only).
  std::vector<std::int32_t> m_conn;      ///< 8 per element
  std::vector<double> m_V0;              ///< reference volume, mm^3
  std::vector<double> m_rho;             ///< density including mass scaling, tonne/mm^3
  std::vector<double> m_rho_phys;        ///< physical density
  std::vector<double> m_rho_in;          ///< selective mass scaling: translational density (empty: off)
  std::vector<double> m_mass_full;       ///< selective mass scaling: lumped masses of the relative modes
  std::vector<double> m_mass_trans;      ///< selective mass scaling: translational lumped masses (from m_rho_in)
  MassColumns m_columns;                 ///< selective mass scaling: through-thickness node columns
  std::vector<double> m_A[6];            ///< orientation tensor (suspension)
  std::vector<double> m_kappa;           ///< penalty modulus per element (suspension), MPa
  std::vector<double> m_J0inv[9];        ///< reference inverse Jacobian (orthotropic)
  std::vector<double> m_c0[12];          ///< reference hourglass vectors c0^alpha (orthotropic)
  std::vector<double> m_khg[12];         ///< hourglass stiffness per mode and local axis, N/mm
  std::vector<double> m_dte;             ///< stable step per element of the last pass
  // Element outputs (filled at store steps).
  std::vector<double> m_sig[6], m_p, m_jac, m_eta;
  std::vector<std::array<double, 36>> m_stiffness;  ///< per material (orthotropic)
  std::vector<double> m_wave_modulus;               ///< per material: largest eigenvalue of the normal block of C, MPa
  // Execution plan.
  std::vector<Chunk> m_chunks;
  std::vector<std::vector<std::size_t>> m_colors;   ///< chunk ids per colour
  // Boundary conditions: per bc, the node ids; per node and component, the bc index or -1.
  std::vector<std::vector<std::int32_t>> m_bc_nodes;
  std::vector<std::int32_t> m_dof_bc;               ///< 3 per node
  std::vector<std::uint8_t> m_front_band;           ///< per element: 1 in the flow front's band (flow_front_band)
  // Time and energies.
  double m_time = 0.0, m_dt = 0.0;
  long m_step = 0;
  double m_orient_elapsed = 0.0;  ///< s since the last update of A (time.orientation_interval)
  double m_w_ext = 0.0, m_e_visc = 0.0, m_e_hg = 0.0, m_w_int = 0.0;
  double m_mass_phys = 0.0;
  double m_e_initial = 0.0; ///< kinetic energy of the initial velocities, mJ (booked as supplied)
  double m_e_kappa = 0.0;   ///< stored energy given by raising kappa (kappa_mode limit), mJ
  double m_e_mass = 0.0;    ///< kinetic energy of the mass added by dynamic mass scaling, mJ
  double m_e_remap = 0.0;   ///< change of kinetic and stored energy made by the column remaps, mJ
  double m_max_volume_error = 0.0;
  double m_max_volume_error_lft = 0.0;
  QualityRecord m_quality;
  std::vector<double> m_bc_reaction;                ///< summed reaction per bc (last step), N
  // Contact with rigid tools (core/contact): only boundary nodes are ever searched.
  std::vector<ToolGeometry> m_tools;
  std::vector<double> m_tool_offset;                ///< 3 per tool: rigid displacement, mm
  std::vector<double> m_tool_velocity;              ///< 3 per tool, mm/s (this step)
  std::vector<double> m_tool_force;                 ///< 3 per tool: force of the charge on the tool, N
  std::vector<std::int32_t> m_surface_nodes;        ///< nodes on boundary faces
  std::vector<std::array<std::int32_t, 4>> m_boundary_faces;
  std::vector<double> m_contact_force;              ///< per node: normal contact force, N (last step)
  std::vector<double> m_contact_margin;             ///< per surface node and mesh tool: distance it can move unsearched, mm
  std::vector<std::int32_t> m_contact_tri;          ///< per surface node and mesh tool: closest triangle last found (-1: none)
  std::vector<double> m_ct_alpha;                   ///< per surface node and tool: column contact constraint (0: none)
  std::vector<std::uint8_t> m_ct_kind;              ///< per surface node and tool: 0 far, 1 distance known, 2 clear by the margin
  std::vector<double> m_ct_n;                       ///< 3 per surface node and tool: its normal (free components)
  std::vector<std::int32_t> m_ct_col_start, m_ct_col_surf, m_ct_cols;  ///< coupled columns with surface nodes
  double m_contact_band = 0.0;                      ///< search band of the mesh tools, mm
  double m_max_penetration = 0.0;                   ///< at the last measured step, mm
  double m_contact_seconds = 0.0;                   ///< wall time in contact passes
  // Column remap of the LFT layers (remap.cpp): the plan and its scratch (derived from the
  // mesh), and what the remaps did.
  ColumnRemapPlan m_remap;
  std::vector<double> m_remap_dV0, m_remap_dx;      ///< per element / 3 per node scratch
  std::vector<std::int32_t> m_surface_index;        ///< per node: its index in m_surface_nodes (-1: none)
  long m_remaps = 0;
  long m_remaps_with_undo = 0, m_remap_undone = 0;  ///< remaps with an undo, column moves undone
  double m_remap_courant = 0.0, m_remap_tilt = 0.0; ///< largest over the run
  double m_remap_boundary = 0.0;                    ///< material volume the boundary sweeps added (+) or removed, mm^3
  Press m_press;
  double m_press_speed = 0.0;
  StableStepReport m_dt_report;
  std::map<std::string, std::vector<double>> m_history;
  std::vector<std::vector<double>*> m_hist_slots;  ///< the series in record order (record_history)
  std::size_t m_hist_reserve = 0;                   ///< samples reserved per series
  long m_element_cycles = 0;
  bool m_limit_penalty = false;  ///< a material with kappa_mode limit (adapt_penalty every 100 steps)
  bool m_parallel = true;  ///< OpenMP only when the mesh is large enough to pay for the fork/join
  // Run control (prepare_run): the end of the run and the history interval.
  bool m_prepared = false;
  double m_t_end = 0.0;        ///< estimated_end_time()
  bool m_press_ends = false;   ///< the press's schedule ends the run (end_time = 0)
  long m_hist_every = 1;       ///< steps between history samples
  double m_dt_free = 0.0;      ///< the last step the stability estimate allowed (before any landing)
  double m_ke_ie_last = 0.0;   ///< KE/IE at the last history sample
  long m_frames = 0;           ///< frames stored so far (run(): frame k at t = k t_end / frames)
  double m_element_seconds = 0.0, m_node_seconds = 0.0, m_output_seconds = 0.0;
  std::function<void(const Progress&)> m_progress;
  const std::atomic<bool>* m_stop = nullptr;  ///< set_stop_request
};

/// The stable step of one element for the damped central-difference scheme:
/// omega^2 dt^2 + 2 lambda dt <= 4 with omega^2 = 4 M / (rho L^2) (M: P-wave modulus) and
/// lambda = 4 E_v / (rho L^2) (E_v: viscous modulus); see core/README.md "Time step".
inline double element_stable_dt(double M, double Ev, double rho, double L) {
  const double w2 = 4.0 * M / (rho * L * L);
  const double lam = 4.0 * Ev / (rho * L * L);
  return 4.0 / (lam + std::sqrt(lam * lam + 4.0 * w2));
}

/// Density for which element_stable_dt equals dt: rho = (M dt^2 + 2 E_v dt) / L^2.
inline double density_for_stable_dt(double M, double Ev, double L, double dt) {
  return (M * dt * dt + 2.0 * Ev * dt) / (L * L);
}

}  // namespace lamiflow
