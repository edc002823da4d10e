// TrialLog: a column table of named signals with units, filled once per control tick. Columns are
// declared before the run and rows reserved, so logging in the tick does not allocate.
#pragma once

#include <string>
#include <vector>

namespace rehab::core {

class TrialLog {
 public:
  /// Declares a column; returns its index. Only before the first row.
  int add_column(const std::string& name, const std::string& unit);
  void reserve(size_t rows) { data_.reserve(rows * names_.size()); }
  /// Starts a new row (all zero) and returns its index.
  size_t new_row() {
    data_.resize(data_.size() + names_.size(), 0.0);
    return rows() - 1;
  }
  void set(size_t row, int col, double v) { data_[row * names_.size() + col] = v; }
  double at(size_t row, int col) const { return data_[row * names_.size() + col]; }
  size_t rows() const { return names_.empty() ? 0 : data_.size() / names_.size(); }
  int cols() const { return static_cast<int>(names_.size()); }
  /// Column index by name; -1 if absent (not for the real-time path).
  int find(const std::string& name) const;
  const std::string& name(int c) const { return names_[c]; }
  const std::string& unit(int c) const { return units_[c]; }
  std::vector<double> column(int c) const;

 private:
  std::vector<std::string> names_, units_;
  std::vector<double> data_;
};

}  // namespace rehab::core
