#include "rehab/io/json_record.hpp"

#include <cmath>

#include "rehab/core/error.hpp"
#include "rehab/core/yaml.hpp"

namespace rehab::io {

JsonRecord JsonRecord::read(const std::string& path) {
  const std::string text = core::read_text_file(path, kMaxRecordBytes);
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // nlohmann's text starts with "[json.exception.parse_error.101] "; keep the plain part.
    std::string what = e.what();
    const auto close = what.find("] ");
    if (close != std::string::npos) what = what.substr(close + 2);
    if (what.size() > 300) what = what.substr(0, 300) + "...";
    throw ConfigError(path, "", "not valid JSON: " + what);
  }
  if (!root.is_object()) throw ConfigError(path, "", "expected a JSON object at the top level");
  return JsonRecord(std::move(root), path);
}

void JsonRecord::fail(const std::string& key, const std::string& reason) const {
  throw ConfigError(file_, key, reason);
}

const nlohmann::json* JsonRecord::find(const std::string& key) const {
  const nlohmann::json* node = &root_;
  size_t pos = 0;
  while (true) {
    const size_t dot = key.find('.', pos);
    const std::string part =
        key.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos);
    if (!node->is_object() || !node->contains(part)) return nullptr;
    node = &(*node)[part];
    if (dot == std::string::npos) return node;
    pos = dot + 1;
  }
}

bool JsonRecord::has(const std::string& key) const {
  return find(key) != nullptr;
}

const nlohmann::json& JsonRecord::at(const std::string& key) const {
  const nlohmann::json* node = find(key);
  if (!node) fail(key, "missing");
  return *node;
}

double JsonRecord::number(const std::string& key) const {
  const auto& v = at(key);
  if (!v.is_number()) fail(key, "expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(key, "must be finite");
  return d;
}

double JsonRecord::positive(const std::string& key) const {
  const double d = number(key);
  if (!(d > 0.0)) fail(key, "must be > 0");
  return d;
}

long JsonRecord::count(const std::string& key, long lo, long hi) const {
  const double d = number(key);
  if (d != std::floor(d) || d < static_cast<double>(lo) || d > static_cast<double>(hi))
    fail(key, "expected a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
  return static_cast<long>(d);
}

std::string JsonRecord::text(const std::string& key) const {
  const auto& v = at(key);
  if (!v.is_string()) fail(key, "expected a string");
  return v.get<std::string>();
}

std::vector<double> JsonRecord::numbers(const std::string& key, size_t n) const {
  const auto& v = at(key);
  if (!v.is_array() || v.size() != n)
    fail(key, "expected a list of " + std::to_string(n) + " numbers");
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) {
    if (!v[i].is_number()) fail(key, "entry " + std::to_string(i) + " is not a number");
    out[i] = v[i].get<double>();
    if (!std::isfinite(out[i])) fail(key, "entry " + std::to_string(i) + " must be finite");
  }
  return out;
}

VecJ JsonRecord::vec(const std::string& key, int n) const {
  const auto v = numbers(key, static_cast<size_t>(n));
  return Eigen::Map<const VecJ>(v.data(), n);
}

VecJ JsonRecord::non_negative_vec(const std::string& key, int n) const {
  VecJ v = vec(key, n);
  for (int i = 0; i < n; ++i)
    if (!(v[i] >= 0.0)) fail(key, "entry " + std::to_string(i) + " must be >= 0");
  return v;
}

}  // namespace rehab::io
