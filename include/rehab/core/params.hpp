// ParamTree: the full, typed-at-load parameter tree of a device (actuation, sensing, plant truth,
// controller model, safety, controller defaults). It is read from a device.yaml, changed by
// `--set key=value` overrides (a leaf must exist and keep its type), printed by `rehab params`,
// and stored in every run's metadata. Typed structs are built from it once, at load; nothing in
// the real-time path looks a key up.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace rehab::core {

class ParamTree {
 public:
  ParamTree() = default;
  ParamTree(nlohmann::ordered_json root, std::string source)
      : root_(std::move(root)), source_(source) {}

  /// Reads a YAML file into a tree. Throws ConfigError on a parse error.
  static ParamTree from_yaml_file(const std::string& path);

  /// Applies one `key=value` override. The key must name an existing leaf; the value (YAML
  /// syntax: 3.5, [1, 2], true, text) must have the leaf's type and, for lists, its length.
  void set(const std::string& assignment);

  bool has(const std::string& key) const;
  double number(const std::string& key) const;
  /// A positive (> 0) finite number.
  double positive(const std::string& key) const;
  /// A finite number >= 0.
  double non_negative(const std::string& key) const;
  bool boolean(const std::string& key) const;
  std::string text(const std::string& key) const;
  /// A list of numbers; when `size` >= 0 the list must have exactly that many entries.
  std::vector<double> numbers(const std::string& key, int size = -1) const;
  /// Subtree at `key` (a copy).
  ParamTree subtree(const std::string& key) const;

  const nlohmann::ordered_json& json() const { return root_; }
  const std::string& source() const { return source_; }

  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;

 private:
  const nlohmann::ordered_json& at(const std::string& key) const;
  nlohmann::ordered_json root_ = nlohmann::ordered_json::object();
  std::string source_;
};

/// Converts a parsed YAML scalar text into JSON: number, bool, null, list, or string.
nlohmann::ordered_json parse_yaml_value(const std::string& text, const std::string& key);

}  // namespace rehab::core
