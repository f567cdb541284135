// pcnl-anatomy as a user runs it: import a labelmap (a raw NRRD written here byte by byte, an
// independent writer) with a label table, then probe the SDF file — a point inside a structure
// negative, outside positive, --ras flipping x and y, a point outside the grid; --help on the tool
// and each subcommand; bad arguments exit 2, refused input exits 1 naming the file and field.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun anatomy(const std::string& args) { return pcnl::testing::run_tool("pcnl-anatomy", args); }

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// 20 × 22 × 24 voxels of 1 mm, first centre (−10, −11, −12) LPS: body 1, stone 2 (index 8…11),
// rib 3; `extra` adds one voxel of value 9 (unmapped).
void write_labelmap(const std::string& path, bool extra = false) {
  const int nx = 20, ny = 22, nz = 24;
  std::vector<std::uint8_t> v(static_cast<std::size_t>(nx * ny * nz), 0);
  auto set = [&](int i0, int i1, int j0, int j1, int k0, int k1, std::uint8_t x) {
    for (int k = k0; k < k1; ++k)
      for (int j = j0; j < j1; ++j)
        for (int i = i0; i < i1; ++i) v[static_cast<std::size_t>(i + nx * (j + ny * k))] = x;
  };
  set(1, 19, 1, 21, 1, 23, 1);
  set(8, 12, 8, 12, 8, 12, 2);
  set(2, 18, 17, 19, 2, 20, 3);
  if (extra) set(3, 4, 3, 4, 3, 4, 9);
  std::ofstream f(path, std::ios::binary);
  f << "NRRD0004\n# written by test_pcnl_anatomy.cpp\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\n"
       "sizes: 20 22 24\nspace directions: (1,0,0) (0,1,0) (0,0,1)\nkinds: domain domain domain\nencoding: raw\n"
       "space origin: (-10,-11,-12)\n\n";
  f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size()));
}

const char* const kTable = R"([imaging]
labelmaps = ["labels.nrrd"]
clamp_mm = 20
[[structure]]
name = "body"
label = 1
class = "body"
[[structure]]
name = "stone"
label = 2
class = "stone"
[[structure]]
name = "rib 12 right"
label = 3
class = "bone"
colon_note = 0
)";

class PcnlAnatomy : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::filesystem::path(::testing::TempDir() + "/pcnl-anatomy-cli").lexically_normal().string();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    write_labelmap(dir_ + "/labels.nrrd");
    std::string t = kTable;
    t.erase(t.find("colon_note = 0\n"));
    std::ofstream(dir_ + "/t.toml") << t;
    import_ = anatomy("import --labels " + dir_ + "/t.toml --out " + dir_ + "/case.sdf");
  }
  static std::string dir_;
  static ToolRun import_;
  std::string sdf() const { return dir_ + "/case.sdf"; }
};
std::string PcnlAnatomy::dir_;
ToolRun PcnlAnatomy::import_;

TEST_F(PcnlAnatomy, GIVEN_a_labelmap_and_a_table_WHEN_imported_THEN_exit_0_with_the_report_and_progress) {
  ASSERT_EQ(import_.status, 0) << import_.out;
  EXPECT_TRUE(has(import_.out, "stone: label 2, stone, target, 64 voxels, 1 component")) << import_.out;
  EXPECT_TRUE(has(import_.out, "rib 12 right: label 3, bone, obstacle, margin 5.00 mm")) << import_.out;
  EXPECT_TRUE(has(import_.out, "safety: min over obstacles")) << import_.out;
  EXPECT_TRUE(has(import_.out, "ROI          the whole grid")) << import_.out;
  EXPECT_TRUE(has(import_.out, "pcnl-anatomy:   0 % read ")) << import_.out;  // not a tty: a line per stage
  EXPECT_TRUE(has(import_.out, "warning: no bowel structure")) << import_.out;
  EXPECT_TRUE(std::filesystem::exists(sdf()));
}

TEST_F(PcnlAnatomy, GIVEN_json_WHEN_imported_THEN_the_report_is_one_json_object_on_stdout) {
  const ToolRun r = pcnl::testing::run_shell(pcnl::testing::bin_dir() + "/pcnl-anatomy import --labels " + dir_ + "/t.toml --out " +
                                             dir_ + "/j.sdf --json 2>/dev/null");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(r.out.rfind("{\"table\":", 0), 0u) << r.out;
  EXPECT_TRUE(has(r.out, "\"name\":\"stone\",\"selector\":\"label 2\"")) << r.out;
  EXPECT_TRUE(has(r.out, "\"input_hash\":\"")) << r.out;
}

TEST_F(PcnlAnatomy, GIVEN_a_point_inside_the_stone_WHEN_probed_THEN_its_distance_is_negative) {
  // Stone voxels 8…11: centre index 9.5 → LPS (−0.5, −1.5, −2.5).
  const ToolRun r = anatomy("probe " + sdf() + " -0.5 -1.5 -2.5 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"inside_grid\":true")) << r.out;
  EXPECT_TRUE(has(r.out, "\"index\":[9.5,9.5,9.5]")) << r.out;
  EXPECT_TRUE(has(r.out, "\"stone\":-")) << r.out;
  EXPECT_TRUE(has(r.out, "\"c_lo_mm\":{")) << r.out;
  const ToolRun t = anatomy("probe " + sdf() + " -0.5 -1.5 -2.5");
  EXPECT_TRUE(has(t.out, "inside grid  yes")) << t.out;
}

