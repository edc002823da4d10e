// `rehab reproduce`: runs every implemented experiment of the reference papers on the simulated
// devices and writes RESULTS.md (our figures beside the paper's, per table) with the plots under
// fig/. It grows with each implemented paper section.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

namespace rehab::experiments {

/// Writes OUT/RESULTS.md and OUT/fig/*.png; returns the headline figures as JSON.
nlohmann::json reproduce(const std::string& out_dir, uint64_t seed);

}  // namespace rehab::experiments
