#include "core/contact/press.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "core/numeric/interp.hpp"

namespace lamiflow {

Press::Press(const PressSpec& spec) : m_spec(spec), m_gap(spec.initial_gap), m_dwell_left(spec.dwell) {
  if (!(spec.initial_gap > spec.final_gap))
    throw std::invalid_argument(fmt::format("press: initial gap {} mm must be larger than press.final_gap = {} mm",
                                            spec.initial_gap, spec.final_gap));
  if (spec.schedule_gap.size() != spec.schedule_speed.size())
    throw std::invalid_argument("press.schedule: every row must be [gap (mm), speed (mm/s)]");
  for (double v : spec.schedule_speed)
    if (!(v > 0.0)) throw std::invalid_argument(fmt::format("press.schedule: speed {} mm/s must be > 0", v));
  std::vector<std::size_t> order(spec.schedule_gap.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return spec.schedule_gap[a] < spec.schedule_gap[b]; });
  for (const std::size_t i : order) {
    m_gaps.push_back(spec.schedule_gap[i]);
    m_speeds.push_back(spec.schedule_speed[i]);
  }
}

double Press::speed(double last_force, double time) const {
  if (m_closed) return 0.0;
  double v = m_spec.speed;
  const auto& g = m_gaps;
  const auto& s = m_speeds;
  // Piecewise linear in the gap, constant beyond the ends (rows sorted by gap once, in the
  // constructor: no allocation in the step loop).
  if (!g.empty()) v = interp_linear(g, s, m_gap);
  if (m_spec.ramp_time > 0.0 && time < m_spec.ramp_time) v *= time / m_spec.ramp_time;
  (void)last_force;
  return v * m_factor;
}

void Press::observe(double force) {
  if (!(m_spec.capacity > 0.0)) return;
  const double whole = force * m_spec.force_scale;  // the capacity holds for the whole part
  const double ratio = whole > 0.0 ? m_spec.capacity / whole : 2.0;
  m_factor = std::clamp(m_factor * std::pow(std::clamp(ratio, 0.5, 2.0), 0.05), 1e-6, 1.0);
}

double Press::max_step(double speed) const {
  if (m_closed || !(speed > 0.0)) return std::numeric_limits<double>::infinity();
  return (m_gap - m_spec.final_gap) / speed;
}

void Press::advance(double dt, double speed) {
  if (m_closed) {
    m_dwell_left -= dt;
    return;
  }
  // Stall: held at its capacity below STALL_FACTOR of the schedule's speed for stall_time.
  if (m_spec.capacity > 0.0 && m_factor < STALL_FACTOR) m_stall_time += dt;
  else m_stall_time = 0.0;
  if (m_spec.capacity > 0.0 && m_stall_time >= m_spec.stall_time) m_stalled = true;
  m_travel += speed * dt;
  m_gap = m_spec.initial_gap - m_travel;
  if (m_gap <= m_spec.final_gap * (1.0 + 1e-12) + 1e-12) {
    m_gap = m_spec.final_gap;
    m_travel = m_spec.initial_gap - m_spec.final_gap;
    m_closed = true;
  }
}

}  // namespace lamiflow