TEST_F(PcnlAnatomy, GIVEN_a_point_outside_the_stone_WHEN_probed_THEN_its_distance_is_positive) {
  const ToolRun r = anatomy("probe " + sdf() + " -1 -7 -3 --json");  // node (9, 4, 9): 4 voxels before the stone along y
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"stone\":3.5")) << r.out;  // φ = 4 at the node, d_nom = φ − ½h_min
}

TEST_F(PcnlAnatomy, GIVEN_ras_WHEN_probed_THEN_x_and_y_are_negated_into_lps) {
  const ToolRun r = anatomy("probe " + sdf() + " 0.5 1.5 -2.5 --ras --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"convention\":\"RAS\",\"lps_mm\":[-0.5,-1.5,-2.5]")) << r.out;
  EXPECT_TRUE(has(r.out, "\"stone\":-")) << r.out;
}

TEST_F(PcnlAnatomy, GIVEN_a_point_outside_the_grid_WHEN_probed_THEN_inside_grid_is_false_without_distances_and_exit_0) {
  const ToolRun r = anatomy("probe " + sdf() + " 500 0 0 --json");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"inside_grid\":false,\"distance_mm\":null")) << r.out;
  const ToolRun t = anatomy("probe " + sdf() + " 0.5m 0 0");
  EXPECT_EQ(t.status, 0) << t.out;
  EXPECT_TRUE(has(t.out, "inside grid  no")) << t.out;
}

TEST_F(PcnlAnatomy, GIVEN_help_WHEN_asked_THEN_the_tool_and_each_subcommand_print_their_usage_and_exit_0) {
  ToolRun r = anatomy("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(has(r.out, "pcnl-anatomy import") && has(r.out, "pcnl-anatomy probe")) << r.out;
  r = anatomy("import --help");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(has(r.out, "--labels FILE") && !has(r.out, "probe FILE.sdf")) << r.out;
  r = anatomy("probe --help");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(has(r.out, "--ras") && !has(r.out, "--labels")) << r.out;
}

TEST_F(PcnlAnatomy, GIVEN_bad_arguments_WHEN_run_THEN_exit_2_with_the_reason) {
  const std::pair<const char*, const char*> cases[] = {
      {"", "usage:"},
      {"plot x", "--out PNG is required"},
      {"plot", "SCENARIO is required"},
      {"plot x --out y.png --view sideways", "--view: expected supine or prone"},
      {"slice x", "unknown subcommand 'slice'"},
      {"import --out x.sdf", "--labels FILE is required"},
      {"import --labels t.toml --bogus 1", "unknown option --bogus"},
      {"probe", "FILE.sdf is required"},
      {"probe x.sdf 1 2", "expected X Y Z"},
      {"probe x.sdf 1 2 abc", "probe Z"},
      {"probe x.sdf 1 2 3 --mm --m", ""},
  };
  for (const auto& [args, says] : cases) {
    const ToolRun r = anatomy(args);
    EXPECT_EQ(r.status, 2) << args << ": " << r.out;
    EXPECT_TRUE(has(r.out, says)) << args << ": " << r.out;
  }
}

TEST_F(PcnlAnatomy, GIVEN_refused_input_WHEN_run_THEN_exit_1_naming_the_file_and_field) {
  const std::string d = dir_ + "/bad";
  std::filesystem::create_directories(d);
  write_labelmap(d + "/labels.nrrd", true);
  std::string t = kTable;
  t.erase(t.find("colon_note = 0\n"));
  std::ofstream(d + "/t.toml") << t;
  ToolRun r = anatomy("import --labels " + d + "/t.toml --out " + d + "/o.sdf");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, d + "/labels.nrrd: labels: ") && has(r.out, "value 9: 1 voxels")) << r.out;
  EXPECT_FALSE(std::filesystem::exists(d + "/o.sdf"));
  std::ofstream(d + "/t2.toml") << kTable;  // an unknown key in the table
  r = anatomy("import --labels " + d + "/t2.toml --out " + d + "/o.sdf");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, d + "/t2.toml:16:1: structure[3].colon_note: unknown key")) << r.out;
  r = anatomy("probe " + d + "/labels.nrrd 0 0 0");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "labels.nrrd")) << r.out;
  // LABELMAP on the command line replaces the table's: the clean one imports.
  r = anatomy(dir_ + "/labels.nrrd --labels " + d + "/t.toml --out " + d + "/o.sdf");
  EXPECT_EQ(r.status, 2) << r.out;  // "import" missing: a usage error
  r = anatomy("import " + dir_ + "/labels.nrrd --labels " + d + "/t.toml --out " + d + "/o.sdf");
  EXPECT_EQ(r.status, 0) << r.out;
}

}  // namespace
