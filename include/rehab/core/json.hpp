// JSON helpers shared by records and results: a fixed-capacity vector as a JSON list, a number
// that may be undefined (NaN, inf) as null.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>

#include "rehab/core/types.hpp"

namespace rehab::core {

/// A joint or task vector (VecJ, VecT) as a JSON list.
template <typename Derived>
nlohmann::ordered_json to_json_list(const Eigen::MatrixBase<Derived>& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

/// `v`, or null when it is not finite (a quantity that could not be determined).
inline nlohmann::ordered_json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

}  // namespace rehab::core
