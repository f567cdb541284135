// The rules that tie the box's config to the safety limits (src/safety/box_rules.hpp) and the
// command-line overrides of a box config (src/config/box_config.hpp), each in its one home.
#include <string>

#include <gtest/gtest.h>

#include "src/config/box_config.hpp"
#include "src/safety/box_rules.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl {
namespace {

safety::SafetyLimits limits() {
  safety::SafetyLimits s;
  s.rcm_max_deviation = 0.002;
  s.tick_budget = 0.0008;
  s.haptic_max_age = 0.010, s.arm_max_age = 0.030, s.can_node_max_age = 0.200;
  return s;
}

TEST(BoxRules, ThePivotOffsetStaysWithinHalfTheRcmLimit) {
  // GIVEN an RCM interlock at 2 mm
  const safety::SafetyLimits s = limits();
  // WHEN the bending config allows 3 mm, THEN 1 mm; WHEN it allows 0.5 mm, THEN 0.5 mm
  EXPECT_DOUBLE_EQ(safety::pivot_offset_limit(0.003, s), 0.001);
  EXPECT_DOUBLE_EQ(safety::pivot_offset_limit(0.0005, s), 0.0005);
}

TEST(BoxRules, ABoxTickBudgetReplacesSafetyTomlsOnlyWhenSet) {
  safety::SafetyLimits s = limits();
  EXPECT_FALSE(safety::apply_tick_budget(s, 0.0));
  EXPECT_DOUBLE_EQ(s.tick_budget, 0.0008) << "0 keeps safety.toml's";
  EXPECT_TRUE(safety::apply_tick_budget(s, 0.1));
  EXPECT_DOUBLE_EQ(s.tick_budget, 0.1);
}

TEST(BoxRules, TheStallToleranceRaisesDeviceDeadlinesButNeverLowersThem) {
  safety::SafetyLimits s = limits();
  EXPECT_FALSE(safety::apply_stall_tolerance(s, 0.0));
  EXPECT_DOUBLE_EQ(s.haptic_max_age, 0.010);
  EXPECT_TRUE(safety::apply_stall_tolerance(s, 0.100));
  EXPECT_DOUBLE_EQ(s.haptic_max_age, 0.100);
  EXPECT_DOUBLE_EQ(s.arm_max_age, 0.100);
  EXPECT_DOUBLE_EQ(s.can_node_max_age, 0.200) << "a longer deadline stays";
}

config::BoxConfig sim_box() { return config::load_box_config(testing::repo_path("config/sim.toml")); }

TEST(BoxOverrides, VirtualTimeMeansNoStallTolerance) {
  // GIVEN the simulated box, whose file asks for a 100 ms stall tolerance on real time
  config::BoxConfig c = sim_box();
  ASSERT_GT(c.loop.stall_tolerance, 0.0);
  // WHEN --virtual-time overrides it THEN the real deadlines hold: virtual time never stalls
  EXPECT_EQ(config::override_box_config(c, "virtual-time", ""), "");
  EXPECT_EQ(config::check_box_overrides(c), "");
  EXPECT_TRUE(c.loop.virtual_time);
  EXPECT_EQ(c.loop.stall_tolerance, 0.0);
  // and so does a file that says virtual_time itself
  const std::string text =
      "[box]\nrobot = \"r\"\nsafety = \"s\"\nbending = \"b\"\n[loop]\nvirtual_time = true\n"
      "stall_tolerance_ms = 50\n[arm]\n[haptic]\n[safety_node]\n";
  EXPECT_EQ(config::parse_box_config(text, "v.toml").loop.stall_tolerance, 0.0);
}

TEST(BoxOverrides, VirtualTimeWithTheArmOverTcpIsRefused) {
  config::BoxConfig c = sim_box();
  EXPECT_EQ(config::override_box_config(c, "arm", "127.0.0.1:1"), "");
  EXPECT_EQ(c.arm.backend, config::ArmBackend::tcp);
  EXPECT_EQ(c.arm.port, 1);
  EXPECT_EQ(config::override_box_config(c, "virtual-time", ""), "");
  EXPECT_NE(config::check_box_overrides(c).find("--virtual-time needs every device simulated"), std::string::npos);
}

TEST(BoxOverrides, BadValuesNameTheFlagAndChangeNothing) {
  config::BoxConfig c = sim_box();
  EXPECT_EQ(config::override_box_config(c, "arm", "nohost"), "--arm nohost: expected HOST:PORT");
  EXPECT_EQ(config::override_box_config(c, "arm", "h:70000"), "--arm h:70000: expected a port 1 to 65535");
  EXPECT_EQ(c.arm.backend, config::ArmBackend::sim);
  EXPECT_EQ(config::override_box_config(c, "operator", "robot"), "--operator robot: expected expert or novice");
  EXPECT_EQ(c.op.skill, "novice");
  EXPECT_NE(config::override_box_config(c, "seed", "x7"), "");
  EXPECT_EQ(config::override_box_config(c, "seed", "7"), "");
  EXPECT_EQ(c.op.seed, 7u);
  // A file that cannot be read is refused naming the flag (was accepted before issue 17).
  EXPECT_EQ(config::override_box_config(c, "path", "no/such/p.toml"),
            "--path no/such/p.toml: cannot open the file: No such file or directory");
  EXPECT_EQ(config::override_box_config(c, "field", testing::repo_path("config")),
            "--field " + testing::repo_path("config") + ": cannot open the file: it is a directory");
  EXPECT_EQ(c.field, "");
  const std::string readable = testing::repo_path("config/safety.toml");
  EXPECT_EQ(config::override_box_config(c, "path", readable), "");
  EXPECT_EQ(c.path, readable);
}

}  // namespace
}  // namespace pcnl
