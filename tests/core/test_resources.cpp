// The device search path (core/resources.hpp, docs/LIBRARY.md): REHAB_DEVICE_PATH's folders in
// order before the built-in share/rehab/devices beside the binary; a listed folder that does not
// exist is an error naming it; a device of an earlier folder shadows one of the same name.
#include <stdlib.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/resources.hpp"
#include "rehab/model/device.hpp"

namespace fs = std::filesystem;
using rehab::test::TempDir;

namespace {

/// Sets REHAB_DEVICE_PATH for one test and restores it after.
struct DevicePathEnv {
  std::string saved;
  bool had = false;
  explicit DevicePathEnv(const std::string& value) {
    if (const char* v = std::getenv("REHAB_DEVICE_PATH")) {
      saved = v;
      had = true;
    }
    ::setenv("REHAB_DEVICE_PATH", value.c_str(), 1);
  }
  ~DevicePathEnv() {
    if (had)
      ::setenv("REHAB_DEVICE_PATH", saved.c_str(), 1);
    else
      ::unsetenv("REHAB_DEVICE_PATH");
  }
};

std::string builtin_folder() {
  return rehab::core::device_search_path().back();
}

void copy_device(const std::string& name, const fs::path& to) {
  fs::create_directories(to.parent_path());
  fs::copy(fs::path(REHAB_DEVICES_DIR) / name, to, fs::copy_options::recursive);
}

}  // namespace

TEST(DeviceSearchPath, BuiltInFolderIsBesideTheBinaryNotTheSourceTree) {
  const DevicePathEnv env("");
  const auto path = rehab::core::device_search_path();
  ASSERT_EQ(path.size(), 1u);
  // The test binary is build/bin/rehab_tests: its install root is the build folder, whose
  // share/rehab/devices the build made.
  EXPECT_EQ(fs::path(rehab::core::code_file()).filename(), "rehab_tests");
  EXPECT_TRUE(rehab::core::code_is_executable());
  EXPECT_EQ(path[0], (fs::path(rehab::core::install_root()) / "share/rehab/devices").string());
  EXPECT_EQ(rehab::core::share_dir(), rehab::core::install_root() + "/share/rehab");
  EXPECT_TRUE(fs::is_regular_file(fs::path(path[0]) / "cbm-motus/device.yaml"));
  EXPECT_EQ(fs::canonical(path[0]), fs::canonical(REHAB_DEVICES_DIR));
}

TEST(DeviceSearchPath, ListedFoldersComeFirstInOrderAndShadowBuiltInNames) {
  TempDir dir("rehab_devpath_");
  copy_device("cbm-motus", dir.path / "a" / "cbm-motus");  // shadows the built-in one
  copy_device("cbm-motus", dir.path / "a" / "lab-motus");
  copy_device("tti-exo", dir.path / "b" / "lab-motus");  // shadowed by a/lab-motus
  const std::string a = (dir.path / "a").string(), b = (dir.path / "b").string();
  const DevicePathEnv env(a + ":" + b);
  const auto path = rehab::core::device_search_path();
  ASSERT_EQ(path.size(), 3u);
  EXPECT_EQ(path[0], a);
  EXPECT_EQ(path[1], b);
  EXPECT_EQ(path[2], builtin_folder());

  EXPECT_EQ(rehab::model::load_device("cbm-motus").config.dir, a + "/cbm-motus");
  EXPECT_EQ(rehab::model::load_device("lab-motus").config.dir, a + "/lab-motus");
  int builtin_shadowed = 0, b_shadowed = 0;
  for (const auto& d : rehab::model::find_devices()) {
    if (d.folder == path[2] && d.name == "cbm-motus") builtin_shadowed += d.shadowed;
    if (d.folder == b && d.name == "lab-motus") b_shadowed += d.shadowed;
    if (d.folder == a) {
      EXPECT_FALSE(d.shadowed) << d.name;
    }
  }
  EXPECT_EQ(builtin_shadowed, 1);
  EXPECT_EQ(b_shadowed, 1);
  const auto names = rehab::model::builtin_device_names();
  EXPECT_EQ(std::count(names.begin(), names.end(), "cbm-motus"), 1);
  EXPECT_EQ(std::count(names.begin(), names.end(), "lab-motus"), 1);
  EXPECT_EQ(std::count(names.begin(), names.end(), "tti-exo"), 1);

  // The CLI lists each device with the folder it comes from.
  std::string out, err;
  ASSERT_EQ(rehab::test::run_cli(std::vector<std::string>{"devices", "--json"}, &out, &err), 0)
      << err;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["search_path"].size(), 3u);
  bool found = false;
  for (const auto& d : j["devices"])
    if (d["name"] == "lab-motus" && d["folder"] == a) found = !d.contains("shadowed");
  EXPECT_TRUE(found) << out;
}

TEST(DeviceSearchPath, MissingOrEmptyEntryIsAnErrorNamingIt) {
  TempDir dir("rehab_devpath_bad_");
  const std::string missing = (dir.path / "not-here").string();
  for (const std::string& value : {missing, dir.path.string() + ":" + missing}) {
    const DevicePathEnv env(value);
    try {
      rehab::core::device_search_path();
      ADD_FAILURE() << "no error for " << value;
    } catch (const rehab::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("REHAB_DEVICE_PATH"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
    }
    std::string err;
    EXPECT_EQ(rehab::test::run_cli({"clock", "--device", "cbm-motus", "--no-db"}, nullptr, &err),
              2);
    EXPECT_NE(err.find(missing), std::string::npos) << err;
  }
  for (const std::string& value : {":" + dir.path.string(), dir.path.string() + "::x"}) {
    const DevicePathEnv env(value);
    EXPECT_THROW(rehab::core::device_search_path(), rehab::ConfigError) << value;
  }
}

TEST(DeviceSearchPath, UnknownNameListsEveryFolderSearched) {
  TempDir dir("rehab_devpath_unknown_");
  const DevicePathEnv env(dir.path.string());
  try {
    rehab::model::load_device("no-such-device");
    ADD_FAILURE() << "no error";
  } catch (const rehab::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(dir.path.string()), std::string::npos) << what;
    EXPECT_NE(what.find(builtin_folder()), std::string::npos) << what;
    EXPECT_NE(what.find("cbm-motus"), std::string::npos) << what;
  }
}
