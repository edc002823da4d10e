// rehab._rehab: the Python package's native part (python/rehab/__init__.py builds the API on it).
// It runs the `rehab` command line in process through rehab::cli::run, so a result in Python is
// the very JSON the CLI prints; the package turns it into dicts and NumPy arrays.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "rehab/core/resources.hpp"
#include "rehab/io/output.hpp"

namespace py = pybind11;

namespace {

/// rehab::cli::run is one call at a time per process (cli.hpp): the GIL is released during a
/// run, so this lock keeps two Python threads from running at once.
std::mutex& run_lock() {
  static std::mutex m;
  return m;
}

}  // namespace

PYBIND11_MODULE(_rehab, m) {
  m.doc() = "native part of the rehab package: the rehab command line, in process";
  m.def(
      "cli",
      [](const std::vector<std::string>& args) {
        std::ostringstream out, err;
        int rc = 0;
        {
          py::gil_scoped_release release;
          const std::lock_guard<std::mutex> lock(run_lock());
          rc = rehab::cli::run(args, out, err);
        }
        return py::make_tuple(rc, py::bytes(out.str()), py::bytes(err.str()));
      },
      py::arg("args"),
      "Runs `rehab ARGS...` in this process; returns (exit code, stdout bytes, stderr bytes).");
  m.def("subcommand_options", &rehab::cli::subcommand_options, py::arg("command"),
        "The long options a subcommand takes (empty list: no such subcommand).");
  m.def("install_root", &rehab::core::install_root,
        "The install root this module was loaded from (the folder above lib/).");
  m.def("share_dir", &rehab::core::share_dir, "install_root()/share/rehab");
  m.def("device_search_path", &rehab::core::device_search_path,
        "Folders searched for a device name: REHAB_DEVICE_PATH's, then share/rehab/devices.");
  m.def("rehab_executable", &rehab::core::rehab_executable,
        "The rehab binary that child runs (sweeps) start.");
  m.def("version", &rehab::io::version, "Version of this build.");
}
