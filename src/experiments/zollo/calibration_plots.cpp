// Figures of the calibration and the constrained task: Zollo 2011 Fig. 7, 8 and 10 (gnuplot).
#include <filesystem>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/io/output.hpp"

namespace fs = std::filesystem;

namespace rehab::experiments {

void plot_force_current(const CalibrationRecord& rec, const std::string& fig7_png,
                        const std::string& fig8_png, const std::string& work_dir) {
  if (!rec.has_force_current) throw RunFailure("plot: the record has no force-current relation");
  const auto& fc = rec.force_current;
  const auto& m = fc.model;
  const int n = static_cast<int>(m.slope_pos.size());
  auto name = [&](int j, int dir) {
    return (j < static_cast<int>(rec.joint_names.size()) ? rec.joint_names[j] : "j") +
           (dir > 0 ? "+" : "-");
  };
  // Fig. 7: one panel per line, points (mean over the moves of one load) and the fitted line.
  std::ostringstream s7;
  s7 << "set terminal pngcairo size 1100,900 font 'Sans,10'\nset output " << io::gp(fig7_png)
     << "\n"
     << "set multiplot layout 2,2 title 'Force/current regressions (Zollo Fig. 7), " << fc.moves
     << " moves'\nset grid\nset xlabel 'corrected current I_c [A]'\nset ylabel 'F/T force [N]'\n";
  for (int j = 0; j < n; ++j)
    for (int dir : {1, -1}) {
      const std::string dat =
          work_dir + "/fig7_" + std::to_string(j) + (dir > 0 ? "p" : "n") + ".dat";
      std::ostringstream d;
      for (const auto& p : fc.points)
        if (p.joint == j && p.direction == dir) d << p.current_a << " " << p.force_n << "\n";
      io::write_file_atomic(dat, d.str());
      const double sl = dir > 0 ? m.slope_pos[j] : m.slope_neg[j];
      const double ic = dir > 0 ? m.intercept_pos[j] : m.intercept_neg[j];
      const double r = dir > 0 ? fc.r_pos[j] : fc.r_neg[j];
      s7 << "set title sprintf('" << name(j, dir) << ": h = %.2f I %+.2f,  R = %.4f', " << sl
         << ", " << ic << ", " << r << ")\n"
         << "plot " << io::gp(dat) << " using 1:2 with points pt 7 ps 1.2 lc rgb '#1f77b4' title "
         << "'mean of moves per load', " << sl << "*x+(" << ic
         << ") with lines lw 2 lc rgb '#d62728' title 'fit'\n";
    }
  s7 << "unset multiplot\n";
  io::run_gnuplot(s7.str(), work_dir + "/fig7.gp");

  // Fig. 8: mean |F/T - h(I)| against the hanging mass, one line per direction.
  std::ostringstream s8;
  s8 << "set terminal pngcairo size 900,600 font 'Sans,10'\nset output " << io::gp(fig8_png) << "\n"
     << "set grid\nset xlabel 'hanging mass [kg]'\nset ylabel 'mean |F_{F/T} - h(I)| [N]'\n"
     << "set title sprintf('Force estimate error per direction (Zollo Fig. 8); overall %.3f N', "
     << fc.mean_abs_error_n << ")\nset key top left\nplot ";
  bool first = true;
  for (int j = 0; j < n; ++j)
    for (int dir : {1, -1}) {
      const std::string dat =
          work_dir + "/fig8_" + std::to_string(j) + (dir > 0 ? "p" : "n") + ".dat";
      std::ostringstream d;
      for (const auto& e : fc.errors)
        if (e.joint == j && e.direction == dir) d << e.mass_kg << " " << e.vs_sensor_n << "\n";
      io::write_file_atomic(dat, d.str());
      s8 << (first ? "" : ", ") << "" << io::gp(dat) << " using 1:2 with linespoints lw 2 title '"
         << name(j, dir) << "'";
      first = false;
    }
  s8 << ", 1.37 with lines dt 2 lc rgb '#888888' title 'paper worst 1.37 N'\n";
  io::run_gnuplot(s8.str(), work_dir + "/fig8.gp");
}

void plot_constrained(const ConstrainedResult& r, const model::Device& dev, const std::string& png,
                      const std::string& work_dir) {
  const auto& log = r.episode.log;
  const auto& cfg = dev.config;
  const std::string dat = work_dir + "/constrained_plot.dat";
  auto col = [&](const std::string& nm) {
    const int c = log.find(nm);
    if (c < 0) throw RunFailure("plot: no column " + nm);
    return c;
  };
  std::ostringstream d;
  const int cxd = col("x_des_x"), cyd = col("x_des_y"), cx = col("x_x"), cy = col("x_y");
  const int ce = r.episode.col_err;
  const int ci0 = col("i_meas_" + cfg.joint_names[0]), ci1 = col("i_meas_" + cfg.joint_names[1]);
  for (size_t k = 0; k < log.rows(); ++k) {
    const double hx = k < r.h_est.size() ? r.h_est[k][0] : 0.0;
    const double hy = k < r.h_est.size() ? r.h_est[k][1] : 0.0;
    const double fy = k < r.f_string.size() ? r.f_string[k][1] : 0.0;
    d << log.at(k, r.episode.col_t) << " " << log.at(k, cxd) << " " << log.at(k, cyd) << " "
      << log.at(k, cx) << " " << log.at(k, cy) << " " << log.at(k, ce) << " " << log.at(k, ci0)
      << " " << log.at(k, ci1) << " " << hx << " " << hy << " " << fy << "\n";
  }
  io::write_file_atomic(dat, d.str());
  std::ostringstream s;
  s << "set terminal pngcairo size 1200,900 font 'Sans,10'\nset output " << io::gp(png) << "\n"
    << "set grid\nset multiplot layout 2,2 title sprintf('Constrained task (Zollo Fig. 10): "
    << "%.1f kg, K_P = %.0f, K_D = %.0f', " << r.mass_kg << ", " << r.kp << ", " << r.kd << ")\n"
    << "set title 'Desired and actual path'\nset size ratio -1\nset xlabel 'x [m]'\n"
    << "set ylabel 'y [m]'\nplot " << io::gp(dat) << " using 2:3 with lines lc rgb '#888888' title "
    << "'desired', '' using 4:5 with lines lw 1.5 lc rgb '#1f77b4' title 'actual'\n"
    << "set size noratio\nset title 'Position error norm'\nset xlabel 't [s]'\n"
    << "set ylabel '|x_d - x| [m]'\nplot '' using 1:6 with lines lc rgb '#d62728' notitle\n"
    << "set title 'Measured motor currents'\nset ylabel 'I [A]'\nplot '' using 1:7 with lines "
    << "title '" << cfg.joint_names[0] << "', '' using 1:8 with lines title '" << cfg.joint_names[1]
    << "'\n"
    << "set title 'Force: current-based h(I) and true string force'\nset ylabel 'F [N]'\n"
    << "plot '' using 1:9 with lines title 'h_x(I)', '' using 1:10 with lines lw 1.5 title "
    << "'h_y(I)', '' using 1:11 with lines dt 2 lc rgb 'black' title 'true F_y'\n"
    << "unset multiplot\n";
  io::run_gnuplot(s.str(), work_dir + "/constrained.gp");
  fs::remove(dat);
}

}  // namespace rehab::experiments
