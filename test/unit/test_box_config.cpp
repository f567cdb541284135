// The box config: the shipped sim and box files load; every broken file is refused with its
// file, line, key and what was expected.
#include <string>

#include <gtest/gtest.h>

#include "src/config/box_config.hpp"
#include "src/config/config_error.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::config {
namespace {

const char* kHead = "[box]\nrobot = \"meca500.toml\"\nsafety = \"safety.toml\"\nbending = \"bending.toml\"\n";

std::string error_of(const std::string& text) {
  try {
    parse_box_config(text, "box.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(BoxConfig, TheShippedFilesLoadWithTheirBackends) {
  const BoxConfig sim = load_box_config(testing::repo_path("config/sim.toml"));
  EXPECT_EQ(sim.arm.backend, ArmBackend::sim);
  EXPECT_EQ(sim.haptic.backend, HapticBackend::sim);
  EXPECT_EQ(sim.node.backend, NodeBackend::sim);
  EXPECT_TRUE(sim.any_simulated());
  EXPECT_NE(sim.robot.find("config/meca500.toml"), std::string::npos) << "paths are relative to the file: " << sim.robot;
  EXPECT_DOUBLE_EQ(sim.teleop.scale, 0.5);
  EXPECT_NEAR(sim.phases.standoff, 0.020, 1e-12);
  const BoxConfig box = load_box_config(testing::repo_path("config/box.toml"));
  EXPECT_EQ(box.arm.backend, ArmBackend::tcp);
  EXPECT_EQ(box.arm.host, "192.168.0.100");
  EXPECT_EQ(box.haptic.backend, HapticBackend::falcon);
  EXPECT_EQ(box.node.backend, NodeBackend::socketcan);
  EXPECT_FALSE(box.any_simulated());
  EXPECT_EQ(box.socket, "/run/pcnl/pcnld.sock");
  EXPECT_DOUBLE_EQ(box.loop.tick_budget, 0.0) << "the box keeps safety.toml's budget";
}

TEST(BoxConfig, DefaultsAreSensibleWhenTablesAreLeftOut) {
  const BoxConfig c = parse_box_config(std::string(kHead) + "[arm]\n[haptic]\n[safety_node]\n", "box.toml");
  EXPECT_DOUBLE_EQ(c.loop.period, 0.001);
  EXPECT_EQ(c.loop.priority, 80);
  EXPECT_TRUE(c.teleop.device_to_base.isIdentity());
  EXPECT_EQ(c.op.skill, "novice");
  EXPECT_DOUBLE_EQ(c.socket_idle_timeout, 60.0) << "an idle console client is closed after a minute";
}

TEST(BoxConfig, BrokenFilesAreRefusedNamingTheKey) {
  const std::string dev = "[arm]\n[haptic]\n[safety_node]\n";
  struct Case {
    std::string text, expect;
  };
  const Case cases[] = {
      {"[arm]\n[haptic]\n[safety_node]\n", "box"},
      {std::string(kHead) + "[arm]\nbackend = \"ethercat\"\n[haptic]\n[safety_node]\n", "arm.backend"},
      {std::string(kHead) + "[arm]\nbackend = \"ethercat\"\n[haptic]\n[safety_node]\n",
       "expected \"sim\" or \"tcp\", found \"ethercat\""},
      {std::string(kHead) + "[arm]\nport = 70000\n[haptic]\n[safety_node]\n", "arm.port"},
      {std::string(kHead) + "[arm]\n[haptic]\nbackend = \"usb\"\n[safety_node]\n", "haptic.backend"},
      {std::string(kHead) + "[arm]\n[haptic]\n[safety_node]\nnode_id = 1\nhost_id = 1\n",
       "expected an id different from node_id"},
      {std::string(kHead) + dev + "[teleop]\ndevice_to_base = [[1, 0, 0], [0, 1, 0], [0, 0, 2]]\n",
       "teleop.device_to_base[3][3]: expected a value in [-1, 1], found 2"},
      {std::string(kHead) + dev + "[teleop]\ndevice_to_base = [[1, 0, 0], [0, 1, 0], [0, 0, 0.5]]\n",
       "expected a rotation matrix"},
      {std::string(kHead) + dev + "[teleop]\ndevice_to_base = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]\n", "determinant +1"},
      {std::string(kHead) + dev + "[teleop]\nscale = 0\n", "teleop.scale"},
      {std::string(kHead) + dev + "[phases]\ninsert_speed_mm_s = 100\n", "phases.insert_speed_mm_s"},
      {std::string(kHead) + dev + "[operator]\nskill = \"surgeon\"\n", "expected \"expert\" or \"novice\""},
      {std::string(kHead) + dev + "[loop]\nperiod_ms = 0.01\n", "loop.period_ms"},
      {std::string(kHead) + dev + "[loop]\npriority = 120\n", "loop.priority"},
      {std::string(kHead) + "[arm]\nbackend = \"tcp\"\n[haptic]\n[safety_node]\n[loop]\nvirtual_time = true\n",
       "virtual time needs every device simulated"},
      {std::string(kHead) + dev + "[phases]\nstandof_mm = 20\n", "standof_mm"},
      {std::string(kHead) + "[arm]\nbackend = \"tcp\"\n[haptic]\nbackend = \"falcon\"\n[safety_node]\nbackend = \"socketcan\"\n"
                            "[loop]\nstall_tolerance_ms = 50\n",
       "the tolerance is for simulated boxes"},
      {std::string(kHead) + dev + "[camera]\n", "camera"},
      {std::string(kHead) + dev + "[control]\nidle_timeout_s = 0\n", "control.idle_timeout_s"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_NE(e.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in: " << e;
    EXPECT_NE(e.find("box.toml"), std::string::npos) << e;
  }
}

}  // namespace
}  // namespace pcnl::config
