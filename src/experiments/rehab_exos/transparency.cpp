#include "rehab/experiments/rehab_exos/transparency.hpp"

#include <cmath>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/core/random.hpp"
#include "rehab/estimation/butterworth.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/experiments/rehab_exos/exos_common.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/io/output.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/runner.hpp"

namespace rehab::experiments {
namespace {

constexpr double kDeg = kPi / 180.0;
constexpr double kGridDt = 0.001;  ///< [s] the intended posture is tabulated at 1 kHz
constexpr int kHumeral = 2;        ///< J3, held by the exoskeleton and by the person

/// The target's phase: its angular speed ramps from 0 to w over T (minimum jerk), then holds.
double phase(double t, double w, double T) {
  if (t >= T) return w * (t - 0.5 * T);
  const double s = t / T;
  return w * T * (2.5 * s * s * s * s - 3.0 * std::pow(s, 5) + std::pow(s, 6));
}

/// A person strapped to the arm: joint impedance around the tabulated posture.
class StrappedPerson final : public human::Subject {
 public:
  StrappedPerson(const std::vector<VecJ>& q_int, VecJ k, VecJ b)
      : q_int_(q_int), k_(std::move(k)), b_(std::move(b)), tau_(VecJ::Zero(k_.size())) {}
  void act(double t, sim::SimulatedRobot& plant) override {
    const double u = std::clamp(t / kGridDt, 0.0, double(q_int_.size() - 2));
    const size_t i = static_cast<size_t>(u);
    const double f = u - i;
    const auto& tr = plant.truth();
    for (int j = 0; j < k_.size(); ++j) {
      const double q = (1.0 - f) * q_int_[i][j] + f * q_int_[i + 1][j];
      const double qd = (q_int_[i + 1][j] - q_int_[i][j]) / kGridDt;
      tau_[j] = k_[j] * (q - tr.q[j]) + b_[j] * (qd - tr.qd[j]);
    }
    plant.set_external_joint_effort(tau_);
  }

 private:
  const std::vector<VecJ>& q_int_;
  VecJ k_, b_, tau_;
};

/// Inverse kinematics on J1, J2, J4 with J3 fixed (Newton on the 3 x 3 Jacobian).
VecJ ik3(model::RobotModel& m, const VecT& x, VecJ q) {
  const int cols[3] = {0, 1, 3};
  for (int it = 0; it < 50; ++it) {
    m.update_kinematics(q);  // the position and J are all a step needs
    const VecT e = x - m.ee_position();
    if (e.norm() < 1e-10) break;
    Eigen::Matrix3d J;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) J(r, c) = m.jacobian()(r, cols[c]);
    const Eigen::Vector3d dq = J.partialPivLu().solve(Eigen::Vector3d(e[0], e[1], e[2]));
    for (int c = 0; c < 3; ++c) q[cols[c]] += dq[c];
  }
  m.update_kinematics(q);  // the position alone is checked
  if ((x - m.ee_position()).norm() > 1e-6)
    throw ConfigError("", "exercise.transparency.centre_m", "the circle leaves the arm's reach");
  return q;
}

}  // namespace

std::vector<double> table_vi_mean_torque_nm(bool fast) {
  return fast ? std::vector<double>{0.58, 0.88, 0.63, 0.44}
              : std::vector<double>{0.54, 0.77, 0.57, 0.39};
}

std::vector<double> table_vi_mean_peak_torque_nm(bool fast) {
  return fast ? std::vector<double>{1.36, 2.36, 1.24, 1.06}
              : std::vector<double>{1.35, 2.05, 1.07, 0.93};
}

