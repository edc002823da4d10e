// The device schema and the strict YAML reader: each class of bad input is refused with the
// file, the line and the key; every problem of a file is listed; docs/CONFIG.md is current.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/schema.hpp"
#include "rehab/core/yaml.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/device_schema.hpp"

namespace fs = std::filesystem;
using rehab::ConfigError;
using rehab::core::parse_yaml_strict;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A copy of a built-in device whose device.yaml has `from` replaced by `to` (asserted to occur).
std::string edited_device(const std::string& name, const std::string& from, const std::string& to) {
  static int counter = 0;
  const fs::path dir = fs::temp_directory_path() / ("rehab_schema_" + std::to_string(::getpid()) +
                                                    "_" + std::to_string(counter++));
  fs::remove_all(dir);
  fs::copy(fs::path(REHAB_DEVICES_DIR) / name, dir, fs::copy_options::recursive);
  std::string yaml = slurp((dir / "device.yaml").string());
  const auto at = yaml.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' not in " << name << "/device.yaml";
  if (at != std::string::npos) yaml.replace(at, from.size(), to);
  std::ofstream((dir / "device.yaml").string()) << yaml;
  return dir.string();
}

std::string error_of(const std::string& dir, const std::vector<std::string>& sets = {}) {
  try {
    rehab::model::load_device(dir, sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(StrictYaml, AliasesAnchorsDuplicatesAndTagsAreRefusedWithTheirLine) {
  EXPECT_THROW(parse_yaml_strict("a: &x [1, 2]\nb: *x\n", "f.yaml"), ConfigError);
  try {
    parse_yaml_strict("a: 1\nb:\n  c: 2\n  c: 3\n", "f.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "f.yaml:4");
    EXPECT_EQ(e.key(), "b.c");
  }
  EXPECT_THROW(parse_yaml_strict("a: !!float 1\n", "f.yaml"), ConfigError);
  EXPECT_THROW(parse_yaml_strict("a: 1\n---\nb: 2\n", "f.yaml"), ConfigError);
  EXPECT_THROW(parse_yaml_strict("? [a, b]\n: 1\n", "f.yaml"), ConfigError);
  // Deep nesting stops at the depth limit, long before the parser's stack is at risk.
  EXPECT_THROW(parse_yaml_strict(std::string(200, '[') + std::string(200, ']'), "f.yaml"),
               ConfigError);
}

TEST(StrictYaml, BillionLaughsIsRefusedAtTheFirstAnchor) {
  std::string bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n";
  for (char c = 'b'; c <= 'j'; ++c) {
    bomb += std::string(1, c) + ": &" + c + " [";
    for (int i = 0; i < 9; ++i) bomb += std::string(i ? ", *" : "*") + static_cast<char>(c - 1);
    bomb += "]\n";
  }
  try {
    parse_yaml_strict(bomb, "bomb.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "bomb.yaml:1");
    EXPECT_NE(std::string(e.what()).find("anchor"), std::string::npos);
  }
}

TEST(StrictYaml, ScalarsKeepTheirTypesAndLines) {
  const auto doc = parse_yaml_strict("n: 2.5\nq: \"2.5\"\nb: true\nl: [1, nan]\nt: {u: x}\n", "f");
  EXPECT_TRUE(doc.root["n"].is_number());
  EXPECT_TRUE(doc.root["q"].is_string());
  EXPECT_TRUE(doc.root["b"].is_boolean());
  EXPECT_TRUE(std::isnan(doc.root["l"][1].get<double>()));  // the schema refuses it, by name
  EXPECT_EQ(doc.key_lines.at("t.u"), 5);
}

TEST(DeviceSchema, BuiltInDevicesAndTheTestArmPass) {
  for (const auto& name : rehab::model::builtin_device_names())
    EXPECT_EQ(error_of(name), "") << name;
  EXPECT_EQ(error_of(rehab::test::data_path("two-link")), "");
}

TEST(DeviceSchema, EveryProblemIsListedWithFileLineAndKey) {
  const std::string dir = edited_device("cbm-motus", "  velocity_filter_hz: 40.0",
                                        "  velocity_filter_hz: nan\n  kpp: 3");
  const std::string e = error_of(dir, {"plant.friction.viscous=[-1, 2]"});
  EXPECT_NE(e.find("3 problems"), std::string::npos) << e;
  EXPECT_NE(e.find("key 'controller.kpp': unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("controller.velocity_filter_hz': must be finite"), std::string::npos) << e;
  EXPECT_NE(e.find("--set plant.friction.viscous: entry 0 must lie in [0, 1000]"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find(dir + "/device.yaml:"), std::string::npos) << e;  // with a line number
}

TEST(DeviceSchema, IncompleteBlockWholeNumbersAndRanges) {
  EXPECT_NE(error_of(edited_device("cbm-motus", "  kd: [10.0, 10.0]", "")).find("controller.kd"),
            std::string::npos);
  EXPECT_NE(error_of("cbm-motus", {"sensing.encoder_counts_per_rev=[16384.5, 16384]"})
                .find("whole number"),
            std::string::npos);
  EXPECT_NE(
      error_of("cbm-motus", {"sensing.encoder_counts_per_rev=[1e30, 16384]"}).find("[4, 1e+09]"),
      std::string::npos);
  EXPECT_NE(error_of("tti-exo", {"exercise.active.cycles=2.5"}).find("whole number"),
            std::string::npos);
  EXPECT_NE(error_of("cbm-motus", {"sensing.control_period_s=1000"}).find("[0.0001, 0.05]"),
            std::string::npos);
  EXPECT_NE(error_of("cbm-motus", {"controller.kp=\"100, 100\""}).find("list of numbers"),
            std::string::npos);
  EXPECT_NE(error_of("cbm-motus", {"controller.kpp=1"}).find("unknown parameter"),
            std::string::npos);
  EXPECT_NE(error_of("cbm-motus", {"plant.friction=1"}).find("is a table"), std::string::npos);
}

TEST(DeviceSchema, CrossKeyRules) {
  // The physics step must divide the control period.
  EXPECT_NE(error_of("cbm-motus", {"sensing.physics_timestep_s=0.0003"}).find("whole multiple"),
            std::string::npos);
  // 10 ms / 10 us = 1000 physics steps per tick > 100.
  EXPECT_NE(error_of("cbm-motus", {"sensing.physics_timestep_s=0.00001"})
                .find("physics steps per control tick"),
            std::string::npos);
  // A supervisor limit above the drive's peak force (200 N) could never trip.
  EXPECT_NE(error_of("cbm-motus", {"safety.max_force_n=500"}).find("peak effort"),
            std::string::npos);
  // Filters above Nyquist (50 Hz at 10 ms).
  EXPECT_NE(error_of("cbm-motus", {"controller.velocity_filter_hz=60"}).find("Nyquist"),
            std::string::npos);
  // An episode longer than the limit is refused before it runs.
  EXPECT_NE(error_of("tti-exo", {"exercise.active.cycles=100", "exercise.active.period_s=60"})
                .find("makes an episode"),
            std::string::npos);
}

TEST(DeviceSchema, SubcommandBlocksNameTheDevicesThatHaveThem) {
  const auto exo = rehab::model::load_device("tti-exo");
  try {
    rehab::model::require_features(exo, {"clock"}, "ellipses");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cbm-motus"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(rehab::model::require_features(exo, {"passive", "wearer"}, "passive"));
}

TEST(DeviceSchema, ConfigReferenceIsCurrent) {
  const std::string committed = slurp(rehab::test::data_path("../../docs/CONFIG.md"));
  EXPECT_EQ(committed, rehab::model::config_reference_markdown())
      << "docs/CONFIG.md is stale: run `build/bin/rehab check --config-reference > docs/CONFIG.md`";
  // Every key of the schema appears in it.
  for (const auto& k : rehab::model::device_schema().keys())
    EXPECT_NE(committed.find("`" + k.key + "`"), std::string::npos) << k.key;
}

TEST(Range, NanIsNeverInside) {
  EXPECT_FALSE(rehab::core::Range::any().contains(std::nan("")));
  EXPECT_FALSE(rehab::core::Range::positive(1.0).contains(0.0));
  EXPECT_TRUE(rehab::core::Range::positive(1.0).contains(1.0));
  EXPECT_FALSE(rehab::core::Range::open(-1.0, 1.0).contains(1.0));
}
