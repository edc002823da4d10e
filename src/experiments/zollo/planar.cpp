#include "rehab/experiments/zollo/planar.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "rehab/control/impedance.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/json.hpp"
#include "rehab/io/output.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/runtime/udp_transport.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/exercise.hpp"

namespace fs = std::filesystem;

namespace rehab::experiments {

std::vector<EllipsePoint> ellipses_at_clock_points(const model::Device& dev) {
  const auto& cfg = dev.config;
  model::RobotModel nominal(cfg, 1.0);
  const int m = nominal.task_dims();
  task::ClockExercise clock(task::ClockParams::from_params(dev.params, m));
  std::vector<EllipsePoint> out;
  const auto pts = clock.points();
  VecJ q = VecJ::Zero(cfg.dofs);
  for (size_t i = 0; i < pts.size(); ++i) {
    q = task::inverse_kinematics(nominal, pts[i], q);
    nominal.update(q, VecJ::Zero(cfg.dofs));
    out.push_back({"P" + std::to_string(i + 1), pts[i],
                   model::analyze_ellipses(nominal.jacobian(), nominal.mass_matrix(),
                                           cfg.peak_joint_effort())});
  }
  return out;
}

nlohmann::ordered_json ellipses_json(const std::vector<EllipsePoint>& pts) {
  nlohmann::ordered_json arr = nlohmann::ordered_json::array();
  for (const auto& p : pts) {
    arr.push_back(
        {{"name", p.name},
         {"x", p.x[0]},
         {"y", p.x[1]},
         {"inertia_norm_kg", p.e.inertia_norm},
         {"inertia_condition", p.e.inertia_condition},
         {"inertia_axes_kg",
          {p.e.lambda.eigenvalues().real().minCoeff(), p.e.lambda.eigenvalues().real().maxCoeff()}},
         {"accel_norm_s2", p.e.accel_norm},
         {"accel_condition", p.e.accel_condition},
         {"max_accel_mps2", p.e.max_accel},
         {"isotropic_accel_mps2", p.e.isotropic_accel}});
  }
  return {{"points", arr}};
}

void plot_ellipses(const std::vector<EllipsePoint>& pts, const std::string& png,
                   const std::string& work_dir) {
  // Ellipses drawn as parametric curves: x = c + sum_i len_i dir_i cos/sin, scaled to fit.
  double max_in = 0, max_acc = 0;
  for (const auto& p : pts) {
    max_in = std::max(max_in, p.e.inertia_axis_length.maxCoeff());
    max_acc = std::max(max_acc, p.e.accel_axis_length.maxCoeff());
  }
  const double spacing = 0.04;  // drawn radius of the largest ellipse [m]
  std::ostringstream data_in, data_acc;
  for (const auto& p : pts) {
    for (int k = 0; k <= 72; ++k) {
      const double a = 2 * kPi * k / 72;
      const VecT ui = p.e.inertia_axis_dir.col(0) * p.e.inertia_axis_length[0] * std::cos(a) +
                      p.e.inertia_axis_dir.col(1) * p.e.inertia_axis_length[1] * std::sin(a);
      const VecT ua = p.e.accel_axis_dir.col(0) * p.e.accel_axis_length[0] * std::cos(a) +
                      p.e.accel_axis_dir.col(1) * p.e.accel_axis_length[1] * std::sin(a);
      data_in << p.x[0] + spacing * ui[0] / max_in << " " << p.x[1] + spacing * ui[1] / max_in
              << "\n";
      data_acc << p.x[0] + spacing * ua[0] / max_acc << " " << p.x[1] + spacing * ua[1] / max_acc
               << "\n";
    }
    data_in << "\n";
    data_acc << "\n";
  }
  const std::string din = work_dir + "/ellipses_inertia.dat";
  const std::string dacc = work_dir + "/ellipses_accel.dat";
  io::write_file_atomic(din, data_in.str());
  io::write_file_atomic(dacc, data_acc.str());
  std::ostringstream labels;
  for (const auto& p : pts)
    labels << "set label '" << p.name << "' at " << p.x[0] + 0.012 << "," << p.x[1] + 0.045
           << " font ',9'\n";
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,520 font 'Sans,10'\n"
    << "set output " << io::gp(png) << "\n"
    << "set multiplot layout 1,2\n"
    << "set size ratio -1\nset grid\nset xlabel 'x [m]'\nset ylabel 'y [m]'\n"
    << labels.str()
    << "set title sprintf('Inertia ellipses u^T {/Symbol L} u (||{/Symbol L}|| = %.3f kg, k = "
       "%.4f)', "
    << pts[0].e.inertia_norm << ", " << pts[0].e.inertia_condition << ")\n"
    << "plot " << io::gp(din) << " with lines lw 2 lc rgb '#1f77b4' notitle\n"
    << "set title sprintf('Acceleration ellipses (||E_v|| = %.4f s^2, k = %.4f)', "
    << pts[0].e.accel_norm << ", " << pts[0].e.accel_condition << ")\n"
    << "plot " << io::gp(dacc) << " with lines lw 2 lc rgb '#d62728' notitle\n"
    << "unset multiplot\n";
  io::run_gnuplot(s.str(), work_dir + "/ellipses.gp");
}

ClockRun run_clock(const model::Device& dev, uint64_t seed, const model::FrictionModel* friction,
                   const std::string& robot) {
  const auto& cfg = dev.config;
  model::RobotModel model(cfg);  // the controller's model (model.mass_scale)
  model::RobotModel log_model(cfg);
  const int m = model.task_dims();
  const auto gains = control::TaskGains::from_params(dev.params, m);
  control::NoForce no_force(m);
  control::ImpedanceController controller(model, gains, friction ? *friction : cfg.model_friction,
                                          no_force);
  task::ClockExercise clock(task::ClockParams::from_params(dev.params, m));
  runtime::SafetySupervisor safety(cfg);
  task::EpisodeOptions opt;
  opt.velocity_filter_hz = dev.params.positive("controller.velocity_filter_hz");
  ClockRun run;
  if (robot.empty()) {
    sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, seed), seed);
    run.episode = task::run_episode(plant, log_model, controller, clock, safety, nullptr, opt);
  } else {
    runtime::UdpRobot io(cfg, robot);
    io.attach_supervisor(&safety);  // a transport fault trips it, with its cause
    run.episode = task::run_episode(io, &io, cfg, log_model, controller, clock, safety, opt);
    io.bye();
    run.robot = robot;
    run.frames = io.frames();
    run.frames_lost = io.frames_lost();
    run.stale_reads = io.stale_reads();
    run.robot_device = io.unit_identity().device;
    run.robot_unit = io.unit_identity().unit;
  }
  run.segments = clock.segments();
  run.report = metrics::tracking_errors(run.episode.log, run.episode.col_t, run.episode.col_err,
                                        run.segments);
  run.outward = metrics::tracking_errors(run.episode.log, run.episode.col_t, run.episode.col_err,
                                         clock.outward_segments());
  run.friction_adapted = gains.friction_adaptation.enabled;
  run.friction_start = friction ? *friction : cfg.model_friction;
  run.friction_end = controller.friction_levels();
  return run;
}

