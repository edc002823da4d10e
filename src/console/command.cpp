#include "rehab/console/command.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

namespace rehab::console {
namespace {

using nlohmann::json;

// The body as a JSON object, or the reason it is not one.
std::optional<json> parse_object(std::string_view body, std::string& error) {
  if (body.size() > kMaxRequestBodyBytes) {
    error = "request body of " + std::to_string(body.size()) + " bytes exceeds " +
            std::to_string(kMaxRequestBodyBytes);
    return std::nullopt;
  }
  json j = json::parse(body.begin(), body.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    error = "malformed JSON";
    return std::nullopt;
  }
  if (!j.is_object()) {
    error = "expected a JSON object";
    return std::nullopt;
  }
  return j;
}

// "" when every key of `j` is one of `allowed`, else the message naming the first unknown key.
std::string unknown_key(const json& j, std::initializer_list<const char*> allowed) {
  for (const auto& [key, value] : j.items()) {
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) {
      std::string shown = key.size() > 40 ? key.substr(0, 40) + "..." : key;
      return "unknown key \"" + shown + "\"";
    }
  }
  return "";
}

std::string range_text(double lo, double hi, const char* unit) {
  std::ostringstream s;
  s << "[" << lo << ", " << hi << "] " << unit;
  return s.str();
}

// A required finite number within [lo, hi] (a NaN fails the range check: `within` style).
// The value of a required key, or null with the message.
const json* required(const json& j, const char* key, std::string& error) {
  const auto it = j.find(key);
  if (it != j.end()) return &*it;
  error = std::string("missing \"") + key + "\"";
  return nullptr;
}

std::optional<double> number_in(const json& j, const char* key, double lo, double hi,
                                const char* unit, std::string& error) {
  const json* it = required(j, key, error);
  if (!it) return std::nullopt;
  if (!it->is_number()) {
    error = std::string("\"") + key + "\" must be a number";
    return std::nullopt;
  }
  const double v = it->get<double>();
  if (!(std::isfinite(v) && v >= lo && v <= hi)) {
    std::ostringstream s;
    s << "\"" << key << "\" = " << v << " is outside the device's range "
      << range_text(lo, hi, unit);
    error = s.str();
    return std::nullopt;
  }
  return v;
}

template <typename Kind>
std::optional<Kind> kind_of(const json& j, const char* key, const std::vector<Kind>& kinds,
                            std::string& error) {
  const json* it = required(j, key, error);
  if (!it) return std::nullopt;
  if (!it->is_string()) {
    error = std::string("\"") + key + "\" must be a string";
    return std::nullopt;
  }
  const auto& s = it->get_ref<const std::string&>();
  std::string names;
  for (const Kind k : kinds) {
    if (s == name(k)) return k;
    names += (names.empty() ? "" : ", ") + std::string(name(k));
  }
  error = std::string("unknown ") + key + " (one of: " + names + ")";
  return std::nullopt;
}

}  // namespace

const char* name(ExerciseKind e) {
  switch (e) {
    case ExerciseKind::kClock:
      return "clock";
    case ExerciseKind::kCircle:
      return "circle";
    case ExerciseKind::kBall:
      return "ball";
  }
  return "?";
}

const char* name(ControllerKind c) {
  switch (c) {
    case ControllerKind::kImpedance:
      return "impedance";
    case ControllerKind::kCompliance:
      return "compliance";
  }
  return "?";
}

const std::vector<ExerciseKind>& all_exercises() {
  static const std::vector<ExerciseKind> kAll = {ExerciseKind::kClock, ExerciseKind::kCircle,
                                                 ExerciseKind::kBall};
  return kAll;
}

const std::vector<ControllerKind>& all_controllers() {
  static const std::vector<ControllerKind> kAll = {ControllerKind::kImpedance,
                                                   ControllerKind::kCompliance};
  return kAll;
}

Validated<StartCommand> parse_start(std::string_view body, const CommandLimits& limits) {
  Validated<StartCommand> out;
  const auto j = parse_object(body, out.error);
  if (!j) return out;
  out.error = unknown_key(*j, {"exercise", "controller", "kp", "kd"});
  if (!out.error.empty()) return out;
  const auto exercise = kind_of(*j, "exercise", all_exercises(), out.error);
  if (!exercise) return out;
  const auto controller = kind_of(*j, "controller", all_controllers(), out.error);
  if (!controller) return out;
  const auto kp =
      number_in(*j, "kp", limits.kp_min_n_per_m, limits.kp_max_n_per_m, "N/m", out.error);
  if (!kp) return out;
  const auto kd =
      number_in(*j, "kd", limits.kd_min_ns_per_m, limits.kd_max_ns_per_m, "N s/m", out.error);
  if (!kd) return out;
  out.value = StartCommand{*exercise, *controller, *kp, *kd};
  return out;
}

Validated<PatientCommand> parse_patient(std::string_view body, const CommandLimits& limits) {
  Validated<PatientCommand> out;
  const auto j = parse_object(body, out.error);
  if (!j) return out;
  out.error = unknown_key(*j, {"x"});
  if (!out.error.empty()) return out;
  const json* it = required(*j, "x", out.error);
  if (!it) return out;
  PatientCommand cmd;
  if (it->is_null()) {
    cmd.release = true;
    out.value = cmd;
    return out;
  }
  const int m = limits.task_dims;
  if (!it->is_array() || static_cast<int>(it->size()) != m) {
    out.error = "\"x\" must be a list of " + std::to_string(m) + " numbers [m] (or null)";
    return out;
  }
  cmd.x.setZero(m);
  for (int a = 0; a < m; ++a) {
    const auto& v = (*it)[static_cast<size_t>(a)];
    if (!v.is_number()) {
      out.error = "\"x\" must be a list of " + std::to_string(m) + " numbers [m] (or null)";
      return out;
    }
    const double x = v.get<double>();
    if (!(std::isfinite(x) && x >= limits.x_min[a] && x <= limits.x_max[a])) {
      std::ostringstream s;
      s << "\"x\"[" << a << "] = " << x << " is outside the workspace "
        << range_text(limits.x_min[a], limits.x_max[a], "m");
      out.error = s.str();
      return out;
    }
    cmd.x[a] = x;
  }
  out.value = cmd;
  return out;
}

std::string check_no_parameters(std::string_view body) {
  if (body.find_first_not_of(" \t\r\n") == std::string_view::npos) return "";
  std::string error;
  const auto j = parse_object(body, error);
  if (!j) return error;
  if (!j->empty()) return unknown_key(*j, {});
  return "";
}

}  // namespace rehab::console
