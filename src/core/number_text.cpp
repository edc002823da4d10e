#include "rehab/core/number_text.hpp"

#include <cctype>
#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdlib>

namespace rehab::core {
namespace {

bool digit(char c) {
  return c >= '0' && c <= '9';
}

/// The decimal grammar of parse_decimal; sets `nonzero` when a mantissa digit is not 0.
bool decimal_syntax(const std::string& s, bool& nonzero) {
  size_t i = 0;
  nonzero = false;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
  size_t mantissa_digits = 0;
  for (; i < s.size() && digit(s[i]); ++i, ++mantissa_digits) nonzero = nonzero || s[i] != '0';
  if (i < s.size() && s[i] == '.') {
    ++i;
    for (; i < s.size() && digit(s[i]); ++i, ++mantissa_digits) nonzero = nonzero || s[i] != '0';
  }
  if (mantissa_digits == 0) return false;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    size_t exponent_digits = 0;
    for (; i < s.size() && digit(s[i]); ++i) ++exponent_digits;
    if (exponent_digits == 0) return false;
  }
  return i == s.size();
}

std::string shown(const std::string& s) {
  return s.size() <= 60 ? "'" + s + "'" : "'" + s.substr(0, 40) + "...'";
}

}  // namespace

bool looks_decimal(const std::string& text) {
  bool nonzero = false;
  return decimal_syntax(text, nonzero);
}

std::optional<double> parse_decimal(const std::string& text, std::string* why) {
  auto fail = [why](const std::string& reason) -> std::optional<double> {
    if (why) *why = reason;
    return std::nullopt;
  };
  bool nonzero = false;
  if (!decimal_syntax(text, nonzero)) {
    // inf, nan, infinity (any case, signed): what strtod reads as not finite.
    char* end = nullptr;
    const double special = std::strtod(text.c_str(), &end);
    if (!text.empty() && !std::isspace(static_cast<unsigned char>(text.front())) && *end == '\0' &&
        !std::isfinite(special) && text.find_first_of("xX") == std::string::npos)
      return fail("must be a finite decimal number, got " + shown(text));
    const bool spaced = !text.empty() && (std::isspace(static_cast<unsigned char>(text.front())) ||
                                          std::isspace(static_cast<unsigned char>(text.back())));
    return fail("expected a decimal number such as 12, -0.5 or 2e-3" +
                std::string(spaced ? " (without surrounding spaces)" : "") + ", got " +
                shown(text));
  }
  // strtod reads the same grammar (and more, which decimal_syntax has already refused). The
  // "C" locale's decimal point is the only one: the CLI never calls setlocale(LC_NUMERIC).
  errno = 0;
  const double v = std::strtod(text.c_str(), nullptr);
  if (std::isinf(v))
    return fail("overflows: " + shown(text) + " is beyond the largest number, 1.8e308");
  // A denormal has lost precision; zero from a nonzero literal is another number altogether.
  if (nonzero && std::fabs(v) < DBL_MIN)
    return fail("underflows: " + shown(text) +
                " is nonzero but smaller than the smallest normal number, 2.2e-308");
  return v;
}

std::optional<uint64_t> parse_whole_number(const std::string& text, uint64_t lo, uint64_t hi,
                                           std::string* why) {
  const std::string range = "expected a whole number from " + std::to_string(lo) + " to " +
                            std::to_string(hi) + " (digits only), got " + shown(text);
  if (text.empty() || text.size() > 20 ||
      text.find_first_not_of("0123456789") != std::string::npos) {
    if (why) *why = range;
    return std::nullopt;
  }
  errno = 0;
  const unsigned long long v = std::strtoull(text.c_str(), nullptr, 10);
  if (errno == ERANGE || v < lo || v > hi) {
    if (why) *why = range;
    return std::nullopt;
  }
  return static_cast<uint64_t>(v);
}

}  // namespace rehab::core
