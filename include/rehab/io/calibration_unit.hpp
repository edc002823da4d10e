// The unit a calibration record was made on, and whether a run applies it to that unit.
// A calibration identifies one unit (its friction, drive gains, sensor offsets lie anywhere in
// the design's spreads; each simulated seed draws another), so a record made on one unit and
// applied to another compensates the wrong friction without any error: measured, the clock's
// error with a seed-5 record on the sim-server's default unit was 5.2 mm instead of 1.4 mm.
// Every record names its unit as "unit": {"device": NAME, "identity": ID}, ID being "seed N"
// for a simulated unit and the robot's serial for hardware (docs/CALIBRATION.md). Used by the
// calibration readers and writers (experiments/) and the CLI, which compares the record's unit
// with the robot's before a run (warning on stderr, `calibration_unit_matches` in the JSON).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "rehab/io/json_record.hpp"

namespace rehab::io {

struct CalibrationUnit {
  std::string device;    ///< the device's name (device.yaml `name`)
  std::string identity;  ///< "seed N" (simulated unit) or the hardware's serial
};

/// The identity of the simulated unit that `seed` draws: "seed N".
std::string simulated_unit_identity(uint64_t seed);
/// {"device": ..., "identity": ...}
nlohmann::ordered_json calibration_unit_json(const CalibrationUnit& unit);
/// The record's "unit" object: exactly the keys device and identity, both plain printable text
/// of 1-128 characters, `device` equal to the record's device `device`. ConfigError(file, key).
CalibrationUnit read_calibration_unit(const JsonRecord& r, const std::string& device);
/// Whether a calibration made on `made_on` belongs to the unit `robot` (same device and same
/// identity). std::nullopt when either is unknown: a record older than the unit field, or a
/// robot that does not report who it is. The one comparison every run uses.
std::optional<bool> calibration_unit_matches(const std::optional<CalibrationUnit>& made_on,
                                             const std::optional<CalibrationUnit>& robot);
/// "cbm-motus seed 5" (for messages).
std::string describe(const CalibrationUnit& unit);

}  // namespace rehab::io