TransparencyResult run_transparency(const model::Device& dev, uint64_t seed,
                                    const TransparencyOptions& o,
                                    const CrosstalkCalibration& calibration) {
  require_rehab_exos(dev, {"transparency"}, "transparency");
  if (o.subjects < 1 || o.repetitions < 1)
    throw ConfigError("", "--subjects", "subjects and repetitions must be >= 1");
  const auto& cfg = dev.config;
  const auto& p = dev.params;
  const int n = cfg.dofs;
  const std::string b = "exercise.transparency.";
  const VecT centre0 = to_eigen<VecT>(p.numbers(b + "centre_m", 3));
  const double radius = 0.5 * p.positive(b + "diameter_m");
  const double w = (o.fast ? p.positive(b + "fast_deg_s") : p.positive(b + "slow_deg_s")) * kDeg;
  const double ramp = p.positive(b + "ramp_s");
  const VecJ k0 = to_eigen<VecJ>(p.numbers(b + "joint_stiffness_nm_per_rad", n));
  const VecJ b0 = to_eigen<VecJ>(p.numbers(b + "joint_damping_nms_per_rad", n));
  const double hand_k = p.positive(b + "hand_stiffness_n_per_m");
  const double hand_b = p.non_negative(b + "hand_damping_ns_per_m");
  const double centre_spread = p.non_negative(b + "centre_spread_m");
  const double imp_spread = p.non_negative(b + "impedance_spread");
  const double period = 2.0 * kPi / w;
  const double duration = ramp + o.repetitions * period + 0.25;
  const VecJ ref = reference_pose(dev);

  TransparencyResult res;
  res.options = o;
  res.mean_torque_nm.assign(n, 0.0);
  res.mean_peak_torque_nm.assign(n, 0.0);
  const sim::PlantTruth unit = sim::draw_unit(dev, seed);
  model::RobotModel ik(cfg, 1.0);
  for (int s = 0; s < o.subjects; ++s) {
    core::RandomStream rng(seed * 1000 + static_cast<uint64_t>(s), core::kStreamExosSubject);
    VecT centre = centre0;
    centre[0] += centre_spread * rng.symmetric();
    centre[2] += centre_spread * rng.symmetric();
    const double kf = 1.0 + imp_spread * rng.symmetric();
    auto target = [&](double t, VecT& x, VecT& xd) {
      const double ph = phase(t, w, ramp);
      const double rate = t >= ramp ? w : w * [&] {
        const double u = t / ramp;
        return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
      }();
      x = centre;
      x[1] += radius * std::cos(ph);
      x[2] += radius * std::sin(ph);
      xd.setZero(3);
      xd[1] = -radius * std::sin(ph) * rate;
      xd[2] = radius * std::cos(ph) * rate;
    };
    // The intended posture along the path (J3 at its reference).
    std::vector<VecJ> q_int;
    q_int.reserve(static_cast<size_t>(duration / kGridDt) + 3);
    VecJ q = ref;
    VecT x(3), xd(3);
    for (double t = 0.0; t <= duration + 2 * kGridDt; t += kGridDt) {
      target(t, x, xd);
      q = ik3(ik, x, q);
      q_int.push_back(q);
    }
    StrappedPerson person(q_int, kf * k0, kf * b0);
    human::SubjectParams hp;
    hp.stiffness = VecT::Constant(3, kf * hand_k);
    hp.damping = VecT::Constant(3, kf * hand_b);
    human::EndpointSubject hand(hp, [&](double t, VecT& xi, VecT& xdi, VecT& f) {
      target(t, xi, xdi);
      f.setZero(3);
    });
    human::Subject* subject = o.multi_contact ? static_cast<human::Subject*>(&person) : &hand;

    sim::SimulatedRobot plant(cfg, unit, seed * 7717 + static_cast<uint64_t>(s));
    model::RobotModel model(cfg);
    control::JointTorqueController ctl(cfg, model,
                                       jtfc_options(dev, o.law, p.number("controller.jtfc.alpha")));
    ctl.set_crosstalk(calibration.networks);
    const auto ex = pose_hold(q_int.front(), VecT::Zero(3), duration);
    runtime::SafetySupervisor safety(cfg);
    task::EpisodeOptions opt;
    opt.velocity_filter_hz = p.positive("controller.velocity_filter_hz");
    std::vector<double> sum(n, 0.0), peak_sum(n, 0.0), rep_peak(n, 0.0);
    int samples = 0, reps_done = 0, current_rep = -1;
    double force_sum = 0.0;
    int force_samples = 0, tick = 0;
    std::vector<double> hx, hy, hz;
    model::RobotModel eval(cfg, 1.0);
    opt.on_tick = [&](const control::RobotState& st) {
      const auto& tr = plant.truth();
      const double t = st.t;
      ++tick;
      if (s == 0 && tick % 20 == 0) {
        VecT xt(3), xdt(3);
        target(t, xt, xdt);
        res.t.push_back(t);
        res.y.push_back(tr.ee_position[1]);
        res.z.push_back(tr.ee_position[2]);
        res.ty.push_back(xt[1]);
        res.tz.push_back(xt[2]);
        if (res.torque.empty()) res.torque.assign(n, {});
        for (int j = 0; j < n; ++j) res.torque[j].push_back(tr.external_effort[j]);
      }
      if (tick % 2 == 0) {
        hx.push_back(tr.ee_position[0]);
        hy.push_back(tr.ee_position[1]);
        hz.push_back(tr.ee_position[2]);
      }
      if (t < ramp) return;
      const int rep = static_cast<int>((t - ramp) / period);
      if (rep >= o.repetitions) return;
      if (rep != current_rep) {
        if (current_rep >= 0) {
          for (int j = 0; j < n; ++j) peak_sum[j] += rep_peak[j];
          ++reps_done;
        }
        std::fill(rep_peak.begin(), rep_peak.end(), 0.0);
        current_rep = rep;
      }
      for (int j = 0; j < n; ++j) {
        const double a = std::abs(tr.external_effort[j]);
        sum[j] += a;
        rep_peak[j] = std::max(rep_peak[j], a);
      }
      ++samples;
      if (tick % 10 == 0) {
        if (!o.multi_contact) {
          force_sum += tr.ee_external_force.norm();
        } else {
          eval.update_kinematics(tr.q);  // J alone
          const MatJT Jt = eval.jacobian().transpose();
          const Eigen::Vector3d F = Jt.completeOrthogonalDecomposition().solve(tr.external_effort);
          force_sum += F.norm();
        }
        ++force_samples;
      }
    };
    const auto ep = task::run_episode(plant, model, ctl, ex, safety, subject, opt);
    if (current_rep >= 0 && ep.completed) {
      for (int j = 0; j < n; ++j) peak_sum[j] += rep_peak[j];
      ++reps_done;
    }
    TransparencySubject ts;
    ts.completed = ep.completed;
    if (!ep.completed) ts.stop_reason = ep.trip.describe(cfg);
    for (int j = 0; j < n; ++j) {
      ts.mean_torque_nm.push_back(samples ? sum[j] / samples : 0.0);
      ts.mean_peak_torque_nm.push_back(reps_done ? peak_sum[j] / reps_done : 0.0);
    }
    ts.ee_force_mean_n = force_samples ? force_sum / force_samples : 0.0;
    // Smoothness: mean |x'''| of the handle path (1 kHz samples), zero-phase 10 Hz low-pass.
    const double dt = 2.0 * cfg.control_period_s;
    if (hx.size() > 64) {
      const estimation::ButterworthLowPass lp(4, 10.0, dt);
      const auto fx = estimation::filtfilt(lp, hx), fy = estimation::filtfilt(lp, hy),
                 fz = estimation::filtfilt(lp, hz);
      const size_t k0 = static_cast<size_t>(ramp / dt) + 3;
      double js = 0.0;
      int nj = 0;
      for (size_t k = std::max<size_t>(k0, 3); k < fx.size(); ++k) {
        auto d3 = [&](const std::vector<double>& v) {
          return (v[k] - 3.0 * v[k - 1] + 3.0 * v[k - 2] - v[k - 3]) / (dt * dt * dt);
        };
        js += std::sqrt(d3(fx) * d3(fx) + d3(fy) * d3(fy) + d3(fz) * d3(fz));
        ++nj;
      }
      ts.smoothness = nj ? js / nj : 0.0;
    }
    for (int j = 0; j < n; ++j) {
      res.mean_torque_nm[j] += ts.mean_torque_nm[j] / o.subjects;
      res.mean_peak_torque_nm[j] += ts.mean_peak_torque_nm[j] / o.subjects;
    }
    res.ee_force_mean_n += ts.ee_force_mean_n / o.subjects;
    res.smoothness += ts.smoothness / o.subjects;
    res.subjects.push_back(std::move(ts));
  }
  return res;
}

