// `rehab devices` and `rehab params`: what devices exist and every parameter of one.
#include <filesystem>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/resources.hpp"

namespace rehab::cli {
namespace {

void print_tree(const nlohmann::ordered_json& j, const std::string& prefix) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it->is_object())
      print_tree(*it, key);
    else
      std::cout << key << " = " << it->dump() << "\n";
  }
}

}  // namespace

void register_devices(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "devices",
      "list the devices found by name: the folders of REHAB_DEVICE_PATH (':'-separated, searched "
      "first), then the built-in ones (share/rehab/devices beside the binary); each with its "
      "folder. A device folder that does not load is listed as broken with its first problem "
      "(exit 0: `rehab check --device PATH` lists them all and exits 2)");
  auto json = std::make_shared<bool>(false);
  sub->add_flag("--json", *json, "print exactly one JSON object on stdout");
  sub->callback([json] {
    nlohmann::json arr = nlohmann::json::array();
    nlohmann::json broken = nlohmann::json::array();
    for (const auto& d : model::find_devices()) {
      nlohmann::json entry = {{"name", d.name}, {"folder", d.folder}, {"path", d.dir}};
      if (d.shadowed) {
        entry["shadowed"] = true;  // an earlier folder's device of that name is the one used
        arr.push_back(entry);
        continue;
      }
      // One broken folder must not hide the others: the listing is how a user finds which.
      model::Device dev;
      std::vector<core::Problem> problems;
      try {
        model::validate_device(d.dir, {}, dev, problems);
      } catch (const ConfigError& e) {
        problems.push_back({e.file(), e.key(), e.reason()});
      }
      if (!problems.empty()) {
        entry["problem"] = problems.front().describe();
        entry["problems"] = problems.size();
        broken.push_back(entry);
        continue;
      }
      entry["description"] = dev.params.text("description");
      entry["dofs"] = dev.config.dofs;
      arr.push_back(entry);
    }
    if (*json) {
      print_json(
          {{"devices", arr}, {"broken", broken}, {"search_path", core::device_search_path()}});
      return;
    }
    for (const auto& folder : core::device_search_path()) {
      std::error_code ec;
      const bool exists = std::filesystem::is_directory(folder, ec);
      std::cout << folder << (exists ? ":" : ": (does not exist)") << "\n";
      for (const auto& d : arr) {
        if (d["folder"] != folder) continue;
        std::cout << "  " << d["name"].get<std::string>();
        if (d.contains("shadowed"))
          std::cout << "  (shadowed by an earlier folder of the search path)\n";
        else
          std::cout << "  (" << d["dofs"].get<int>() << " DoF)  "
                    << d["description"].get<std::string>() << "\n";
      }
      for (const auto& d : broken) {
        if (d["folder"] != folder) continue;
        const auto n = d["problems"].get<size_t>();
        std::cout << "  " << d["name"].get<std::string>()
                  << "  BROKEN: " << d["problem"].get<std::string>()
                  << (n > 1 ? " (and " + std::to_string(n - 1) + " more)" : "")
                  << "; see `rehab check --device " << d["path"].get<std::string>() << "`\n";
      }
    }
  });
}

void register_params(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "params",
      "print the full parameter tree of a device (after --set), validated exactly as every "
      "experiment validates it (see `rehab check`)");
  auto o = std::make_shared<CommonOptions>();
  sub->add_option("--device", o->device, "built-in device name or path")->capture_default_str();
  sub->add_option("--set", o->sets, "override a parameter (dotted path = value)");
  sub->add_flag("--json", o->json, "print exactly one JSON object on stdout");
  sub->callback([o] {
    const auto dev = load(*o);
    if (o->json) {
      print_json(dev.full_params());
      return;
    }
    std::cout << "# " << dev.config.yaml_path << "\n";
    print_tree(dev.full_params(), "");
  });
}

void register_check(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "check",
      "validate a device folder (device.yaml against the schema of docs/CONFIG.md, model.xml, "
      "cross-key rules) and list every problem found; exit 0 if none, 2 otherwise. "
      "--config-reference prints docs/CONFIG.md");
  auto o = std::make_shared<CommonOptions>();
  auto reference = std::make_shared<bool>(false);
  sub->add_option("--device", o->device, "built-in device name or path")->capture_default_str();
  sub->add_option("--set", o->sets, "override a parameter (dotted path = value)");
  sub->add_flag("--json", o->json, "print exactly one JSON object on stdout");
  sub->add_flag("--config-reference", *reference,
                "print the device.yaml reference (Markdown) generated from the schema");
  sub->callback([o, reference] {
    if (*reference) {
      std::cout << model::config_reference_markdown();
      return;
    }
    std::vector<model::Override> overrides;
    for (const auto& s : o->sets) overrides.push_back({s, ""});
    model::Device dev;
    std::vector<core::Problem> problems;
    model::validate_device(o->device, overrides, dev, problems);
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& p : problems)
      list.push_back({{"source", p.source}, {"key", p.key}, {"reason", p.reason}});
    if (!problems.empty()) {
      std::cerr << "rehab: configuration error: " << problems.size() << " problem"
                << (problems.size() == 1 ? "" : "s") << " in device '" << o->device << "':\n";
      for (const auto& p : problems) std::cerr << "  " << p.describe() << "\n";
      throw CheckFailed();
    }
    const auto features = model::device_schema().features_present(dev.params);
    if (o->json) {
      print_json({{"device", dev.config.name},
                  {"path", dev.config.dir},
                  {"ok", true},
                  {"blocks", features},
                  {"problems", list}});
      return;
    }
    std::cout << dev.config.name << ": ok (" << dev.config.yaml_path << ", " << dev.config.dofs
              << " joints; blocks:";
    for (const auto& f : features) std::cout << " " << f;
    std::cout << ")\n";
  });
}

}  // namespace rehab::cli
