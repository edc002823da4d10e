// `rehab sweep`: being written.
#include "common.hpp"

namespace rehab::cli {

void register_sweep(CLI::App&) {}

}  // namespace rehab::cli
