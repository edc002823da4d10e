// Strict YAML reading for device files and `--set` values. The file is read event by event
// (yaml-cpp's parser, not its node tree) into JSON, refusing what a parameter file never needs
// and what turns a small file into a huge tree or a silent surprise: anchors and aliases (the
// "billion laughs" bomb), duplicate keys (last one would win), several documents, tags, keys
// that are not plain text, nesting deeper than kMaxYamlDepth, more than kMaxYamlNodes nodes and
// files over kMaxYamlBytes. Each key's line is kept so that errors can point at it.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>

namespace rehab::core {

inline constexpr size_t kMaxYamlBytes = 1 << 20;  ///< 1 MiB: a device file is a few kB
inline constexpr int kMaxYamlDepth = 16;
inline constexpr int kMaxYamlNodes = 20000;

struct YamlDocument {
  nlohmann::ordered_json root;
  std::map<std::string, int> key_lines;  ///< dotted key -> 1-based line in the source
};

/// Parses YAML text. `source` names it in errors (a file path, or `--set KEY`). Throws
/// ConfigError(source, key, reason) with the line number in the reason.
YamlDocument parse_yaml_strict(const std::string& text, const std::string& source);

/// Reads and parses a YAML file (size-checked before it is read). Throws ConfigError.
YamlDocument read_yaml_file(const std::string& path);

/// Reads a whole text file of at most `max_bytes`. Throws ConfigError(path, "", plain reason):
/// missing, a directory, unreadable (permission), too large, a symlink loop.
std::string read_text_file(const std::string& path, size_t max_bytes);

}  // namespace rehab::core
