#include "rehab/human/rhythmic_subject.hpp"

#include <algorithm>
#include <cmath>

#include "rehab/core/error.hpp"
#include "rehab/core/random.hpp"

namespace rehab::human {
namespace {

// The model's constants (see the header); [A] each.
constexpr double kImpactPhase =
    kPi / 5.0;                           ///< phi*: rising at 0.81 of its peak speed, decelerating
constexpr double kAmplitudeGain = 0.15;  ///< gamma of the apex learning rule
constexpr double kMinFrequency = 0.7, kMaxFrequency = 2.0;     ///< [Hz]
constexpr double kMinAmplitude = 0.005, kMaxAmplitude = 0.06;  ///< [m]
constexpr double kFrequencyTime = 0.15;      ///< [s] time constant of a change of rhythm
constexpr double kAmplitudeTime = 0.3;       ///< [s] time constant of a change of amplitude
constexpr double kMinStroke = 0.35;          ///< [s] impacts closer than this: the same stroke
constexpr double kMaxIntentAmplitude = 0.1;  ///< [m] what the hand will move, whatever the model
constexpr int kWristSubsteps = 8;  ///< per physics step: the wrist's mode is 14-23 Hz, h 0.125 ms

}  // namespace

RhythmicSubjectParams RhythmicSubjectParams::from_params(const core::ParamTree& p, int m) {
  RhythmicSubjectParams s;
  s.stiffness = to_eigen<VecT>(p.numbers_or_one("subject.stiffness_n_per_m", m));
  s.damping = to_eigen<VecT>(p.numbers_or_one("subject.damping_ns_per_m", m));
  s.mass = p.non_negative("subject.mass_kg");
  const std::string r = "subject.rhythmic.";
  s.frequency_hz = p.positive(r + "frequency_hz");
  s.amplitude_m = p.positive(r + "amplitude_m");
  s.co_contraction_stiffness = p.positive(r + "co_contraction_stiffness");
  s.co_contraction_damping = p.positive(r + "co_contraction_damping");
  s.spread = p.non_negative(r + "impedance_spread");
  s.hand_mass = p.non_negative("subject.wrist.hand_mass_kg");
  s.internal_model = p.boolean(r + "internal_model");
  s.model_error = p.non_negative(r + "model_error");
  // The robot as the person has learnt it in practice: the admittance as configured.
  s.model_kp = p.non_negative("controller.admittance.kp_m_per_ns");
  s.model_ki = p.non_negative("controller.admittance.ki_m_per_ns2");
  s.model_handle_mass = p.non_negative("sensing.force_torque.handle_mass_kg");
  s.wrist_stiffness = p.non_negative("subject.wrist.stiffness_n_per_m");
  s.wrist_damping = p.non_negative("subject.wrist.damping_ns_per_m");
  // The arm beyond the wrist keeps a mass of its own (with the spread's lowest draw).
  if (s.compliant_wrist() && !(s.hand_mass < (1.0 - s.spread) * s.mass))
    p.fail("subject.wrist.hand_mass_kg", "must be below subject.mass_kg x (1 - the spread) (" +
                                             std::to_string((1.0 - s.spread) * s.mass) +
                                             " kg) when the wrist is compliant");
  return s;
}

RhythmicSubjectParams RhythmicSubjectParams::person(uint64_t seed, bool co_contracted) const {
  RhythmicSubjectParams out = *this;
  if (seed != 0 && spread > 0.0) {
    core::RandomStream rng(seed, core::kStreamRhythmicSubject);
    for (int a = 0; a < out.stiffness.size(); ++a) {
      out.stiffness[a] *= 1.0 + spread * rng.symmetric();
      out.damping[a] *= 1.0 + spread * rng.symmetric();
    }
    out.mass *= 1.0 + spread * rng.symmetric();
    out.frequency_hz *= 1.0 + 0.1 * rng.symmetric();  // preferred rhythm +-10 %
  }
  if (co_contracted) {
    out.stiffness *= co_contraction_stiffness;
    out.damping *= co_contraction_damping;
    out.wrist_stiffness *= co_contraction_stiffness;
    out.wrist_damping *= co_contraction_damping;
  }
  // The internal model: the person's own vertical K, B, I and the robot's gains, as learnt, each
  // off by up to +-model_error (a stream of its own: the draws above do not depend on it).
  out.model_stiffness = out.stiffness[1];
  out.model_damping = out.damping[1];
  out.model_mass = out.mass;
  if (seed != 0 && model_error > 0.0) {
    core::RandomStream rng(seed, core::kStreamRhythmicModel);
    out.model_stiffness *= 1.0 + model_error * rng.symmetric();
    out.model_damping *= 1.0 + model_error * rng.symmetric();
    out.model_mass *= 1.0 + model_error * rng.symmetric();
    out.model_kp *= 1.0 + model_error * rng.symmetric();
    out.model_ki *= 1.0 + model_error * rng.symmetric();
  }
  return out;
}

std::complex<double> RhythmicSubjectParams::modelled_response(double w) const {
  // Linearised, without lags: the robot s z = (Kp + Ki / s) F, the hand F = (K + B s)(z_v - z)
  // - M s^2 z with M = I + the handle beyond the sensor (docs/BALL_BOUNCING.md):
  //   z / z_v = C (B s + K) / [s^2 + C (M s^2 + B s + K)],   C = Kp s + Ki.
  const std::complex<double> s(0.0, w);
  const std::complex<double> c = model_kp * s + model_ki;
  const std::complex<double> hand = model_damping * s + model_stiffness;
  return c * hand / (s * s + c * ((model_mass + model_handle_mass) * s * s + hand));
}

VecT RhythmicSubjectParams::arm_stiffness() const {
  if (!compliant_wrist()) return stiffness;
  VecT k(stiffness.size());
  for (int a = 0; a < k.size(); ++a) {
    if (!(stiffness[a] < 0.5 * wrist_stiffness))
      throw ConfigError("", "subject.stiffness_n_per_m",
                        "must be below half the wrist's stiffness (subject.wrist.*)");
    k[a] = stiffness[a] * wrist_stiffness / (wrist_stiffness - stiffness[a]);  // K K_w/(K_w - K)
  }
  return k;
}

VecT RhythmicSubjectParams::arm_damping() const {
  if (!compliant_wrist()) return damping;
  const VecT k = arm_stiffness();
  VecT b(damping.size());
  for (int a = 0; a < b.size(); ++a) {
    const double sum = k[a] + wrist_stiffness;
    b[a] = (damping[a] * sum * sum - wrist_damping * k[a] * k[a]) /
           (wrist_stiffness * wrist_stiffness);
    if (!(b[a] >= 0.0))
      throw ConfigError("", "subject.damping_ns_per_m",
                        "too small for the wrist's damping in series (subject.wrist.*)");
  }
  return b;
}

RhythmicSubject::RhythmicSubject(const RhythmicSubjectParams& person, const VecT& hand_centre)
    : p_(person), centre_(hand_centre) {
  f_ = f_target_ = p_.frequency_hz;
  amplitude_ = amplitude_target_ = p_.amplitude_m;
  z_v_ = centre_[1];
  f_out_.setZero(centre_.size());
  arm_x_ = centre_;
  arm_v_.setZero(centre_.size());
  arm_k_ = p_.arm_stiffness();
  arm_b_ = p_.arm_damping();
}

void RhythmicSubject::grasp(double t, bool wait_for_first_bounce) {
  grasped_ = true;
  t_last_ = t;
  arm_at_handle_ = true;  // act() puts the arm behind the wrist at the handle on its first step
  phase_ = 0.0;
  amplitude_ = 0.0;  // the rhythm builds up from rest (kAmplitudeTime)
  waiting_for_bounce_ = wait_for_first_bounce;
  if (waiting_for_bounce_) amplitude_target_ = 0.0;  // the hand holds still
}

void RhythmicSubject::observe(const GameView& v) {
  if (!v.impact || !grasped_ || !rhythm_on_) return;
  // One correction per stroke: a re-hit soon after an impact (the ball dribbling on the paddle)
  // is not a new cycle to adapt to.
  if (v.t - last_impact_t_ < kMinStroke) return;
  last_impact_t_ = v.t;
  // Phase: back at phi* when the ball is back down, T = 2 zd+ / g from now (eq. 1).
  const double flight = 2.0 * std::max(v.ball_velocity, 0.0) / v.gravity;
  if (waiting_for_bounce_) {  // the first bounce, off the still paddle: join in
    waiting_for_bounce_ = false;
    phase_ = kImpactPhase - 2.0 * kPi * f_ * flight;
    amplitude_target_ = p_.amplitude_m;
    return;
  }
  if (flight >= kMinStroke) {
    const double now = std::fmod(phase_, 2.0 * kPi);
    double to_go = std::fmod(kImpactPhase - now + 4.0 * kPi, 2.0 * kPi);
    if (to_go < kPi) to_go += 2.0 * kPi;  // about one cycle per flight, never a double stroke
    // The mean tempo that brings phi to phi* over the flight; the tempo relaxes towards it
    // (kFrequencyTime), so the hit lands near phi*, behind it after a slowing and ahead after a
    // quickening. A target that lands the phase exactly (solving for the relaxation) was tried
    // and loses the game at K = 1200 N/m (apex RMS p95 0.37 m over 100 persons): the lag left
    // here damps the tempo from stroke to stroke (docs/BALL_BOUNCING.md).
    f_target_ = std::clamp(to_go / (2.0 * kPi * flight), kMinFrequency, kMaxFrequency);
  }
  // Amplitude: learn from the apex error.
  if (v.target > 0.0)
    amplitude_target_ =
        std::clamp(amplitude_target_ * (1.0 + kAmplitudeGain * (v.target - v.apex) / v.target),
                   kMinAmplitude, kMaxAmplitude);
}

void RhythmicSubject::act(double t, sim::SimulatedRobot& plant) {
  const auto& tr = plant.truth();
  const int m = static_cast<int>(centre_.size());
  f_out_.setZero(m);
  f_out_[1] = p_.mass_on_handle() * kGravity;  // carries its own arm's weight
  if (!grasped_) {
    plant.set_ee_force(f_out_);
    return;
  }
  const double dt = std::max(t - t_last_, 0.0);
  t_last_ = t;
  f_ += (f_target_ - f_) * (1.0 - std::exp(-dt / kFrequencyTime));
  amplitude_ += (amplitude_target_ - amplitude_) * (1.0 - std::exp(-dt / kAmplitudeTime));
  const double w = 2.0 * kPi * f_;
  if (rhythm_on_) {
    phase_ += w * dt;
    if (p_.internal_model) {
      // The planned paddle is z_c + A sin(phi); the intent leads it by the modelled lag and is
      // scaled by the modelled gain, at the present rhythm.
      const std::complex<double> h = p_.modelled_response(w);
      const double a = std::min(amplitude_ / std::abs(h), kMaxIntentAmplitude);
      const double lead = -std::arg(h);
      z_v_ = centre_[1] + a * std::sin(phase_ + lead);
      zd_v_ = a * w * std::cos(phase_ + lead);
    } else {
      z_v_ = centre_[1] + amplitude_ * std::sin(phase_);
      zd_v_ = amplitude_ * w * std::cos(phase_);
    }
  } else {
    z_v_ = centre_[1];
    zd_v_ = 0.0;
  }
  // The intent on each task axis: held at the centre in x, the rhythm in z.
  auto intent = [&](int a) { return a == 1 ? z_v_ : centre_[a]; };
  auto intent_velocity = [&](int a) { return a == 1 ? zd_v_ : 0.0; };
  if (!p_.compliant_wrist()) {
    for (int a = 0; a < m; ++a)
      f_out_[a] += p_.stiffness[a] * (intent(a) - tr.ee_position[a]) +
                   p_.damping[a] * (intent_velocity(a) - tr.ee_velocity[a]);
    plant.set_ee_force(f_out_);
    return;
  }
  // The arm beyond the wrist (see the header), integrated over this physics step in sub-steps
  // (semi-implicit Euler), the handle moving on at its velocity; the wrist's force at the step's
  // start acts on the handle through the step, as every force the plant is given does.
  if (arm_at_handle_) {
    for (int a = 0; a < m; ++a) {
      arm_x_[a] = tr.ee_position[a];
      arm_v_[a] = tr.ee_velocity[a];
    }
    arm_at_handle_ = false;
  }
  const double arm_mass = p_.mass - p_.hand_mass;
  for (int a = 0; a < m; ++a) {
    // The wrist's force on the handle at x, xd (and its reaction on the arm).
    auto wrist = [&](double x, double xd) {
      return p_.wrist_stiffness * (arm_x_[a] - x) + p_.wrist_damping * (arm_v_[a] - xd);
    };
    f_out_[a] += wrist(tr.ee_position[a], tr.ee_velocity[a]);
    const double xv = intent(a), xdv = intent_velocity(a);
    const double h = dt / kWristSubsteps;
    for (int k = 0; k < kWristSubsteps; ++k) {
      const double tau = (k + 0.5) * h;  // the handle, moved on at its velocity
      const double x = tr.ee_position[a] + tr.ee_velocity[a] * tau, xd = tr.ee_velocity[a];
      const double fw = wrist(x, xd);
      const double acc =
          (arm_k_[a] * (xv - arm_x_[a]) + arm_b_[a] * (xdv - arm_v_[a]) - fw) / arm_mass;
      arm_v_[a] += acc * h;
      arm_x_[a] += arm_v_[a] * h;
    }
  }
  plant.set_ee_force(f_out_);
}

}  // namespace rehab::human
