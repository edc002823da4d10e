// The strict record reader's key and joint-name checks, and the calibration unit (issue 34).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "rehab/core/error.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/io/json_record.hpp"

namespace {

using rehab::ConfigError;
using rehab::io::CalibrationUnit;
using rehab::io::JsonRecord;

JsonRecord record(const std::string& text) {
  return JsonRecord(nlohmann::json::parse(text), "rec.json");
}

/// The key a ConfigError names, or "" when `f` does not throw one.
template <typename F>
std::string refused_key(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "rec.json");
    return e.key().empty() ? "(no key)" : e.key();
  }
  return "";
}

const std::vector<std::string> kKeys = {"format",     "a.b",      "a.list[].x",
                                        "a.list[].y", "fits.*.r", "free"};

TEST(JsonRecordKeys, AcceptsEveryNamedKey) {
  const auto r = record(R"({"format": "f", "a": {"b": 1, "list": [{"x": 1}, {"x": 2, "y": 3}]},
                            "fits": {"x+": {"r": 0.9}, "y-": {"r": 0.8}},
                            "free": {"anything": {"goes": [1, {"here": 2}]}}})");
  EXPECT_EQ(refused_key([&] { r.refuse_unknown_keys(kKeys); }), "");
}

TEST(JsonRecordKeys, RefusesUnknownKeysAtEveryLevelNamingThePath) {
  EXPECT_EQ(
      refused_key([] { record(R"({"format": "f", "extra": 1})").refuse_unknown_keys(kKeys); }),
      "extra");
  EXPECT_EQ(refused_key([] { record(R"({"a": {"b": 1, "c": 2}})").refuse_unknown_keys(kKeys); }),
            "a.c");
  EXPECT_EQ(refused_key([] {
              record(R"({"a": {"list": [{"x": 1}, {"x": 1, "z": 0}]}})").refuse_unknown_keys(kKeys);
            }),
            "a.list[1].z");
  EXPECT_EQ(refused_key([] {
              record(R"({"fits": {"x+": {"r": 1, "slope": 2}}})").refuse_unknown_keys(kKeys);
            }),
            "fits.x+.slope");
  // A list where an object is expected holds no keys to refuse; its type is the reader's check.
  EXPECT_EQ(refused_key([] { record(R"({"a": [1, 2]})").refuse_unknown_keys(kKeys); }), "");
}

TEST(JsonRecordNames, MustBeTheDevicesJointsInOrder) {
  const std::vector<std::string> joints = {"x", "y"};
  auto check = [&](const std::string& list) {
    return refused_key(
        [&] { record(R"({"joint_names": )" + list + "}").names("joint_names", joints); });
  };
  EXPECT_EQ(check(R"(["x", "y"])"), "");
  EXPECT_EQ(check(R"(["y", "x"])"), "joint_names");
  EXPECT_EQ(check(R"(["x", "y", "z"])"), "joint_names");
  EXPECT_EQ(check(R"(["x"])"), "joint_names");
  EXPECT_EQ(check(R"(["x", 2])"), "joint_names");
  EXPECT_EQ(check(R"("x y")"), "joint_names");
  try {
    record(R"({"joint_names": ["x", "y", "z"]})").names("joint_names", joints);
    ADD_FAILURE() << "an extra joint was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(e.reason().find("extra joint 'z'"), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find("[x, y]"), std::string::npos) << e.what();
  }
}

TEST(CalibrationUnit, ReadsAndComparesUnits) {
  const auto r = record(R"({"unit": {"device": "cbm-motus", "identity": "seed 5"}})");
  const auto u = rehab::io::read_calibration_unit(r, "cbm-motus");
  EXPECT_EQ(u.device, "cbm-motus");
  EXPECT_EQ(u.identity, "seed 5");
  EXPECT_EQ(rehab::io::simulated_unit_identity(5), "seed 5");
  const CalibrationUnit same{"cbm-motus", "seed 5"}, other{"cbm-motus", "seed 1"},
      other_device{"tti-exo", "seed 5"};
  EXPECT_EQ(rehab::io::calibration_unit_matches(u, same), std::optional<bool>(true));
  EXPECT_EQ(rehab::io::calibration_unit_matches(u, other), std::optional<bool>(false));
  EXPECT_EQ(rehab::io::calibration_unit_matches(u, other_device), std::optional<bool>(false));
  EXPECT_EQ(rehab::io::calibration_unit_matches(std::nullopt, same), std::nullopt);
  EXPECT_EQ(rehab::io::calibration_unit_matches(u, std::nullopt), std::nullopt);
}

TEST(CalibrationUnit, RefusesAMalformedUnit) {
  auto key = [](const std::string& unit) {
    return refused_key([&] {
      rehab::io::read_calibration_unit(record(R"({"unit": )" + unit + "}"), "cbm-motus");
    });
  };
  EXPECT_EQ(key(R"({"device": "cbm-motus", "identity": "SN 0042"})"), "");
  EXPECT_EQ(key(R"("seed 5")"), "unit");
  EXPECT_EQ(key(R"({"device": "cbm-motus"})"), "unit.identity");
  EXPECT_EQ(key(R"({"device": "cbm-motus", "identity": ""})"), "unit.identity");
  EXPECT_EQ(key(R"({"device": "cbm-motus", "identity": "seed\n5"})"), "unit.identity");
  EXPECT_EQ(key(R"({"device": "cbm-motus", "identity": 5})"), "unit.identity");
  EXPECT_EQ(key(R"({"device": "tti-exo", "identity": "seed 5"})"), "unit.device");
  EXPECT_EQ(key(R"({"device": "cbm-motus", "identity": "seed 5", "serial": "x"})"), "unit.serial");
}

}  // namespace