nlohmann::ordered_json transparency_json(const TransparencyResult& r) {
  nlohmann::ordered_json j;
  j["subjects"] = static_cast<int>(r.subjects.size());
  j["controller"] = control::torque_law_name(r.options.law);
  j["speed"] = r.options.fast ? "fast" : "slow";
  j["contact"] = r.options.multi_contact ? "multi" : "single";
  j["repetitions"] = r.options.repetitions;
  j["mean_torque_nm"] = r.mean_torque_nm;
  j["mean_peak_torque_nm"] = r.mean_peak_torque_nm;
  j["ee_force_mean_n"] = r.ee_force_mean_n;
  j["smoothness"] = r.smoothness;
  bool all = true;
  nlohmann::ordered_json per = nlohmann::ordered_json::array();
  for (const auto& s : r.subjects) {
    all = all && s.completed;
    per.push_back({{"completed", s.completed},
                   {"mean_torque_nm", s.mean_torque_nm},
                   {"mean_peak_torque_nm", s.mean_peak_torque_nm},
                   {"ee_force_mean_n", s.ee_force_mean_n},
                   {"smoothness", s.smoothness},
                   {"stop_reason", s.stop_reason}});
  }
  j["completed"] = all;
  j["paper_jtfc1_mean_torque_nm"] = table_vi_mean_torque_nm(r.options.fast);
  j["paper_jtfc1_mean_peak_torque_nm"] = table_vi_mean_peak_torque_nm(r.options.fast);
  j["per_subject"] = per;
  j["units"] = {{"torque", "N m (J1, J2, J3, J4)"}, {"force", "N"}, {"smoothness", "m/s^3"}};
  return j;
}

