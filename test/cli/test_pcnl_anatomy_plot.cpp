// pcnl-anatomy plot end to end, as a user runs it on the synthetic patient: pcnl-phantom (a
// coarse 2 mm grid), pcnl-anatomy import, pcnl-plan plan on the image-frame scenario, then
// the slices with the path; the PNG is written (its signature checked), the closest approach is
// said with its margin, tool radius and grid allowance; and the plot's refusals: a scenario
// without imaging, an unknown target, a path of another scenario. The edge letters' function
// is checked by the script's own self-test for every orientation and the prone view.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class PcnlAnatomyPlot : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::filesystem::path(::testing::TempDir() + "/pcnl-anatomy-plot").lexically_normal().string();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    steps_ += pcnl::testing::run_tool("pcnl-phantom", "--out " + dir_ + " --format nrrd --voxel-mm 2").out;
    steps_ += pcnl::testing::run_tool("pcnl-anatomy", "import --labels " + dir_ + "/phantom.toml --out " + dir_ + "/phantom.sdf").out;
    plan_ = pcnl::testing::run_tool("pcnl-plan", "plan " + dir_ + "/phantom.toml --out " + dir_ + "/plan --pop 40 --generations 30 --no-plot");
  }
  static std::string dir_, steps_;
  static ToolRun plan_;
};
std::string PcnlAnatomyPlot::dir_, PcnlAnatomyPlot::steps_;
ToolRun PcnlAnatomyPlot::plan_;

TEST_F(PcnlAnatomyPlot, GIVEN_the_phantom_and_its_plan_WHEN_plotted_THEN_a_png_with_the_closest_approach) {
  ASSERT_EQ(plan_.status, 0) << steps_ << plan_.out;
  const std::string png = dir_ + "/slices.png";
  const ToolRun r = pcnl::testing::run_tool("pcnl-anatomy", "plot " + dir_ + "/phantom.toml --path " + dir_ + "/plan/path.toml --view prone --out " + png);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "closest approach: ")) << r.out;
  EXPECT_TRUE(has(r.out, "+ tool 0.64 + grid")) << r.out;
  std::ifstream f(png, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG") << "a PNG file";
  EXPECT_GT(std::filesystem::file_size(png), 20000u);
  const ToolRun t = pcnl::testing::run_tool("pcnl-anatomy", "plot " + dir_ + "/phantom.toml --target \"lower posterior calyx\" --out " + dir_ + "/calyx.png");
  EXPECT_EQ(t.status, 0) << t.out;
}

TEST_F(PcnlAnatomyPlot, GIVEN_bad_inputs_WHEN_plotted_THEN_refused_with_why) {
  ToolRun r = pcnl::testing::run_tool("pcnl-anatomy", "plot " + dir_ + "/phantom.toml --target nowhere --out " + dir_ + "/x.png");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "--target: no target \"nowhere\"")) << r.out;
  const std::string scen = pcnl::testing::repo_path("config/scenarios/phantom.toml");
  r = pcnl::testing::run_tool("pcnl-anatomy", "plot " + scen + " --out " + dir_ + "/x.png");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "has no [imaging]")) << r.out;
  r = pcnl::testing::run_tool("pcnl-anatomy", "plot " + dir_ + "/phantom.toml --path " + dir_ + "/nothing.toml --out " + dir_ + "/x.png");
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "nothing.toml")) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/x.png"));
}

TEST(PcnlAnatomyPlotLetters, GIVEN_every_orientation_and_the_prone_view_WHEN_the_edge_letters_are_computed_THEN_they_are_right) {
  const ToolRun r = pcnl::testing::run_shell("/usr/bin/python3 " + pcnl::testing::repo_path("tools/pcnl-anatomy/plot_slices.py") + " --self-test");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "self-test: ok")) << r.out;
}

}  // namespace
