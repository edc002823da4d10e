// libFuzzer target: the calibration readers (`--calibration FILE`). The input is the file's
// content; it is written to a per-process temporary file and read with both readers, each for
// its built-in device (loaded once): rehab::experiments::read_calibration() (the CBM-Motus
// power-on calibration) and read_exo_calibration() (the TTI-Exo ramp friction). Bad input must
// throw rehab::ConfigError; anything else escaping is a bug. A record that reads must also
// serialize again.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "rehab/core/error.hpp"
#include "rehab/experiments/calibration.hpp"
#include "rehab/experiments/exo.hpp"
#include "rehab/model/device.hpp"

namespace {

std::string g_dir, g_path;
std::unique_ptr<rehab::model::Device> g_motus, g_exo;

void remove_dir() {
  if (!g_dir.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(g_dir, ec);
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::string tmpl =
      (std::filesystem::temp_directory_path() / "rehab-fuzz-calibration-XXXXXX").string();
  if (!::mkdtemp(tmpl.data())) {
    std::perror("fuzz_calibration: mkdtemp");
    std::abort();
  }
  g_dir = tmpl;
  g_path = g_dir + "/calibration.json";
  std::atexit(remove_dir);
  // Not caught: the built-in devices must load.
  const std::string devices = REHAB_DEVICES_DIR;
  g_motus =
      std::make_unique<rehab::model::Device>(rehab::model::load_device(devices + "/cbm-motus"));
  g_exo = std::make_unique<rehab::model::Device>(rehab::model::load_device(devices + "/tti-exo"));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  {
    std::ofstream f(g_path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!f) {
      std::fprintf(stderr, "fuzz_calibration: cannot write %s\n", g_path.c_str());
      std::abort();
    }
  }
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
