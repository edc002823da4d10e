// `rehab reproduce` end to end (make results and make demo run it, CI does not otherwise): with a
// two-unit robustness table, every section is written, the table has its rows and no failures,
// and the headline JSON holds what RESULTS.md shows.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../test_util.hpp"

using namespace rehab;

TEST(Reproduce, WritesEverySectionAndARobustnessTableWithoutFailures) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("rehab_reproduce_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::string out, err;
  ASSERT_EQ(test::run_cli({"reproduce", "--out", dir.string(), "--units", "2",
                           "--transparency-people", "2", "--transparency-circles", "1", "--json"},
                          &out, &err),
            0)
      << err;
  const auto summary = nlohmann::json::parse(out);
  std::ifstream f(dir / "RESULTS.md");
  ASSERT_TRUE(f.good());
  std::stringstream md;
  md << f.rdbuf();
  const std::string text = md.str();
  for (const char* section :
       {"### Clock exercise, free motion", "### Power-on calibration",
        "### Ramp friction identification", "### Patient-passive task", "### Patient-active task",
        "### Power assistance", "### Five participants", "### Natural frequencies (Table V)",
        "### Torque-sensor crosstalk network", "### Dynamics compensation", "### Transparency",
        "#### Fast, 90 deg/s", "Paired t-tests", "#### Single contact", "### Haptic rendering",
        "## Robustness over drawn units"})
    EXPECT_NE(text.find(section), std::string::npos) << section;
  const auto& rows = summary["robustness"]["rows"];
  EXPECT_GE(rows.size(), 20u);
  for (const auto& r : rows) EXPECT_EQ(r["units"], 2) << r["quantity"];
  EXPECT_TRUE(summary["robustness"]["failures"].empty()) << summary["robustness"]["failures"];
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "fig" / "zollo_fig9a_clock_comp.png"));
  for (const char* png : {"rehab_exos_fig13_transparency_fast.png", "rehab_exos_fig16_wall.png"})
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / "fig" / png)) << png;
  // The headline JSON holds the Rehab-Exos section: nine walls, t-tests at both speeds.
  const auto& exos = summary["rehab_exos"];
  EXPECT_EQ(exos["wall"].size(), 9u);
  EXPECT_EQ(exos["transparency"]["slow"]["t_tests"].size(), 12u);
  EXPECT_EQ(exos["transparency"]["fast"]["controllers"]["jtfc1"]["subjects"], 2);
  std::filesystem::remove_all(dir);
}
