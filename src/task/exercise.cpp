#include "rehab/task/exercise.hpp"

#include <cmath>

#include "rehab/task/runner.hpp"
#include "rehab/task/trajectory.hpp"

namespace rehab::task {

VecJ Exercise::start_configuration(model::RobotModel& model) const {
  return inverse_kinematics(model, start(), VecJ::Zero(model.dofs()));
}

ClockParams ClockParams::from_params(const core::ParamTree& p, int m) {
  ClockParams c;
  c.centre = to_eigen<VecT>(p.numbers("exercise.clock.centre_m", m));
  c.radius = p.positive("exercise.clock.radius_m");
  c.move_time = p.positive("exercise.clock.move_time_s");
  c.hold_time = p.non_negative("exercise.clock.hold_time_s");
  return c;
}

ClockExercise::ClockExercise(const ClockParams& p) : p_(p) {
  const double per_target = 2.0 * (p.move_time + p.hold_time);
  for (int k = 0; k < 8; ++k) {
    targets_.push_back(target(k));
    segments_.push_back({"P" + std::to_string(k + 2), k * per_target, (k + 1) * per_target});
    outward_.push_back({"P" + std::to_string(k + 2), k * per_target, k * per_target + p.move_time});
  }
  duration_ = 8 * per_target;
}

VecT ClockExercise::target(int k) const {
  // Clockwise from 12 o'clock: P2 +y, P4 +x, P6 -y, P8 -x (the first two task axes).
  const double a = kPi / 2.0 - k * kPi / 4.0;
  VecT x = p_.centre;
  x[0] += p_.radius * std::cos(a);
  x[1] += p_.radius * std::sin(a);
  return x;
}

std::vector<VecT> ClockExercise::points() const {
  std::vector<VecT> pts{p_.centre};
  for (const auto& t : targets_) pts.push_back(t);
  return pts;
}

void ClockExercise::reference(double t, control::Reference& r) const {
  const double per_target = 2.0 * (p_.move_time + p_.hold_time);
  int k = static_cast<int>(std::floor(t / per_target));
  if (k < 0) k = 0;
  if (k > 7) k = 7;
  const double tl = t - k * per_target;
  const VecT& goal = targets_[k];
  if (tl < p_.move_time + p_.hold_time)
    minimum_jerk(p_.centre, goal, p_.move_time, tl, r);
  else
    minimum_jerk(goal, p_.centre, p_.move_time, tl - p_.move_time - p_.hold_time, r);
}

}  // namespace rehab::task
