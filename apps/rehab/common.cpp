#include "common.hpp"

#include <iostream>
#include <sstream>

#include "rehab/io/output.hpp"

namespace rehab::cli {

void add_common(CLI::App* app, CommonOptions& o) {
  app->add_option("--device", o.device, "built-in device name or path to a device folder")
      ->capture_default_str();
  app->add_option("--set", o.sets,
                  "override a parameter by its dotted path, e.g. "
                  "--set plant.friction.coulomb=[3.0,1.5] (repeatable; see `rehab params`)");
  app->add_option("--seed", o.seed, "random seed (same seed, same numbers)")->capture_default_str();
  app->add_option("--out", o.out, "write time series (CSV), metadata (JSON) and plots here");
  app->add_flag("--json", o.json, "print exactly one JSON object on stdout");
}

model::Device load(const CommonOptions& o, const std::vector<std::string>& extra) {
  std::vector<std::string> all = o.sets;
  all.insert(all.end(), extra.begin(), extra.end());
  return model::load_device(o.device, all);
}

void print_json(const nlohmann::ordered_json& j) {
  std::cout << j.dump(2) << std::endl;
}

void write_metadata(const CommonOptions& o, const model::Device& dev, const std::string& command,
                    const nlohmann::ordered_json& result) {
  if (o.out.empty()) return;
  io::ensure_dir(o.out);
  nlohmann::ordered_json meta = io::run_metadata(dev, o.seed, command);
  meta["result"] = result;
  io::write_file_atomic(o.out + "/metadata.json", meta.dump(2) + "\n");
}

std::string repeat_list(double v, int n) {
  std::ostringstream s;
  s.precision(17);
  s << "[";
  for (int i = 0; i < n; ++i) s << (i ? "," : "") << v;
  s << "]";
  return s.str();
}

}  // namespace rehab::cli
