// Wearer: a simulated person whose arm is strapped to a two-link sagittal-plane exoskeleton
// (TTI-Exo, Ugurlu 2015). The upper arm and the forearm + hand are rigid segments with Winter's
// anthropometric mass, centre-of-mass and gyration fractions (attached to the plant's links, so
// MuJoCo carries their inertia and weight); the muscles apply joint torques through
// plant.set_external_joint_effort(). Relaxed (passive task): joint tissue stiffness and damping
// around a resting posture. Active: impedance around an intended motion plus a learned
// feed-forward (integral of the tracking error). Each seed draws an individual that differs from
// the population table. The person's effort (RMS muscle torque / maximum voluntary torque)
// stands in for the paper's normalized EMG. Used by the exoskeleton experiments and tests.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "rehab/core/params.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/two_link_arm.hpp"

namespace rehab::human {

using model::TwoLinkArm;

struct SegmentFractions {
  double mass = 0;      ///< of body mass [W]
  double com = 0;       ///< of segment length, from the proximal joint [W]
  double gyration = 0;  ///< radius of gyration about the CoM / segment length [W]
};

struct WearerParams {
  double body_mass_kg = 75.0;
  double upper_length_m = 0.28, lower_length_m = 0.275;  ///< = the exoskeleton's links
  SegmentFractions upper_arm, forearm_hand;
  double var_mass = 0, var_com = 0, var_impedance = 0, var_strength = 0;  ///< 1-sigma, relative
  double trial_rest = 0;                    ///< [rad] half-width, trial to trial
  double trial_tone = 0;                    ///< relative half-width, trial to trial
  VecJ passive_k, passive_b, rest_q;        ///< [N m/rad], [N m s/rad], [rad]
  VecJ active_k, active_b, feedforward_ki;  ///< [N m/rad], [N m s/rad], [N m/(rad s)]
  VecJ max_voluntary_torque;                ///< [N m]

  /// Reads subject.* (see devices/tti-exo/device.yaml); link lengths from the device's MJCF.
  static WearerParams from_params(const core::ParamTree& p, const model::DeviceConfig& cfg);
  /// The population (Winter) arm of a person of this body mass: what a controller may assume.
  TwoLinkArm nominal_arm() const;
};

class Wearer final : public Subject {
 public:
  /// kPassive: relaxed arm (no voluntary torque). kActive: follows the intent.
  enum class Mode { kPassive, kActive };
  /// Intended joint motion at time t: q_int [rad], qd_int [rad/s]. Must be real-time safe.
  using Intent = std::function<void(double t, VecJ& q_int, VecJ& qd_int)>;

  /// Draws the individual of this seed around the population values of `nominal`.
  Wearer(const WearerParams& nominal, uint64_t seed);

  /// Straps the arm segments to the plant's links (before the episode).
  void attach(sim::SimulatedRobot& plant) const;
  void set_passive() { mode_ = Mode::kPassive; }
  /// This person on another trial: the relaxed posture and tone drawn anew around the
  /// individual's (subject.variation.trial_*), from the individual's seed and `trial`.
  /// Trial 0 is the individual's own values.
  void begin_trial(uint64_t trial);
  void set_active(Intent intent) {
    mode_ = Mode::kActive;
    intent_ = std::move(intent);
  }
  /// Clears the records and the learned feed-forward; reserves `samples` records.
  void reset(size_t samples);

  void act(double t, sim::SimulatedRobot& plant) override;

  /// The true arm of this individual and its strength.
  const TwoLinkArm& arm() const { return arm_; }
  const VecJ& max_voluntary_torque() const { return mvt_; }
  const WearerParams& params() const { return p_; }

  /// One record per act() call. interaction = muscle torque minus the arm's own dynamics: the
  /// torque the limb applies to the exoskeleton through the straps (what a torque sensor in the
  /// straps would measure), completed at the next call (it needs this step's acceleration).
  struct Sample {
    double t = 0;
    VecJ muscle;       ///< [N m]
    VecJ interaction;  ///< [N m]
    VecJ q_int;        ///< [rad]
  };
  const std::vector<Sample>& records() const { return rec_; }
  /// Number of records whose interaction torque is complete.
  size_t complete() const { return rec_.empty() ? 0 : rec_.size() - 1; }
  /// RMS of muscle torque over [t0, t1) divided by the maximum voluntary torque, per joint.
  VecJ effort_rms(double t0, double t1) const;

 private:
  WearerParams p_;
  TwoLinkArm arm_;
  VecJ k_act_, b_act_, ki_act_, k_pas_, b_pas_, mvt_;
  VecJ k_pas_ind_, b_pas_ind_;  ///< the individual's relaxed tone (trial 0)
  VecJ rest_q_;                 ///< relaxed posture of this trial [rad]
  uint64_t seed_ = 0;
  Mode mode_ = Mode::kPassive;
  Intent intent_;
  VecJ q_int_, qd_int_, ff_, tau_, q_prev_, qd_prev_;
  double t_prev_ = -1.0;
  std::vector<Sample> rec_;
};

}  // namespace rehab::human
