// The torque sensors' crosstalk compensation (Rehab-Exos sec. II-B): the arm visits a fixed set
// of static poses spread over the workspace (a Halton sequence: the same poses for every unit),
// held by a stiff motor-side PD; at each, after it settles, the readings are averaged and the
// residual delta_j = G^_j(q^) - r_j (the model's gravity torque minus the reading) is the
// target of one network per joint (identification/crosstalk_network.hpp: inputs q^_1..q^_4 and
// G^_j, 7 sigmoid units), trained on 70 %, validated on 20 %, tested on 10 % of the poses.
// What the residual holds: the reading's crosstalk from the bearings' non-axial moment, its
// mounting error and offset, and the gravity model's own error (the paper's network learns the
// same mixture). Scored on the held-out test poses: the RMS of delta before and after the
// network, and the regression R of the network on them (the paper: R = 0.99).
// The plant's truth is not used: the residual is what a real calibration could measure.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rehab/identification/crosstalk_network.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/model/device.hpp"

namespace rehab::experiments {

struct CrosstalkJoint {
  std::string name;
  int joint = 0;
  identification::TrainingReport report;
};

struct CrosstalkCalibration {
  std::string device;  ///< the device it was made on
  uint64_t seed = 0;   ///< the unit (seed) it was made on
  /// The unit it was made on; empty for a record older than the unit field (format -1).
  std::optional<io::CalibrationUnit> unit;
  std::vector<std::string> joint_names;  ///< the device's, in order
  std::string source;  ///< the record file it was read from; empty: identified in this run
  int poses = 0;
  std::vector<CrosstalkJoint> joints;  ///< the joints with a compensated sensor (J1, J2, J4)
  /// One network per joint (empty where none was trained), for JointTorqueController.
  std::vector<std::optional<identification::CrosstalkNetwork>> networks;
  double r_test = 0.0;                  ///< the smallest test R over the joints
  double residual_rms_before_nm = 0.0;  ///< test poses, all compensated joints
  double residual_rms_after_nm = 0.0;
  // The poses and their residuals (for the figure): per joint, test-set target and prediction.
  std::vector<std::vector<double>> test_target, test_prediction;
};

/// Visits the poses on the unit `seed` draws and trains the networks (deterministic).
CrosstalkCalibration identify_crosstalk(const model::Device& dev, uint64_t seed);
nlohmann::ordered_json crosstalk_json(const CrosstalkCalibration& c);
/// The calibration record (format rehab-crosstalk-calibration-2; -1 records, which name neither
/// the unit nor the joints, stay readable): the unit, the joints, the scores and each
/// joint's network (weights and standardization). The test poses' points of the figure are not
/// kept. Written atomically.
void write_crosstalk_calibration(const CrosstalkCalibration& c, const std::string& path);
/// Reads a record written by write_crosstalk_calibration (`rehab identify crosstalk --out`) for
/// `dev`; a wrong format, device, joint_names, network size, non-finite weight, score out of
/// range or a key the format does not have is a ConfigError (file, key).
CrosstalkCalibration read_crosstalk_calibration(const std::string& path, const model::Device& dev);
/// The record at `path`, or without one (empty), the power-on calibration of the unit `seed`.
CrosstalkCalibration obtain_crosstalk(const model::Device& dev, uint64_t seed,
                                      const std::string& path);

/// Network output against target on the test poses, per joint.
void plot_crosstalk(const CrosstalkCalibration& c, const std::string& png,
                    const std::string& work_dir);

}  // namespace rehab::experiments