std::vector<TransparencyTTest> transparency_t_tests(const std::vector<TransparencyResult>& runs) {
  std::vector<TransparencyTTest> out;
  for (size_t i = 0; i < runs.size(); ++i)
    for (size_t k = i + 1; k < runs.size(); ++k) {
      const auto& ra = runs[i];
      const auto& rb = runs[k];
      if (ra.subjects.size() != rb.subjects.size())
        throw std::invalid_argument("transparency_t_tests: the runs have different subjects");
      const size_t joints = ra.mean_torque_nm.size();
      for (size_t j = 0; j < joints; ++j) {
        std::vector<double> a, b;
        for (size_t s = 0; s < ra.subjects.size(); ++s) {
          a.push_back(ra.subjects[s].mean_torque_nm[j]);
          b.push_back(rb.subjects[s].mean_torque_nm[j]);
        }
        TransparencyTTest t;
        t.a = control::torque_law_name(ra.options.law);
        t.b = control::torque_law_name(rb.options.law);
        t.joint = static_cast<int>(j);
        t.test = identification::paired_t_test(a, b);
        out.push_back(t);
      }
    }
  return out;
}

nlohmann::ordered_json transparency_comparison_json(const std::vector<TransparencyResult>& runs) {
  nlohmann::ordered_json j;
  if (!runs.empty()) {
    j["speed"] = runs[0].options.fast ? "fast" : "slow";
    j["contact"] = runs[0].options.multi_contact ? "multi" : "single";
    j["subjects"] = static_cast<int>(runs[0].subjects.size());
  }
  nlohmann::ordered_json ctl = nlohmann::ordered_json::object();
  for (const auto& r : runs) ctl[control::torque_law_name(r.options.law)] = transparency_json(r);
  j["controllers"] = ctl;
  j["t_tests"] = nlohmann::ordered_json::array();
  const char* names[] = {"J1", "J2", "J3", "J4"};
  if (runs.size() >= 2 && runs[0].subjects.size() >= 2)
    for (const auto& t : transparency_t_tests(runs))
      j["t_tests"].push_back({{"joint", t.joint < 4 ? names[t.joint] : std::to_string(t.joint + 1)},
                              {"a", t.a},
                              {"b", t.b},
                              {"mean_difference_nm", t.test.mean_difference},
                              {"t", t.test.t},
                              {"dof", t.test.dof},
                              {"p", t.test.p_value}});
  j["note"] =
      "paired t-tests across the subjects of each joint's mean |tau_h|, a - b; two-sided p "
      "(the paper: alpha = 0.05, JTFC1 against JTFC2 and JTFC3)";
  return j;
}

