// What the console tests share: the built-in CBM-Motus and its power-on calibration (run once
// per test process: it takes a few seconds).
#pragma once

#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/model/device.hpp"

namespace rehab::console::test_fixture {

inline const model::Device& motus() {
  static const model::Device dev = model::load_device("cbm-motus");
  return dev;
}

inline const experiments::CalibrationRecord& calibration() {
  static const experiments::CalibrationRecord rec = experiments::run_calibration(motus(), 1, true);
  return rec;
}

}  // namespace rehab::console::test_fixture
