// pcnl-assess as a user runs it: a run that followed its planned path scores (almost) zero path
// deviation and reaches the goal; a path for another anatomy is refused.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "hal/telemetry/log_writer.hpp"
#include "src/plan/planner.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  return at == std::string::npos ? std::nan("") : std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

TEST(PcnlAssess, ARunAlongItsPlannedPathScoresZeroDeviationAndReachesTheGoal) {
  const std::string dir = ::testing::TempDir() + "/pcnl-assess-cli";
  const std::string phantom = "config/scenarios/phantom.toml";
  const ToolRun plan = pcnl::testing::run_tool("pcnl-plan", "plan " + phantom + " --pop 40 --generations 30 --no-plot --json --out " + dir);
  ASSERT_EQ(plan.status, 0) << plan.out;
  const pcnl::plan::Scenario s = pcnl::plan::load_scenario(pcnl::testing::repo_path(phantom));
  const pcnl::plan::PlannedPath p = pcnl::plan::load_path_file(dir + "/path.toml", s);
  // 3 s along the path, 1 kHz, shaft through the entry.
  const std::string log = dir + "/run.log";
  {
    pcnl::hal::TelemetryLog w;
    std::string err;
    ASSERT_TRUE(w.open(log, 0, err)) << err;
    const auto pts = pcnl::plan::sample_path(p.control, 3001);
    for (std::size_t k = 0; k < pts.size(); ++k) {
      pcnl::telemetry::TickRecord r;
      r.t_ns = static_cast<std::int64_t>(k) * 1'000'000;
      for (int i = 0; i < 3; ++i) r.tip[static_cast<std::size_t>(i)] = pts[k][i];
      r.flags = pcnl::telemetry::kInside;
      r.rcm_deviation = 0.0002;
      while (!w.record(r)) usleep(100);
    }
  }
  const ToolRun a = pcnl::testing::run_tool("pcnl-assess", "trial " + log + " --path " + dir + "/path.toml --scenario " + phantom + " --json");
  ASSERT_EQ(a.status, 0) << a.out;
  EXPECT_LT(json_number(a.out, "path_dev_max_mm"), 0.05) << a.out;
  EXPECT_NEAR(json_number(a.out, "rcm_rms_mm"), 0.2, 1e-9);
  EXPECT_TRUE(has(a.out, "\"goal_reached\":true"));
  EXPECT_NEAR(json_number(a.out, "economy"), 1.0, 0.01);
  const ToolRun text = pcnl::testing::run_tool("pcnl-assess", "trial " + log + " --path " + dir + "/path.toml --scenario " + phantom);
  EXPECT_TRUE(has(text.out, "RCM deviation")) << text.out;
  const ToolRun other = pcnl::testing::run_tool("pcnl-assess", "trial " + log + " --path " + dir + "/path.toml --scenario config/scenarios/patient.toml");
  EXPECT_EQ(other.status, 2);
  EXPECT_TRUE(has(other.out, "refusing a path planned for another anatomy")) << other.out;
  EXPECT_EQ(pcnl::testing::run_tool("pcnl-assess", "trial " + log).status, 2);
}

}  // namespace