void plot_transparency_comparison(const std::vector<TransparencyResult>& runs,
                                  const std::string& png, const std::string& work_dir) {
  if (runs.empty()) return;
  const bool fast = runs[0].options.fast;
  const auto paper = table_vi_mean_torque_nm(fast);
  const auto paper_peak = table_vi_mean_peak_torque_nm(fast);
  // Rows: joints; columns per controller: mean, sd of the mean, mean peak, sd; then the paper's.
  std::ostringstream d;
  const char* names[] = {"J1", "J2", "J3", "J4"};
  const size_t joints = runs[0].mean_torque_nm.size();
  for (size_t j = 0; j < joints; ++j) {
    d << names[j % 4];
    for (const auto& r : runs) {
      for (bool peak : {false, true}) {
        double m = 0.0, ss = 0.0;
        const size_t n = r.subjects.size();
        for (const auto& s : r.subjects) m += peak ? s.mean_peak_torque_nm[j] : s.mean_torque_nm[j];
        m /= static_cast<double>(std::max<size_t>(n, 1));
        for (const auto& s : r.subjects) {
          const double v = peak ? s.mean_peak_torque_nm[j] : s.mean_torque_nm[j];
          ss += (v - m) * (v - m);
        }
        d << " " << m << " " << (n > 1 ? std::sqrt(ss / static_cast<double>(n - 1)) : 0.0);
      }
    }
    d << " " << paper[j % 4] << " " << paper_peak[j % 4] << "\n";
  }
  const std::string dat = work_dir + "/transparency_comparison.dat";
  io::write_file_atomic(dat, d.str());
  const size_t pc = 2 + 4 * runs.size();  // the paper's mean column
  std::ostringstream g;
  g << "set terminal pngcairo size 1200,520 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset multiplot layout 1,2 title 'Transparency by controller, "
    << (fast ? "fast (90 deg/s)" : "slow (45 deg/s)") << ", " << runs[0].subjects.size()
    << " simulated people (cf. Fig. 13, Table VI)'\nset grid ytics\nset style data "
       "histogram\nset style histogram errorbars gap 1 lw 1\nset style fill solid 0.7 border "
       "-1\nset key top right\nset yrange [0:*]\nset ylabel 'torque [N m]'\n";
  const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c"};
  for (bool peak : {false, true}) {
    g << "set title '" << (peak ? "mean peak |tau_h|" : "mean |tau_h|") << "'\nplot ";
    for (size_t i = 0; i < runs.size(); ++i) {
      const size_t c = 2 + 4 * i + (peak ? 2 : 0);
      g << (i ? ", " : "") << (i ? "''" : io::gp(dat)) << " using " << c << ":" << c + 1
        << ":xtic(1) lc rgb '" << colours[i % 3] << "' title '"
        << control::torque_law_name(runs[i].options.law) << "'";
    }
    g << ", '' using " << pc + (peak ? 1 : 0)
      << ":(0) lc rgb '#999999' title 'paper JTFC1 (Table VI)'\n";
  }
  g << "unset multiplot\n";
  io::run_gnuplot(g.str(), work_dir + "/transparency_comparison.gp");
}

void plot_transparency_paths(const std::vector<TransparencyResult>& runs, const std::string& png,
                             const std::string& work_dir) {
  if (runs.empty()) return;
  std::ostringstream d;
  for (const auto& r : runs) {  // one block per controller: handle y z, target y z
    for (size_t k = 0; k < r.t.size(); ++k)
      d << r.y[k] << " " << r.z[k] << " " << r.ty[k] << " " << r.tz[k] << "\n";
    d << "\n\n";
  }
  const std::string dat = work_dir + "/transparency_paths.dat";
  io::write_file_atomic(dat, d.str());
  std::ostringstream g;
  g << "set terminal pngcairo size 1350,480 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset multiplot layout 1," << runs.size() << " title 'Handle paths of the first person, "
    << (runs[0].options.fast ? "fast (90 deg/s)" : "slow (45 deg/s)") << ", "
    << (runs[0].options.multi_contact ? "multi" : "single")
    << " contact (cf. Fig. 12)'\nset grid\nset xlabel 'y [m]'\nset ylabel 'z [m]'\nset size "
       "ratio -1\nset key bottom right\n";
  for (size_t i = 0; i < runs.size(); ++i)
    g << "set title '" << control::torque_law_name(runs[i].options.law) << "'\nplot " << io::gp(dat)
      << " index " << i << " using 3:4 with lines dt 2 lc rgb 'black' title 'target', '' index "
      << i << " using 1:2 with lines lc rgb '#1f77b4' title 'handle'\n";
  g << "unset multiplot\n";
  io::run_gnuplot(g.str(), work_dir + "/transparency_paths.gp");
}

