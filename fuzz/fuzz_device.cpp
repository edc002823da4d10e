// libFuzzer target: the device loader (device.yaml + model.xml + `--set` overrides).
// Input: <device.yaml text> NUL <model.xml text> [NUL <overrides, one `key=value` per line>].
// Without a NUL the whole input is device.yaml and model.xml is the built-in cbm-motus model, so
// that mutations of the YAML alone reach the deeper checks. Both files are written into one
// temporary folder per process and rehab::model::load_device() is called on it. Bad input must
// throw rehab::ConfigError; anything else escaping (another exception, a crash, a sanitizer
// report, a hang) is a bug. A device that loads must also serialize, as every run's
// metadata.json and `rehab params --json` do.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"
#include "rehab/model/device.hpp"

namespace {

std::string g_dir;          // the per-process device folder
std::string g_default_xml;  // devices/cbm-motus/model.xml

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_dir = rehab::fuzz::make_scratch_dir("rehab-fuzz-device");
  g_default_xml = read_text(std::string(REHAB_DEVICES_DIR) + "/cbm-motus/model.xml");
  if (g_default_xml.empty()) {
    std::fprintf(stderr, "fuzz_device: cannot read the built-in cbm-motus model.xml\n");
    std::abort();
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  std::string_view yaml = in, xml = g_default_xml, sets;
  if (const size_t a = in.find('\0'); a != std::string_view::npos) {
    yaml = in.substr(0, a);
    xml = in.substr(a + 1);
    if (const size_t b = xml.find('\0'); b != std::string_view::npos) {
      sets = xml.substr(b + 1);
      xml = xml.substr(0, b);
    }
  }
  std::vector<std::string> overrides;
  while (!sets.empty() && overrides.size() < 16) {
    const size_t nl = sets.find('\n');
    std::string_view line = sets.substr(0, nl);
    if (!line.empty()) overrides.emplace_back(line);
    if (nl == std::string_view::npos) break;
    sets.remove_prefix(nl + 1);
  }
  // A previous input may have replaced a file by something else; start from a clean folder.
  std::error_code ec;
  std::filesystem::remove_all(g_dir, ec);
  std::filesystem::create_directories(g_dir);
  rehab::fuzz::write_or_abort(g_dir + "/device.yaml", yaml);
  rehab::fuzz::write_or_abort(g_dir + "/model.xml", xml);
  try {
    const rehab::model::Device dev = rehab::model::load_device(g_dir, overrides);
    const std::string meta = rehab::io::run_metadata(dev, 1, "fuzz").dump(2);
    const std::string params = dev.params.json().dump(2);
    if (meta.empty() || params.empty()) std::abort();
  } catch (const rehab::ConfigError&) {
    // Bad input, reported the way the CLI reports it: fine.
  }
  return 0;
}
