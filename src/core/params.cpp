#include "rehab/core/params.hpp"

#include <cmath>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/core/yaml.hpp"

namespace rehab::core {
namespace {

const char* type_name(const nlohmann::ordered_json& v) {
  if (v.is_number()) return "number";
  if (v.is_boolean()) return "boolean";
  if (v.is_string()) return "string";
  if (v.is_array()) return "list";
  if (v.is_object()) return "table";
  return "null";
}

}  // namespace

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  return parts;
}

nlohmann::ordered_json parse_override_value(const std::string& text, const std::string& origin,
                                            const std::string& key) {
  try {
    YamlDocument doc = parse_yaml_strict(text, origin);
    return std::move(doc.root);
  } catch (const ConfigError& e) {
    throw ConfigError(origin, key, "cannot read the value '" + text + "': " + e.reason());
  }
}

ParamTree ParamTree::from_yaml_file(const std::string& path) {
  YamlDocument doc = read_yaml_file(path);
  return ParamTree(std::move(doc.root), path, std::move(doc.key_lines));
}

std::string ParamTree::origin(const std::string& key) const {
  const std::string full = prefix_.empty() ? key : prefix_ + "." + key;
  // The nearest overridden key on the path (an override of a table covers its leaves).
  for (std::string k = full;;) {
    auto it = override_origin_.find(k);
    if (it != override_origin_.end()) return it->second;
    const auto dot = k.rfind('.');
    if (dot == std::string::npos) break;
    k = k.substr(0, dot);
  }
  auto line = key_lines_.find(full);
  if (line != key_lines_.end()) return source_ + ":" + std::to_string(line->second);
  return source_;
}

void ParamTree::fail(const std::string& key, const std::string& reason) const {
  throw ConfigError(origin(key), prefix_.empty() ? key : prefix_ + "." + key, reason);
}

const nlohmann::ordered_json* ParamTree::find(const std::string& key) const {
  const nlohmann::ordered_json* node = &root_;
  for (const auto& part : split_key(key)) {
    if (!node->is_object() || !node->contains(part)) return nullptr;
    node = &(*node)[part];
  }
  return node;
}

const nlohmann::ordered_json& ParamTree::at(const std::string& key) const {
  const auto* node = find(key);
  if (!node) fail(key, "missing");
  return *node;
}

bool ParamTree::has(const std::string& key) const {
  return find(key) != nullptr;
}

void ParamTree::assign(const std::string& key, nlohmann::ordered_json value,
                       const std::string& origin) {
  nlohmann::ordered_json* node = &root_;
  for (const auto& part : split_key(key)) {
    if (!node->is_object()) *node = nlohmann::ordered_json::object();
    node = &(*node)[part];
  }
  *node = std::move(value);
  override_origin_[prefix_.empty() ? key : prefix_ + "." + key] = origin;
}

void ParamTree::erase(const std::string& key) {
  const auto parts = split_key(key);
  nlohmann::ordered_json* node = &root_;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    if (!node->is_object() || !node->contains(parts[i])) return;
    node = &(*node)[parts[i]];
  }
  if (node->is_object()) node->erase(parts.back());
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

std::vector<double> ParamTree::numbers_or_one(const std::string& key, int size) const {
  const auto& v = at(key);
  if (v.is_number()) {
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(key, "must be finite");
    return std::vector<double>(static_cast<size_t>(std::max(size, 0)), d);
  }
  return numbers(key, size);
}

ParamTree ParamTree::subtree(const std::string& key) const {
  ParamTree t(at(key), source_, key_lines_);
  t.prefix_ = prefix_.empty() ? key : prefix_ + "." + key;
  t.override_origin_ = override_origin_;
  return t;
}

}  // namespace rehab::core
