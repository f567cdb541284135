// pcnl-assess as a user runs it: a run that followed its planned path scores (almost) zero path
// deviation and reaches the goal; a path for another anatomy is refused; a small training study
// prints its table, repeats for a seed and writes its plots; bad study options are refused.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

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
  const ToolRun plan =
      pcnl::testing::run_tool("pcnl-plan", "plan " + phantom + " --pop 40 --generations 30 --no-plot --json --out " + dir);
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
  const ToolRun a =
      pcnl::testing::run_tool("pcnl-assess", "trial " + log + " --path " + dir + "/path.toml --scenario " + phantom + " --json");
  ASSERT_EQ(a.status, 0) << a.out;
  // The JSON is SI with the unit in each key (issue 17 point 7): 0.2 mm is rcm_rms_m 0.0002.
  EXPECT_LT(json_number(a.out, "path_dev_max_m"), 0.05e-3) << a.out;
  EXPECT_NEAR(json_number(a.out, "rcm_rms_m"), 0.0002, 1e-12) << a.out;
  EXPECT_NEAR(json_number(a.out, "rcm_max_m"), 0.0002, 1e-12) << a.out;
  EXPECT_GT(json_number(a.out, "completion_s"), 0.0) << a.out;
  EXPECT_LE(json_number(a.out, "completion_s"), 3.001) << "the log is 3 s long\n" << a.out;
  EXPECT_GT(json_number(a.out, "path_length_m"), 0.01) << a.out;
  EXPECT_LT(json_number(a.out, "path_length_m"), 0.5) << "metres: the phantom's path is tens of mm\n" << a.out;
  EXPECT_LT(json_number(a.out, "target_error_m"), 1e-3) << a.out;
  for (const char* key : {"rcm_mean_m", "path_dev_mean_m", "path_dev_rms_m", "mean_force_n", "field_work_j", "near_limits_s"})
    EXPECT_FALSE(std::isnan(json_number(a.out, key))) << key << " in " << a.out;
  for (const char* unit : {"_mm\"", "_mj\"", "_um\""}) EXPECT_FALSE(has(a.out, unit)) << unit << " in " << a.out;
  EXPECT_TRUE(has(a.out, "\"goal_reached\":true"));
  EXPECT_NEAR(json_number(a.out, "economy"), 1.0, 0.01);
  const ToolRun text =
      pcnl::testing::run_tool("pcnl-assess", "trial " + log + " --path " + dir + "/path.toml --scenario " + phantom);
  EXPECT_TRUE(has(text.out, "RCM deviation      mean 0.200  RMS 0.200  max 0.200 mm")) << "the text stays in mm\n" << text.out;
  const ToolRun other = pcnl::testing::run_tool(
      "pcnl-assess", "trial " + log + " --path " + dir + "/path.toml --scenario config/scenarios/patient.toml");
  EXPECT_EQ(other.status, 2);
  EXPECT_TRUE(has(other.out, "refusing a path planned for another anatomy")) << other.out;
  EXPECT_EQ(pcnl::testing::run_tool("pcnl-assess", "trial " + log).status, 2);
}

TEST(PcnlAssess, HelpNamesBothSubcommands) {
  const ToolRun r = pcnl::testing::run_tool("pcnl-assess", "--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(has(r.out, "pcnl-assess trial")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnl-assess study")) << r.out;
  EXPECT_TRUE(has(r.out, "--rates")) << r.out;
}

TEST(PcnlAssess, StudyPrintsItsTableAndWritesThePlots) {
  const std::string dir = ::testing::TempDir() + "/pcnl-assess-study";
  const ToolRun r = pcnl::testing::run_tool("pcnl-assess", "study --novices 4 --trials 2 --seed 3 --out " + dir);
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* w :
       {"2 guided / 2 unguided", "completion s", "path dev mm", "RCM RMS um", "target err mm", "log DLJ", "force N",
        "guided    1", "unguided  2", "guided    retention", "unguided  retention", "Welch", "training 2", "trials  12 / 12"}) {
    EXPECT_TRUE(has(r.out, w)) << w << "\n" << r.out;
  }
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") != 0) {
    EXPECT_TRUE(has(r.out, "matplotlib is not installed")) << r.out;
    GTEST_SKIP() << "python3 matplotlib is not installed: the PNG plots were not written (make deps installs it)";
  }
  for (const char* png : {"learning_curves.png", "retention.png", "example_paths.png"}) {
    std::ifstream f(dir + "/" + png, std::ios::binary);
    EXPECT_TRUE(f.good()) << png;
    char magic[4] = {};
    f.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << png;
  }
}

TEST(PcnlAssess, StudyWithoutMatplotlibStillPrintsTheTable) {
  // A matplotlib module that fails to import, first on python's path, stands in for its absence.
  const std::string fake = ::testing::TempDir() + "/pcnl-assess-no-matplotlib";
  std::filesystem::create_directories(fake);
  ASSERT_TRUE(std::filesystem::is_directory(fake)) << fake;
  std::ofstream(fake + "/matplotlib.py") << "raise ImportError('hidden by the test')\n";
  const std::string dir = ::testing::TempDir() + "/pcnl-assess-study-no-plots";
  std::filesystem::remove_all(dir);
  setenv("PYTHONPATH", fake.c_str(), 1);
  const ToolRun r = pcnl::testing::run_tool("pcnl-assess", "study --novices 2 --trials 1 --out " + dir);
  unsetenv("PYTHONPATH");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "unguided  retention")) << r.out;
  EXPECT_TRUE(has(r.out, "no plots: python3 with matplotlib is not installed")) << r.out;
  EXPECT_FALSE(std::ifstream(dir + "/learning_curves.png").good());
}

TEST(PcnlAssess, StudyRepeatsForASeed) {
  auto cells = [](const std::string& args) {
    const ToolRun r = pcnl::testing::run_tool("pcnl-assess", "study --novices 4 --trials 2 --no-plot --json " + args);
    EXPECT_EQ(r.status, 0) << r.out;
    const auto at = r.out.find("\"cells\":");
    EXPECT_NE(at, std::string::npos) << r.out;
    return at == std::string::npos ? std::string() : r.out.substr(at, r.out.find('\n', at) - at);
  };
  const std::string a = cells("--seed 4 --threads 1"), b = cells("--seed 4 --threads 2"), c = cells("--seed 5");
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_TRUE(has(a, "\"group\":\"guided\",\"trial\":3,\"retention\":true")) << a;
  EXPECT_TRUE(has(a, "\"metric\":\"path_dev_mean_m\"")) << a;
}

TEST(PcnlAssess, StudyRefusesBadOptions) {
  for (const auto& [args, says] : std::vector<std::pair<std::string, std::string>>{
           {"--novices 3", "--novices: expected an even number"},
           {"--novices 0", "--novices: expected an integer from 2 to 200"},
           {"--novices x", "--novices"},
           {"--trials 0", "--trials: expected an integer from 1 to 50"},
           {"--trials 2.5", "--trials"},
           {"--seed -1", "--seed"},
           {"--rates 0.2,0.2,0.2", "--rates"},
           {"--rates 0.2,0.2,1.5,0.2", "--rates: expected KR,HAPTIC,USE,MOTOR each from 0 to 1"},
           {"--threads 999", "--threads"},
           {"--bogus 1", "bogus"},
           {"--scenario /nonexistent.toml", "/nonexistent.toml"}}) {
    const ToolRun r = pcnl::testing::run_tool("pcnl-assess", "study --no-plot " + args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, says)) << args << "\n" << r.out;
  }
}

}  // namespace
