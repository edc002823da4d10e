// What both libFuzzer targets need around the code they fuzz: a per-process scratch folder,
// removed at exit, and writing an input there. Any failure here is the harness's, not the
// input's, so it aborts (libFuzzer reports it) instead of throwing.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace rehab::fuzz {

inline std::string& scratch_dir_storage() {
  static std::string dir;
  return dir;
}

/// Makes $TMPDIR/<prefix>-XXXXXX once per process and removes it (with its files) at exit.
inline std::string make_scratch_dir(const std::string& prefix) {
  std::string tmpl = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) {
    std::perror((prefix + ": mkdtemp").c_str());
    std::abort();
  }
  scratch_dir_storage() = tmpl;
  std::atexit([] {
    std::error_code ec;
    std::filesystem::remove_all(scratch_dir_storage(), ec);
  });
  return tmpl;
}

/// Writes `text` to `path` (truncating), or aborts.
inline void write_or_abort(const std::string& path, std::string_view text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!f) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
    std::abort();
  }
}

}  // namespace rehab::fuzz
