#include "rehab/human/wearer.hpp"

#include <algorithm>
#include <cmath>

#include "rehab/core/error.hpp"
#include "rehab/core/random.hpp"
#include "rehab/model/mujoco_util.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::human {
namespace {

VecJ list(const core::ParamTree& p, const std::string& key, int n, bool positive) {
  const auto v = p.numbers(key, n);
  VecJ out(n);
  for (int i = 0; i < n; ++i) {
    if (positive ? !(v[i] > 0.0) : !(v[i] >= 0.0))
      p.fail(key, positive ? "entries must be > 0" : "entries must be >= 0");
    out[i] = v[i];
  }
  return out;
}

SegmentFractions fractions(const core::ParamTree& p, const std::string& key) {
  SegmentFractions f;
  f.mass = p.positive(key + ".mass_fraction");
  f.com = p.positive(key + ".com_fraction");
  f.gyration = p.positive(key + ".gyration_fraction");
  if (!(f.mass < 0.2)) p.fail(key + ".mass_fraction", "must be below 0.2 of body mass");
  if (!(f.com < 1.0)) p.fail(key + ".com_fraction", "must be below 1");
  return f;
}

// Relative factor 1 + sigma N(0,1), kept within [0.6, 1.4] so an individual stays a person.
double draw(core::RandomStream& rs, double sigma) {
  return std::clamp(1.0 + sigma * rs.normal(), 0.6, 1.4);
}

}  // namespace

WearerParams WearerParams::from_params(const core::ParamTree& p, const model::DeviceConfig& cfg) {
  if (cfg.dofs != 2) throw ConfigError(cfg.yaml_path, "subject", "the wearer needs a 2-joint arm");
  WearerParams w;
  w.body_mass_kg = p.positive("subject.body_mass_kg");
  if (!(w.body_mass_kg >= 30.0 && w.body_mass_kg <= 200.0))
    p.fail("subject.body_mass_kg", "expected an adult's body mass, 30 to 200 kg");
  // Segment lengths = the exoskeleton's links (its link lengths are adjusted to the wearer).
  auto m = model::load_mjcf(cfg.model_path);
  const int site = mj_name2id(m.get(), mjOBJ_SITE, cfg.ee_site.c_str());
  const int b2 = m->jnt_bodyid[1];
  w.upper_length_m = std::sqrt(m->body_pos[3 * b2] * m->body_pos[3 * b2] +
                               m->body_pos[3 * b2 + 1] * m->body_pos[3 * b2 + 1] +
                               m->body_pos[3 * b2 + 2] * m->body_pos[3 * b2 + 2]);
  const double* sp = m->site_pos + 3 * site;
  w.lower_length_m = std::sqrt(sp[0] * sp[0] + sp[1] * sp[1] + sp[2] * sp[2]);
  w.upper_arm = fractions(p, "subject.upper_arm");
  w.forearm_hand = fractions(p, "subject.forearm_hand");
  w.var_mass = p.non_negative("subject.variation.segment_mass");
  w.var_com = p.non_negative("subject.variation.segment_com");
  w.var_impedance = p.non_negative("subject.variation.impedance");
  w.var_strength = p.non_negative("subject.variation.strength");
  w.trial_rest = p.non_negative("subject.variation.trial_rest_deg") * kPi / 180.0;
  w.trial_tone = p.non_negative("subject.variation.trial_tone");
  w.passive_k = list(p, "subject.passive_stiffness_nm_per_rad", 2, false);
  w.passive_b = list(p, "subject.passive_damping_nms_per_rad", 2, false);
  const auto rest = p.numbers("subject.rest_deg", 2);
  w.rest_q.resize(2);
  for (int j = 0; j < 2; ++j) w.rest_q[j] = rest[j] * kPi / 180.0;
  w.active_k = list(p, "subject.active_stiffness_nm_per_rad", 2, true);
  w.active_b = list(p, "subject.active_damping_nms_per_rad", 2, true);
  w.feedforward_ki = list(p, "subject.feedforward_gain_nm_per_rad_s", 2, false);
  w.max_voluntary_torque = list(p, "subject.max_voluntary_torque_nm", 2, true);
  return w;
}

TwoLinkArm WearerParams::nominal_arm() const {
  TwoLinkArm a;
  a.L1 = upper_length_m;
  a.m1 = upper_arm.mass * body_mass_kg;
  a.c1 = upper_arm.com * upper_length_m;
  a.I1 = a.m1 * std::pow(upper_arm.gyration * upper_length_m, 2);
  a.m2 = forearm_hand.mass * body_mass_kg;
  a.c2 = forearm_hand.com * lower_length_m;
  a.I2 = a.m2 * std::pow(forearm_hand.gyration * lower_length_m, 2);
  return a;
}

