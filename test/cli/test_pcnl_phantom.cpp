// pcnl-phantom as a user runs it: --help, a coarse run with its progress bar and the files it
// names, and the usage errors (exit 2 with a message naming the option and what was expected).
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun phantom(const std::string& args) { return pcnl::testing::run_tool("pcnl-phantom", args); }

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string dir(const std::string& name) { return ::testing::TempDir() + "pcnl-phantom-cli/" + name; }

TEST(PcnlPhantom, GivenHelpWhenRunThenItExitsZeroAndNamesEveryOptionAndFile) {
  const ToolRun r = phantom("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* s : {"--out DIR", "--format", "--seed", "--voxel-mm", "--variant", "--retrorenal", "--fat-mm",
                        "--skin-calyx-mm", "phantom.seg.nrrd", "phantom-layers.seg.nrrd", "phantom-n2.nii", "truth.json",
                        "phantom.toml", "SPACE=LPS"})
    EXPECT_TRUE(has(r.out, s)) << s;
  EXPECT_EQ(phantom("").status, 2) << "no arguments: the usage, status 2";
}

TEST(PcnlPhantom, GivenACoarseGridWhenRunThenItWritesEveryFileAndShowsProgress) {
  const std::string d = dir("coarse");
  std::filesystem::remove_all(d);
  const ToolRun r = phantom("--out " + d + " --voxel-mm 5 --seed 3");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "sampling 100 %")) << r.out;  // a line per quarter: not a terminal
  EXPECT_TRUE(has(r.out, "skin-to-calyx 95.000 mm")) << r.out;
  for (const char* f : {"phantom.nrrd", "phantom.seg.nrrd", "phantom-layers.seg.nrrd", "phantom.nii.gz", "phantom-n2.nii",
                        "kidney_right.stl", "rib_right_11.stl", "rib_right_12.stl", "colon.stl", "truth.json", "phantom.toml"}) {
    EXPECT_TRUE(std::filesystem::exists(d + "/" + f)) << f;
    EXPECT_TRUE(has(r.out, std::string("wrote ") + d + "/" + f)) << f;
  }
  const ToolRun n = phantom("--out " + dir("nifti") + " --voxel-mm 5 --format nifti --fat-mm 20mm");
  ASSERT_EQ(n.status, 0) << n.out;
  EXPECT_TRUE(has(n.out, "fat 20.000 mm (given)")) << n.out;
  EXPECT_FALSE(std::filesystem::exists(dir("nifti") + "/phantom.nrrd"));
}

TEST(PcnlPhantom, GivenBadArgumentsWhenRunThenExit2WithAMessageNamingTheOption) {
  const std::string d = dir("bad");
  const struct {
    std::string args, message;
  } cases[] = {
      {"--out " + d + " --format dicom", "--format: expected nrrd, nifti or all, found 'dicom'"},
      {"--out " + d + " --seed abc", "--seed: expected a whole number"},
      {"--out " + d + " --seed -1", "--seed: expected a whole number"},
      {"--out " + d + " --seed 1.5", "--seed: expected a whole number"},
      {"--out " + d + " --variant huge", "--variant: expected default, 1mm, aniso or oblique, found 'huge'"},
      {"--out " + d + " --voxel-mm 2 --variant 1mm", "expected one of them"},
      {"--out " + d + " --voxel-mm 0.01", "--voxel-mm"},
      {"--out " + d + " --fat-mm 10 --skin-calyx-mm 90", "expected one of them"},
      {"--out " + d + " --skin-calyx-mm 500", "--skin-calyx-mm"},
      {"--out " + d + " --threads 0", "--threads"},
      {"--out " + d + " --bogus 1", "bogus"},
      {"--format nrrd", "--out: expected the output folder"},
      {"--out /proc/pcnl-phantom-cannot-be-here", "--out: '/proc/pcnl-phantom-cannot-be-here': expected a folder that can be "
                                                  "created and written"},
  };
  for (const auto& c : cases) {
    const ToolRun r = phantom(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, c.message)) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, "pcnl-phantom: ")) << r.out;
  }
  // A folder that exists but cannot be written (and a file in the way) is refused as well.
  const std::string file = dir("a-file");
  std::filesystem::create_directories(dir(""));
  std::ofstream(file) << "x";
  ToolRun r = phantom("--out " + file + "/sub --voxel-mm 5");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "expected a folder that can be created and written")) << r.out;
  if (::geteuid() != 0) {  // root writes anywhere
    const std::string ro = dir("read-only");
    std::filesystem::create_directories(ro);
    ::chmod(ro.c_str(), 0555);
    r = phantom("--out " + ro + " --voxel-mm 5");
    EXPECT_EQ(r.status, 2) << r.out;
    ::chmod(ro.c_str(), 0755);
  }
}

}  // namespace
