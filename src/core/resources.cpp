#include "rehab/core/resources.hpp"

#include <dlfcn.h>
#include <link.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "rehab/core/error.hpp"

namespace fs = std::filesystem;

namespace rehab::core {
namespace {

struct CodeLocation {
  std::string file;
  bool executable = false;
};

fs::path canonical_or_self(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::canonical(p, ec);
  return ec ? fs::absolute(p, ec).lexically_normal() : c;
}

CodeLocation locate() {
  // The object that holds this function holds all of rehab (the library is static). The link
  // map's name is empty for the main program: then the file is /proc/self/exe.
  Dl_info info{};
  struct link_map* map = nullptr;
  const bool found = ::dladdr1(reinterpret_cast<void*>(&code_file), &info,
                               reinterpret_cast<void**>(&map), RTLD_DL_LINKMAP) != 0;
  if (found && map && map->l_name && map->l_name[0] != '\0')
    return {canonical_or_self(map->l_name).string(), false};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw RunFailure("cannot find the running binary (/proc/self/exe): " + ec.message());
  return {exe.string(), true};
}

const CodeLocation& location() {
  static const CodeLocation loc = locate();
  return loc;
}

}  // namespace

const std::string& code_file() {
  return location().file;
}

bool code_is_executable() {
  return location().executable;
}

std::string install_root() {
  return fs::path(code_file()).parent_path().parent_path().string();
}

std::string share_dir() {
  return (fs::path(install_root()) / "share" / "rehab").string();
}

std::vector<std::string> device_search_path() {
  std::vector<std::string> folders;
  if (const char* env = std::getenv("REHAB_DEVICE_PATH"); env && *env) {
    const std::string list = env;
    size_t start = 0;
    while (true) {
      const size_t colon = list.find(':', start);
      const std::string entry = list.substr(start, colon - start);
      if (entry.empty())
        throw ConfigError("REHAB_DEVICE_PATH", "",
                          "'" + list +
                              "' has an empty entry (a leading, trailing or doubled ':'); "
                              "list folders of devices separated by ':'");
      std::error_code ec;
      if (!fs::is_directory(entry, ec))
        throw ConfigError("REHAB_DEVICE_PATH", "",
                          "'" + entry + "' is not a folder" +
                              (fs::exists(entry, ec) ? "" : " (it does not exist)"));
      folders.push_back(entry);
      if (colon == std::string::npos) break;
      start = colon + 1;
    }
  }
  folders.push_back((fs::path(share_dir()) / "devices").string());
  return folders;
}

std::string rehab_executable() {
  if (code_is_executable()) return code_file();
  const std::string exe = (fs::path(install_root()) / "bin" / "rehab").string();
  if (::access(exe.c_str(), X_OK) != 0)
    throw RunFailure("cannot find the rehab binary for child runs: " + exe +
                     " is missing or not executable (it is installed beside " + code_file() + ")");
  return exe;
}

}  // namespace rehab::core
