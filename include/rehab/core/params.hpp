// ParamTree: the full parameter tree of a device (actuation, sensing, plant truth, controller
// model, safety, controller defaults, exercises, subject). It is read from a device.yaml (strict
// YAML, core/yaml.hpp), changed by `--set key=value` overrides, checked once against the device
// schema at load (model/device_schema.hpp), printed by `rehab params` and stored in every run's
// metadata. Every key remembers where its value came from (the file and line, or the option that
// set it), so that an error names the right place. Typed structs are built from it once, at
// load; nothing in the real-time path looks a key up.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace rehab::core {

class ParamTree {
 public:
  ParamTree() = default;
  ParamTree(nlohmann::ordered_json root, std::string source,
            std::map<std::string, int> key_lines = {})
      : root_(std::move(root)), source_(std::move(source)), key_lines_(std::move(key_lines)) {}

  /// Reads a YAML file (strict, see core/yaml.hpp) into a tree. Throws ConfigError.
  static ParamTree from_yaml_file(const std::string& path);

  /// Sets `key` (creating the tables on its path) to `value`; `origin` names where the value
  /// came from in error messages (e.g. "--set controller.kp" or "--kp").
  void assign(const std::string& key, nlohmann::ordered_json value, const std::string& origin);

  /// Removes `key` (a value or a table) if present.
  void erase(const std::string& key);
  bool has(const std::string& key) const;
  /// The raw value at `key`, or nullptr if absent.
  const nlohmann::ordered_json* find(const std::string& key) const;
  double number(const std::string& key) const;
  /// A positive (> 0) finite number.
  double positive(const std::string& key) const;
  /// A finite number >= 0.
  double non_negative(const std::string& key) const;
  bool boolean(const std::string& key) const;
  std::string text(const std::string& key) const;
  /// A list of numbers; when `size` >= 0 the list must have exactly that many entries.
  std::vector<double> numbers(const std::string& key, int size = -1) const;
  /// A list of `size` numbers, or one number meaning the same on all `size` entries (keys of
  /// LengthRule::kOneOrPerTaskAxis).
  std::vector<double> numbers_or_one(const std::string& key, int size) const;
  /// Subtree at `key` (a copy, with the same origins).
  ParamTree subtree(const std::string& key) const;

  const nlohmann::ordered_json& json() const { return root_; }
  const std::string& source() const { return source_; }
  /// Where the value of `key` came from: "FILE:LINE", "FILE", or the option that set it.
  std::string origin(const std::string& key) const;
  /// Keys set by an option rather than by the file, with that option.
  const std::map<std::string, std::string>& overrides() const { return override_origin_; }

  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;

 private:
  const nlohmann::ordered_json& at(const std::string& key) const;
  nlohmann::ordered_json root_ = nlohmann::ordered_json::object();
  std::string source_;
  std::string prefix_;  ///< dotted path of this subtree in the full tree ("" for the root)
  std::map<std::string, int> key_lines_;                ///< full dotted key -> line
  std::map<std::string, std::string> override_origin_;  ///< full dotted key -> option
};

/// Splits "a.b.c" into its parts.
std::vector<std::string> split_key(const std::string& key);

/// Parses the value text of a `--set key=value` (YAML syntax: 3.5, [1, 2], true, text).
/// Throws ConfigError naming `origin`.
nlohmann::ordered_json parse_override_value(const std::string& text, const std::string& origin,
                                            const std::string& key);

}  // namespace rehab::core
