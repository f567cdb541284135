// can-node-sim as a user runs it: help, bad options, and a clear refusal on a machine without
// kernel CAN support (or without the interface).
#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "test/support/process.hpp"

namespace {

std::pair<int, std::string> run(const std::string& args) {
  const pcnl::testing::ToolRun r = pcnl::testing::run_tool("can-node-sim", args);
  return {r.status, r.out};
}

TEST(CanNodeSim, HelpBadOptionsAndAClearRefusalWithoutCan) {
  auto [rc, out] = run("--help");
  EXPECT_EQ(rc, 0);
  EXPECT_NE(out.find("estop press"), std::string::npos);
  std::tie(rc, out) = run("");
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("--interface NAME is required"), std::string::npos) << out;
  std::tie(rc, out) = run("--interface vcan0 --node-id 300");
  EXPECT_EQ(rc, 2);
  std::tie(rc, out) = run("--interface pcnl-no-such-can9");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_TRUE(out.find("no kernel CAN support") != std::string::npos || out.find("no CAN interface") != std::string::npos) << out;
}

}  // namespace
