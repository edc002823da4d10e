// Transparency (Rehab-Exos sec. V-A2, Table VI-VII, Fig. 13): the desired interaction torque is
// zero and simulated people drive the arm around a circle of 0.3 m diameter in the coronal
// plane at chest height, at 45 deg/s (slow) or 90 deg/s (fast), 10 repetitions each.
// The people (by seed, 10 of them): the circle's centre moves with their size (+-3 cm up and
// forward), their arm's joint impedance varies +-30 %. They are strapped to the arm (multi-
// contact: arm, forearm and handle, the paper's Table VI test): their muscles give the joint
// torques tau_h = K (q_int - q) + B (q_int' - q') around the posture q_int(t) that puts the hand
// on the target (inverse kinematics of J1, J2, J4 with the humeral rotation J3 at its
// reference); with --contact single they hold the handle only (a hand impedance around the
// target). The person's own arm dynamics are the person's: tau_h is what passes between person
// and exoskeleton, the pHRI torque the paper reads.
// Scored over the 10 repetitions (the 1 s start excluded):
//   mean_torque_nm       mean |tau_h_j| per joint (J1..J4), mean over the subjects
//   mean_peak_torque_nm  mean over repetitions of max |tau_h_j|, mean over the subjects
//   ee_force_mean_n      mean |F| at the handle: the hand's force (single contact), or the
//                        least-squares handle force of tau_h, (J^T)^+ tau_h (multi-contact)
//   smoothness           mean |x'''| of the handle [m/s^3], the jerk metric (Jarrasse et al.
//                        2010, eq. 3: the average rate of change of acceleration), from the true
//                        handle path low-passed at 10 Hz (zero phase)
// The controller is the chosen JTFC with alpha of controller.jtfc.alpha and the unit's crosstalk
// calibration (obtain_crosstalk: the power-on identification or a record of it).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/control/joint_torque.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/identification/statistics.hpp"
#include "rehab/model/device.hpp"

namespace rehab::experiments {

struct TransparencyOptions {
  control::TorqueLaw law = control::TorqueLaw::kJtfc1;
  bool fast = false;
  bool multi_contact = true;
  int subjects = 10;
  int repetitions = 10;
};

struct TransparencySubject {
  std::vector<double> mean_torque_nm, mean_peak_torque_nm;  ///< per joint
  double ee_force_mean_n = 0.0, smoothness = 0.0;
  bool completed = false;
  std::string stop_reason;
};

struct TransparencyResult {
  TransparencyOptions options;
  std::vector<TransparencySubject> subjects;
  std::vector<double> mean_torque_nm, mean_peak_torque_nm;  ///< mean over subjects, per joint
  double ee_force_mean_n = 0.0, smoothness = 0.0;
  // A representative trace (subject 1): time, handle y and z, target y and z, |tau_h| per joint.
  std::vector<double> t, y, z, ty, tz;
  std::vector<std::vector<double>> torque;
};

/// Table VI: JTFC1's mean and mean peak |tau_h| per joint (J1..J4) [N m], slow or fast.
std::vector<double> table_vi_mean_torque_nm(bool fast);
std::vector<double> table_vi_mean_peak_torque_nm(bool fast);

TransparencyResult run_transparency(const model::Device& dev, uint64_t seed,
                                    const TransparencyOptions& o,
                                    const CrosstalkCalibration& calibration);

/// The dynamics-compensation test (sec. V-A1, Fig. 10): one person (by seed) strapped to the arm
/// moves J1, J2 and J4 in sines of 0.2 rad range at 0.5 Hz about the reference pose
/// (exercise.sine_test.*), JTFC1 at zero desired torque, once with `alpha` and once with
/// alpha = 0; the person's mean |tau_h| per joint over the last `cycles` periods of each.
struct SineTestResult {
  double alpha = 0.0;
  std::vector<double> mean_torque_nm, mean_torque_alpha0_nm;  ///< J1..J4
  std::vector<double> mean_peak_torque_nm, mean_peak_torque_alpha0_nm;
  bool completed = false;
  // Fig. 10: J2's position, estimated acceleration and the person's torque, both runs.
  std::vector<double> t, q2, qdd2, tau2, q2_0, qdd2_0, tau2_0;
};
SineTestResult run_sine_test(const model::Device& dev, uint64_t seed, double alpha,
                             const CrosstalkCalibration& calibration);
nlohmann::ordered_json sine_test_json(const SineTestResult& r);
void plot_sine_test(const SineTestResult& r, const std::string& png, const std::string& work_dir);
nlohmann::ordered_json transparency_json(const TransparencyResult& r);

/// Sec. V-A2's statistics: paired t-tests across the subjects (the same simulated people, by
/// seed, under each controller) of each joint's mean |tau_h|, for every pair of the runs given
/// (the paper tests JTFC1 against JTFC2 and against JTFC3). The paper removed outliers first
/// (Thompson tau); the simulated people have none to remove, so all are kept.
struct TransparencyTTest {
  std::string a, b;  ///< controller names: the difference is a - b
  int joint = 0;     ///< 0-based (J1 = 0)
  identification::PairedTTest test;
};
std::vector<TransparencyTTest> transparency_t_tests(const std::vector<TransparencyResult>& runs);
/// The runs (one speed, several controllers) side by side with their t-tests.
nlohmann::ordered_json transparency_comparison_json(const std::vector<TransparencyResult>& runs);
/// Fig. 13: mean and mean peak |tau_h| per joint for each controller (bars: mean over subjects,
/// whiskers: their standard deviation), the paper's JTFC1 values (Table VI) beside them.
void plot_transparency_comparison(const std::vector<TransparencyResult>& runs,
                                  const std::string& png, const std::string& work_dir);
/// Fig. 12: the first person's handle path in the coronal plane under each controller, against
/// the target circle.
void plot_transparency_paths(const std::vector<TransparencyResult>& runs, const std::string& png,
                             const std::string& work_dir);
/// Fig. 12 and 14: the handle's path against the circle, and the joint torques over time.
void plot_transparency(const TransparencyResult& r, const std::string& png,
                       const std::string& work_dir);

}  // namespace rehab::experiments
