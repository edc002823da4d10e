#include "rehab/model/device.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "rehab/core/error.hpp"
#include "rehab/core/resources.hpp"
#include "rehab/core/schema.hpp"
#include "rehab/model/device_schema.hpp"
#include "rehab/model/mujoco_util.hpp"

namespace fs = std::filesystem;

namespace rehab::model {
namespace {

VecJ to_vec(const std::vector<double>& v) {
  VecJ out(static_cast<int>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) out[static_cast<int>(i)] = v[i];
  return out;
}

VecJ positive_list(const core::ParamTree& p, const std::string& key, int n) {
  VecJ v = to_vec(p.numbers(key, n));
  for (int i = 0; i < n; ++i)
    if (!(v[i] > 0.0)) p.fail(key, "entry " + std::to_string(i) + " must be > 0");
  return v;
}

VecJ non_negative_list(const core::ParamTree& p, const std::string& key, int n) {
  VecJ v = to_vec(p.numbers(key, n));
  for (int i = 0; i < n; ++i)
    if (!(v[i] >= 0.0)) p.fail(key, "entry " + std::to_string(i) + " must be >= 0");
  return v;
}

}  // namespace

std::string device_model_path(const core::ParamTree& p, const std::string& dir) {
  const std::string text = p.text("kinematics.model");
  const fs::path rel(text);
  if (text.empty()) p.fail("kinematics.model", "is empty; expected a file in the device folder");
  // The device folder is the unit of trust (it is what `rehab check` validates and what a
  // device name finds): the MJCF it names must be one of its own files, not any file the user
  // can read (`model: /etc/passwd` would be opened, and its first bytes shown in the error).
  if (rel.is_absolute())
    p.fail("kinematics.model",
           "must be a path relative to the device folder, got the absolute path '" + text + "'");
  const fs::path normal = rel.lexically_normal();
  if (!normal.empty() && *normal.begin() == "..")
    p.fail("kinematics.model", "'" + text + "' climbs out of the device folder ('..')");
  // The same rule after symbolic links are resolved: a link inside the folder that points
  // elsewhere is refused too (the folder must hold its model, e.g. to be copied whole).
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::path(dir), ec);
  const fs::path target = ec ? fs::path() : fs::weakly_canonical(fs::path(dir) / rel, ec);
  if (ec)
    p.fail("kinematics.model", "cannot resolve '" + text + "': " + plain_errno_reason(ec.value()));
  auto r = root.begin();
  auto t = target.begin();
  for (; r != root.end() && t != target.end() && *r == *t; ++r, ++t) {
  }
  if (r != root.end() || t == target.end())
    p.fail("kinematics.model", "'" + text + "' resolves to " + target.string() +
                                   ", outside the device folder " + root.string() +
                                   " (a symbolic link out of the folder is refused)");
  const auto st = fs::status(target, ec);
  const std::string path = (fs::path(dir) / rel).string();
  if (!ec && fs::exists(st) && !fs::is_regular_file(st))
    p.fail("kinematics.model", "'" + text + "' (" + path + ") is not a regular file");
  return path;
}

nlohmann::ordered_json Device::full_params() const {
  nlohmann::ordered_json all = params.json();
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  // Keep device.yaml's order: the plant block goes back after sensing.
  for (auto it = all.begin(); it != all.end(); ++it) {
    out[it.key()] = *it;
    if (it.key() == "sensing") out["plant"] = plant.json();
  }
  if (!out.contains("plant")) out["plant"] = plant.json();
  return out;
}

VecJ DeviceConfig::peak_joint_effort() const {
  return peak_torque.cwiseProduct(transmission_ratio);
}

VecJ DeviceConfig::effort_trip_level() const {
  VecJ lim(dofs);
  for (int j = 0; j < dofs; ++j)
    lim[j] = joint_types[j] == JointType::kPrismatic ? safety.max_force_n : safety.max_torque_nm;
  return lim;
}

VecT DeviceConfig::gravity_task() const {
  const int m = static_cast<int>(task_axes.size());
  VecT g = VecT::Zero(m);
  for (int r = 0; r < m; ++r)
    if (task_axes[r] == 2) g[r] = kGravity;
  return g;
}

