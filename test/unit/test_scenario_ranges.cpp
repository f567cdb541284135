// Scenario files' numbers within physical ranges (issue 17 point 4): positions inside the body
// box around the robot base, structure sizes in the shared region reader's [0.5, 800] mm,
// direction components in [-1, 1], angles in [-360, 360] deg; each refusal names file:line:col,
// the key, the range and the value found.
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/plan/scenario.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::plan {
namespace {

using pcnl::testing::replaced;
using pcnl::testing::repo_text;

/// The refusal of the phantom with `from` replaced by `to` ("" if it loads).
std::string refusal(const std::string& from, const std::string& to) {
  const std::string text = repo_text("config/scenarios/phantom.toml");
  EXPECT_NE(text.find(from), std::string::npos) << from;
  try {
    parse_scenario(replaced(text, from, to), "edited.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(ScenarioRanges, GivenTheShippedScenariosWhenLoadedThenTheyPass) {
  EXPECT_NO_THROW(load_scenario(pcnl::testing::repo_path("config/scenarios/phantom.toml")));
  EXPECT_NO_THROW(load_scenario(pcnl::testing::repo_path("config/scenarios/patient.toml")));
}

TEST(ScenarioRanges, GivenAHugeRadiusWhenLoadedThenItIsRefusedAtItsKey) {
  const std::string why = refusal("to_mm = [330, -16, 126]\nradius_mm = 5", "to_mm = [330, -16, 126]\nradius_mm = 1e308");
  EXPECT_TRUE(has(why, "edited.toml:")) << why;
  EXPECT_TRUE(has(why, "structure[7].radius_mm: expected a value in [0.5, 800] mm, found 1e+308")) << why;
}

TEST(ScenarioRanges, GivenAStructureSizeInMicrometresWhenLoadedThenItIsRefused) {
  const std::string why = refusal("half_extents_mm = [90, 80, 2.5]", "half_extents_mm = [90000, 80, 2.5]");
  EXPECT_TRUE(has(why, "structure[1].half_extents_mm[1]: expected a value in [0.5, 800] mm, found 90000")) << why;
}

TEST(ScenarioRanges, GivenAPositionOutsideTheBodyBoxWhenLoadedThenItIsRefused) {
  const std::string why = refusal("from_mm = [150, -16, 126]", "from_mm = [150, -16, 126000]");
  EXPECT_TRUE(has(why, "structure[7].from_mm[3]: expected a value in [-800, 800] mm")) << why;
  EXPECT_TRUE(has(why, "found 126000")) << why;
  EXPECT_TRUE(has(refusal("center_mm = [200, 0, 140]", "center_mm = [200, 0, 1e308]"),
                  "skin.center_mm[3]: expected a value in [-1000, 1000] mm, found 1e+308"));
  EXPECT_TRUE(has(refusal("center_mm = [215, 0, 64]", "center_mm = [215, 0, -2000]"),
                  "center_mm[3]: expected a value in [-800, 800] mm"));
}

TEST(ScenarioRanges, GivenAnOverflowingDirectionWhenLoadedThenItIsRefused) {
  const std::string why = refusal("normal = [0, 0, 1]", "normal = [0, 0, 1e300]");
  EXPECT_TRUE(has(why, "skin.normal[3]: expected a value in [-1, 1], found 1e+300")) << why;
}

TEST(ScenarioRanges, GivenAnAngleBeyondATurnWhenLoadedThenItIsRefused) {
  const std::string why = refusal("rpy_deg = [0, 0, -20]", "rpy_deg = [0, 0, -2000]");
  EXPECT_TRUE(has(why, "structure[8].rpy_deg[3]: expected a value in [-360, 360] deg, found -2000")) << why;
}

}  // namespace
}  // namespace pcnl::plan
