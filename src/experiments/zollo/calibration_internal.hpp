// Building blocks of the calibration procedures and the Table 2-3 experiments (private to
// src/experiments/zollo/calibration_*.cpp, apparent_mass.cpp): exercises defined by a function, the
// calibration controllers (a current-ramp probe and a stiff joint-space tracker), the calibration
// rig's F/T sensor and a recording force source. All run inside task::run_episode.
#pragma once

#include <functional>
#include <vector>

#include "rehab/control/controller.hpp"
#include "rehab/core/random.hpp"
#include "rehab/core/trial_log.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/task/exercise.hpp"

namespace rehab::experiments::detail {

/// The time-function exercise of the calibrations (task::FunctionExercise).
using FunctionExercise = task::FunctionExercise;

/// Another exercise, preceded by `delay` seconds at its start point (e.g. a hanging load settles
/// before the task starts, as an experimenter hangs the weight first). Segments are shifted.
class DelayedExercise final : public task::Exercise {
 public:
  /// `start_offset`: the robot starts at inner.start() + start_offset (task plane) at rest.
  DelayedExercise(const task::Exercise& inner, double delay, const VecT& start_offset)
      : inner_(inner), delay_(delay), offset_(start_offset) {
    start_ = inner.start() + start_offset;
    for (auto seg : inner.segments()) {
      seg.t_begin += delay;
      seg.t_end += delay;
      segments_.push_back(seg);
    }
  }
  double duration() const override { return inner_.duration() + delay_; }
  void reference(double t, control::Reference& r) const override {
    inner_.reference(t < delay_ ? 0.0 : t - delay_, r);
  }
  const std::vector<task::Segment>& segments() const override { return segments_; }
  const VecT& start() const override { return start_; }
  double delay() const { return delay_; }

 private:
  const task::Exercise& inner_;
  double delay_;
  VecT offset_, start_;
  std::vector<task::Segment> segments_;
};

/// Static friction probe (Zollo sec. 4): on every joint at once, the current rises from 0 to
/// `start` over `approach_s`, then at `rate` [A/s] in direction `sign`, until the encoders show
/// the joint sliding: its mean speed over the last 10 ticks, (q_k - q_{k-10}) / (10 T), exceeds
/// `speed_threshold`; then that joint's current is cut. A speed test, not a displacement test:
/// the elastic pre-sliding of the bristles (LuGre: x = -(g/sigma0) ln(1 - F/g)) creeps ever
/// faster as F nears breakaway, so any fixed displacement threshold is crossed early when the
/// bristles are soft, while its speed stays ~ (dx/dF) dF/dt, small on a slow ramp. The
/// breakaway current is the mean measured current of the 5 ticks before detection.
class ProbeController final : public control::Controller {
 public:
  ProbeController(model::RobotModel& model, const VecJ& start_a, double approach_s,
                  const VecJ& rate_a_per_s, double sign, double speed_threshold);
  void reset() override;
  const Command& update(const control::RobotState& s, const control::Reference& r) override;
  const VecJ& effort() const override { return tau_; }

  bool detected(int j) const { return detected_[j]; }
  bool all_detected() const;
  double breakaway_current(int j) const { return i_break_[j]; }  ///< signed [A]
  double detection_time(int j) const { return t_break_[j]; }

 private:
  static constexpr int kWindow = 5;
  static constexpr int kSpeedTicks = 10;
  model::RobotModel& model_;
  VecJ start_, rate_;
  double approach_, sign_, threshold_;
  VecJ effort_per_amp_, tau_, q0_, i_break_, t_break_;
  bool detected_[kMaxJoints] = {};
  double hist_[kMaxJoints][kWindow] = {};
  double qhist_[kMaxJoints][kSpeedTicks] = {};
  int ticks_ = 0;
  Command cmd_;
};

/// Stiff joint-space tracking for calibration moves: computed torque on the controller model,
///   tau = M(q) (qdd_r + wn^2 (q_r - q) + 2 zeta wn (qd_r - qd)) + c + g,
/// no friction compensation (the trials measure it). Uses r.q, r.qd, r.qdd.
class TrackingController final : public control::Controller {
 public:
  TrackingController(model::RobotModel& model, double bandwidth_hz, double damping_ratio);
  void reset() override;
  const Command& update(const control::RobotState& s, const control::Reference& r) override;
  const VecJ& effort() const override { return tau_; }

 private:
  model::RobotModel& model_;
  double wn_, zeta_;
  control::ActuatorMap map_;
  VecJ tau_, a_;
  Command cmd_;
};

/// The calibration rig of Zollo sec. 6.1: a mass on a pulley string (attached to the plant with
/// attach_hanging_mass, which carries its weight and inertia) and a six-axis F/T sensor between
/// handle and string. Sensed: the string force on the handle, T u with T = m (g - u . a_handle),
/// sampled at the physics rate, with noise, first-order Butterworth low-pass and resolution; one
/// sample is kept per control tick (aligned with the tick's measurements). It applies nothing
/// itself. The true tension is kept too, for scoring.
class RigSensor final : public human::Subject {
 public:
  struct Params {
    double mass_kg = 0.0;
    VecT direction;  ///< unit vector the string pulls the handle along
    double noise_std = 0.02, resolution = 0.01, filter_hz = 30.0, full_scale = 100.0;
  };
  RigSensor(const Params& p, uint64_t seed, int substeps, double dt, size_t ticks);
  void act(double t, sim::SimulatedRobot& plant) override;
  /// Per control tick: the sensor's force along each task axis [N], and the true tension.
  const std::vector<VecT>& sensed() const { return sensed_; }
  const std::vector<VecT>& truth() const { return truth_; }

 private:
  Params p_;
  core::RandomStream noise_;
  int substeps_;
  double dt_, alpha_;
  long calls_ = 0;
  bool primed_ = false;
  VecT v_prev_, filt_, tension_;
  std::vector<VecT> sensed_, truth_;
};

/// Wraps a ForceSource and keeps every value it returned (reserved: no allocation in the loop).
class RecordingForceSource final : public control::ForceSource {
 public:
  RecordingForceSource(control::ForceSource& inner, size_t ticks) : inner_(inner) {
    values_.reserve(ticks + 1);
  }
  const VecT& force(const control::RobotState& s) override {
    const VecT& h = inner_.force(s);
    if (values_.size() < values_.capacity()) values_.push_back(h);
    return h;
  }
  bool senses() const override { return inner_.senses(); }
  const std::vector<VecT>& values() const { return values_; }

 private:
  control::ForceSource& inner_;
  std::vector<VecT> values_;
};

/// Column of a log by name; RunFailure if absent.
int column(const core::TrialLog& log, const std::string& name);

/// Velocity of a smooth ramp-hold-ramp profile: 0 -> v over ramp (raised cosine), hold, v -> 0.
/// Position is its integral. Used by the viscous trials.
void ramp_hold_profile(double t, double v, double ramp, double hold, double& pos, double& vel,
                       double& acc);

}  // namespace rehab::experiments::detail
