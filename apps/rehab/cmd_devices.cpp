// `rehab devices` and `rehab params`: what devices exist and every parameter of one.
#include <iostream>

#include "common.hpp"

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
  auto* sub = app.add_subcommand("devices", "list the built-in devices");
  auto json = std::make_shared<bool>(false);
  sub->add_flag("--json", *json, "print exactly one JSON object on stdout");
  sub->callback([json] {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& name : model::builtin_device_names()) {
      const auto dev = model::load_device(name);
      arr.push_back({{"name", name},
                     {"description", dev.params.text("description")},
                     {"dofs", dev.config.dofs},
                     {"path", dev.config.dir}});
    }
    if (*json) {
      print_json({{"devices", arr}});
      return;
    }
    for (const auto& d : arr)
      std::cout << d["name"].get<std::string>() << "  (" << d["dofs"].get<int>() << " DoF)  "
                << d["description"].get<std::string>() << "\n";
  });
}

void register_params(CLI::App& app) {
  auto* sub = app.add_subcommand("params", "print the full parameter tree of a device");
  auto o = std::make_shared<CommonOptions>();
  sub->add_option("--device", o->device, "built-in device name or path")->capture_default_str();
  sub->add_option("--set", o->sets, "override a parameter (dotted path = value)");
  sub->add_flag("--json", o->json, "print exactly one JSON object on stdout");
  sub->callback([o] {
    const auto dev = load(*o);
    if (o->json) {
      print_json(dev.params.json());
      return;
    }
    std::cout << "# " << dev.config.yaml_path << "\n";
    print_tree(dev.params.json(), "");
  });
}

}  // namespace rehab::cli
