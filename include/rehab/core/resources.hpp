// Where rehab finds its files at run time (devices, and the binary that child runs start),
// without any path compiled in: relative to the file that holds rehab's code. That file is the
// running executable (/proc/self/exe) when rehab is linked into a program, or the shared object
// that holds it (found with dladdr), such as the Python module. Its install root is the folder
// above the one holding that file: `P` for `P/bin/rehab` or `P/lib/...so`. The build tree has
// the same layout (build/bin/rehab, build/share/rehab/devices made by the build), so the build
// and the installed tree take the same code path. Used by model::load_device (device names), the
// CLI (`rehab devices`, the sweep's children) and the Python package. docs/LIBRARY.md.
#pragma once

#include <string>
#include <vector>

namespace rehab::core {

/// The file holding rehab's code (absolute, symbolic links resolved); computed once.
const std::string& code_file();
/// Whether that file is the running executable (not a shared object loaded into it).
bool code_is_executable();
/// The install root: the folder above the one holding code_file().
std::string install_root();
/// install_root()/share/rehab: rehab's read-only data (devices/, and the web console's web/).
std::string share_dir();
/// The folders searched, in order, for a device given by name: each folder of the environment
/// variable REHAB_DEVICE_PATH (':'-separated, searched before the built-in ones), then
/// share_dir()/devices (listed even when it does not exist, so an error can name it). A
/// REHAB_DEVICE_PATH entry that is empty or not a folder is a ConfigError naming it, not skipped.
std::vector<std::string> device_search_path();
/// The `rehab` binary for child runs (sweeps, reproduce): the running executable when rehab's
/// code is in it, else install_root()/bin/rehab. Throws RunFailure if that is not executable.
std::string rehab_executable();

}  // namespace rehab::core
