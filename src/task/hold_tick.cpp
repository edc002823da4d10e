#include "rehab/task/hold_tick.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rehab/control/controller.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/control_tick.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::task {
namespace {

// The posture hold of current and torque drives (see SimulatedHoldTick). Real-time safe.
class PostureHold final : public control::Controller {
 public:
  PostureHold(const model::DeviceConfig& cfg, model::RobotModel& model, const VecJ& q0)
      : model_(model), map_(cfg), q0_(q0) {
    const int n = cfg.dofs;
    const VecJ zero = VecJ::Zero(n);
    model_.update(q0_, zero);
    const double w = 2.0 * kPi * SimulatedHoldTick::kHoldHz;
    kp_.resize(n);
    kd_.resize(n);
    step_.resize(n);
    for (int j = 0; j < n; ++j) {
      const double m = model_.mass_matrix()(j, j);
      kp_[j] = m * w * w;
      kd_[j] = 2.0 * m * w;
      // Half the supervisor's rate limit, so that the hold never trips it by itself.
      step_[j] = cfg.safety.max_effort_rate.size() == n
                     ? 0.5 * cfg.safety.max_effort_rate[j] * cfg.control_period_s
                     : std::numeric_limits<double>::infinity();
    }
    zero_ = zero;
    reset();
  }
  void reset() override {
    tau_.setZero(q0_.size());
    applied_.setZero(q0_.size());
    cmd_.value.setZero(q0_.size());
  }
  const Command& update(const control::RobotState& s, const control::Reference&) override {
    model_.update(s.q, zero_);  // gravity only
    tau_ = model_.gravity() + kp_.cwiseProduct(q0_ - s.q) - kd_.cwiseProduct(s.qd);
    for (int j = 0; j < tau_.size(); ++j)
      tau_[j] = std::clamp(tau_[j], applied_[j] - step_[j], applied_[j] + step_[j]);
    map_.to_command(tau_, cmd_);
    map_.applied_effort(tau_, applied_);  // the saturated effort: the next step's base
    return cmd_;
  }
  const VecJ& effort() const override { return tau_; }

 private:
  model::RobotModel& model_;
  control::ActuatorMap map_;
  VecJ q0_, kp_, kd_, step_, zero_, tau_, applied_;
  Command cmd_;
};

// The hold of velocity drives: a zero velocity reference, the drive's own loop holds it.
class ZeroVelocityHold final : public control::Controller {
 public:
  explicit ZeroVelocityHold(int dofs) {
    cmd_.mode = Command::Mode::kJointVelocity;
    cmd_.value.setZero(dofs);
    effort_.setZero(dofs);
  }
  void reset() override {}
  const Command& update(const control::RobotState&, const control::Reference&) override {
    return cmd_;
  }
  const VecJ& effort() const override { return effort_; }  // the drive's loop sets it

 private:
  Command cmd_;
  VecJ effort_;
};

VecJ mid_range(const model::DeviceConfig& cfg) {
  return 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
}

std::unique_ptr<control::Controller> make_hold(const model::DeviceConfig& cfg,
                                               model::RobotModel& model, const VecJ& q0) {
  if (cfg.native_command_mode() == Command::Mode::kJointVelocity)
    return std::make_unique<ZeroVelocityHold>(cfg.dofs);
  return std::make_unique<PostureHold>(cfg, model, q0);
}

}  // namespace

struct SimulatedHoldTick::Impl {
  Impl(const model::Device& dev, uint64_t seed)
      : cfg(dev.config),
        plant(cfg, sim::draw_unit(dev, seed), seed),
        model(cfg),
        safety(cfg),
        q0(mid_range(cfg)),
        hold(make_hold(cfg, model, q0)),
        control_tick(plant, velocity, *hold, safety) {
    const int n = cfg.dofs;
    plant.reset(q0);
    velocity.reset(n, dev.params.positive("controller.velocity_filter_hz"), cfg.control_period_s);
    ref.joint_space = true;
    ref.q = q0;
    ref.qd.setZero(n);
    ref.qdd.setZero(n);
    safety.reset();
  }

  bool tick() {
    const Measurements& meas = control_tick.read();
    const bool tripped = control_tick.step(meas.t, ref).tripped;
    for (int j = 0; j < q0.size(); ++j) max_dev = std::max(max_dev, std::abs(meas.q[j] - q0[j]));
    for (int s = 0; s < plant.substeps(); ++s) plant.step();
    return !tripped;
  }

  model::DeviceConfig cfg;
  sim::SimulatedRobot plant;
  model::RobotModel model;
  runtime::SafetySupervisor safety;
  VecJ q0;
  estimation::VelocityEstimator velocity;
  std::unique_ptr<control::Controller> hold;
  runtime::ControlTick control_tick;
  control::Reference ref;
  double max_dev = 0.0;
};

SimulatedHoldTick::SimulatedHoldTick(const model::Device& dev, uint64_t seed)
    : impl_(std::make_unique<Impl>(dev, seed)) {}
SimulatedHoldTick::~SimulatedHoldTick() = default;
bool SimulatedHoldTick::operator()() {
  return impl_->tick();
}
void SimulatedHoldTick::deadline_stop(long misses, long limit) {
  impl_->control_tick.stop(runtime::TripCause::kDeadlineMiss, static_cast<double>(misses),
                           static_cast<double>(limit));
}
bool SimulatedHoldTick::tripped() const {
  return impl_->safety.tripped();
}
const runtime::TripRecord& SimulatedHoldTick::trip() const {
  return impl_->safety.record();
}
const VecJ& SimulatedHoldTick::start_configuration() const {
  return impl_->q0;
}
double SimulatedHoldTick::simulated_time() const {
  return impl_->plant.time();
}
double SimulatedHoldTick::max_deviation() const {
  return impl_->max_dev;
}
int SimulatedHoldTick::substeps() const {
  return impl_->plant.substeps();
}

}  // namespace rehab::task
