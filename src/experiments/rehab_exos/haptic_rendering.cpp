#include "rehab/experiments/rehab_exos/haptic_rendering.hpp"

#include <algorithm>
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
#include "rehab/task/trajectory.hpp"

namespace rehab::experiments {
namespace {

constexpr double kContactForce = 2.0;    ///< [N] F^D above this: in contact
constexpr double kMaxForce = 400.0;      ///< [N] beyond this the rendering has failed
constexpr double kVibrationHz = 15.0;    ///< content above this is vibration
constexpr double kVibrationFloor = 3.0;  ///< [N]
constexpr double kApproachS = 0.1;       ///< [s] outside the plane before a new arrival
constexpr double kOutside = 0.03;        ///< [m] a slide starts this far outside the wall

/// A smooth 0 -> 1 over [t0, t0 + T] (minimum jerk).
double blend(double t, double t0, double T) {
  const double s = std::clamp((t - t0) / T, 0.0, 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}
double blend_rate(double t, double t0, double T) {
  const double s = (t - t0) / T;
  if (s <= 0.0 || s >= 1.0) return 0.0;
  return 30.0 * s * s * (1.0 - s) * (1.0 - s) / T;
}

/// One trial's intended hand path: depth into the wall (along n; < 0 outside) and slide along t.
struct TrialPlan {
  std::string name;
  bool slide = true;
  double force = 0.0;     ///< [N] target normal force (slide) or peak (strike)
  double rise_s = 1.0;    ///< press-in time
  double duration = 0.0;  ///< [s]
  int strikes = 3;
  double slide_amp = 0.0, slide_hz = 0.0;
  double hold_s = 0.3, out_s = 0.6, pause_s = 0.6;
};

/// Mean loading slope of a force record [N/s]: per press, from the force's rise through the
/// contact threshold to its peak, (F_peak - F_0) / (t_peak - t_0); a press ends when the force
/// falls back below half its peak. Mean over the presses (0 without any).
double mean_press_slope(const std::vector<double>& t, const std::vector<double>& f) {
  double slope_sum = 0.0;
  int presses = 0;
  bool in = false;
  size_t k0 = 0, kmax = 0;
  auto close = [&] {
    if (kmax > k0 && t[kmax] > t[k0]) {
      slope_sum += (f[kmax] - f[k0]) / (t[kmax] - t[k0]);
      ++presses;
    }
  };
  for (size_t k = 1; k < f.size(); ++k) {
    if (!in && f[k] > kContactForce && f[k - 1] <= kContactForce) {
      in = true;
      k0 = kmax = k;
    } else if (in) {
      if (f[k] > f[kmax]) kmax = k;
      if (f[k] < 0.5 * f[kmax]) {
        close();
        in = false;
      }
    }
  }
  if (in) close();
  return presses ? slope_sum / presses : 0.0;
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

}  // namespace

WallResult run_wall(const model::Device& dev, uint64_t seed, control::TorqueLaw law,
                    double stiffness, double damping, const CrosstalkCalibration& calibration) {
  require_rehab_exos(dev, {"wall"}, "wall");
  const auto& cfg = dev.config;
  const auto& p = dev.params;
  const std::string b = "exercise.wall.";
  const VecT point = to_eigen<VecT>(p.numbers(b + "point_m", 3));
  const VecT normal = to_eigen<VecT>(p.numbers(b + "normal", 3)).normalized();
  // The slide runs along the plane's steepest line (forward-up, back-down): normal to the
  // subject's left-right axis y, which would take the shoulder's abduction J1 to its limit.
  const Eigen::Vector3d ny(normal[0], normal[1], normal[2]);
  const Eigen::Vector3d along = Eigen::Vector3d::UnitY().cross(ny).normalized();
  VecT tangent(3);
  tangent << along[0], along[1], along[2];
  // The experimenter (by seed): hand stiffness, damping, mass around the stated values.
  core::RandomStream rng(seed, core::kStreamExosSubject);
  const double spread = p.non_negative(b + "hand_spread");
  const double kh = p.positive(b + "hand_stiffness_n_per_m") * (1.0 + spread * rng.symmetric());
  const double bh = p.positive(b + "hand_damping_ns_per_m") * (1.0 + spread * rng.symmetric());
  const double mh = p.non_negative(b + "hand_mass_kg");
  const auto slide_force = p.numbers(b + "slide_force_n", 2);
  const auto strike_force = p.numbers(b + "strike_force_n", 2);
  const auto strike_rise = p.numbers(b + "strike_rise_s", 2);
  const double strike_start = p.non_negative(b + "strike_start_m");
  std::vector<TrialPlan> plans(4);
  for (int i = 0; i < 2; ++i) {
    auto& s = plans[i];
    s.name = i == 0 ? "T1" : "T2";
    s.slide = true;
    s.force = slide_force[i];
    s.rise_s = 1.0;
    s.slide_amp = p.positive(b + "slide_amplitude_m");
    s.slide_hz = p.positive(b + "slide_frequency_hz");
    s.duration = 0.5 + s.rise_s + 2.0 / s.slide_hz + s.rise_s + 0.5;
    auto& k = plans[2 + i];
    k.name = i == 0 ? "T3" : "T4";
    k.slide = false;
    k.force = strike_force[i];
    k.rise_s = strike_rise[i];
    k.duration = 0.5 + k.strikes * (k.rise_s + k.hold_s + k.out_s + k.pause_s);
  }

  WallResult res;
  res.law = law;
  res.stiffness = stiffness;
  res.damping = damping;
  res.stable = true;
  const sim::PlantTruth unit = sim::draw_unit(dev, seed);
  model::RobotModel ik_model(cfg);
  const VecJ guess = reference_pose(dev);
  const VecT x_start = point - kOutside * normal;
  const VecJ q_start = task::inverse_kinematics(ik_model, x_start, guess);
  // The law holds no state: one object renders (through the controller's estimate) and scores
  // (at the true handle).
  control::VirtualWall wall(point, normal, stiffness, damping);
  double sum_norm = 0.0, sum_normal = 0.0, sum_angle = 0.0, sum_norm_t = 0.0, sum_normal_t = 0.0;
  int samples = 0, saturated_total = 0;
  for (size_t i = 0; i < plans.size(); ++i) {
    const TrialPlan& plan = plans[i];
    // Depth of the intent at the target force: the hand's compliance plus the wall's.
    const double depth = plan.force / kh + plan.force / stiffness;
    auto depth_of = [&](double t, double& rate) {
      rate = 0.0;
      if (plan.slide) {
        const double t_in = 0.5, t_out = plan.duration - 0.5 - plan.rise_s;
        const double d = -kOutside + (depth + kOutside) * (blend(t, t_in, plan.rise_s) -
                                                           blend(t, t_out, plan.rise_s));
        rate = (depth + kOutside) *
               (blend_rate(t, t_in, plan.rise_s) - blend_rate(t, t_out, plan.rise_s));
        return d;
      }
      const double cycle = plan.rise_s + plan.hold_s + plan.out_s + plan.pause_s;
      const double tc = t - 0.5;
      if (tc < 0.0 || tc >= plan.strikes * cycle) return -strike_start;
      const double u = std::fmod(tc, cycle);
      const double in =
          blend(u, 0.0, plan.rise_s) - blend(u, plan.rise_s + plan.hold_s, plan.out_s);
      rate = (depth + strike_start) * (blend_rate(u, 0.0, plan.rise_s) -
                                       blend_rate(u, plan.rise_s + plan.hold_s, plan.out_s));
      return -strike_start + (depth + strike_start) * in;
    };
    auto slide_of = [&](double t, double& rate) {
      rate = 0.0;
      if (!plan.slide) return 0.0;
      const double t0 = 0.5 + plan.rise_s, t1 = t0 + 2.0 / plan.slide_hz;
      if (t < t0 || t > t1) return 0.0;
      const double w = 2.0 * kPi * plan.slide_hz;
      rate = plan.slide_amp * w * std::cos(w * (t - t0));
      return plan.slide_amp * std::sin(w * (t - t0));
    };
    human::SubjectParams hp;
    hp.stiffness = VecT::Constant(3, kh);
    hp.damping = VecT::Constant(3, bh);
    hp.hand_mass = mh;
    human::EndpointSubject hand(hp, [&](double t, VecT& x, VecT& xd, VecT& f) {
      double dr = 0.0, sr = 0.0;
      const double d = depth_of(t, dr);
      const double s = slide_of(t, sr);
      x = point + d * normal + s * tangent;
      xd = dr * normal + sr * tangent;
      f.setZero(3);
      f[2] = mh * kGravity;  // the person carries their own hand's weight
    });
    sim::SimulatedRobot plant(cfg, unit, seed * 1009 + i);
    plant.add_ee_mass(mh);
    model::RobotModel model(cfg);
    control::JointTorqueController ctl(cfg, model, jtfc_options(dev, law, p.number(b + "alpha")));
    ctl.set_task_force(&wall);
    ctl.set_crosstalk(calibration.networks);
    const auto ex = pose_hold(q_start, x_start, plan.duration);
    runtime::SafetySupervisor safety(cfg);
    task::EpisodeOptions opt;
    opt.velocity_filter_hz = p.positive("controller.velocity_filter_hz");
    WallTrial tr;
    tr.name = plan.name;
    std::vector<double> fd_t, fd_n, f_n, fd_tr_n, err_norm, err_normal, err_angle, err_norm_t,
        err_normal_t, f_mag, f_tan;
    const size_t ticks = static_cast<size_t>(plan.duration / cfg.control_period_s) + 4;
    for (auto* v : {&fd_t, &fd_n, &f_n, &fd_tr_n, &f_mag, &f_tan}) v->reserve(ticks);
    VecT h_truth(3), F(3);
    // The handle's speed into the wall where it meets the plane (each press), and the contact
    // ticks on which a drive's limit cut the controller's command.
    double speed_sum = 0.0, last_depth = -1.0, left_at = -1e9;
    int arrivals = 0, saturated_ticks = 0;
    opt.on_tick = [&](const control::RobotState& s) {
      const auto& truth = plant.truth();
      // What the palm exerts on the handle: the arm's force on the hand minus the hand's own
      // weight and inertia (the hand's mass rides on the handle in the plant).
      F = truth.ee_external_force - mh * (truth.ee_acceleration + cfg.gravity_task());
      const VecT& FD = ctl.desired_force();
      wall.desired_force(truth.ee_position, truth.ee_velocity, h_truth);
      fd_t.push_back(s.t);
      fd_n.push_back(FD.dot(normal));
      f_n.push_back(F.dot(normal));
      fd_tr_n.push_back(h_truth.dot(normal));
      f_mag.push_back(F.norm());
      f_tan.push_back((F - F.dot(normal) * normal).norm());
      // An arrival: the handle meets the plane after at least kApproachS outside it (a bounce
      // off the wall and back is not a new arrival).
      const double depth_now = (truth.ee_position - point).dot(normal);
      if (depth_now < 0.0) {
        if (last_depth >= 0.0) left_at = s.t;
      } else if (last_depth < 0.0 && s.t - left_at >= kApproachS) {
        speed_sum += truth.ee_velocity.dot(normal);
        ++arrivals;
      }
      last_depth = depth_now;
      if (FD.norm() > kContactForce) {
        if (ctl.saturated_joints() > 0) ++saturated_ticks;
        const VecT e = F - FD;
        err_norm.push_back(e.norm());
        err_normal.push_back(std::abs(e.dot(normal)));
        const double c = F.dot(FD) / std::max(F.norm() * FD.norm(), 1e-9);
        err_angle.push_back(std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi);
        const VecT et = F - h_truth;
        err_norm_t.push_back(et.norm());
        err_normal_t.push_back(std::abs(et.dot(normal)));
      }
    };
    const auto ep = task::run_episode(plant, model, ctl, ex, safety, &hand, opt);
    tr.completed = ep.completed;
    if (!ep.completed) tr.stop_reason = ep.trip.describe(cfg);
    tr.contact_samples = static_cast<int>(err_norm.size());
    tr.contact_speed_m_s = arrivals ? speed_sum / arrivals : 0.0;
    tr.saturated_fraction =
        err_norm.empty() ? 0.0 : static_cast<double>(saturated_ticks) / err_norm.size();
    saturated_total += saturated_ticks;
    tr.force_error_norm_n = mean(err_norm);
    tr.normal_error_n = mean(err_normal);
    tr.angle_error_deg = mean(err_angle);
    tr.force_error_norm_truth_n = mean(err_norm_t);
    tr.normal_error_truth_n = mean(err_normal_t);
    // Vibration: the force above 15 Hz while in contact.
    double vib = 0.0, fsum = 0.0;
    int nv = 0;
    if (f_mag.size() > 16) {
      const estimation::ButterworthLowPass lp(4, kVibrationHz, cfg.control_period_s);
      const auto low = estimation::filtfilt(lp, f_n);
      for (size_t k = 0; k < f_n.size(); ++k)
        if (fd_n[k] > kContactForce) {
          vib += (f_n[k] - low[k]) * (f_n[k] - low[k]);
          fsum += f_n[k];
          ++nv;
        }
    }
    tr.vibration_rms_n = nv ? std::sqrt(vib / nv) : 0.0;
    tr.mean_normal_force_n = nv ? fsum / nv : 0.0;
    for (size_t k = 0; k < f_mag.size(); ++k) {
      tr.max_force_n = std::max(tr.max_force_n, f_mag[k]);
      tr.peak_normal_force_n = std::max(tr.peak_normal_force_n, f_n[k]);
    }
    // Peak slope of the rendered normal force over 20 ms.
    const size_t w = static_cast<size_t>(std::lround(0.02 / cfg.control_period_s));
    for (size_t k = w; k < f_n.size(); ++k)
      tr.peak_slope_n_per_s =
          std::max(tr.peak_slope_n_per_s, (f_n[k] - f_n[k - w]) / (fd_t[k] - fd_t[k - w]));
    // Table VIII's "average slope" (sec. V-B: "the average slope of the desired force
    // profiles"), of the rendered and of the desired normal force.
    tr.mean_slope_n_per_s = mean_press_slope(fd_t, f_n);
    tr.desired_mean_slope_n_per_s = mean_press_slope(fd_t, fd_n);
    tr.stable = tr.completed && std::isfinite(tr.force_error_norm_n) &&
                tr.max_force_n < kMaxForce &&
                tr.vibration_rms_n < std::max(kVibrationFloor, 0.1 * tr.mean_normal_force_n);
    // Traces at 200 Hz for the figure.
    const size_t every = std::max<size_t>(1, static_cast<size_t>(0.005 / cfg.control_period_s));
    for (size_t k = 0; k < fd_t.size(); k += every) {
      tr.t.push_back(fd_t[k]);
      tr.desired_n.push_back(fd_n[k]);
      tr.rendered_n.push_back(f_n[k]);
      tr.tangential_n.push_back(f_tan[k]);
    }
    res.stable = res.stable && tr.stable;
    for (size_t k = 0; k < err_norm.size(); ++k) {
      sum_norm += err_norm[k];
      sum_normal += err_normal[k];
      sum_angle += err_angle[k];
      sum_norm_t += err_norm_t[k];
      sum_normal_t += err_normal_t[k];
    }
    samples += static_cast<int>(err_norm.size());
    res.trials.push_back(std::move(tr));
  }
  // The indices over every contact sample of the four trials.
  if (samples > 0) {
    res.force_error_norm_n = sum_norm / samples;
    res.normal_error_n = sum_normal / samples;
    res.angle_error_deg = sum_angle / samples;
    res.force_error_norm_truth_n = sum_norm_t / samples;
    res.normal_error_truth_n = sum_normal_t / samples;
    res.saturated_fraction = static_cast<double>(saturated_total) / samples;
  } else {
    res.stable = false;
  }
  return res;
}

nlohmann::ordered_json wall_json(const WallResult& r) {
  nlohmann::ordered_json j;
  j["controller"] = control::torque_law_name(r.law);
  j["stiffness_n_per_m"] = r.stiffness;
  j["damping_ns_per_m"] = r.damping;
  j["stable"] = r.stable;
  j["force_error_norm_n"] = r.force_error_norm_n;
  j["normal_error_n"] = r.normal_error_n;
  j["angle_error_deg"] = r.angle_error_deg;
  j["force_error_norm_truth_n"] = r.force_error_norm_truth_n;
  j["normal_error_truth_n"] = r.normal_error_truth_n;
  j["saturated_fraction"] = r.saturated_fraction;
  nlohmann::ordered_json trials;
  for (const auto& t : r.trials)
    trials[t.name] = {{"stable", t.stable},
                      {"completed", t.completed},
                      {"force_error_norm_n", t.force_error_norm_n},
                      {"normal_error_n", t.normal_error_n},
                      {"angle_error_deg", t.angle_error_deg},
                      {"force_error_norm_truth_n", t.force_error_norm_truth_n},
                      {"mean_normal_force_n", t.mean_normal_force_n},
                      {"peak_normal_force_n", t.peak_normal_force_n},
                      {"peak_slope_n_per_s", t.peak_slope_n_per_s},
                      {"mean_slope_n_per_s", t.mean_slope_n_per_s},
                      {"desired_mean_slope_n_per_s", t.desired_mean_slope_n_per_s},
                      {"vibration_rms_n", t.vibration_rms_n},
                      {"max_force_n", t.max_force_n},
                      {"contact_samples", t.contact_samples},
                      {"contact_speed_m_s", t.contact_speed_m_s},
                      {"saturated_fraction", t.saturated_fraction},
                      {"stop_reason", t.stop_reason}};
  j["trials"] = trials;
  j["units"] = {{"force", "N"},
                {"angle", "deg"},
                {"slope", "N/s"},
                {"speed", "m/s"},
                {"saturated_fraction", "- (contact ticks)"}};
  return j;
}

void plot_wall(const WallResult& r, const std::string& png, const std::string& work_dir) {
  std::ostringstream d;
  for (const auto& t : r.trials) {
    for (size_t k = 0; k < t.t.size(); ++k)
      d << t.t[k] << " " << t.desired_n[k] << " " << t.rendered_n[k] << " " << t.tangential_n[k]
        << "\n";
    d << "\n\n";
  }
  const std::string dat = work_dir + "/wall.dat";
  io::write_file_atomic(dat, d.str());
  std::ostringstream g;
  g << "set terminal pngcairo size 1200,800 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset multiplot layout 2,2 title 'Virtual wall " << r.stiffness / 1000.0 << " kN/m, "
    << r.damping << " N s/m, " << control::torque_law_name(r.law)
    << " (cf. Fig. 15): desired normal force (dashed), rendered normal (blue), tangential "
       "(magenta)'\nset grid\nset xlabel 't [s]'\nset ylabel 'force [N]'\n";
  for (size_t i = 0; i < r.trials.size(); ++i)
    g << "set title '" << r.trials[i].name << "'\nplot " << io::gp(dat) << " index " << i
      << " using 1:2 with lines dt 2 lw 2 lc rgb '#d62728' title 'desired', '' index " << i
      << " using 1:3 with lines lw 1.2 lc rgb '#1f77b4' title 'rendered', '' index " << i
      << " using 1:4 with lines lw 1 lc rgb '#e377c2' title 'tangential'\n";
  g << "unset multiplot\n";
  io::run_gnuplot(g.str(), work_dir + "/wall.gp");
}

void plot_wall_comparison(const std::vector<WallResult>& results, const std::string& png,
                          const std::string& work_dir) {
  std::vector<double> walls;
  for (const auto& r : results)
    if (std::find(walls.begin(), walls.end(), r.stiffness) == walls.end())
      walls.push_back(r.stiffness);
  std::sort(walls.begin(), walls.end());
  const control::TorqueLaw laws[] = {control::TorqueLaw::kJtfc1, control::TorqueLaw::kJtfc2,
                                     control::TorqueLaw::kJtfc3};
  // Rows: walls; per controller three columns (norm, normal, angle); NaN where not run.
  std::ostringstream d;
  for (double k : walls) {
    d << "\"" << k / 1000.0 << " kN/m\"";  // gnuplot quotes a column with a space in ""
    for (auto law : laws) {
      const WallResult* found = nullptr;
      for (const auto& r : results)
        if (r.stiffness == k && r.law == law) found = &r;
      if (found)
        d << " " << found->force_error_norm_n << " " << found->normal_error_n << " "
          << found->angle_error_deg;
      else
        d << " NaN NaN NaN";
    }
    d << "\n";
  }
  const std::string dat = work_dir + "/wall_comparison.dat";
  io::write_file_atomic(dat, d.str());
  std::ostringstream g;
  g << "set terminal pngcairo size 1350,460 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset multiplot layout 1,3 title 'Virtual wall: rendering indices by controller and "
       "stiffness (cf. Fig. 16)'\nset grid ytics\nset style data histogram\nset style histogram "
       "clustered gap 1\nset style fill solid 0.7 border -1\nset key top left\nset yrange "
       "[0:*]\nset offsets 0, 0, graph 0.12, 0\n";
  const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c"};
  const char* titles[] = {"mean |F - F^D| [N]", "mean normal-component error [N]",
                          "mean angle between F and F^D [deg]"};
  const double paper[] = {10.0, 5.0, -1.0};
  for (int m = 0; m < 3; ++m) {
    // The paper's level as a dashed line, named in the title (a label would sit on the bars);
    // a double-quoted gnuplot string, so that \n breaks the line.
    g << "set title \"" << titles[m];
    if (paper[m] > 0)
      g << "\\n(dashed: the paper's JTFC1, about " << paper[m]
        << " N)\"\nset arrow 1 from graph 0, "
        << "first " << paper[m] << " to graph 1, first " << paper[m]
        << " nohead dt 2 lc rgb 'black'\n";
    else
      g << "\"\nunset arrow 1\n";
    g << "plot ";
    for (int l = 0; l < 3; ++l)
      g << (l ? ", ''" : io::gp(dat)) << " using " << 2 + 3 * l + m << ":xtic(1) lc rgb '"
        << colours[l] << "' title '" << control::torque_law_name(laws[l]) << "'";
    g << "\n";
  }
  g << "unset multiplot\n";
  io::run_gnuplot(g.str(), work_dir + "/wall_comparison.gp");
}

}  // namespace rehab::experiments