void plot_transparency(const TransparencyResult& r, const std::string& png,
                       const std::string& work_dir) {
  std::ostringstream d;
  for (size_t k = 0; k < r.t.size(); ++k) {
    d << r.t[k] << " " << r.y[k] << " " << r.z[k] << " " << r.ty[k] << " " << r.tz[k];
    for (const auto& tj : r.torque) d << " " << tj[k];
    d << "\n";
  }
  const std::string dat = work_dir + "/transparency.dat";
  io::write_file_atomic(dat, d.str());
  std::ostringstream g;
  g << "set terminal pngcairo size 1200,520 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset multiplot layout 1,2 title 'Transparency, " << control::torque_law_name(r.options.law)
    << ", " << (r.options.fast ? "fast (90 deg/s)" : "slow (45 deg/s)")
    << ", subject 1 (cf. Fig. 12, 14)'\nset grid\nset title 'handle in the coronal plane'\n"
       "set xlabel 'y [m]'\nset ylabel 'z [m]'\nset size ratio -1\nplot "
    << io::gp(dat)
    << " using 4:5 with lines dt 2 lc rgb 'black' title 'target', '' using 2:3 "
       "with lines lc rgb '#1f77b4' title 'handle'\nset size noratio\nset title 'pHRI "
       "torque'\nset xlabel 't [s]'\nset ylabel 'torque [N m]'\nplot ";
  const char* names[] = {"J1", "J2", "J3", "J4"};
  for (size_t j = 0; j < r.torque.size(); ++j)
    g << (j ? ", " : "") << "'' using 1:" << 6 + j << " with lines title '" << names[j % 4] << "'";
  g << "\nunset multiplot\n";
  io::run_gnuplot(g.str(), work_dir + "/transparency.gp");
}

SineTestResult run_sine_test(const model::Device& dev, uint64_t seed, double alpha,
                             const CrosstalkCalibration& calibration) {
  require_rehab_exos(dev, {"transparency", "sine_test"}, "sine-test");
  const auto& cfg = dev.config;
  const auto& p = dev.params;
  const int n = cfg.dofs;
  const std::string b = "exercise.sine_test.";
  const double range = p.positive(b + "range_rad"), hz = p.positive(b + "frequency_hz");
  const int cycles = static_cast<int>(p.number(b + "cycles"));
  const double settle = p.non_negative(b + "settle_s");
  const VecJ k0 = to_eigen<VecJ>(p.numbers("exercise.transparency.joint_stiffness_nm_per_rad", n));
  const VecJ b0 = to_eigen<VecJ>(p.numbers("exercise.transparency.joint_damping_nms_per_rad", n));
  const VecJ ref = reference_pose(dev);
  const double period = 1.0 / hz, duration = settle + cycles * period;
  // The intended posture: J1, J2, J4 in phase-shifted sines (J3 held), ramped in over settle.
  std::vector<VecJ> q_int;
  for (double t = 0.0; t <= duration + 2 * kGridDt; t += kGridDt) {
    VecJ q = ref;
    const double ramp = std::min(1.0, t / std::max(settle, 1e-9));
    const double phases[] = {0.0, 2.0, 0.0, 4.0};
    for (int j : {0, 1, 3}) q[j] += ramp * 0.5 * range * std::sin(2.0 * kPi * hz * t + phases[j]);
    q_int.push_back(q);
  }
  SineTestResult res;
  res.alpha = alpha;
  res.completed = true;
  const sim::PlantTruth unit = sim::draw_unit(dev, seed);
  for (double a : {alpha, 0.0}) {
    StrappedPerson person(q_int, k0, b0);
    sim::SimulatedRobot plant(cfg, unit, seed * 6151 + (a == 0.0 ? 1 : 0));
    model::RobotModel model(cfg);
    control::JointTorqueController ctl(cfg, model,
                                       jtfc_options(dev, control::TorqueLaw::kJtfc1, a));
    ctl.set_crosstalk(calibration.networks);
    const auto ex = pose_hold(q_int.front(), VecT::Zero(3), duration);
    runtime::SafetySupervisor safety(cfg);
    task::EpisodeOptions opt;
    opt.velocity_filter_hz = p.positive("controller.velocity_filter_hz");
    std::vector<double> sum(n, 0.0), peak(n, 0.0);
    int samples = 0, tick = 0;
    const bool first = a == alpha;
    opt.on_tick = [&](const control::RobotState& st) {
      const auto& tr = plant.truth();
      if (++tick % 10 == 0) {
        if (first) res.t.push_back(st.t);
        (first ? res.q2 : res.q2_0).push_back(tr.q[1]);
        (first ? res.qdd2 : res.qdd2_0).push_back(ctl.acceleration()[1]);
        (first ? res.tau2 : res.tau2_0).push_back(tr.external_effort[1]);
      }
      if (st.t < settle) return;
      for (int j = 0; j < n; ++j) {
        sum[j] += std::abs(tr.external_effort[j]);
        peak[j] = std::max(peak[j], std::abs(tr.external_effort[j]));
      }
      ++samples;
    };
    const auto ep = task::run_episode(plant, model, ctl, ex, safety, &person, opt);
    res.completed = res.completed && ep.completed;
    auto& mean = first ? res.mean_torque_nm : res.mean_torque_alpha0_nm;
    auto& pk = first ? res.mean_peak_torque_nm : res.mean_peak_torque_alpha0_nm;
    for (int j = 0; j < n; ++j) {
      mean.push_back(samples ? sum[j] / samples : 0.0);
      pk.push_back(peak[j]);
    }
  }
  return res;
}