Wearer::Wearer(const WearerParams& nominal, uint64_t seed) : p_(nominal) {
  core::RandomStream rs(seed, core::kStreamWearer);
  arm_ = nominal.nominal_arm();
  // The individual: segment masses and CoM positions differ from the table (inertia about the
  // CoM follows the mass, the gyration fraction is kept).
  const double f1 = draw(rs, nominal.var_mass), f2 = draw(rs, nominal.var_mass);
  arm_.m1 *= f1;
  arm_.I1 *= f1;
  arm_.m2 *= f2;
  arm_.I2 *= f2;
  arm_.c1 *= draw(rs, nominal.var_com);
  arm_.c2 *= draw(rs, nominal.var_com);
  k_act_ = nominal.active_k;
  b_act_ = nominal.active_b;
  ki_act_ = nominal.feedforward_ki;
  k_pas_ = nominal.passive_k;
  b_pas_ = nominal.passive_b;
  mvt_ = nominal.max_voluntary_torque;
  for (int j = 0; j < 2; ++j) {
    const double fi = draw(rs, nominal.var_impedance);
    k_act_[j] *= fi;
    b_act_[j] *= fi;
    ki_act_[j] *= fi;
    const double fp = draw(rs, nominal.var_impedance);
    k_pas_[j] *= fp;
    b_pas_[j] *= fp;
    mvt_[j] *= draw(rs, nominal.var_strength);
  }
  k_pas_ind_ = k_pas_;
  b_pas_ind_ = b_pas_;
  rest_q_ = nominal.rest_q;
  seed_ = seed;
  reset(0);
}

void Wearer::begin_trial(uint64_t trial) {
  k_pas_ = k_pas_ind_;
  b_pas_ = b_pas_ind_;
  rest_q_ = p_.rest_q;
  if (trial == 0) return;
  core::RandomStream rs(seed_ * 0x100000001B3ULL + trial, core::kStreamWearerTrial);
  for (int j = 0; j < 2; ++j) {
    rest_q_[j] += p_.trial_rest * (2.0 * rs.uniform() - 1.0);
    const double tone = 1.0 + p_.trial_tone * (2.0 * rs.uniform() - 1.0);
    k_pas_[j] *= tone;
    b_pas_[j] *= tone;
  }
}

void Wearer::attach(sim::SimulatedRobot& plant) const {
  // Segments hang along the links' -z axes (model.xml); inertia about the CoM on the two axes
  // normal to the segment (a slender segment: ~0 about its own axis).
  plant.add_body_mass(0, arm_.m1, Eigen::Vector3d(0, 0, -arm_.c1),
                      Eigen::Vector3d(arm_.I1, arm_.I1, 0.05 * arm_.I1));
  plant.add_body_mass(1, arm_.m2, Eigen::Vector3d(0, 0, -arm_.c2),
                      Eigen::Vector3d(arm_.I2, arm_.I2, 0.05 * arm_.I2));
}

void Wearer::reset(size_t samples) {
  rec_.clear();
  rec_.reserve(samples + 2);
  q_int_.setZero(2);
  qd_int_.setZero(2);
  ff_.setZero(2);
  tau_.setZero(2);
  q_prev_.setZero(2);
  qd_prev_.setZero(2);
  t_prev_ = -1.0;
}

void Wearer::act(double t, sim::SimulatedRobot& plant) {
  const auto& tr = plant.truth();
  // Complete the previous record: tr.qdd is the acceleration of the step just taken, from the
  // state (q_prev_, qd_prev_) the previous torque acted on.
  if (!rec_.empty()) {
    auto& last = rec_.back();
    last.interaction = last.muscle - arm_.inverse_dynamics(q_prev_, qd_prev_, tr.qdd);
  }
  const double dt = t_prev_ >= 0.0 ? t - t_prev_ : 0.0;
  if (mode_ == Mode::kPassive) {
    tau_ = k_pas_.cwiseProduct(rest_q_ - tr.q) - b_pas_.cwiseProduct(tr.qd);
    q_int_ = rest_q_;
  } else {
    intent_(t, q_int_, qd_int_);
    const VecJ e = q_int_ - tr.q;
    // Learned feed-forward: slow integral of the tracking error (the person adapts over
    // repetitions), then impedance around the intended motion.
    ff_ += ki_act_.cwiseProduct(e) * dt;
    tau_ = ff_ + k_act_.cwiseProduct(e) + b_act_.cwiseProduct(qd_int_ - tr.qd);
  }
  plant.set_external_joint_effort(tau_);
  if (rec_.size() < rec_.capacity()) {
    Sample s;
    s.t = t;
    s.muscle = tau_;
    s.interaction.setZero(2);
    s.q_int = q_int_;
    rec_.push_back(s);
  }
  q_prev_ = tr.q;
  qd_prev_ = tr.qd;
  t_prev_ = t;
}

VecJ Wearer::effort_rms(double t0, double t1) const {
  VecJ sum = VecJ::Zero(2);
  int n = 0;
  for (const auto& s : rec_) {
    if (s.t < t0 || s.t >= t1) continue;
    sum += s.muscle.cwiseProduct(s.muscle);
    ++n;
  }
  if (n == 0) return sum;
  return (sum / n).cwiseSqrt().cwiseQuotient(mvt_);
}

}  // namespace rehab::human
