#include "rehab/core/params.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <sstream>

#include "rehab/core/error.hpp"

namespace rehab::core {
namespace {

nlohmann::ordered_json scalar_to_json(const YAML::Node& node) {
  const std::string& s = node.Scalar();
  if (node.Tag() == "!") return s;  // quoted: always a string
  if (s == "null" || s == "~" || s.empty()) return nullptr;
  if (s == "true" || s == "True") return true;
  if (s == "false" || s == "False") return false;
  // A number only if the whole scalar parses as one.
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() && *end == '\0') return v;
  return s;
}

nlohmann::ordered_json yaml_to_json(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map: {
      nlohmann::ordered_json obj = nlohmann::ordered_json::object();
      for (const auto& kv : node) obj[kv.first.as<std::string>()] = yaml_to_json(kv.second);
      return obj;
    }
    case YAML::NodeType::Sequence: {
      nlohmann::ordered_json arr = nlohmann::ordered_json::array();
      for (const auto& item : node) arr.push_back(yaml_to_json(item));
      return arr;
    }
    case YAML::NodeType::Scalar:
      return scalar_to_json(node);
    default:
      return nullptr;
  }
}

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  return parts;
}

const char* type_name(const nlohmann::ordered_json& v) {
  if (v.is_number()) return "number";
  if (v.is_boolean()) return "boolean";
  if (v.is_string()) return "string";
  if (v.is_array()) return "list";
  if (v.is_object()) return "table";
  return "null";
}

}  // namespace

nlohmann::ordered_json parse_yaml_value(const std::string& text, const std::string& key) {
  try {
    return yaml_to_json(YAML::Load(text));
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set", key, "cannot parse value '" + text + "': " + e.msg);
  }
}

ParamTree ParamTree::from_yaml_file(const std::string& path) {
  try {
    YAML::Node node = YAML::LoadFile(path);
    if (!node.IsMap()) throw ConfigError(path, "", "top level must be a mapping");
    return ParamTree(yaml_to_json(node), path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path, "", "cannot open file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(path, "",
                      "YAML error at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

void ParamTree::fail(const std::string& key, const std::string& reason) const {
  throw ConfigError(source_, key, reason);
}

const nlohmann::ordered_json& ParamTree::at(const std::string& key) const {
  const nlohmann::ordered_json* node = &root_;
  for (const auto& part : split_key(key)) {
    if (!node->is_object() || !node->contains(part)) fail(key, "missing");
    node = &(*node)[part];
  }
  return *node;
}

bool ParamTree::has(const std::string& key) const {
  const nlohmann::ordered_json* node = &root_;
  for (const auto& part : split_key(key)) {
    if (!node->is_object() || !node->contains(part)) return false;
    node = &(*node)[part];
  }
  return true;
}

void ParamTree::set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set", assignment, "expected key=value");
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  nlohmann::ordered_json* node = &root_;
  for (const auto& part : split_key(key)) {
    if (!node->is_object() || !node->contains(part))
      throw ConfigError("--set", key, "unknown parameter (see `rehab params`)");
    node = &(*node)[part];
  }
  if (node->is_object()) throw ConfigError("--set", key, "is a table, not a value");
  nlohmann::ordered_json value = parse_yaml_value(text, key);
  const bool same_kind = (node->is_number() && value.is_number()) ||
                         (node->is_boolean() && value.is_boolean()) ||
                         (node->is_string() && value.is_string()) ||
                         (node->is_array() && value.is_array()) || node->is_null();
  if (!same_kind)
    throw ConfigError("--set", key,
                      std::string("expected a ") + type_name(*node) + ", got '" + text + "'");
  if (node->is_array()) {
    if (value.size() != node->size())
      throw ConfigError("--set", key,
                        "expected a list of " + std::to_string(node->size()) + " entries, got " +
                            std::to_string(value.size()));
    for (size_t i = 0; i < value.size(); ++i)
      if ((*node)[i].is_number() != value[i].is_number())
        throw ConfigError("--set", key, "entry " + std::to_string(i) + " has the wrong type");
  }
  *node = std::move(value);
}

double ParamTree::number(const std::string& key) const {
  const auto& v = at(key);
  if (!v.is_number()) fail(key, std::string("expected a number, got a ") + type_name(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(key, "must be finite");
  return d;
}

double ParamTree::positive(const std::string& key) const {
  const double d = number(key);
  if (!(d > 0.0)) fail(key, "must be > 0, got " + std::to_string(d));
  return d;
}

double ParamTree::non_negative(const std::string& key) const {
  const double d = number(key);
  if (!(d >= 0.0)) fail(key, "must be >= 0, got " + std::to_string(d));
  return d;
}

bool ParamTree::boolean(const std::string& key) const {
  const auto& v = at(key);
  if (!v.is_boolean()) fail(key, std::string("expected true/false, got a ") + type_name(v));
  return v.get<bool>();
}

std::string ParamTree::text(const std::string& key) const {
  const auto& v = at(key);
  if (!v.is_string()) fail(key, std::string("expected a string, got a ") + type_name(v));
  return v.get<std::string>();
}

std::vector<double> ParamTree::numbers(const std::string& key, int size) const {
  const auto& v = at(key);
  if (!v.is_array()) fail(key, std::string("expected a list of numbers, got a ") + type_name(v));
  if (size >= 0 && static_cast<int>(v.size()) != size)
    fail(key, "expected " + std::to_string(size) + " entries (one per joint), got " +
                  std::to_string(v.size()));
  std::vector<double> out;
  for (const auto& item : v) {
    if (!item.is_number()) fail(key, "every entry must be a number");
    const double d = item.get<double>();
    if (!std::isfinite(d)) fail(key, "every entry must be finite");
    out.push_back(d);
  }
  return out;
}

ParamTree ParamTree::subtree(const std::string& key) const {
  return ParamTree(at(key), source_);
}

}  // namespace rehab::core
