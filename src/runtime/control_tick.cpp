#include "rehab/runtime/control_tick.hpp"

namespace rehab::runtime {

ControlTick::ControlTick(RobotIO& io, estimation::VelocityEstimator& velocity,
                         control::Controller& controller, SafetySupervisor& safety)
    : io_(io), velocity_(velocity), controller_(&controller), safety_(safety) {
  // The copies' storage is inline (VecJ has a fixed capacity): copying into them never
  // allocates, whatever size the first measurement has.
  result_.meas = &meas_;
  result_.qd = &velocity_.value();
}

Measurements& ControlTick::read() {
  meas_ = io_.read();
  return meas_;
}

const TickResult& ControlTick::step(double t, const control::Reference& ref) {
  const VecJ& qd = velocity_.update(meas_.q);
  state_.t = t;
  state_.q = meas_.q;
  state_.qd = qd;
  state_.meas = &meas_;
  if (observer_ && *observer_) (*observer_)(state_);
  control::Controller& c = *controller_;
  const Command& cmd = c.update(state_, ref);
  // One policy: the controller's interaction-force estimate with its own error bound.
  const Command& safe = safety_.filter(meas_, qd, cmd, c.interaction_force_estimate(),
                                       c.interaction_force_error_bound());
  io_.write(safe);
  result_.qd = &qd;
  result_.command = &cmd;
  result_.safe = &safe;
  result_.tripped = safety_.tripped();
  return result_;
}

void ControlTick::stop(TripCause cause, double value, double limit) {
  meas_ = io_.read();
  safety_.trip_external(cause, value, limit, meas_.t);
  // A tripped supervisor returns the safe state's command whatever it is given.
  const Command& safe = safety_.filter(meas_, velocity_.value(), none_);
  io_.write(safe);
  result_.safe = &safe;
  result_.tripped = true;
}

}  // namespace rehab::runtime
