// Subject: a simulated person physically coupled to the robot. The runner calls act() before every
// physics step; the subject reads the plant's true state (as a real limb feels the real device)
// and applies its force or joint torques. What it applies is the truth that estimates are scored
// against.
//
// EndpointSubject: a person holding the handle of an end-effector device. The hand behaves as an
// endpoint impedance (stiffness K, damping B) around an intended (virtual) position, plus a
// voluntary force, and adds its mass to the handle:
//   F_h = K (x_int - x) + B (xd_int - xd) + F_vol(t)
// The intent is one of: hold still at a point, push with a force profile, or follow a reference
// (reach to targets). The subject reads the plant's true end-effector state, as a real hand feels
// the real handle; its force is the truth that force estimates are scored against.
#pragma once

#include <functional>

#include "rehab/control/controller.hpp"
#include "rehab/core/params.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::human {

struct SubjectParams {
  VecT stiffness;          ///< [N/m]
  VecT damping;            ///< [N s/m]
  double hand_mass = 0.0;  ///< [kg]
  /// Reads subject.{stiffness_n_per_m, damping_ns_per_m, hand_mass_kg}.
  static SubjectParams from_params(const core::ParamTree& p, int task_dims);
};

class Subject {
 public:
  virtual ~Subject() = default;
  /// Applies this instant's force/torques to the plant (called at the physics rate).
  virtual void act(double t, sim::SimulatedRobot& plant) = 0;
};

class EndpointSubject final : public Subject {
 public:
  /// Intent: fills the intended position/velocity and voluntary force at time t.
  using Intent = std::function<void(double t, VecT& x_int, VecT& xd_int, VecT& f_vol)>;
  /// kImpedance: spring and damper around the intended motion plus voluntary force.
  /// kPush: no spring (the hand goes where the handle goes), damper against the handle's
  /// velocity, plus the voluntary force.
  enum class Mode { kImpedance, kPush };

  EndpointSubject(const SubjectParams& p, Intent intent, Mode mode = Mode::kImpedance);
  /// Holds still at x0 (no voluntary force).
  static EndpointSubject holding_still(const SubjectParams& p, const VecT& x0);
  /// Follows a reference (e.g. reaching to targets): intent(t) -> x, xd.
  static EndpointSubject reaching(const SubjectParams& p, Intent intent) {
    return EndpointSubject(p, intent);
  }
  /// Pushes with the force profile f(t) [N].
  static EndpointSubject pushing(const SubjectParams& p,
                                 std::function<void(double, VecT&)> profile);

  void act(double t, sim::SimulatedRobot& plant) override {
    plant.set_ee_force(force(t, plant.truth()));
  }

  /// Hand force on the handle at time t given the plant's true state [N]. Real-time safe when the
  /// intent is.
  const VecT& force(double t, const sim::Truth& truth);
  const SubjectParams& params() const { return p_; }

 private:
  SubjectParams p_;
  Intent intent_;
  Mode mode_;
  VecT x_int_, xd_int_, f_vol_, f_;
};

}  // namespace rehab::human