nlohmann::ordered_json clock_json(const ClockRun& run) {
  nlohmann::ordered_json targets = nlohmann::ordered_json::array();
  for (const auto& s : run.report.segments)
    targets.push_back({{"name", s.name}, {"mean_error_m", s.mean}, {"max_error_m", s.max}});
  nlohmann::ordered_json outward = nlohmann::ordered_json::array();
  for (const auto& s : run.outward.segments)
    outward.push_back({{"name", s.name}, {"mean_error_m", s.mean}, {"max_error_m", s.max}});
  nlohmann::ordered_json j = {
      {"targets", targets},
      {"mean_error_m", run.report.mean},
      {"max_error_m", run.report.max},
      {"outward", {{"targets", outward}, {"mean_error_m", run.outward.mean}}},
      {"completed", run.episode.completed}};
  if (!run.robot.empty())
    j["transport"] = {{"robot", run.robot},
                      {"frames", run.frames},
                      {"frames_lost", run.frames_lost},
                      {"stale_reads", run.stale_reads}};
  if (run.friction_adapted) {
    auto levels = [](const model::FrictionModel& f) {
      return nlohmann::ordered_json{{"coulomb_pos_n", core::to_json_list(f.coulomb_pos)},
                                    {"coulomb_neg_n", core::to_json_list(f.coulomb_neg)},
                                    {"viscous_pos_ns_per_m", core::to_json_list(f.viscous_pos)},
                                    {"viscous_neg_ns_per_m", core::to_json_list(f.viscous_neg)}};
    };
    j["friction_adaptation"] = {{"start", levels(run.friction_start)},
                                {"end", levels(run.friction_end)}};
  }
  return j;
}

