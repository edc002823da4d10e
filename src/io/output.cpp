#include "rehab/io/output.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/io/process.hpp"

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
    if (!f) throw RunFailure("cannot write " + tmp + ": " + std::strerror(errno));
    f << content;
    f.flush();
    if (!f) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw RunFailure("cannot write " + tmp + " (disk full?)");
    }
  }
  move_into_place(tmp, path);
}

void move_into_place(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw RunFailure("cannot rename " + tmp + " to " + path + ": " + ec.message());
  }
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
          {"version", version()},      {"parameters", dev.full_params()}};
}

std::string gp(const std::string& text) {
  std::string q = "'";
  for (char c : text) {
    if (c == '\'')
      q += "''";
    else if (c == '\n' || c == '\r')
      q += ' ';  // a newline would end the command
    else
      q += c;
  }
  return q + "'";
}

void run_gnuplot(const std::string& script, const std::string& script_path) {
  write_file_atomic(script_path, script);
  // An argument vector, never a shell: the path may hold quotes, $, ; or anything else.
  const ProcessResult r = run_process({"gnuplot", script_path}, {"", 120.0, true, true, ""});
  if (!r.started) throw RunFailure("cannot run gnuplot: " + r.error);
  if (r.timed_out) throw RunFailure("gnuplot did not finish within 120 s on " + script_path);
  if (r.exit_code != 0)
    throw RunFailure("gnuplot failed on " + script_path + ": " + r.err.substr(0, 2000));
}

}  // namespace rehab::io
