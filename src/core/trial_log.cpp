#include "rehab/core/trial_log.hpp"

#include <cassert>

namespace rehab::core {

int TrialLog::add_column(const std::string& name, const std::string& unit) {
  assert(data_.empty());
  names_.push_back(name);
  units_.push_back(unit);
  return static_cast<int>(names_.size()) - 1;
}

int TrialLog::find(const std::string& name) const {
  for (size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == name) return static_cast<int>(i);
  return -1;
}

std::vector<double> TrialLog::column(int c) const {
  std::vector<double> out(rows());
  for (size_t r = 0; r < rows(); ++r) out[r] = at(r, c);
  return out;
}

}  // namespace rehab::core
