// The calibration record: settings, running the procedure, JSON out and back in.
#include "rehab/experiments/zollo/calibration.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/core/json.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/io/json_record.hpp"
#include "rehab/io/output.hpp"
#include "rehab/sim/plant_truth.hpp"

namespace rehab::experiments {
namespace {

// /2 names the unit the record was made on; /1 (before units were recorded) stays readable.
constexpr const char* kFormat = "rehab-calibration/2";
constexpr const char* kFormatWithoutUnit = "rehab-calibration/1";

/// Every key of the format (io::JsonRecord::refuse_unknown_keys): a misspelt or foreign key is
/// refused rather than ignored (it would otherwise stand for a value the loop never reads).
const std::vector<std::string>& record_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k = {"format",      "device",        "date",       "seed",
                                  "unit.device", "unit.identity", "joint_names"};
    for (const char* f :
         {"static_n", "static_ci_n", "static_std_n", "static_trials[].q",
          "static_trials[].breakaway_pos_n", "static_trials[].breakaway_neg_n", "viscous_ns_per_m",
          "viscous_pos_ns_per_m", "viscous_neg_ns_per_m", "viscous_std_error_ns_per_m", "coulomb_n",
          "coulomb_pos_n", "coulomb_neg_n", "residual_rms_n", "samples_per_joint"})
      k.push_back(std::string("friction.") + f);
    for (const char* f : {"slope_pos_n_per_a",
                          "intercept_pos_n",
                          "slope_neg_n_per_a",
                          "intercept_neg_n",
                          "r_pos",
                          "r_neg",
                          "thresholds_a",
                          "free_lo_pos_a",
                          "free_hi_pos_a",
                          "free_lo_neg_a",
                          "free_hi_neg_a",
                          "single_axis_slope_n_per_a",
                          "viscous_ns_per_m",
                          "current_filter_hz",
                          "motion_band_mps",
                          "mean_abs_error_n",
                          "mean_abs_error_truth_n",
                          "held_out_mean_abs_error_n",
                          "held_out_mean_abs_error_truth_n",
                          "held_out_moves",
                          "measured_current.fits.*.slope_n_per_a",
                          "measured_current.fits.*.intercept_n",
                          "measured_current.fits.*.r",
                          "measured_current.thresholds_a",
                          "measured_current.single_axis_slope_n_per_a",
                          "measured_current.held_out_mean_abs_error_n",
                          "measured_current.held_out_mean_abs_error_truth_n",
                          "moves",
                          "points[].joint",
                          "points[].direction",
                          "points[].load_kg",
                          "points[].current_a",
                          "points[].force_n",
                          "points[].moves",
                          "errors[].joint",
                          "errors[].direction",
                          "errors[].mass_kg",
                          "errors[].vs_sensor_n",
                          "errors[].vs_truth_n",
                          "errors[].samples"})
      k.push_back(std::string("force_current.") + f);
    return k;
  }();
  return keys;
}

