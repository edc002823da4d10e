#include "rehab/io/output.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "rehab/core/error.hpp"

namespace fs = std::filesystem;

namespace rehab::io {

void ensure_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw ConfigError("", "--out", "cannot create directory '" + dir + "': " + ec.message());
}

void write_file_atomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw RunFailure("cannot write " + tmp);
    f << content;
    if (!f) throw RunFailure("cannot write " + tmp);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw RunFailure("cannot rename " + tmp + " to " + path + ": " + ec.message());
}

void write_csv(const core::TrialLog& log, const std::string& path) {
  std::ostringstream s;
  s << std::setprecision(10);
  for (int c = 0; c < log.cols(); ++c)
    s << (c ? "," : "") << log.name(c) << " [" << log.unit(c) << "]";
  s << "\n";
  for (size_t r = 0; r < log.rows(); ++r) {
    for (int c = 0; c < log.cols(); ++c) s << (c ? "," : "") << log.at(r, c);
    s << "\n";
  }
  write_file_atomic(path, s.str());
}

nlohmann::ordered_json run_metadata(const model::Device& dev, uint64_t seed,
                                    const std::string& command) {
  return {{"device", dev.config.name}, {"device_dir", dev.config.dir},
          {"command", command},        {"seed", seed},
          {"version", version()},      {"parameters", dev.params.json()}};
}

void run_gnuplot(const std::string& script, const std::string& script_path) {
  write_file_atomic(script_path, script);
  const std::string cmd = "gnuplot '" + script_path + "' 2>'" + script_path + ".log'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::ifstream f(script_path + ".log");
    std::stringstream ss;
    ss << f.rdbuf();
    throw RunFailure("gnuplot failed on " + script_path + ": " + ss.str());
  }
  fs::remove(script_path + ".log");
}

}  // namespace rehab::io
