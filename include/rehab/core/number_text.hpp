// The one reading of a number written by a user: every number option of the CLI (rehab::cli's
// add_number, add_seed, parse_whole) and the plain scalars of a parameter file or a --set value
// (core/yaml.cpp) go through it, so `0x10`, `' 5'` or `1e-400` mean the same everywhere: refused.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace rehab::core {

/// A decimal number: an optional sign, digits with an optional fraction (`5`, `-2.5`, `.5`,
/// `5.`), an optional exponent (`1e3`, `2.5E-4`). No hex, no inf or nan, no surrounding spaces.
/// A literal beyond +-DBL_MAX is refused (overflow), and so is a nonzero literal that rounds to
/// 0 or to a denormal (underflow: `1e-400`, `1e-310`): it would silently be another number.
/// Returns the value, or std::nullopt with the reason in `why` ("expected a decimal number",
/// "overflows ...", "underflows ...").
std::optional<double> parse_decimal(const std::string& text, std::string* why = nullptr);

/// True if `text` is written as a decimal number (the syntax of parse_decimal, whatever its
/// magnitude): the parameter-file reader tells a number that underflows from a word by it.
bool looks_decimal(const std::string& text);

/// A whole number in [lo, hi] written with digits only (no sign, no point, no exponent, no
/// spaces): `-1` is not wrapped to 2^64 - 1 and `2.5` is not cut to 2. Returns std::nullopt with
/// the reason in `why` otherwise.
std::optional<uint64_t> parse_whole_number(const std::string& text, uint64_t lo, uint64_t hi,
                                           std::string* why = nullptr);

}  // namespace rehab::core