std::vector<std::string> drifted_friction_overrides() {
  // Device file: Coulomb 2.02 / 2.43 N, viscous 3.42 / 4.59 N s/m.
  return {"plant.friction.coulomb=[2.626,3.159]", "plant.friction.viscous=[2.394,3.213]"};
}

void plot_clock(const ClockRun& run, const model::Device& dev, const std::string& png,
                const std::string& work_dir, const std::string& title) {
  const std::string csv = work_dir + "/clock_plot.csv";
  io::write_csv(run.episode.log, csv);
  const auto& log = run.episode.log;
  const auto& cfg = dev.config;
  auto col = [&](const std::string& name) {
    const int c = log.find(name);
    if (c < 0) throw RunFailure("plot: no column " + name);
    return c + 1;  // gnuplot columns are 1-based
  };
  const std::string j0 = cfg.joint_names[0], j1 = cfg.joint_names[1];
  // Force from measured current through the datasheet: F = Kt I / R (Zollo eq. 9).
  const double k0 = cfg.torque_constant[0] * cfg.transmission_ratio[0];
  const double k1 = cfg.torque_constant[1] * cfg.transmission_ratio[1];
  std::ostringstream s;
  s << "set terminal pngcairo size 1200,900 font 'Sans,10'\n"
    << "set output " << io::gp(png) << "\n"
    << "set datafile separator ','\nset key autotitle columnhead\nset grid\n"
    << "set multiplot layout 2,2 title " << io::gp(title) << "\n"
    << "set title 'Desired and actual path'\nset size ratio -1\nset xlabel 'x [m]'\n"
    << "set ylabel 'y [m]'\n"
    << "plot " << io::gp(csv) << " using " << col("x_des_x") << ":" << col("x_des_y")
    << " with lines lw 1 lc rgb '#888888' title 'desired', '' using " << col("x_x") << ":"
    << col("x_y") << " with lines lw 1.5 lc rgb '#1f77b4' title 'actual'\n"
    << "set size noratio\nset title 'Position error norm'\nset xlabel 't [s]'\n"
    << "set ylabel '|x_d - x| [m]'\n"
    << "plot '' using 1:" << col("error_norm") << " with lines lc rgb '#d62728' notitle\n"
    << "set title 'Measured motor currents'\nset ylabel 'I [A]'\n"
    << "plot '' using 1:" << col("i_meas_" + j0) << " with lines title '" << j0
    << "', '' using 1:" << col("i_meas_" + j1) << " with lines title " << io::gp(j1) << "\n"
    << "set title 'Force from currents (K_t I / R)'\nset ylabel 'F [N]'\n"
    << "plot '' using 1:($" << col("i_meas_" + j0) << "*" << k0 << ") with lines title '" << j0
    << "', '' using 1:($" << col("i_meas_" + j1) << "*" << k1 << ") with lines title '" << j1
    << "'\n"
    << "unset multiplot\n";
  io::run_gnuplot(s.str(), work_dir + "/clock.gp");
  fs::remove(csv);
}

}  // namespace rehab::experiments
