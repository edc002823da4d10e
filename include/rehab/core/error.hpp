// The error types of rehab. Bad user input (a device file, a --set override, a CLI flag) throws
// ConfigError at load time naming the file, the key and the reason; the CLI maps it to exit 2.
// RunFailure is a run-time failure (a safety stop that aborted an experiment): exit 1.
// The real-time tick never throws; it reports status through return values.
#pragma once

#include <stdexcept>
#include <string>

namespace rehab {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& file, const std::string& key, const std::string& reason)
      : std::runtime_error(format(file, key, reason)), file_(file), key_(key), reason_(reason) {}

  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  const std::string& reason() const { return reason_; }

 private:
  static std::string format(const std::string& file, const std::string& key,
                            const std::string& reason) {
    std::string s;
    if (!file.empty()) s += file + ": ";
    // "--set KEY" already names the key.
    const bool option_names_key = file.rfind("--", 0) == 0 && file.find(key) != std::string::npos;
    if (!key.empty() && !option_names_key) s += "key '" + key + "': ";
    return s + reason;
  }
  std::string file_, key_, reason_;
};

/// Plain words for a file-system errno (ENOENT, EACCES, ELOOP, ...), for messages about paths.
std::string plain_errno_reason(int errno_value);

class RunFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace rehab
