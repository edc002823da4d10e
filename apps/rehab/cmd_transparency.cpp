// `rehab transparency`: zero-torque following of a circle by simulated people (Rehab-Exos
// sec. V-A2, Table VI-VII, Fig. 12-14).
#include <functional>
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/rehab_exos/transparency.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {
namespace {

/// `--controller all` as text: the three side by side, then the paired t-tests.
void print_comparison(const std::vector<experiments::TransparencyResult>& runs,
                      const std::string& speed, const std::string& contact) {
  std::cout << std::fixed << std::setprecision(3) << speed << ", " << contact << " contact, "
            << runs[0].subjects.size()
            << " subjects\nmean |tau_h| [N m]   J1     J2     J3     J4    e.e. force [N]  "
               "smoothness [m/s^3]\n";
  for (const auto& r : runs) {
    std::cout << "  " << control::torque_law_name(r.options.law) << "         ";
    for (double v : r.mean_torque_nm) std::cout << std::setw(7) << v;
    std::cout << std::setw(12) << r.ee_force_mean_n << std::setw(14) << r.smoothness << "\n";
  }
  if (runs[0].subjects.size() < 2) {
    std::cout << "(paired t-tests need 2 or more subjects)\n";
    return;
  }
  std::cout << "paired t-tests across the people (mean |tau_h|, a - b):\n";
  const char* names[] = {"J1", "J2", "J3", "J4"};
  for (const auto& t : experiments::transparency_t_tests(runs)) {
    std::cout << "  " << names[t.joint % 4] << "  " << t.a << " - " << t.b << " = " << std::setw(7)
              << t.test.mean_difference << " N m   t(" << t.test.dof << ") = " << std::setw(8)
              << t.test.t << "   p ";
    if (t.test.p_value < 1e-4)
      std::cout << "< 1e-4\n";
    else
      std::cout << "= " << std::setprecision(4) << t.test.p_value << std::setprecision(3) << "\n";
  }
}

}  // namespace

void register_transparency(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "transparency",
      "Transparency of a joint torque controller (Rehab-Exos sec. V-A2): 10 simulated people "
      "strapped to the arm drive the handle around a 0.3 m circle in the coronal plane, 10 "
      "times, at 45 deg/s (slow) or 90 deg/s (fast), while the controller keeps the "
      "interaction torque at zero. JSON: mean_torque_nm and mean_peak_torque_nm per joint "
      "(J1-J4) [N m], ee_force_mean_n [N], smoothness (mean handle jerk [m/s^3]). With "
      "--controller all the three run on the same people and unit, with paired t-tests "
      "across the people of each joint's mean torque (sec. V-A2)");
  auto o = std::make_shared<CommonOptions>();
  o->device = "rehab-exos";
  add_common(sub, *o);
  auto controller = std::make_shared<std::string>("jtfc1");
  auto speed = std::make_shared<std::string>("slow");
  auto contact = std::make_shared<std::string>("multi");
  sub->add_option("--controller", *controller,
                  "jtfc1, jtfc2, jtfc3, or all (the three, compared; JSON: controllers, t_tests)")
      ->check(CLI::IsMember({"jtfc1", "jtfc2", "jtfc3", "all"}));
  sub->add_option("--speed", *speed, "slow (45 deg/s) or fast (90 deg/s)")
      ->check(CLI::IsMember({"slow", "fast"}));
  sub->add_option("--contact", *contact,
                  "multi (strapped at arm, forearm and handle; Table VI) or single (the handle)")
      ->check(CLI::IsMember({"multi", "single"}));
  auto subjects = std::make_shared<std::optional<uint64_t>>();
  auto reps = std::make_shared<std::optional<uint64_t>>();
  add_whole(sub, "--subjects", *subjects, "number of simulated people, 1 to 50 (default 10)", 1,
            50);
  add_whole(sub, "--repetitions", *reps, "circles per person, 1 to 50 (default 10)", 1, 50);
  add_crosstalk_calibration(sub, *o);
  sub->callback([o, controller, speed, contact, subjects, reps] {
    const auto dev = load(*o);
    const auto out = open_output(*o);
    experiments::TransparencyOptions to;
    to.fast = *speed == "fast";
    to.multi_contact = *contact == "multi";
    if (*subjects) to.subjects = static_cast<int>(**subjects);
    if (*reps) to.repetitions = static_cast<int>(**reps);
    const auto cal = crosstalk_calibration(*o, dev, out.get());
    // The folder and the JSON alike for one controller or the three; true: JSON printed.
    auto finish = [&](const nlohmann::ordered_json& j, const std::function<void()>& plot) {
      note_result(j);
      if (out) {
        plot();
        write_metadata(out.get(), *o, dev, "transparency", j);
        out->commit();
      }
      if (o->json) print_json(j);
      return o->json;
    };
    if (*controller == "all") {
      std::vector<experiments::TransparencyResult> runs;
      for (auto law :
           {control::TorqueLaw::kJtfc1, control::TorqueLaw::kJtfc2, control::TorqueLaw::kJtfc3}) {
        to.law = law;
        runs.push_back(experiments::run_transparency(dev, o->seed, to, cal));
      }
      if (!finish(experiments::transparency_comparison_json(runs), [&] {
            experiments::plot_transparency_comparison(
                runs, out->path("transparency_comparison.png"), out->dir());
          }))
        print_comparison(runs, *speed, *contact);
      return;
    }
    to.law = control::torque_law_from_name(*controller, "--controller");
    const auto r = experiments::run_transparency(dev, o->seed, to, cal);
    if (finish(experiments::transparency_json(r), [&] {
          experiments::plot_transparency(r, out->path("transparency.png"), out->dir());
        }))
      return;
    std::cout << std::fixed << std::setprecision(2) << *controller << ", " << *speed << ", "
              << *contact << " contact, " << r.subjects.size() << " subjects\n"
              << "                 J1     J2     J3     J4\nmean [N m]    ";
    for (double v : r.mean_torque_nm) std::cout << std::setw(7) << v;
    std::cout << "\nmean peak     ";
    for (double v : r.mean_peak_torque_nm) std::cout << std::setw(7) << v;
    std::cout << "\nend-effector force " << r.ee_force_mean_n << " N, smoothness " << r.smoothness
              << " m/s^3\n";
  });
}

}  // namespace rehab::cli
