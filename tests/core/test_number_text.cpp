// The one number reader of the CLI options and the parameter files (core/number_text.hpp).
#include <gtest/gtest.h>

#include <cfloat>
#include <string>

#include "rehab/core/number_text.hpp"

namespace {

using rehab::core::parse_decimal;
using rehab::core::parse_whole_number;

TEST(NumberText, DecimalForms) {
  for (const auto& [text, value] : std::vector<std::pair<std::string, double>>{
           {"5", 5.0},
           {"-2.5", -2.5},
           {"+3", 3.0},
           {".5", 0.5},
           {"5.", 5.0},
           {"2.5E-4", 2.5e-4},
           {"1e3", 1000.0},
           {"0", 0.0},
           {"-0.0", 0.0},
           {"0e-999", 0.0},  // zero written small is still zero, not an underflow
           {"2.2250738585072014e-308", DBL_MIN},
           {"1.7976931348623157e308", DBL_MAX}}) {
    std::string why;
    const auto v = parse_decimal(text, &why);
    ASSERT_TRUE(v) << text << ": " << why;
    EXPECT_EQ(*v, value) << text;
  }
}

TEST(NumberText, RefusesWhatIsNotPlainDecimal) {
  for (const std::string text :
       {"",  " 5",  "5 ",  "\t5",   "5\n", "0x10", "0X1p3", "0x1p3", "1e",   "e5",  ".",
        "-", "+-1", "1,5", "1_000", "5kg", "--5",  "1e+",   "0b101", " inf", "nan5"}) {
    std::string why;
    EXPECT_FALSE(parse_decimal(text, &why)) << "'" << text << "'";
    EXPECT_NE(why.find("expected a decimal number"), std::string::npos) << why;
  }
  std::string why;
  for (const std::string text : {"inf", "-inf", "nan", "NaN", "infinity", "+INF"}) {
    EXPECT_FALSE(parse_decimal(text, &why)) << text;
    EXPECT_NE(why.find("must be a finite decimal number"), std::string::npos) << why;
  }
  parse_decimal(" 5", &why);
  EXPECT_NE(why.find("without surrounding spaces"), std::string::npos) << why;
}

TEST(NumberText, RefusesOverflowAndUnderflow) {
  std::string why;
  EXPECT_FALSE(parse_decimal("1e400", &why));
  EXPECT_NE(why.find("overflows"), std::string::npos) << why;
  EXPECT_FALSE(parse_decimal("-1.8e308", &why));
  EXPECT_NE(why.find("overflows"), std::string::npos) << why;
  // Rounds to 0, and to a denormal (which has lost digits): both another number.
  for (const std::string text : {"1e-400", "-1e-400", "1e-310", "4.9e-324", "0.000001e-303"}) {
    EXPECT_FALSE(parse_decimal(text, &why)) << text;
    EXPECT_NE(why.find("underflows"), std::string::npos) << text << ": " << why;
  }
  EXPECT_TRUE(rehab::core::looks_decimal("1e-400"));
  EXPECT_FALSE(rehab::core::looks_decimal("0x10"));
}

TEST(NumberText, WholeNumbers) {
  EXPECT_EQ(parse_whole_number("0", 0, 10), 0u);
  EXPECT_EQ(parse_whole_number("010", 0, 10), 10u);
  EXPECT_EQ(parse_whole_number("18446744073709551615", 0, UINT64_MAX), UINT64_MAX);
  for (const std::string text : {"", " 5", "5 ", "0x10", "-1", "+1", "2.5", "1e3", "11",
                                 "18446744073709551616", "99999999999999999999999"}) {
    std::string why;
    EXPECT_FALSE(parse_whole_number(text, 0, 10, &why)) << "'" << text << "'";
    EXPECT_NE(why.find("expected a whole number from 0 to 10"), std::string::npos) << why;
  }
  EXPECT_FALSE(parse_whole_number("0", 1, 10));
}

}  // namespace
