#pragma once
/// \file model.hpp
/// The built model a Simulation runs: mesh, element materials, boundary conditions and
/// controls. Produced from a case file by core/case.cpp (or directly by tests).
#include <array>
#include <limits>
#include <string>
#include <variant>
#include <vector>

#include "core/contact/press.hpp"
#include "core/contact/rigid_tool.hpp"
#include "core/materials/orthotropic.hpp"
#include "core/materials/suspension.hpp"
#include "core/mesh/mesh.hpp"

namespace lamiflow {

/// One material instance as used by elements (a case material with its layer's overrides).
struct MaterialSpec {
  std::string name;
  std::variant<SuspensionParams, OrthotropicParams> law;
};

/// Piecewise-linear time function given by samples (t_i, value_i); constant beyond the ends.
/// Empty means the constant 1.
struct TimeFunction {
  std::vector<double> t, value;
  double operator()(double time) const;
};

enum class BcKind { fixed, velocity };

/// Prescribed motion of the components of a node set. `fixed` holds them at zero velocity;
/// `velocity` prescribes value * history(t). Symmetry planes are fixed normal components.
struct BoundaryCondition {
  BcKind kind = BcKind::fixed;
  std::string node_set;
  std::array<bool, 3> components{false, false, false};
  double value = 0.0;          ///< mm/s
  TimeFunction history;        ///< scale factor of value over time
  bool press = false;          ///< record /history/press_force and /history/gap for this set
  std::string gap_to;          ///< node set the gap is measured to (press only)
};

enum class MassScaling { off, fixed, dynamic };

struct TimeControl {
  double end_time = 0.0;             ///< s; 0 with a press: until the press has closed and dwelt
  double safety = 0.9;               ///< factor on the stable-step estimate
  double dt = 0.0;                   ///< fixed step (s) if > 0, else automatic
  MassScaling mass_scaling = MassScaling::off;
  double target_dt = 0.0;            ///< s, for mass scaling
  bool selective_mass = false;       ///< mass scaling on the relative motion of node columns only (core/time/selective_mass.hpp)
  double bulk_q1 = 0.06;             ///< linear bulk viscosity coefficient (-)
  double bulk_q2 = 1.5;              ///< quadratic bulk viscosity coefficient (-)
  long max_steps = 50'000'000;
  double dt_floor = 1e-3;            ///< stop when the step falls below this fraction of the initial step
  double energy_tolerance = 0.2;     ///< stop when |energy balance error| exceeds this fraction of the work
  double max_volume_change = 0.5;    ///< stop when |J - 1| of a suspension element exceeds this
  double min_corner_jacobian = 0.2;  ///< element quality limit (corner scaled Jacobian): counted, warned
  /// Steps between updates of the fibre orientation (Eq. 9): A advances over the time
  /// accumulated since its last update, with the velocity gradient of the update step; the
  /// viscosity uses the latest A in between. Frame steps also update A. >= 1.
  long orientation_interval = 1;
  /// Steps between column remaps of the LFT layers (core/mesh/column_remap.hpp): their nodes
  /// go back onto the through-thickness columns of the WFT and the material crosses the
  /// element faces (donor-cell advection of V0, A, kappa). 0: off (fully Lagrangian).
  long remap_interval = 0;
};

struct OutputControl {
  int frames = 10;                   ///< frames at equal time intervals after the initial one (0: first and last only)
  long history_every = 0;            ///< steps between history samples; 0: automatic (about 1000 samples)
  double progress_seconds = 2.0;     ///< wall time between progress lines; <= 0: silent
  bool frames_enabled = true;        ///< false: no frames at all (studies)
};

struct ModelSpec {
  std::string title;
  Mesh mesh;
  std::vector<MaterialSpec> materials;       ///< element materials
  std::vector<std::int32_t> element_material;///< per element, index into materials
  std::vector<BoundaryCondition> bcs;
  std::vector<ToolSpec> tools;               ///< rigid tools (molds, platens)
  PressSpec press;                           ///< moves the tools marked `moving`
  double contact_band = 0.0;                 ///< search band of mesh tools, mm (0: from the mesh)
  TimeControl time;
  OutputControl output;
};

}  // namespace lamiflow
