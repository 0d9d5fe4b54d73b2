#pragma once
/// \file press.hpp
/// The press: closing schedule (speed as a function of the gap), final gap, dwell and an
/// optional capacity (maximum force) with the speed reduced to hold it, as real presses do.
#include <array>
#include <string>
#include <vector>

namespace lamiflow {

struct PressSpec {
  bool enabled = false;
  std::array<double, 3> direction{0, 0, -1};  ///< closing direction of the moving tools (unit)
  std::vector<double> schedule_gap;           ///< mm, decreasing or increasing; empty: constant speed
  std::vector<double> schedule_speed;         ///< mm/s at those gaps (piecewise linear in the gap)
  double speed = 1.0;                         ///< mm/s when there is no schedule
  double initial_gap = 0.0;                   ///< mm; 0: from the tools' points along the direction
  double final_gap = 0.0;                     ///< mm: the press stops there
  double dwell = 0.0;                         ///< s held at the final gap before the run ends
  double capacity = 0.0;                      ///< N; 0: unlimited
  double ramp_time = 0.0;                     ///< s over which the speed ramps up from 0 at the start
  double force_scale = 1.0;                   ///< whole part's press force over the model's (2, 4: half, quarter charge models)
  double stall_time = 0.05;                   ///< s held at capacity below STALL_FACTOR of the schedule's speed: stalled
};

/// A press held at its capacity with its speed below this fraction of the schedule's has
/// stalled once that lasts PressSpec::stall_time: the run ends there, short of the final gap.
inline constexpr double STALL_FACTOR = 0.01;

/// What a press holds besides its spec: the state a restart restores (Press::state()).
struct PressState {
  double gap = 0.0, travel = 0.0, dwell_left = 0.0, factor = 1.0, stall_time = 0.0;
  bool closed = false, stalled = false;
};

/// Press state advanced by the solver's loop.
class Press {
 public:
  Press() = default;
  explicit Press(const PressSpec& spec);

  /// Speed for the next step (mm/s): the schedule times the capacity factor (see observe()).
  double speed(double last_force, double time) const;
  /// Capacity control: the speed factor follows (capacity / force)^0.05 per step, so the force
  /// settles at the capacity without the bang-bang chatter of a per-step switch (the force of a
  /// mass-scaled run includes inertia that reacts to every speed change). Without a capacity,
  /// or below it, the factor returns to 1.
  void observe(double force);
  double capacity_factor() const { return m_factor; }
  /// Largest step that does not overshoot the final gap at `speed` (or +inf).
  double max_step(double speed) const;
  /// Advance by dt at `speed`: travel, gap, dwell.
  void advance(double dt, double speed);

  double gap() const { return m_gap; }
  double travel() const { return m_travel; }
  bool closed() const { return m_closed; }
  bool done() const { return (m_closed && m_dwell_left <= 0.0) || m_stalled; }
  /// Stopped at its capacity short of the final gap (see STALL_FACTOR).
  bool stalled() const { return m_stalled; }
  const PressSpec& spec() const { return m_spec; }
  /// Position, dwell, capacity factor and stall state (the schedule is rebuilt from the spec).
  PressState state() const { return {m_gap, m_travel, m_dwell_left, m_factor, m_stall_time, m_closed, m_stalled}; }
  void set_state(const PressState& s) {
    m_gap = s.gap;
    m_travel = s.travel;
    m_dwell_left = s.dwell_left;
    m_factor = s.factor;
    m_stall_time = s.stall_time;
    m_closed = s.closed;
    m_stalled = s.stalled;
  }

 private:
  PressSpec m_spec;
  std::vector<double> m_gaps, m_speeds;  ///< the schedule sorted by gap
  double m_gap = 0.0, m_travel = 0.0, m_dwell_left = 0.0, m_factor = 1.0, m_stall_time = 0.0;
  bool m_closed = false, m_stalled = false;
};

}  // namespace lamiflow
