#include "test/support/plan_fixture.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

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

namespace {
std::string text_of(const std::string& file) {
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

std::string moved_toward_rod(const std::string& path, const std::string& out) {
  std::string t = text_of(path);
  const auto row = t.find("], [", t.find("control_points_mm")) + 4;
  t = t.substr(0, row) + "200.0, -16.0, 130.0" + t.substr(t.find(']', row));
  std::ofstream(out) << t;
  return out;
}

std::string with_value(const std::string& path, const std::string& key, const std::string& value, const std::string& out) {
  std::string t = text_of(path);
  const auto at = t.find("\n" + key + " = ") + 1;
  t = t.substr(0, at) + key + " = " + value + t.substr(t.find('\n', at));
  std::ofstream(out) << t;
  return out;
}

}  // namespace pcnl::testing