VecJ DeviceConfig::effort_from_current(const VecJ& current) const {
  return current.cwiseProduct(torque_constant).cwiseProduct(transmission_ratio);
}

Command::Mode DeviceConfig::native_command_mode() const {
  switch (command) {
    case CommandInterface::kJointTorque:
      return Command::Mode::kJointTorque;
    case CommandInterface::kJointVelocity:
      return Command::Mode::kJointVelocity;
    case CommandInterface::kCurrent:
      break;
  }
  return Command::Mode::kCurrent;
}

VecJ DeviceConfig::effort_per_command() const {
  return command == CommandInterface::kJointTorque
             ? VecJ(VecJ::Ones(dofs))
             : VecJ(torque_constant.cwiseProduct(transmission_ratio));
}

VecJ DeviceConfig::current_from_effort(const VecJ& effort) const {
  return effort.cwiseQuotient(torque_constant.cwiseProduct(transmission_ratio));
}

std::vector<FoundDevice> find_devices() {
  std::vector<FoundDevice> found;
  std::vector<std::string> seen;
  for (const auto& folder : core::device_search_path()) {
    std::vector<FoundDevice> here;
    std::error_code ec;
    for (auto it = fs::directory_iterator(folder, ec); !ec && it != fs::directory_iterator();
         it.increment(ec))
      if (it->is_directory(ec) && fs::exists(it->path() / "device.yaml", ec))
        here.push_back({it->path().filename().string(), folder, it->path().string(), false});
    std::sort(here.begin(), here.end(),
              [](const FoundDevice& a, const FoundDevice& b) { return a.name < b.name; });
    for (auto& d : here) {
      d.shadowed = std::find(seen.begin(), seen.end(), d.name) != seen.end();
      if (!d.shadowed) seen.push_back(d.name);
      found.push_back(d);
    }
  }
  return found;
}

std::vector<std::string> builtin_device_names() {
  std::vector<std::string> names;
  for (const auto& d : find_devices())
    if (!d.shadowed) names.push_back(d.name);
  std::sort(names.begin(), names.end());
  return names;
}

