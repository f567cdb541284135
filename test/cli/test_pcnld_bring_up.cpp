// pcnld's start: every device is probed (configured: connected, firmware, nothing moves) and
// each result reported, so one start names everything missing, not just the first; none is
// activated unless all answered, and pcnld then exits 1 naming those that failed. Devices are
// made to fail on this host only: the arm at a closed loopback port, the Falcon at an index no
// host has, the CAN node on an interface that does not exist (never the robot's real address).
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace {

namespace fs = std::filesystem;
using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// A box config with every device real but unreachable here, its files named absolutely.
std::string unreachable_box() {
  const fs::path dir = fs::path(::testing::TempDir()) / ("pcnld-bring-up-" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string cfg = fs::absolute(pcnl::testing::repo_path("config")).lexically_normal().string();
  const fs::path f = dir / "unreachable.toml";
  std::ofstream(f) << "[box]\nrobot = \"" << cfg << "/meca500.toml\"\nsafety = \"" << cfg << "/safety.toml\"\nbending = \"" << cfg
                   << "/bending.toml\"\n[loop]\nlock_memory = false\n"
                   << "[arm]\nbackend = \"tcp\"\nhost = \"127.0.0.1\"\nport = 1\n"
                   << "[haptic]\nbackend = \"falcon\"\nindex = 15\n"
                   << "[safety_node]\nbackend = \"socketcan\"\ninterface = \"pcnlnone0\"\n"
                   << "[control]\nsocket = \"\"\n[log]\ndir = \"" << dir.string() << "\"\n";
  return f.string();
}

// GIVEN the simulated box with the arm at a closed port WHEN pcnld starts THEN the arm's failure and the
// other two devices' success are each reported, nothing is activated, and it exits 1 naming the arm.
TEST(PcnldBringUp, ReportsEveryDeviceWhenOneFails) {
  const ToolRun r = run_tool("pcnld", "--config config/sim.toml --arm 127.0.0.1:1 --no-realtime --socket '' --log " +
                                          (fs::path(::testing::TempDir()) / "bring-up-arm.log").string());
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: arm did not come up: connect to 127.0.0.1:1")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: haptic found (")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: safety node found (")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: not started: arm did not come up (every device was probed; none was activated)")) << r.out;
  EXPECT_FALSE(has(r.out, "haptic up")) << "nothing is activated (homed) unless every device answered: " << r.out;
}

// GIVEN every device unreachable WHEN pcnld starts THEN each of the three is reported with its reason, not
// only the first.
TEST(PcnldBringUp, ReportsEachOfSeveralFailures) {
  const ToolRun r = run_tool("pcnld", "--config " + unreachable_box() + " --no-realtime");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: arm did not come up: connect to 127.0.0.1:1")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: haptic did not come up: ")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: safety node did not come up: ")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: not started: arm, haptic, safety node did not come up")) << r.out;
}

}  // namespace
