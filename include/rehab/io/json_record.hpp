// Strict reading of a JSON record file (calibration records): the file is size-checked and read
// with plain-worded errors, parsed, and every value is fetched by dotted key with its type,
// finiteness, length and range checked. Every failure is a ConfigError naming the file and key.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/core/types.hpp"

namespace rehab::io {

inline constexpr size_t kMaxRecordBytes = 16 << 20;

class JsonRecord {
 public:
  /// Reads and parses `path`; the top level must be an object.
  static JsonRecord read(const std::string& path);
  JsonRecord(nlohmann::json root, std::string file)
      : root_(std::move(root)), file_(std::move(file)) {}

  bool has(const std::string& key) const;
  const nlohmann::json& at(const std::string& key) const;
  double number(const std::string& key) const;
  double positive(const std::string& key) const;
  /// A whole number in [lo, hi].
  long count(const std::string& key, long lo, long hi) const;
  std::string text(const std::string& key) const;
  /// A list of exactly n finite numbers (any length; vec() for joint vectors).
  std::vector<double> numbers(const std::string& key, size_t n) const;
  VecJ vec(const std::string& key, int n) const;
  VecJ non_negative_vec(const std::string& key, int n) const;
  /// A list of strings equal to `expected` (the device's joint names, in order); the message
  /// names the first entry that differs, a missing one or an extra one.
  void names(const std::string& key, const std::vector<std::string>& expected) const;
  /// Refuses any key of the file that `allowed` does not name. A pattern is a dotted path;
  /// `name[]` stands for every element of the list `name`, `*` for any one key. A key is known
  /// when a pattern names it or a key below it; the keys inside a value are checked only where
  /// a pattern names one of them (so `a.b` alone leaves the contents of b free). The message
  /// names the key with its list indices (`friction.static_trials[2].extra`).
  void refuse_unknown_keys(const std::vector<std::string>& allowed) const;
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;

 private:
  const nlohmann::json* find(const std::string& key) const;
  nlohmann::json root_;
  std::string file_;
};

}  // namespace rehab::io
