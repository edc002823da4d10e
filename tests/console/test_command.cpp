// The console's command validation (console/command.hpp): a request either parses into exactly
// the command it says, or is refused with a reason; every boundary of the device's ranges is
// checked at the limit (accepted) and just beyond it (refused).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "rehab/console/command.hpp"

namespace rehab::console {
namespace {

CommandLimits limits() {
  CommandLimits l;
  l.task_dims = 2;
  l.kp_min_n_per_m = 0.0;
  l.kp_max_n_per_m = 2000.0;
  l.kd_min_ns_per_m = 0.0;
  l.kd_max_ns_per_m = 60.0;
  l.x_min = VecT::Constant(2, -0.25);
  l.x_max = VecT::Constant(2, 0.25);
  return l;
}

std::string start_body(const std::string& kp, const std::string& kd) {
  return R"({"exercise":"clock","controller":"impedance","kp":)" + kp + R"(,"kd":)" + kd + "}";
}

TEST(ConsoleCommand, AValidStartParsesIntoItsValues) {
  const auto v = parse_start(
      R"({"exercise":"circle","controller":"compliance","kp":150.5,"kd":12})", limits());
  ASSERT_TRUE(v.value) << v.error;
  EXPECT_EQ(v.value->exercise, ExerciseKind::kCircle);
  EXPECT_EQ(v.value->controller, ControllerKind::kCompliance);
  EXPECT_DOUBLE_EQ(v.value->kp_n_per_m, 150.5);
  EXPECT_DOUBLE_EQ(v.value->kd_ns_per_m, 12.0);
}

TEST(ConsoleCommand, GainsAtTheRangeLimitsPassAndJustBeyondAreRefused) {
  EXPECT_TRUE(parse_start(start_body("2000", "60"), limits()).value);
  EXPECT_TRUE(parse_start(start_body("0", "0"), limits()).value);
  const auto over = parse_start(start_body("2000.000001", "10"), limits());
  EXPECT_FALSE(over.value);
  EXPECT_NE(over.error.find("\"kp\""), std::string::npos) << over.error;
  EXPECT_NE(over.error.find("[0, 2000] N/m"), std::string::npos) << over.error;
  EXPECT_FALSE(parse_start(start_body("-0.001", "10"), limits()).value);
  EXPECT_FALSE(parse_start(start_body("100", "60.001"), limits()).value);
  EXPECT_FALSE(parse_start(start_body("100", "-1"), limits()).value);
  // Beyond double's range JSON numbers are not finite: refused.
  EXPECT_FALSE(parse_start(start_body("1e400", "10"), limits()).value);
}

TEST(ConsoleCommand, MalformedWrongTypesUnknownKeysAndMissingKeysAreRefusedWithAReason) {
  const auto l = limits();
  const struct {
    const char* body;
    const char* reason;
  } cases[] = {
      {"", "malformed JSON"},
      {"{", "malformed JSON"},
      {"[1,2]", "expected a JSON object"},
      {R"({"exercise":"clock","controller":"impedance","kp":"100","kd":10})", "must be a number"},
      {R"({"exercise":"clock","controller":"impedance","kp":null,"kd":10})", "must be a number"},
      {R"({"exercise":"clock","controller":"impedance","kp":100})", "missing \"kd\""},
      {R"({"exercise":"clock","controller":"impedance","kp":100,"kd":10,"ki":1})",
       "unknown key \"ki\""},
      {R"({"exercise":"juggling","controller":"impedance","kp":100,"kd":10})", "unknown exercise"},
      {R"({"exercise":3,"controller":"impedance","kp":100,"kd":10})", "must be a string"},
      {R"({"exercise":"clock","controller":"pid","kp":100,"kd":10})", "unknown controller"},
  };
  for (const auto& c : cases) {
    const auto v = parse_start(c.body, l);
    EXPECT_FALSE(v.value) << c.body;
    EXPECT_NE(v.error.find(c.reason), std::string::npos) << c.body << " -> " << v.error;
  }
}

TEST(ConsoleCommand, ABodyBeyondTheLimitIsRefused) {
  std::string body = start_body("100", "10");
  body += std::string(kMaxRequestBodyBytes, ' ');
  const auto v = parse_start(body, limits());
  EXPECT_FALSE(v.value);
  EXPECT_NE(v.error.find("exceeds"), std::string::npos) << v.error;
}

TEST(ConsoleCommand, APatientPositionMustBeInsideTheWorkspace) {
  const auto ok = parse_patient(R"({"x":[0.1,-0.25]})", limits());
  ASSERT_TRUE(ok.value) << ok.error;
  EXPECT_FALSE(ok.value->release);
  EXPECT_DOUBLE_EQ(ok.value->x[0], 0.1);
  EXPECT_DOUBLE_EQ(ok.value->x[1], -0.25);
  const auto release = parse_patient(R"({"x":null})", limits());
  ASSERT_TRUE(release.value);
  EXPECT_TRUE(release.value->release);
  for (const char* bad : {R"({"x":[0.1,0.2500001]})", R"({"x":[0.1]})", R"({"x":[0.1,0.1,0.1]})",
                          R"({"x":[0.1,"0"]})", R"({"x":0.1})", R"({"y":[0,0]})", R"({})",
                          R"({"x":[0,0],"force":1})"})
    EXPECT_FALSE(parse_patient(bad, limits()).value) << bad;
}

TEST(ConsoleCommand, CommandsWithoutParametersTakeAnEmptyBodyOrObjectOnly) {
  EXPECT_EQ(check_no_parameters(""), "");
  EXPECT_EQ(check_no_parameters(" \n"), "");
  EXPECT_EQ(check_no_parameters("{}"), "");
  EXPECT_NE(check_no_parameters(R"({"now":true})"), "");
  EXPECT_NE(check_no_parameters("[]"), "");
  EXPECT_NE(check_no_parameters("{"), "");
}

TEST(ConsoleCommand, NamesAreTheContractsNames) {
  EXPECT_STREQ(name(ExerciseKind::kClock), "clock");
  EXPECT_STREQ(name(ExerciseKind::kCircle), "circle");
  EXPECT_STREQ(name(ExerciseKind::kBall), "ball");
  EXPECT_STREQ(name(ControllerKind::kImpedance), "impedance");
  EXPECT_STREQ(name(ControllerKind::kCompliance), "compliance");
}

}  // namespace
}  // namespace rehab::console
