// libFuzzer target: the calibration readers (`--calibration FILE`). The input is the file's
// content; it is written to a per-process temporary file and read with both readers, each for
// its built-in device (loaded once): rehab::experiments::read_calibration() (the CBM-Motus
// power-on calibration) and read_exo_calibration() (the TTI-Exo ramp friction). Bad input must
// throw rehab::ConfigError; anything else escaping is a bug. A record that reads must also
// serialize again.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/model/device.hpp"

namespace {

std::string g_path;  // the input, in the per-process scratch folder
std::unique_ptr<rehab::model::Device> g_motus, g_exo;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_path = rehab::fuzz::make_scratch_dir("rehab-fuzz-calibration") + "/calibration.json";
  // Not caught: the built-in devices must load.
  const std::string devices = REHAB_DEVICES_DIR;
  g_motus =
      std::make_unique<rehab::model::Device>(rehab::model::load_device(devices + "/cbm-motus"));
  g_exo = std::make_unique<rehab::model::Device>(rehab::model::load_device(devices + "/tti-exo"));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rehab::fuzz::write_or_abort(g_path, std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    const auto rec = rehab::experiments::read_calibration(g_path, *g_motus);
    (void)rec.friction_model();
    if (rehab::experiments::calibration_json(rec).dump().empty()) std::abort();
  } catch (const rehab::ConfigError&) {
    // Bad input, reported the way the CLI reports it: fine.
  }
  try {
    (void)rehab::experiments::read_exo_calibration(g_path, *g_exo);
  } catch (const rehab::ConfigError&) {
  }
  return 0;
}
