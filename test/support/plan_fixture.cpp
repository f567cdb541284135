#include "test/support/plan_fixture.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "test/support/process.hpp"

namespace pcnl::testing {

const PlanFixture& small_plan(const std::string& tag) {
  static std::map<std::string, PlanFixture> plans;
  auto it = plans.find(tag);
  if (it != plans.end()) return it->second;
  PlanFixture q;
  q.dir = ::testing::TempDir() + "/" + tag + "-" + std::to_string(getpid());
  std::filesystem::create_directories(q.dir);
  const ToolRun r =
      run_tool("pcnl-plan", "plan config/scenarios/phantom.toml --pop 40 --generations 30 --no-plot --out " + q.dir + "/plan");
  EXPECT_EQ(r.status, 0) << r.out;
  q.path = q.dir + "/plan/path.toml";
  std::ifstream in(q.path);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("candidate = ", 0) == 0) q.candidate = std::stoi(line.substr(12));
  EXPECT_GE(q.candidate, 0) << "no candidate in " << q.path;
  return plans.emplace(tag, q).first->second;
}

}  // namespace pcnl::testing
