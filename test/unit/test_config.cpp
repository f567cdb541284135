// The robot config loader: the shipped file holds the thesis's tables, and every broken file
// gives its precise message (file, line, column, key, expected, found).
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "src/config/robot_config.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::config {
namespace {

using kin::deg_to_rad;

std::string shipped_text() {
  std::ifstream in(pcnl::testing::repo_path("config/meca500.toml"));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The shipped file with the first occurrence of `from` replaced by `to`.
std::string edited(const std::string& from, const std::string& to) {
  std::string text = shipped_text();
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test edit not found: " << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

/// 1-based line of the first occurrence of `needle` in `text`.
int line_of(const std::string& text, const std::string& needle) {
  const auto at = text.find(needle);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

std::string error_of(const std::string& text) {
  try {
    parse_robot_config(text, "broken.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(RobotConfig, ShippedFileHoldsTable21InSi) {
  const RobotConfig cfg = load_robot_config(pcnl::testing::repo_path("config/meca500.toml"));
  EXPECT_EQ(cfg.model, "Meca500 R3");
  const auto& j = cfg.chain.joints;
  EXPECT_DOUBLE_EQ(j[0].d, 0.135);
  EXPECT_DOUBLE_EQ(j[1].alpha, deg_to_rad(-90));
  EXPECT_DOUBLE_EQ(j[1].theta_offset, deg_to_rad(-90));
  EXPECT_DOUBLE_EQ(j[2].a, 0.135);
  EXPECT_DOUBLE_EQ(j[3].a, 0.038);
  EXPECT_DOUBLE_EQ(j[3].d, 0.120);
  EXPECT_DOUBLE_EQ(j[4].alpha, deg_to_rad(90));
  EXPECT_DOUBLE_EQ(j[5].d, 0.070);
  EXPECT_DOUBLE_EQ(cfg.chain.tool.alpha, deg_to_rad(-90));
  EXPECT_GT(cfg.chain.tool.length, 0.0);
}

TEST(RobotConfig, ShippedFileHoldsBothLimitSetsOfTable22) {
  const RobotConfig cfg = load_robot_config(pcnl::testing::repo_path("config/meca500.toml"));
  EXPECT_EQ(cfg.limit_names(), "default, modified");
  const kin::JointLimits& d = *cfg.find_limits("default");
  const kin::JointLimits& m = *cfg.find_limits("modified");
  EXPECT_NEAR(d.lower[0], -3.05, 0.01);
  EXPECT_NEAR(d.upper[0], 3.05, 0.01);
  EXPECT_DOUBLE_EQ(d.lower[1], deg_to_rad(-70));
  EXPECT_DOUBLE_EQ(d.upper[2], deg_to_rad(70));
  EXPECT_DOUBLE_EQ(d.upper[4], deg_to_rad(115));
  EXPECT_DOUBLE_EQ(m.lower[0], -1.0);
  EXPECT_DOUBLE_EQ(m.upper[0], 0.4);
  for (int i = 1; i < kin::kJoints; ++i) {  // only J1 differs
    EXPECT_NEAR(m.lower[i], d.lower[i], 1e-12) << "joint " << i + 1;
    EXPECT_NEAR(m.upper[i], d.upper[i], 1e-12) << "joint " << i + 1;
  }
  EXPECT_EQ(cfg.find_limits("nonesuch"), nullptr);
}

TEST(RobotConfig, MissingFileNamesTheFileAndTheReason) {
  try {
    load_robot_config("no/such/robot.toml");
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "no/such/robot.toml: cannot open the file: No such file or directory");
  }
}

TEST(RobotConfig, SyntaxErrorGivesLineAndColumn) {
  const std::string text = edited("length_mm = 150", "length_mm = = 150");
  const std::string line = std::to_string(line_of(text, "length_mm = = 150"));
  const std::string err = error_of(text);
  EXPECT_EQ(err.rfind("broken.toml:" + line + ":", 0), 0u) << err;
  EXPECT_NE(err.find("TOML syntax error"), std::string::npos) << err;
}

struct BrokenCase {
  const char* name;
  const char* from;
  const char* to;
  const char* located_at;  ///< text of the line the error must point at
  int column;
  const char* message;  ///< everything after "broken.toml:LINE:COL: "
};

class BrokenFile : public ::testing::TestWithParam<BrokenCase> {};

TEST_P(BrokenFile, GivesItsPreciseMessage) {
  const BrokenCase& c = GetParam();
  const std::string text = edited(c.from, c.to);
  const std::string expected =
      "broken.toml:" + std::to_string(line_of(text, c.located_at)) + ":" + std::to_string(c.column) + ": " + c.message;
  EXPECT_EQ(error_of(text), expected);
}

const BrokenCase kBroken[] = {
    {"typo_in_key", "a_mm             = [", "a_m              = [", "a_m ", 1, "dh.a_m: unknown key (did you mean 'a_mm'?)"},
    {"unknown_key_at_end", "theta_offset_deg = [", "offset_typo = 1\ntheta_offset_deg = [", "offset_typo", 1,
     "dh.offset_typo: unknown key; expected one of: a_mm, alpha_deg, d_mm, theta_offset_deg"},
    {"short_array", "d_mm             = [135,    0,    0,  120,    0,   70]", "d_mm             = [135,    0,    0,  120,    0]",
     "d_mm ", 20, "dh.d_mm: expected an array of 6 numbers, found an array of 5"},
    {"string_element", "alpha_deg        = [  0,  -90,    0,", "alpha_deg        = [  0,  -90, \"x\",", "alpha_deg        =", 32,
     "dh.alpha_deg[3]: expected a value in [-0.5, 0.5] deg, found the string \"x\""},
    {"missing_key", "length_mm = 150", "# no length", "[tool]", 1,
     "tool.length_mm: missing key; expected a value in [20, 400] mm"},
    {"negative_length", "length_mm = 150", "length_mm = -5", "length_mm = -5", 13,
     "tool.length_mm: expected a value in [20, 400] mm, found -5"},
    {"wrong_type", "model = \"Meca500 R3\"", "model = 5", "model = 5", 9, "robot.model: expected a string, found the integer 5"},
    {"limit_beyond_datasheet", "upper_deg = [ 175,   90,", "upper_deg = [ 175,  -80,", "upper_deg = [", 21,
     "limits.default.upper_deg[2]: expected a value in [-70, 90] deg, found -80"},
    {"limits_crossed", "upper_deg = [ 175,   90,", "upper_deg = [ 175,  -60,", "upper_deg = [", 13,
     "limits.default.upper_deg: joint 2: expected upper ≥ lower (-70) + 25 (the Meca500's smallest joint range), found -60"},
    {"constrained_off_shaft", "[tool.constrained]  # column c: the same shaft line, d = l_c\nalpha_deg = -90",
     "[tool.constrained]\nalpha_deg = -80", "alpha_deg = -80", 13,
     "tool.constrained.alpha_deg: expected -90 (tool.tip.alpha_deg: the constrained point lies on "
     "the shaft), found -80"},
    {"iterations_zero", "max_iterations = 60 ", "max_iterations = 0  ", "max_iterations = 0", 18,
     "ik.max_iterations: expected a whole number in [1, 10000] iterations, found 0"},
    {"gain_too_big", "gain = 1.0 ", "gain = 1.5 ", "gain = 1.5", 8, "ik.gain: expected a value in [0.01, 1], found 1.5"},
    {"unknown_table", "[robot]\n", "[robto]\nmodel = \"x\"\n[robot]\n", "[robto]", 2,
     "robto: unknown key (did you mean 'robot'?); expected one of: dh, ik, limits, robot, tool"},
    {"degraded_below_tolerance", "degraded_tolerance_m = 1e-4", "degraded_tolerance_m = 1e-9", "degraded_tolerance_m = 1e-9", 24,
     "ik.degraded_tolerance_m: expected a value in [1e-07, 0.1] m, found 1e-09"},
};

INSTANTIATE_TEST_SUITE_P(EachMistake, BrokenFile, ::testing::ValuesIn(kBroken),
                         [](const auto& p) { return std::string(p.param.name); });

TEST(RobotConfig, BothUnitsInOneLimitSetIsRefused) {
  const std::string text = edited("[limits.modified]\n", "[limits.modified]\nlower_deg = [0,0,0,0,0,0]\n");
  EXPECT_EQ(error_of(text), "broken.toml:" + std::to_string(line_of(text, "[limits.modified]")) +
                                ":1: limits.modified: expected lower/upper in one unit, found both _deg and "
                                "_rad keys");
}

TEST(RobotConfig, NoDefaultLimitSetIsRefused) {
  const std::string text = edited("[limits.default]", "[limits.factory]");
  const std::string err = error_of(text);
  EXPECT_NE(err.find("limits: expected a limit set named 'default' ([limits.default]), found: "
                     "factory, modified"),
            std::string::npos)
      << err;
}

TEST(RobotConfig, AnErrorLeavesTheCallersConfigUntouched) {
  RobotConfig cfg = load_robot_config(pcnl::testing::repo_path("config/meca500.toml"));
  const double before = cfg.chain.tool.length;
  try {
    cfg = parse_robot_config(edited("length_mm = 150", "length_mm = -1"), "broken.toml");
  } catch (const ConfigError&) {}
  EXPECT_EQ(cfg.chain.tool.length, before);
}

}  // namespace
}  // namespace pcnl::config
