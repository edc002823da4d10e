#include "rehab/estimation/current_force_monitor.hpp"

namespace rehab::estimation {

void CurrentForceMonitor::reset() {
  inner_.reset();
  est_.reset();
}

const Command& CurrentForceMonitor::update(const control::RobotState& s,
                                           const control::Reference& r) {
  const Command& cmd = inner_.update(s, r);
  // Without currents this tick the last estimate stands (as CurrentForceSource keeps it).
  if (s.meas != nullptr && s.meas->has_current) est_.update(s.q, s.qd, s.meas->current);
  return cmd;
}

}  // namespace rehab::estimation