nlohmann::ordered_json sine_test_json(const SineTestResult& r) {
  nlohmann::ordered_json j;
  j["alpha"] = r.alpha;
  j["completed"] = r.completed;
  j["mean_torque_nm"] = r.mean_torque_nm;
  j["mean_torque_alpha0_nm"] = r.mean_torque_alpha0_nm;
  j["peak_torque_nm"] = r.mean_peak_torque_nm;
  j["peak_torque_alpha0_nm"] = r.mean_peak_torque_alpha0_nm;
  std::vector<double> ratio;
  for (size_t k = 0; k < r.mean_torque_nm.size(); ++k)
    ratio.push_back(
        r.mean_torque_alpha0_nm[k] > 0 ? r.mean_torque_nm[k] / r.mean_torque_alpha0_nm[k] : 0.0);
  j["ratio"] = ratio;
  j["units"] = {{"torque", "N m (J1, J2, J3, J4)"}, {"ratio", "alpha run / alpha = 0 run"}};
  return j;
}

void plot_sine_test(const SineTestResult& r, const std::string& png, const std::string& work_dir) {
  std::ostringstream d;
  const size_t m = std::min({r.t.size(), r.q2.size(), r.q2_0.size(), r.tau2.size(), r.tau2_0.size(),
                             r.qdd2.size(), r.qdd2_0.size()});
  for (size_t k = 0; k < m; ++k)
    d << r.t[k] << " " << r.q2[k] << " " << r.qdd2[k] << " " << r.tau2[k] << " " << r.q2_0[k] << " "
      << r.qdd2_0[k] << " " << r.tau2_0[k] << "\n";
  const std::string dat = work_dir + "/sine_test.dat";
  io::write_file_atomic(dat, d.str());
  std::ostringstream g;
  g << "set terminal pngcairo size 1100,800 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset multiplot layout 3,2 title 'Dynamics compensation on J2 (cf. Fig. 10): left alpha = "
    << r.alpha << ", right alpha = 0'\nset grid\n";
  const char* what[] = {"position [rad]", "estimated acceleration [rad/s^2]",
                        "torque the person applies [N m]"};
  for (int row = 0; row < 3; ++row)
    for (int side = 0; side < 2; ++side)
      g << "set ylabel '" << what[row] << "'\nset xlabel 't [s]'\nplot " << io::gp(dat)
        << " using 1:" << (side == 0 ? 2 + row : 5 + row) << " with lines lc rgb '"
        << (row == 2 ? "#d62728" : "black") << "' notitle\n";
  g << "unset multiplot\n";
  io::run_gnuplot(g.str(), work_dir + "/sine_test.gp");
}

}  // namespace rehab::experiments
