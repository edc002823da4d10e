// An ideal force/torque sensor between the person's hand and the handle of a simulated robot:
// the hand force the plant applies, read at the control tick, with no noise, offset, filter or
// delay. For comparison runs (`rehab apparent-mass --force-source sensor`) and tests; a real
// sensor model has noise, bias and a filter (experiments/zollo RigSensor).
#pragma once

#include "rehab/control/controller.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::sim {

class IdealForceSensor final : public control::ForceSource {
 public:
  /// `plant` must outlive the sensor.
  explicit IdealForceSensor(const SimulatedRobot& plant) : plant_(plant) {}
  /// The force on the end-effector from person and loads [N] (ForceSource's convention).
  const VecT& force(const control::RobotState&) override {
    f_ = plant_.truth().ee_external_force;
    return f_;
  }

 private:
  const SimulatedRobot& plant_;
  VecT f_ = VecT::Zero(kMaxTask);
};

}  // namespace rehab::sim
