// Exercises: the reference over time and the named segments that metrics are computed over.
// The clock exercise (Zollo 2011 sec. 3.1, 6.2; Fig. 3-4): from the centre P1 out to each of the
// eight targets P2..P9 on a circle and back, each move a minimum-jerk profile. Circle tracking:
// the handle follows the clock's circle at a steady pace (the therapist console's second task).
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "rehab/control/controller.hpp"
#include "rehab/core/params.hpp"
#include "rehab/model/robot_model.hpp"

namespace rehab::task {

struct Segment {
  std::string name;
  double t_begin = 0.0, t_end = 0.0;  ///< [s]
};

class Exercise {
 public:
  virtual ~Exercise() = default;
  virtual double duration() const = 0;
  /// Reference at time t (real-time safe).
  virtual void reference(double t, control::Reference& r) const = 0;
  virtual const std::vector<Segment>& segments() const = 0;
  /// Task-space start point [m].
  virtual const VecT& start() const = 0;
  /// Joint configuration to start from; default: inverse kinematics of start() on `model`.
  virtual VecJ start_configuration(model::RobotModel& model) const;
};

/// An exercise whose reference is a function of time, starting at a given joint configuration
/// (a hold, a ramp, a calibration probe): the experiments' small exercises are this, not each a
/// class of its own. `segments`: the spans errors are reported over (default one, "all").
class FunctionExercise final : public Exercise {
 public:
  using Fn = std::function<void(double t, control::Reference& r)>;
  FunctionExercise(const VecJ& q0, const VecT& x0, double duration, Fn fn)
      : FunctionExercise(q0, x0, duration, std::move(fn), {{"all", 0.0, duration + 1.0}}) {}
  FunctionExercise(const VecJ& q0, const VecT& x0, double duration, Fn fn,
                   std::vector<Segment> segments)
      : q0_(q0), x0_(x0), duration_(duration), fn_(std::move(fn)), segments_(std::move(segments)) {}
  double duration() const override { return duration_; }
  void reference(double t, control::Reference& r) const override { fn_(t, r); }
  const std::vector<Segment>& segments() const override { return segments_; }
  const VecT& start() const override { return x0_; }
  VecJ start_configuration(model::RobotModel&) const override { return q0_; }

 private:
  VecJ q0_;
  VecT x0_;
  double duration_;
  Fn fn_;
  std::vector<Segment> segments_;
};

struct ClockParams {
  VecT centre;             ///< P1 [m]
  double radius = 0.14;    ///< [m]
  double move_time = 2.0;  ///< [s] each way
  double hold_time = 0.5;  ///< [s] at the target and back at P1
  /// Reads exercise.clock.{centre_m, radius_m, move_time_s, hold_time_s}.
  static ClockParams from_params(const core::ParamTree& p, int task_dims);
};

class ClockExercise final : public Exercise {
 public:
  explicit ClockExercise(const ClockParams& p);
  double duration() const override { return duration_; }
  void reference(double t, control::Reference& r) const override;
  /// One segment per target: the move out to it, the hold, the move back and the hold at P1.
  const std::vector<Segment>& segments() const override { return segments_; }
  /// The outward moves P1 -> Pi alone (the span of Zollo Table 1), one per target.
  const std::vector<Segment>& outward_segments() const { return outward_; }
  const VecT& start() const override { return p_.centre; }
  /// Target k (0..7 for P2..P9): clockwise from 12 o'clock (+y), 45 degrees apart.
  VecT target(int k) const;
  /// The nine clock points P1..P9.
  std::vector<VecT> points() const;

 private:
  ClockParams p_;
  double duration_ = 0.0;
  std::vector<Segment> segments_, outward_;
  std::vector<VecT> targets_;
};

struct CircleParams {
  VecT centre;            ///< [m]
  double radius = 0.14;   ///< [m]
  double period_s = 8.0;  ///< one lap at full pace [s]
  int laps = 2;           ///< >= 1
  double ramp_s = 1.0;    ///< the pace ramps up from rest and back to rest over this [s]
};

/// Circle tracking: clockwise from 12 o'clock (+y), as the clock's targets run, `laps` times.
/// The angular speed follows w b(t / ramp_s) at the start and w b((T - t) / ramp_s) at the end,
/// b the minimum-jerk blend 10u^3 - 15u^4 + 6u^5 (w = 2 pi / period_s), so the reference starts
/// and ends at rest without a step in acceleration. One segment, "lap", over the whole run.
class CircleExercise final : public Exercise {
 public:
  explicit CircleExercise(const CircleParams& p);
  double duration() const override { return duration_; }
  void reference(double t, control::Reference& r) const override;
  const std::vector<Segment>& segments() const override { return segments_; }
  const VecT& start() const override { return start_; }

 private:
  CircleParams p_;
  double duration_ = 0.0;
  VecT start_;
  std::vector<Segment> segments_;
};

}  // namespace rehab::task
