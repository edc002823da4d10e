// Schema of a parameter file: every key declared once, with its type, unit, allowed range,
// length (per joint, per task axis, fixed or bounded), the feature (block) it belongs to, whether
// it is required there, and its documentation line. `validate` checks a whole parameter tree
// against it and collects every problem (unknown keys, missing keys, wrong types, lengths,
// non-finite values, ranges, fractional counts), so that `rehab check` can list them all at once.
// docs/CONFIG.md is generated from the same table (`schema_markdown`).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "rehab/core/params.hpp"

namespace rehab::core {

enum class ValueKind { kNumber, kInteger, kBoolean, kText, kChoice, kNumberList, kIntegerList };
/// kOneOrPerTaskAxis: a single number (the same on every task axis) or one per task axis.
enum class LengthRule { kScalar, kPerJoint, kPerTaskAxis, kOneOrPerTaskAxis, kFixed, kBounded };

/// Allowed interval of a number (or of every list entry).
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  static Range any() { return {}; }
  static Range at_least(double lo) { return {lo, std::numeric_limits<double>::infinity()}; }
  /// (0, hi]
  static Range positive(double hi) { return {0.0, hi, true, false}; }
  /// [0, hi]
  static Range non_negative(double hi) { return {0.0, hi}; }
  /// [lo, hi]
  static Range closed(double lo, double hi) { return {lo, hi}; }
  /// (lo, hi)
  static Range open(double lo, double hi) { return {lo, hi, true, true}; }
  bool contains(double v) const;
  std::string describe() const;  ///< "(0, 600]" etc.
};

struct KeySpec {
  std::string key;      ///< dotted path
  std::string feature;  ///< block it belongs to ("device" = every device file)
  ValueKind kind = ValueKind::kNumber;
  LengthRule length = LengthRule::kScalar;
  int min_len = 0, max_len = 0;  ///< kFixed: both equal; kBounded: the bounds
  Range range;
  std::string unit;                  ///< SI unit, "-" for dimensionless, "" for text
  std::vector<std::string> choices;  ///< kChoice
  bool required = true;              ///< within its feature
  std::string doc;
};

/// One problem found in a parameter tree.
struct Problem {
  std::string source;  ///< file path or `--set KEY`
  std::string key;
  std::string reason;
  std::string describe() const;
};

/// Sizes that per-joint and per-axis lists must have (0 = unknown: not checked).
struct SchemaDims {
  int joints = 0;
  int task_axes = 0;
};

class Schema {
 public:
  explicit Schema(std::vector<KeySpec> keys, std::vector<std::string> feature_docs = {});
  const std::vector<KeySpec>& keys() const { return keys_; }
  const KeySpec* find(const std::string& key) const;
  /// True if `key` is a declared key or a table above declared keys.
  bool is_table(const std::string& key) const;
  /// Features present in a tree: those with at least one key present.
  std::vector<std::string> features_present(const ParamTree& tree) const;
  /// Appends every problem of `tree` to `problems`.
  void validate(const ParamTree& tree, const SchemaDims& dims,
                std::vector<Problem>& problems) const;
  /// Checks one value for `key` (type, finiteness, range, length); empty = fine.
  std::string check_value(const KeySpec& spec, const nlohmann::ordered_json& v,
                          const SchemaDims& dims) const;
  /// Markdown reference: one table per feature.
  std::string markdown(const std::string& title, const std::string& intro) const;

 private:
  std::vector<KeySpec> keys_;
  std::vector<std::string> feature_docs_;  ///< "feature: description" lines
};

/// Throws ConfigError listing every problem (a single one keeps its source and key); no-op if none.
void throw_if_any(const std::vector<Problem>& problems);

}  // namespace rehab::core