DeviceConfig parse_device_config(const core::ParamTree& p, const std::string& dir) {
  DeviceConfig c;
  c.dir = dir;
  c.yaml_path = p.source();
  c.name = p.text("name");
  if (c.name.empty() || c.name.size() > 64 ||
      c.name.find_first_not_of(
          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") != std::string::npos)
    p.fail("name", "must be a plain name (letters, digits, '_', '.', '-'; at most 64)");
  c.model_path = device_model_path(p, dir);
  c.ee_site = p.text("kinematics.ee_site");
  const std::string axes = p.text("kinematics.task_axes");
  if (axes.size() < 2 || axes.size() > static_cast<size_t>(kMaxTask))
    p.fail("kinematics.task_axes", "expected 2 or 3 of x, y, z (e.g. xy)");
  for (char a : axes) {
    if (a < 'x' || a > 'z') p.fail("kinematics.task_axes", "letters must be x, y or z");
    // A repeated axis gives two equal rows of every task Jacobian: the task-space inertia
    // (J M^-1 J^T)^-1 is singular and the log's columns collide (x_des_x twice).
    if (std::find(c.task_axes.begin(), c.task_axes.end(), a - 'x') != c.task_axes.end())
      p.fail("kinematics.task_axes",
             std::string("'") + axes + "' names axis " + a + " twice; each axis at most once");
    c.task_axes.push_back(a - 'x');
  }

  // The MJCF decides the number and type of joints; every list must match it.
  MjModelPtr m = load_mjcf(c.model_path);
  if (m->njnt != m->nv || m->njnt != m->nu)
    throw ConfigError(c.model_path, "",
                      "every joint must be a 1-DoF slide or hinge with one motor");
  c.dofs = m->njnt;
  if (c.dofs < 1 || c.dofs > kMaxJoints)
    throw ConfigError(c.model_path, "", "between 1 and 8 joints are supported");
  for (int j = 0; j < c.dofs; ++j) {
    const int type = m->jnt_type[j];
    if (type != mjJNT_SLIDE && type != mjJNT_HINGE)
      throw ConfigError(c.model_path, "", "joint " + std::to_string(j) + " is not slide or hinge");
    c.joint_types.push_back(type == mjJNT_SLIDE ? JointType::kPrismatic : JointType::kRevolute);
    const char* nm = mj_id2name(m.get(), mjOBJ_JOINT, j);
    c.joint_names.push_back(nm ? nm : "joint" + std::to_string(j));
    // Joint names become CSV column names and plot labels: keep them plain.
    const std::string& jn = c.joint_names.back();
    if (jn.empty() || jn.size() > 40 ||
        jn.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") !=
            std::string::npos)
      throw ConfigError(c.model_path, "",
                        "joint " + std::to_string(j) +
                            " needs a plain name (letters, digits, _ and -, at most 40)");
    if (m->actuator_trntype[j] != mjTRN_JOINT || m->actuator_trnid[2 * j] != j)
      throw ConfigError(c.model_path, "",
                        "actuator " + std::to_string(j) + " must drive joint " + std::to_string(j));
    // The transmission lives in device.yaml; a second one in the MJCF would scale every
    // command silently (gear="2") or reverse it (gear="-1").
    const mjtNum* gear = m->actuator_gear + 6 * j;
    if (gear[0] != 1.0 || gear[1] != 0.0 || gear[2] != 0.0 || gear[3] != 0.0 || gear[4] != 0.0 ||
        gear[5] != 0.0)
      throw ConfigError(c.model_path, "",
                        "actuator " + std::to_string(j) + " must have gear=\"1\" (got " +
                            std::to_string(gear[0]) +
                            "): the transmission is declared in device.yaml (actuation.*)");
    if (m->actuator_gaintype[j] != mjGAIN_FIXED || m->actuator_gainprm[10 * j] != 1.0 ||
        m->actuator_biastype[j] != mjBIAS_NONE || m->actuator_dyntype[j] != mjDYN_NONE)
      throw ConfigError(c.model_path, "",
                        "actuator " + std::to_string(j) + " must be a plain <motor>");
  }
  if (mj_name2id(m.get(), mjOBJ_SITE, c.ee_site.c_str()) < 0)
    p.fail("kinematics.ee_site", "no site named '" + c.ee_site + "' in " + c.model_path);
  const int n = c.dofs;

  const std::string command = p.text("actuation.command");
  if (command == "current")
    c.command = CommandInterface::kCurrent;
  else if (command == "torque")
    c.command = CommandInterface::kJointTorque;
  else if (command == "velocity")
    c.command = CommandInterface::kJointVelocity;
  else
    p.fail("actuation.command", "expected 'current', 'torque' or 'velocity'");
  c.torque_constant = positive_list(p, "actuation.torque_constant_nm_per_a", n);
  const std::string transmission = p.text("actuation.transmission");
  if (transmission == "pulley") {
    c.transmission_ratio = positive_list(p, "actuation.pulley_radius_m", n).cwiseInverse();
    for (int j = 0; j < n; ++j)
      if (c.joint_types[j] != JointType::kPrismatic)
        p.fail("actuation.transmission", "a pulley drive needs prismatic joints");
  } else if (transmission == "gear") {
    c.transmission_ratio = positive_list(p, "actuation.gear_ratio", n);
  } else {
    p.fail("actuation.transmission", "expected 'pulley' or 'gear'");
  }
  c.rotor_inertia = non_negative_list(p, "actuation.rotor_inertia_kgm2", n);
  c.reflected_inertia =
      c.rotor_inertia.cwiseProduct(c.transmission_ratio).cwiseProduct(c.transmission_ratio);
  c.rated_torque = positive_list(p, "actuation.rated_torque_nm", n);
  c.peak_torque = positive_list(p, "actuation.peak_torque_nm", n);
  c.current_loop_bandwidth_hz = positive_list(p, "actuation.current_loop_bandwidth_hz", n);
  if (p.has("actuation.velocity_loop.kp_a_s_per_rad")) {
    c.velocity_loop.present = true;
    c.velocity_loop.kp = positive_list(p, "actuation.velocity_loop.kp_a_s_per_rad", n);
    c.velocity_loop.ki = non_negative_list(p, "actuation.velocity_loop.ki_a_per_rad", n);
    c.velocity_loop.velocity_filter_hz = p.positive("actuation.velocity_loop.velocity_filter_hz");
    c.velocity_loop.current_limit = positive_list(p, "actuation.velocity_loop.current_limit_a", n);
    for (int j = 0; j < n; ++j)
      if (!(c.velocity_loop.current_limit[j] <= c.peak_torque[j] / c.torque_constant[j] + 1e-12))
        p.fail("actuation.velocity_loop.current_limit_a",
               "joint " + std::to_string(j) + ": above the motor's peak current " +
                   std::to_string(c.peak_torque[j] / c.torque_constant[j]) +
                   " A (actuation.peak_torque_nm / torque_constant_nm_per_a)");
  }

  if (p.has("actuation.elastic.stiffness_nm_per_rad")) {
    c.elastic.present = true;
    c.elastic.stiffness = positive_list(p, "actuation.elastic.stiffness_nm_per_rad", n);
    c.elastic.damping = non_negative_list(p, "actuation.elastic.damping_nms_per_rad", n);
  }
  if (p.has("actuation.voltage_limit.supply_v")) {
    auto& v = c.voltage_limit;
    v.present = true;
    v.supply_v = positive_list(p, "actuation.voltage_limit.supply_v", n);
    v.resistance_ohm = positive_list(p, "actuation.voltage_limit.resistance_ohm", n);
    v.back_emf_v_s_per_rad =
        non_negative_list(p, "actuation.voltage_limit.back_emf_v_s_per_rad", n);
  }
  if (p.has("sensing.joint_torque.full_scale_nm")) {
    auto& t = c.joint_torque;
    t.present = true;
    t.full_scale_nm = positive_list(p, "sensing.joint_torque.full_scale_nm", n);
    t.adc_bits = static_cast<int>(p.number("sensing.joint_torque.adc_bits"));
    t.noise_std_nm = non_negative_list(p, "sensing.joint_torque.noise_std_nm", n);
  }

  const VecJ counts = positive_list(p, "sensing.encoder_counts_per_rev", n);
  const std::string location = p.text("sensing.encoder_location");
  if (location == "motor") {
    c.encoder_location = EncoderLocation::kMotor;
    c.encoder_resolution = (2.0 * kPi) * counts.cwiseInverse().cwiseQuotient(c.transmission_ratio);
  } else if (location == "joint") {
    c.encoder_location = EncoderLocation::kJoint;
    for (int j = 0; j < n; ++j)
      if (c.joint_types[j] != JointType::kRevolute)
        p.fail("sensing.encoder_location", "'joint' needs revolute joints (counts per rev)");
    c.encoder_resolution = (2.0 * kPi) * counts.cwiseInverse();
  } else {
    p.fail("sensing.encoder_location", "expected 'motor' or 'joint'");
  }
  c.current_noise_std = non_negative_list(p, "sensing.current_noise_std_a", n);
  c.current_resolution = non_negative_list(p, "sensing.current_resolution_a", n);
  c.control_period_s = p.positive("sensing.control_period_s");
  c.physics_timestep_s = p.positive("sensing.physics_timestep_s");
  c.latency_s = p.non_negative("sensing.latency_s");
  c.latency_steps = static_cast<int>(std::lround(c.latency_s / c.physics_timestep_s));
  if (p.has("sensing.force_torque.noise_std_n")) {
    auto& f = c.force_torque;
    f.present = true;
    f.noise_std_n = p.non_negative("sensing.force_torque.noise_std_n");
    f.noise_std_nm = p.non_negative("sensing.force_torque.noise_std_nm");
    f.resolution_n = p.non_negative("sensing.force_torque.resolution_n");
    f.resolution_nm = p.non_negative("sensing.force_torque.resolution_nm");
    f.full_scale_n = p.positive("sensing.force_torque.full_scale_n");
    f.handle_mass_kg = p.non_negative("sensing.force_torque.handle_mass_kg");
  }
  if (p.has("sensing.mocap.rate_hz")) {
    c.mocap.present = true;
    c.mocap.rate_hz = p.positive("sensing.mocap.rate_hz");
    c.mocap.noise_std_m = p.non_negative("sensing.mocap.noise_std_m");
  }
  // Whole multiple, steps per tick: cross-key rules (model/device_schema.cpp).

  c.model_mass_scale = p.positive("model.mass_scale");
  c.model_friction = FrictionModel::symmetric(non_negative_list(p, "model.friction.coulomb", n),
                                              non_negative_list(p, "model.friction.viscous", n));

  c.safety.max_force_n = p.positive("safety.max_force_n");
  c.safety.max_torque_nm = p.positive("safety.max_torque_nm");
  c.safety.max_joint_velocity = positive_list(p, "safety.max_joint_velocity", n);
  c.safety.max_interaction_force_n =
      p.has("safety.max_interaction_force_n") ? p.positive("safety.max_interaction_force_n") : 0.0;
  c.safety.joint_position_min = to_vec(p.numbers("safety.joint_position_min", n));
  c.safety.joint_position_max = to_vec(p.numbers("safety.joint_position_max", n));
  for (int j = 0; j < n; ++j)
    if (!(c.safety.joint_position_min[j] < c.safety.joint_position_max[j]))
      p.fail("safety.joint_position_min", "must be below safety.joint_position_max");
  c.safety.max_effort_rate = positive_list(p, "safety.max_effort_rate", n);
  c.safety.watchdog_s = p.positive("safety.watchdog_s");
  if (c.safety.watchdog_s < c.control_period_s)
    p.fail("safety.watchdog_s", "must be at least one control period (sensing.control_period_s)");
  const double misses = p.positive("safety.max_deadline_misses");
  if (misses != std::floor(misses)) p.fail("safety.max_deadline_misses", "must be a whole number");
  c.safety.max_deadline_misses = static_cast<int>(misses);
  const std::string safe = p.text("safety.safe_state");
  const bool velocity_drive = c.command == CommandInterface::kJointVelocity;
  if (safe == "zero_velocity") {
    if (!velocity_drive)
      p.fail("safety.safe_state",
             "zero_velocity needs a drive with its own velocity loop (actuation.command: "
             "velocity)");
    c.safety.safe_state = SafetyLimits::SafeState::kZeroVelocity;
  } else {
    if (velocity_drive)
      p.fail("safety.safe_state",
             "a velocity drive stops by a zero velocity reference (zero_velocity): torque off "
             "would let the arm fall");
    c.safety.safe_state = safe == "damped_stop" ? SafetyLimits::SafeState::kDampedStop
                                                : SafetyLimits::SafeState::kTorqueOff;
  }
  if (c.safety.safe_state == SafetyLimits::SafeState::kDampedStop) {
    if (!p.has("safety.stop_damping"))
      p.fail("safety.stop_damping", "is required by safety.safe_state: damped_stop");
    c.safety.stop_damping = positive_list(p, "safety.stop_damping", n);
  } else if (p.has("safety.stop_damping")) {
    p.fail("safety.stop_damping", "applies only to safety.safe_state: damped_stop");
  }
  if (velocity_drive) {
    if (!p.has("safety.max_velocity_command_rate"))
      p.fail("safety.max_velocity_command_rate",
             "is required by a velocity drive (actuation.command: velocity)");
    c.safety.max_velocity_command_rate = positive_list(p, "safety.max_velocity_command_rate", n);
  } else if (p.has("safety.max_velocity_command_rate")) {
    p.fail("safety.max_velocity_command_rate",
           "applies only to a velocity drive (actuation.command: velocity)");
  }
  return c;
}

namespace {

std::string plain_fs_reason(const std::error_code& ec) {
  return plain_errno_reason(ec.value());
}

std::string shorten(const std::string& s) {
  return s.size() <= 200 ? s
                         : s.substr(0, 120) + "... (" + std::to_string(s.size()) + " characters)";
}

fs::path resolve_device_dir(const std::string& name_or_path) {
  if (name_or_path.empty()) throw ConfigError("--device", "", "the device name is empty");
  if (name_or_path.size() > 4096)
    throw ConfigError("--device", "", "'" + shorten(name_or_path) + "' is too long for a path");
  std::error_code ec;
  const fs::path dir(name_or_path);
  const auto st = fs::status(dir, ec);
  if (!ec && fs::is_directory(st)) return dir;
  if (ec && ec.value() != ENOENT)
    throw ConfigError("--device", "", "'" + shorten(name_or_path) + "': " + plain_fs_reason(ec));
  if (!ec && fs::exists(st))
    throw ConfigError("--device", "",
                      "'" + shorten(name_or_path) +
                          "' is a file; a device is a folder holding "
                          "model.xml and device.yaml");
  const auto search = core::device_search_path();
  // A name is searched in order; the first folder holding it wins (a broken device there is an
  // error, not a reason to fall back to a later folder's).
  if (name_or_path.find('/') == std::string::npos)
    for (const auto& folder : search) {
      const fs::path found = fs::path(folder) / name_or_path;
      if (fs::is_directory(found, ec)) return found;
    }
  std::string known, searched;
  for (const auto& nm : builtin_device_names()) known += (known.empty() ? "" : ", ") + nm;
  for (const auto& folder : search) {
    searched += (searched.empty() ? "" : ", ") + folder;
    if (!fs::is_directory(folder, ec)) searched += " (missing)";
  }
  throw ConfigError("--device", "",
                    "'" + shorten(name_or_path) + "' is neither a device found by name (" +
                        (known.empty() ? "none" : known) + "; searched " + searched +
                        ", REHAB_DEVICE_PATH first) nor a folder with model.xml and device.yaml");
}

void apply_override(core::ParamTree& params, const Override& o) {
  const auto eq = o.assignment.find('=');
  const std::string label = o.option.empty() ? "--set" : o.option;
  if (eq == std::string::npos || eq == 0)
    throw ConfigError(label, shorten(o.assignment), "expected key=value");
  const std::string key = o.assignment.substr(0, eq);
  const std::string text = o.assignment.substr(eq + 1);
  const std::string origin = o.option.empty() ? "--set " + key : o.option;
  const auto& schema = device_schema();
  if (!schema.find(key)) {
    if (schema.is_table(key))
      throw ConfigError(origin, key, "is a table of parameters; set one of its keys");
    throw ConfigError(origin, shorten(key),
                      "unknown parameter (see `rehab params` and docs/CONFIG.md)");
  }
  params.assign(key, core::parse_override_value(text, origin, key), origin);
}

}  // namespace

Device load_device(const std::string& name_or_path, const std::vector<std::string>& overrides) {
  std::vector<Override> all;
  for (const auto& o : overrides) all.push_back({o, ""});
  return load_device_with(name_or_path, all);
}

Device load_device_with(const std::string& name_or_path, const std::vector<Override>& overrides) {
  Device dev;
  std::vector<core::Problem> problems;
  validate_device(name_or_path, overrides, dev, problems);
  core::throw_if_any(problems);
  return dev;
}

void validate_device(const std::string& name_or_path, const std::vector<Override>& overrides,
                     Device& dev, std::vector<core::Problem>& problems) {
  const fs::path dir = resolve_device_dir(name_or_path);
  dev.params = core::ParamTree::from_yaml_file((dir / "device.yaml").string());
  for (const auto& o : overrides) apply_override(dev.params, o);
  const auto& schema = device_schema();
  // Lengths per joint need the MJCF; check everything else even when the MJCF is broken.
  core::SchemaDims dims;
  const auto* model = dev.params.find("kinematics.model");
  const auto* axes = dev.params.find("kinematics.task_axes");
  if (axes && axes->is_string()) dims.task_axes = static_cast<int>(axes->get<std::string>().size());
  if (model && model->is_string()) {
    try {
      const std::string path = device_model_path(dev.params, dir.string());
      MjModelPtr m = load_mjcf(path);
      dims.joints = m->njnt;
    } catch (const ConfigError& e) {
      problems.push_back({e.file(), e.key(), e.reason()});
    }
  }
  const size_t before = problems.size();
  schema.validate(dev.params, dims, problems);
  if (problems.size() > before || dims.joints == 0) return;
  try {
    dev.config = parse_device_config(dev.params, dir.string());
  } catch (const ConfigError& e) {
    problems.push_back({e.file(), e.key(), e.reason()});
    return;
  }
  check_cross_key_rules(dev, problems);
  if (!problems.empty()) return;
  // The plant's truth leaves the tree that controllers can reach.
  dev.plant = dev.params.subtree("plant");
  dev.params.erase("plant");
}

}  // namespace rehab::model
