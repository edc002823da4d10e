#include "rehab/task/exercise.hpp"

#include <algorithm>
#include <cmath>

#include "rehab/core/error.hpp"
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

CircleExercise::CircleExercise(const CircleParams& p) : p_(p) {
  if (!(p.radius > 0.0 && p.period_s > 0.0 && p.laps >= 1 && p.ramp_s > 0.0))
    throw ConfigError("", "exercise.circle", "radius, period and ramp must be > 0, laps >= 1");
  // Each ramp covers half the angle a full-pace ramp would: total angle w (T - ramp_s).
  duration_ = p.laps * p.period_s + p.ramp_s;
  start_ = p.centre;
  start_[1] += p.radius;
  segments_ = {{"lap", 0.0, duration_ + 1.0}};
}

void CircleExercise::reference(double t, control::Reference& r) const {
  const double w = 2.0 * kPi / p_.period_s, tr = p_.ramp_s, T = duration_;
  const double tc = std::clamp(t, 0.0, T);
  // Angle, angular speed and acceleration of the blended pace.
  const auto blend_integral = [](double u) { return u * u * u * u * (2.5 - 3.0 * u + u * u); };
  const auto blend = [](double u) { return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u); };
  const auto blend_rate = [](double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); };
  double th = 0.0, thd = 0.0, thdd = 0.0;
  if (tc < tr) {
    const double u = tc / tr;
    th = w * tr * blend_integral(u);
    thd = w * blend(u);
    thdd = w * blend_rate(u) / tr;
  } else if (tc > T - tr) {
    const double v = (T - tc) / tr;
    th = w * (T - tr) - w * tr * blend_integral(v);
    thd = w * blend(v);
    thdd = -w * blend_rate(v) / tr;
  } else {
    th = w * (0.5 * tr + (tc - tr));
    thd = w;
  }
  if (t < 0.0 || t > T) thd = thdd = 0.0;
  // x = c + R (sin th, cos th): clockwise from +y.
  const double s = std::sin(th), c = std::cos(th), R = p_.radius;
  r.joint_space = false;
  r.x = p_.centre;
  r.x[0] += R * s;
  r.x[1] += R * c;
  r.xd.setZero(r.x.size());
  r.xdd.setZero(r.x.size());
  r.xd[0] = R * thd * c;
  r.xd[1] = -R * thd * s;
  r.xdd[0] = R * (thdd * c - thd * thd * s);
  r.xdd[1] = R * (-thdd * s - thd * thd * c);
}

}  // namespace rehab::task
