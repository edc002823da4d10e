#include "rehab/io/calibration_unit.hpp"

namespace rehab::io {

std::string simulated_unit_identity(uint64_t seed) {
  return "seed " + std::to_string(seed);
}

nlohmann::ordered_json calibration_unit_json(const CalibrationUnit& unit) {
  return {{"device", unit.device}, {"identity", unit.identity}};
}

CalibrationUnit read_calibration_unit(const JsonRecord& r, const std::string& device) {
  if (!r.at("unit").is_object())
    r.fail("unit", "expected an object {\"device\": NAME, \"identity\": \"seed N\" or a serial}");
  r.refuse_unknown_keys({"unit.device", "unit.identity", "*"});
  auto plain = [&](const std::string& key) {
    const std::string v = r.text(key);
    // Printed in warnings and stored in the JSON: no control characters, bounded.
    bool ok = !v.empty() && v.size() <= 128;
    for (unsigned char ch : v) ok = ok && ch >= 0x20 && ch != 0x7f;
    if (!ok) r.fail(key, "expected plain text of 1 to 128 printable characters");
    return v;
  };
  CalibrationUnit u{plain("unit.device"), plain("unit.identity")};
  if (u.device != device)
    r.fail("unit.device",
           "the unit is a '" + u.device + "', but the record is for '" + device + "'");
  return u;
}

std::optional<bool> calibration_unit_matches(const std::optional<CalibrationUnit>& made_on,
                                             const std::optional<CalibrationUnit>& robot) {
  if (!made_on || !robot) return std::nullopt;
  return made_on->device == robot->device && made_on->identity == robot->identity;
}

std::string describe(const CalibrationUnit& unit) {
  return unit.device + " " + unit.identity;
}

}  // namespace rehab::io