std::string utc_now() {
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

CalibrationSettings CalibrationSettings::from_params(const core::ParamTree& p) {
  CalibrationSettings s;
  auto count = [&](const std::string& key, int min) {
    const double v = p.number(key);
    if (!(v >= min) || v != std::floor(v))
      p.fail(key, "must be a whole number >= " + std::to_string(min));
    return static_cast<int>(v);
  };
  const std::string st = "calibration.static_friction.";
  s.static_trials = count(st + "trials", 2);
  s.confidence = p.positive(st + "confidence");
  if (!(s.confidence < 1.0)) p.fail(st + "confidence", "must lie in (0, 1)");
  s.workspace_fraction = p.positive(st + "workspace_fraction");
  if (!(s.workspace_fraction < 1.0)) p.fail(st + "workspace_fraction", "must lie in (0, 1)");
  s.coarse_rate = p.positive(st + "coarse_rate_a_per_s");
  s.fine_start_fraction = p.non_negative(st + "fine_start_fraction");
  if (!(s.fine_start_fraction < 1.0)) p.fail(st + "fine_start_fraction", "must lie in [0, 1)");
  s.fine_rate = p.positive(st + "fine_rate_a_per_s");
  s.motion_speed = p.positive(st + "motion_speed_mps");
  const std::string vi = "calibration.viscous_friction.";
  s.viscous_trials = count(vi + "trials", 4);
  s.window_s = p.positive(vi + "window_s");
  s.speed_min = p.positive(vi + "speed_min_mps");
  s.speed_max = p.positive(vi + "speed_max_mps");
  if (!(s.speed_max > s.speed_min)) p.fail(vi + "speed_max_mps", "must exceed speed_min_mps");
  s.ramp_s = p.positive(vi + "ramp_s");
  s.settle_s = p.non_negative(vi + "settle_s");
  s.friction_period = to_eigen<VecJ>(p.numbers(vi + "friction_period"));
  const std::string fc = "calibration.force_current.";
  s.moves = count(fc + "moves", 1);
  s.masses_kg = p.numbers(fc + "masses_kg");
  if (s.masses_kg.size() < 2) p.fail(fc + "masses_kg", "need free motion and at least one mass");
  for (double m : s.masses_kg)
    if (!(m >= 0.0)) p.fail(fc + "masses_kg", "masses must be >= 0");
  if (s.masses_kg[0] != 0.0) p.fail(fc + "masses_kg", "the first entry must be 0 (free motion)");
  s.directions = count(fc + "directions", 4);
  s.move_distance = p.positive(fc + "move_distance_m");
  s.move_time = p.positive(fc + "move_time_s");
  s.pause = p.non_negative(fc + "pause_s");
  s.fc_settle = p.non_negative(fc + "settle_s");
  s.current_filter_hz = p.positive(fc + "current_filter_hz");
  s.motion_band = p.positive(fc + "motion_band_mps");
  s.tracking_bandwidth_hz = p.positive("calibration.tracking.bandwidth_hz");
  s.tracking_damping = p.positive("calibration.tracking.damping_ratio");
  const std::string fs = "calibration.force_sensor.";
  s.sensor_resolution = p.non_negative(fs + "resolution_n");
  s.sensor_full_scale = p.positive(fs + "full_scale_n");
  s.sensor_noise = p.non_negative(fs + "noise_std_n");
  s.sensor_filter_hz = p.positive(fs + "filter_hz");
  s.sensor_mass = p.non_negative(fs + "mass_kg");
  return s;
}

model::FrictionModel CalibrationRecord::friction_model() const {
  model::FrictionModel f;
  // The sliding Coulomb level compensates friction in motion; it equals the breakaway level of
  // eq. (11) when the plant has no Stribeck peak (the paper's model). Every level is >= 0: the
  // identification clamps its fits, read_calibration() refuses a negative one.
  const auto& v = viscous_friction;
  f.coulomb = v.coulomb;
  f.viscous = v.viscous;
  // By direction (eq. 14-15 with the |qd| and constant columns): compensation pushes with the
  // level of the direction the axis moves in.
  f.coulomb_pos = v.coulomb_pos;
  f.coulomb_neg = v.coulomb_neg;
  f.viscous_pos = v.viscous_pos;
  f.viscous_neg = v.viscous_neg;
  return f;
}

CalibrationRecord run_calibration(const model::Device& dev, uint64_t seed,
                                  bool with_force_current) {
  if (dev.config.command != model::CommandInterface::kCurrent)
    throw ConfigError("", "--device",
                      "the power-on calibration of Zollo 2011 needs a current-driven device");
  const auto s = CalibrationSettings::from_params(dev.params);
  CalibrationRecord rec;
  rec.device = dev.config.name;
  rec.date = utc_now();
  rec.seed = seed;
  rec.unit = io::CalibrationUnit{dev.config.name, io::simulated_unit_identity(seed)};
  rec.joint_names = dev.config.joint_names;
  rec.static_friction = identify_static_friction(dev, seed, s);
  rec.viscous_friction = identify_viscous_friction(dev, seed, s);
  if (with_force_current) {
    rec.force_current = identify_force_current(dev, seed, s, rec.viscous_friction);
    rec.has_force_current = true;
  }
  return rec;
}

nlohmann::ordered_json calibration_json(const CalibrationRecord& rec) {
  nlohmann::ordered_json j;
  j["format"] = rec.unit ? kFormat : kFormatWithoutUnit;
  j["device"] = rec.device;
  j["date"] = rec.date;
  j["seed"] = rec.seed;
  if (rec.unit) j["unit"] = io::calibration_unit_json(*rec.unit);
  j["joint_names"] = rec.joint_names;
  const auto& st = rec.static_friction;
  nlohmann::ordered_json trials = nlohmann::ordered_json::array();
  for (size_t k = 0; k < st.trial_points.size(); ++k) {
    nlohmann::ordered_json pos = nlohmann::ordered_json::array(),
                           neg = nlohmann::ordered_json::array();
    for (size_t jn = 0; jn < st.trial_pos.size(); ++jn) {
      pos.push_back(st.trial_pos[jn][k]);
      neg.push_back(st.trial_neg[jn][k]);
    }
    trials.push_back({{"q", core::to_json_list(st.trial_points[k])},
                      {"breakaway_pos_n", pos},
                      {"breakaway_neg_n", neg}});
  }
  const auto& vf = rec.viscous_friction;
  j["friction"] = {{"static_n", core::to_json_list(st.static_n)},
                   {"static_ci_n", core::to_json_list(st.static_ci_n)},
                   {"static_std_n", core::to_json_list(st.std_n)},
                   {"static_trials", trials},
                   {"viscous_ns_per_m", core::to_json_list(vf.viscous)},
                   {"viscous_pos_ns_per_m", core::to_json_list(vf.viscous_pos)},
                   {"viscous_neg_ns_per_m", core::to_json_list(vf.viscous_neg)},
                   {"viscous_std_error_ns_per_m", core::to_json_list(vf.viscous_std_error)},
                   {"coulomb_n", core::to_json_list(vf.coulomb)},
                   {"coulomb_pos_n", core::to_json_list(vf.coulomb_pos)},
                   {"coulomb_neg_n", core::to_json_list(vf.coulomb_neg)},
                   {"residual_rms_n", core::to_json_list(vf.residual_rms)},
                   {"samples_per_joint", vf.samples}};
  if (rec.has_force_current) {
    const auto& fc = rec.force_current;
    const auto& m = fc.model;
    nlohmann::ordered_json pts = nlohmann::ordered_json::array();
    for (const auto& p : fc.points)
      pts.push_back({{"joint", p.joint},
                     {"direction", p.direction},
                     {"load_kg", p.load_kg},
                     {"current_a", p.current_a},
                     {"force_n", p.force_n},
                     {"moves", p.moves}});
    nlohmann::ordered_json errs = nlohmann::ordered_json::array();
    for (const auto& e : fc.errors)
      errs.push_back({{"joint", e.joint},
                      {"direction", e.direction},
                      {"mass_kg", e.mass_kg},
                      {"vs_sensor_n", e.vs_sensor_n},
                      {"vs_truth_n", e.vs_truth_n},
                      {"samples", e.samples}});
    j["force_current"] = {{"slope_pos_n_per_a", core::to_json_list(m.slope_pos)},
                          {"intercept_pos_n", core::to_json_list(m.intercept_pos)},
                          {"slope_neg_n_per_a", core::to_json_list(m.slope_neg)},
                          {"intercept_neg_n", core::to_json_list(m.intercept_neg)},
                          {"r_pos", core::to_json_list(fc.r_pos)},
                          {"r_neg", core::to_json_list(fc.r_neg)},
                          {"thresholds_a", core::to_json_list(m.threshold_a)},
                          {"free_lo_pos_a", core::to_json_list(m.free_lo_pos)},
                          {"free_hi_pos_a", core::to_json_list(m.free_hi_pos)},
                          {"free_lo_neg_a", core::to_json_list(m.free_lo_neg)},
                          {"free_hi_neg_a", core::to_json_list(m.free_hi_neg)},
                          {"single_axis_slope_n_per_a", core::to_json_list(fc.single_axis_slope)},
                          {"viscous_ns_per_m", core::to_json_list(m.viscous)},
                          {"current_filter_hz", m.current_filter_hz},
                          {"motion_band_mps", m.motion_band},
                          {"mean_abs_error_n", fc.mean_abs_error_n},
                          {"mean_abs_error_truth_n", fc.mean_abs_error_truth_n},
                          {"held_out_mean_abs_error_n", fc.held_out_error_n},
                          {"held_out_mean_abs_error_truth_n", fc.held_out_error_truth_n},
                          {"held_out_moves", fc.held_out_moves},
                          {"measured_current", measured_current_json(rec)},
                          {"moves", fc.moves},
                          {"points", pts},
                          {"errors", errs}};
  }
  return j;
}

void write_calibration(const CalibrationRecord& rec, const std::string& path) {
  io::write_file_atomic(path, calibration_json(rec).dump(2) + "\n");
}

CalibrationRecord read_calibration(const std::string& path, const model::Device& dev) {
  const io::JsonRecord r = io::JsonRecord::read(path);
  const std::string format = r.text("format");
  if (format != kFormat && format != kFormatWithoutUnit)
    r.fail("format",
           std::string("expected '") + kFormat + "' (or the older '" + kFormatWithoutUnit + "')");
  const bool names_unit = format == kFormat;
  std::vector<std::string> keys = record_keys();
  if (!names_unit)
    std::erase_if(keys, [](const std::string& k) { return k.rfind("unit.", 0) == 0; });
  r.refuse_unknown_keys(keys);
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  CalibrationRecord rec;
  rec.source = path;
  rec.device = r.text("device");
  if (rec.device != cfg.name)
    r.fail("device", "the record is for '" + rec.device + "', not '" + cfg.name + "'");
  if (names_unit) rec.unit = io::read_calibration_unit(r, rec.device);
  rec.date = r.text("date");
  const auto& seed = r.at("seed");
  if (!seed.is_number_unsigned()) r.fail("seed", "expected a whole number >= 0");
  rec.seed = seed.get<uint64_t>();
  // Every per-joint list is in the record's joint order: it must be the device's.
  r.names("joint_names", cfg.joint_names);
  rec.joint_names = cfg.joint_names;
  auto& st = rec.static_friction;
  st.static_n = r.non_negative_vec("friction.static_n", n);
  st.static_ci_n = r.non_negative_vec("friction.static_ci_n", n);
  st.std_n = r.non_negative_vec("friction.static_std_n", n);
  st.trial_pos.assign(n, {});
  st.trial_neg.assign(n, {});
  auto& vf = rec.viscous_friction;
  // What the loop's friction compensation reads (friction_model()): every level >= 0, or the
  // compensation would push along the motion (a negative Coulomb level ran with 18 x the error).
  vf.viscous = r.non_negative_vec("friction.viscous_ns_per_m", n);
  vf.viscous_pos = r.non_negative_vec("friction.viscous_pos_ns_per_m", n);
  vf.viscous_neg = r.non_negative_vec("friction.viscous_neg_ns_per_m", n);
  vf.viscous_std_error = r.non_negative_vec("friction.viscous_std_error_ns_per_m", n);
  vf.coulomb = r.non_negative_vec("friction.coulomb_n", n);
  vf.coulomb_pos = r.non_negative_vec("friction.coulomb_pos_n", n);
  vf.coulomb_neg = r.non_negative_vec("friction.coulomb_neg_n", n);
  vf.residual_rms = r.non_negative_vec("friction.residual_rms_n", n);
  vf.samples = static_cast<int>(r.count("friction.samples_per_joint", 0, 100000000));
  if (r.has("force_current")) {
    rec.has_force_current = true;
    auto& fc = rec.force_current;
    auto& m = fc.model;
    m.slope_pos = r.vec("force_current.slope_pos_n_per_a", n);
    m.intercept_pos = r.vec("force_current.intercept_pos_n", n);
    m.slope_neg = r.vec("force_current.slope_neg_n_per_a", n);
    m.intercept_neg = r.vec("force_current.intercept_neg_n", n);
    fc.r_pos = r.vec("force_current.r_pos", n);
    fc.r_neg = r.vec("force_current.r_neg", n);
    m.threshold_a = r.non_negative_vec("force_current.thresholds_a", n);
    m.free_lo_pos = r.vec("force_current.free_lo_pos_a", n);
    m.free_hi_pos = r.vec("force_current.free_hi_pos_a", n);
    m.free_lo_neg = r.vec("force_current.free_lo_neg_a", n);
    m.free_hi_neg = r.vec("force_current.free_hi_neg_a", n);
    fc.single_axis_slope = r.vec("force_current.single_axis_slope_n_per_a", n);
    m.viscous = r.non_negative_vec("force_current.viscous_ns_per_m", n);
    m.current_filter_hz = r.positive("force_current.current_filter_hz");
    m.motion_band = r.positive("force_current.motion_band_mps");
    fc.mean_abs_error_n = r.number("force_current.mean_abs_error_n");
    fc.mean_abs_error_truth_n = r.number("force_current.mean_abs_error_truth_n");
    fc.moves = static_cast<int>(r.count("force_current.moves", 0, 100000000));
    for (int j = 0; j < n; ++j) {
      // A line that does not fall with the current cannot be inverted into a force.
      if (!(m.slope_pos[j] < 0.0)) r.fail("force_current.slope_pos_n_per_a", "slopes must be < 0");
      if (!(m.slope_neg[j] < 0.0)) r.fail("force_current.slope_neg_n_per_a", "slopes must be < 0");
      // The free-motion band [lo, hi] decides "no interaction"; an inverted band holds nothing.
      if (!(m.free_lo_pos[j] <= m.free_hi_pos[j]))
        r.fail("force_current.free_hi_pos_a", "entries must be >= free_lo_pos_a's");
      if (!(m.free_lo_neg[j] <= m.free_hi_neg[j]))
        r.fail("force_current.free_hi_neg_a", "entries must be >= free_lo_neg_a's");
    }
  }
  return rec;
}

CalibrationRecord obtain_calibration(const model::Device& dev, uint64_t seed,
                                     const std::string& path, bool need_force_current) {
  if (path.empty()) return run_calibration(dev, seed, need_force_current);
  auto rec = read_calibration(path, dev);
  if (need_force_current && !rec.has_force_current)
    throw ConfigError(path, "force_current",
                      "missing (this experiment needs the force-current "
                      "relation; run `rehab identify force-current`)");
  return rec;
}

nlohmann::ordered_json friction_truth_json(const model::Device& dev, uint64_t seed) {
  return sim::friction_truth_json(sim::draw_unit(dev, seed));
}

nlohmann::ordered_json identify_friction_json(const CalibrationRecord& rec,
                                              const model::Device& dev) {
  const auto truth = friction_truth_json(dev, rec.seed);
  // Scored against what a current-based calibration can identify (truth's *_datasheet_*), and,
  // beside it, against the true newtons (which also carry the unit's torque-constant error).
  auto abs_error_pct = [&](const VecJ& id, const char* key) {
    const auto t = truth[key].get<std::vector<double>>();
    std::vector<double> e(t.size());
    for (size_t j = 0; j < t.size(); ++j) e[j] = 100.0 * std::abs(id[j] - t[j]) / t[j];
    return e;
  };
  const VecJ& fs = rec.static_friction.static_n;
  const VecJ& fv = rec.viscous_friction.viscous;
  return {{"static_n", core::to_json_list(fs)},
          {"static_ci_n", core::to_json_list(rec.static_friction.static_ci_n)},
          {"viscous_ns_per_m", core::to_json_list(fv)},
          {"score",
           {{"static_abs_error_pct", abs_error_pct(fs, "static_datasheet_n")},
            {"viscous_abs_error_pct", abs_error_pct(fv, "viscous_datasheet_ns_per_m")},
            {"static_abs_error_vs_true_pct", abs_error_pct(fs, "static_n")},
            {"viscous_abs_error_vs_true_pct", abs_error_pct(fv, "viscous_ns_per_m")}}},
          {"truth", truth}};
}

namespace {

/// Lines are named by joint and motion direction: x+, x-, y+, y- on the CBM-Motus (Fig. 7).
nlohmann::ordered_json fits_json(const CalibrationRecord& rec,
                                 const estimation::CurrentForceModel& m, const VecJ& r_pos,
                                 const VecJ& r_neg) {
  nlohmann::ordered_json fits;
  const int n = static_cast<int>(m.slope_pos.size());
  for (int j = 0; j < n; ++j) {
    const std::string jn = j < static_cast<int>(rec.joint_names.size()) ? rec.joint_names[j] : "";
    fits[jn + "+"] = {
        {"slope_n_per_a", m.slope_pos[j]}, {"intercept_n", m.intercept_pos[j]}, {"r", r_pos[j]}};
    fits[jn + "-"] = {
        {"slope_n_per_a", m.slope_neg[j]}, {"intercept_n", m.intercept_neg[j]}, {"r", r_neg[j]}};
  }
  return fits;
}

}  // namespace

nlohmann::ordered_json measured_current_json(const CalibrationRecord& rec) {
  const auto& fc = rec.force_current;
  const auto& mc = fc.measured;
  if (mc.model.slope_pos.size() == 0) return nullptr;  // read from a file: not kept
  return {{"fits", fits_json(rec, mc.model, mc.r_pos, mc.r_neg)},
          {"thresholds_a", core::to_json_list(mc.model.threshold_a)},
          {"single_axis_slope_n_per_a", core::to_json_list(mc.single_axis_slope)},
          {"held_out_mean_abs_error_n", fc.measured_held_out_error_n},
          {"held_out_mean_abs_error_truth_n", fc.measured_held_out_error_truth_n}};
}

nlohmann::ordered_json identify_force_current_json(const CalibrationRecord& rec) {
  const auto& fc = rec.force_current;
  const auto& m = fc.model;
  return {{"fits", fits_json(rec, m, fc.r_pos, fc.r_neg)},
          {"thresholds_a", core::to_json_list(m.threshold_a)},
          {"mean_abs_error_n", fc.mean_abs_error_n},
          {"single_axis_slope_n_per_a", core::to_json_list(fc.single_axis_slope)},
          {"mean_abs_error_truth_n", fc.mean_abs_error_truth_n},
          {"held_out_mean_abs_error_n", fc.held_out_error_n},
          {"held_out_mean_abs_error_truth_n", fc.held_out_error_truth_n},
          {"held_out_moves", fc.held_out_moves},
          {"moves", fc.moves},
          {"measured_current", measured_current_json(rec)}};
}

}  // namespace rehab::experiments
