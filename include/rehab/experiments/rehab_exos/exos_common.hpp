// Shared pieces of the Rehab-Exos experiments: the device check, the controller's options from
// device.yaml, and the per-tick record of what the experiments score.
#pragma once

#include <functional>
#include <string>

#include "rehab/control/joint_torque.hpp"
#include "rehab/model/device.hpp"
#include "rehab/task/exercise.hpp"

namespace rehab::experiments {

/// ConfigError unless `dev` is a four-joint elastic-joint arm with the given features.
void require_rehab_exos(const model::Device& dev, const std::vector<std::string>& features,
                        const std::string& command);

/// The arm starting at rest at pose q and held there in joint space for `duration` seconds (the
/// joint-space reference of the rigs and sessions; J3's hold reads it).
inline task::FunctionExercise pose_hold(const VecJ& q, const VecT& x, double duration) {
  return task::FunctionExercise(q, x, duration,
                                [q](double, control::Reference& r) {
                                  r.joint_space = true;
                                  r.q = q;
                                  r.qd.setZero(q.size());
                                  r.qdd.setZero(q.size());
                                },
                                {});
}

/// The rigs' motor-side PD about the joint-space reference with the model's gravity at the
/// encoder angles as feed-forward: tau = G^(theta_m) + K_p (q_ref - theta_m) - K_d theta_m' (the
/// crosstalk poses' hold; the natural-frequency rig's brake), plus an optional excitation torque
/// on one joint (the rig's chirp). Real-time safe.
class MotorPd final : public control::Controller {
 public:
  MotorPd(const model::DeviceConfig& cfg, model::RobotModel& model, VecJ kp, VecJ kd);
  /// Adds torque(t) [N m] to `joint` every tick. Not real-time (set before the run).
  void set_excitation(int joint, std::function<double(double)> torque);
  void reset() override;
  const Command& update(const control::RobotState& s, const control::Reference& r) override;
  const VecJ& effort() const override { return tau_; }

 private:
  model::RobotModel& model_;
  control::ActuatorMap map_;
  VecJ kp_, kd_, tau_, zero_;
  bool started_ = false;  ///< false until the first update after reset()
  int joint_ = -1;
  std::function<double(double)> excitation_;
  Command cmd_;
};

/// controller.jtfc.reference_pose_deg in radians: the pose the gains' link inertias are taken at,
/// the experiments' start and guess for inverse kinematics.
VecJ reference_pose(const model::Device& dev);

/// controller.jtfc.* for `law`; alpha from the file unless given.
control::JointTorqueOptions jtfc_options(const model::Device& dev, control::TorqueLaw law,
                                         double alpha);

}  // namespace rehab::experiments
