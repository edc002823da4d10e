// JSON helpers shared by records and results: a fixed-capacity vector as a JSON list.
#pragma once

#include <nlohmann/json.hpp>

#include "rehab/core/types.hpp"

namespace rehab::core {

inline nlohmann::ordered_json to_json_list(const VecJ& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

}  // namespace rehab::core
