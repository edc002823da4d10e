#include "common.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {
namespace {

std::string shown(const std::string& s) {
  return s.size() <= 60 ? "'" + s + "'" : "'" + s.substr(0, 40) + "...'";
}

}  // namespace

void add_seed(CLI::App* app, uint64_t& seed) {
  app->add_option_function<std::string>(
         "--seed",
         [&seed](const std::string& s) {
           // Digits only: strtoull would wrap "-1" to 2^64-1 and read "" as 0.
           if (s.empty() || s.size() > 20 || s.find_first_not_of("0123456789") != std::string::npos)
             throw CLI::ValidationError("--seed",
                                        "expected a whole number from 0 to "
                                        "18446744073709551615, got " +
                                            shown(s));
           errno = 0;
           const unsigned long long v = std::strtoull(s.c_str(), nullptr, 10);
           if (errno == ERANGE)
             throw CLI::ValidationError("--seed", "larger than 18446744073709551615");
           seed = v;
         },
         "random seed: a whole number >= 0 (same seed, same numbers; default 1)")
      ->type_name("N");
}

CLI::Option* add_number(CLI::App* app, const std::string& name, std::optional<double>& value,
                        const std::string& help, double lo, double hi) {
  return app
      ->add_option_function<std::string>(
          name,
          [&value, name, lo, hi](const std::string& s) {
            char* end = nullptr;
            const double v = std::strtod(s.c_str(), &end);
            if (s.empty() || end == s.c_str() || *end != '\0')
              throw CLI::ValidationError(name, "expected a number, got " + shown(s));
            if (!std::isfinite(v))
              throw CLI::ValidationError(name, "must be a finite number, got " + shown(s));
            if (!(v >= lo && v <= hi)) {
              std::ostringstream r;
              r << "must lie in [" << lo << ", " << hi << "], got " << s;
              throw CLI::ValidationError(name, r.str());
            }
            value = v;
          },
          help)
      ->type_name("X");
}

void add_common(CLI::App* app, CommonOptions& o) {
  app->add_option("--device", o.device, "built-in device name or path to a device folder")
      ->capture_default_str();
  app->add_option("--set", o.sets,
                  "override a parameter by its dotted path, e.g. "
                  "--set plant.friction.coulomb=[3.0,1.5] (repeatable; see `rehab params` and "
                  "docs/CONFIG.md)");
  add_seed(app, o.seed);
  app->add_option("--out", o.out,
                  "write time series (CSV), metadata (JSON) and plots into this folder (all or "
                  "nothing: a failed run leaves no files)");
  app->add_flag("--keep-plot-data", o.keep_plot_data,
                "keep gnuplot's scripts and data (.gp, .dat) in --out");
  app->add_flag("--json", o.json, "print exactly one JSON object on stdout");
}

model::Device load(const CommonOptions& o, const std::vector<model::Override>& extra) {
  std::vector<model::Override> all;
  for (const auto& s : o.sets) all.push_back({s, ""});
  all.insert(all.end(), extra.begin(), extra.end());
  return model::load_device_with(o.device, all);
}

std::unique_ptr<io::OutputFolder> open_output(const CommonOptions& o) {
  if (o.out.empty()) return nullptr;
  return io::OutputFolder::open(o.out, o.keep_plot_data);
}

void print_json(const nlohmann::ordered_json& j) {
  std::cout << j.dump(2) << std::endl;
  if (!std::cout) throw RunFailure("cannot write to standard output");
}

void write_metadata(io::OutputFolder* out, const CommonOptions& o, const model::Device& dev,
                    const std::string& command, const nlohmann::ordered_json& result,
                    bool completed) {
  if (!out) return;
  nlohmann::ordered_json meta = io::run_metadata(dev, o.seed, command);
  meta["completed"] = completed;
  meta["result"] = result;
  io::write_file_atomic(out->path("metadata.json"), meta.dump(2) + "\n");
}

std::string repeat_list(double v, int n) {
  std::ostringstream s;
  s.precision(17);
  s << "[";
  for (int i = 0; i < n; ++i) s << (i ? "," : "") << v;
  s << "]";
  return s.str();
}

std::vector<std::string> subcommand_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(sub->get_name());
  return names;
}

void add_crosstalk_calibration(CLI::App* app, CommonOptions& o) {
  app->add_option("--calibration", o.calibration,
                  "torque-sensor crosstalk record (crosstalk_calibration.json from `rehab identify "
                  "crosstalk --out DIR`); without it the power-on calibration (414 poses, about "
                  "10 s) runs first");
}

experiments::CrosstalkCalibration crosstalk_calibration(const CommonOptions& o,
                                                        const model::Device& dev,
                                                        io::OutputFolder* out) {
  auto c = experiments::obtain_crosstalk(dev, o.seed, o.calibration);
  if (out && o.calibration.empty())
    experiments::write_crosstalk_calibration(c, out->path("crosstalk_calibration.json"));
  return c;
}

}  // namespace rehab::cli
