#include "rehab/io/json_record.hpp"

#include <algorithm>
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

void JsonRecord::names(const std::string& key, const std::vector<std::string>& expected) const {
  const auto& v = at(key);
  std::string want;
  for (const auto& e : expected) want += (want.empty() ? "" : ", ") + e;
  const std::string device = " (the device's joints are [" + want + "])";
  if (!v.is_array()) fail(key, "expected a list of joint names" + device);
  for (size_t i = 0; i < v.size(); ++i)
    if (!v[i].is_string()) fail(key, "entry " + std::to_string(i) + " is not a name" + device);
  for (size_t i = 0; i < std::max(v.size(), expected.size()); ++i) {
    if (i >= v.size()) fail(key, "joint '" + expected[i] + "' is missing" + device);
    const auto got = v[i].get<std::string>();
    const std::string shown = got.size() <= 40 ? got : got.substr(0, 40) + "...";
    if (i >= expected.size()) fail(key, "extra joint '" + shown + "'" + device);
    if (got != expected[i])
      fail(key, "entry " + std::to_string(i) + " is '" + shown + "', not '" + expected[i] + "'" +
                    device);
  }
}

namespace {

using Segments = std::vector<std::string>;

/// "a.b[].c" -> {"a", "b", "[]", "c"}.
Segments split_pattern(const std::string& pattern) {
  Segments out;
  size_t pos = 0;
  while (pos <= pattern.size()) {
    const size_t dot = std::min(pattern.find('.', pos), pattern.size());
    std::string part = pattern.substr(pos, dot - pos);
    const bool list = part.size() > 2 && part.compare(part.size() - 2, 2, "[]") == 0;
    if (list) part.resize(part.size() - 2);
    out.push_back(part);
    if (list) out.push_back("[]");
    pos = dot + 1;
  }
  return out;
}

/// Whether `pattern` starts with `path` (segment by segment, `*` matching any key).
bool extends(const Segments& pattern, const Segments& path) {
  if (pattern.size() < path.size()) return false;
  for (size_t i = 0; i < path.size(); ++i)
    if (pattern[i] != path[i] && !(pattern[i] == "*" && path[i] != "[]")) return false;
  return true;
}

bool any_extends(const std::vector<Segments>& patterns, const Segments& path, bool strictly) {
  for (const auto& p : patterns)
    if (extends(p, path) && (!strictly || p.size() > path.size())) return true;
  return false;
}

void check_keys(const JsonRecord& r, const nlohmann::json& node, const std::string& shown,
                Segments& path, const std::vector<Segments>& patterns) {
  if (node.is_object()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      path.push_back(it.key());
      const std::string name = shown.empty() ? it.key() : shown + "." + it.key();
      if (!any_extends(patterns, path, false))
        r.fail(name.size() <= 120 ? name : name.substr(0, 120) + "...",
               "unknown key (not part of this record's format)");
      if (any_extends(patterns, path, true)) check_keys(r, *it, name, path, patterns);
      path.pop_back();
    }
  } else if (node.is_array()) {
    path.push_back("[]");
    if (any_extends(patterns, path, true))
      for (size_t i = 0; i < node.size(); ++i)
        check_keys(r, node[i], shown + "[" + std::to_string(i) + "]", path, patterns);
    path.pop_back();
  }
}

}  // namespace

void JsonRecord::refuse_unknown_keys(const std::vector<std::string>& allowed) const {
  std::vector<Segments> patterns;
  for (const auto& a : allowed) patterns.push_back(split_pattern(a));
  Segments path;
  check_keys(*this, root_, "", path, patterns);
}

}  // namespace rehab::io
