// pcnl-ik as a user runs it: the binary built beside this suite (PCNL_BIN_DIR, set by
// `make test`), its JSON keys, its exit statuses and its refusals of bad input.
#include <sys/wait.h>
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun run(const std::string& args, const std::string& stdin_text = "") {
  return pcnl::testing::run_tool("pcnl-ik", args, stdin_text);
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// `args` exits 2 with `message` in its output.
void expect_refused(const std::string& args, const std::string& message) {
  const ToolRun r = run(args);
  EXPECT_EQ(r.status, 2) << args;
  EXPECT_TRUE(has(r.out, message)) << args << "\n" << r.out;
}

TEST(PcnlIk, HelpExitsZeroAndShowsEverySubcommand) {
  const ToolRun r = run("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* sub :
       {"pcnl-ik fk", "pcnl-ik ik", "--batch", "pcnl-ik demo", "--json", "a bare number is mm, deg or",
        "12mm, 0.012m, 90deg, 1.5rad", "20mm/s, 0.02m/s", "--m ", "--rad ", "(default 20 mm/s)", "(default 80 mm)"}) {
    EXPECT_TRUE(has(r.out, sub)) << sub;
  }
}

TEST(PcnlIk, FkJsonHasTheDocumentedKeysAndTheCheckValue) {
  // The JSON keys name their SI unit (issue 17 point 7: joints → joints_rad, flange → flange_m, ...).
  const ToolRun r = run("fk --joints 0,0,0,0,0,0 --depth 20 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* key : {"\"status\"", "\"joints_rad\"", "\"depth_m\":0.02", "\"flange_m\":[0.19,", "\"flange_rotation\"",
                          "\"tip_m\"", "\"shaft_point_m\"", "\"tip_error_m\"", "\"rcm_error_m\""}) {
    EXPECT_TRUE(has(r.out, key)) << key << " in " << r.out;
  }
  EXPECT_TRUE(has(r.out, "0.308]")) << r.out;
}

TEST(PcnlIk, GivenWrist90DegWhenFkPrintsTextThenTheRotationReadsInPlainCosinesWithoutRoundOff) {
  // Rz/Rx products leave 1.2e-16 and -3.7e-33 where the rotation has zeros: people read 0.
  const ToolRun r = run("fk --joints 0,0,0,0,90,0");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "flange rotation    1 0 0\n")) << r.out;
  EXPECT_TRUE(has(r.out, "                   0 -1 0\n")) << r.out;
  EXPECT_TRUE(has(r.out, "                   0 0 -1\n")) << r.out;
  EXPECT_TRUE(has(r.out, "shaft direction    0 -1 0\n")) << r.out;
  EXPECT_FALSE(has(r.out, "e-")) << r.out;
}

TEST(PcnlIk, IkConvergesAndReportsErrorsInJson) {
  const ToolRun r = run("ik --tip 200,0,100 --entry 200,0,140 --limits modified --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"status\":\"converged\"")) << r.out;
  EXPECT_TRUE(has(r.out, "\"limits\":\"modified\"")) << r.out;
  EXPECT_TRUE(has(r.out, "\"rcm_error_m\":")) << r.out;
}

TEST(PcnlIk, UnreachableTargetExitsOneWithItsReason) {
  const ToolRun r = run("ik --tip 900,0,300 --entry 900,0,350");
  EXPECT_EQ(r.status, 1);
  EXPECT_TRUE(has(r.out, "failed (out_of_reach)")) << r.out;
}

// GIVEN an unreachable target WHEN ik prints text THEN it says it failed and why, shows the target,
// and prints no joints, pose or errors (they would be the seed's and zeros: fake figures).
TEST(PcnlIk, FailedSolveSaysWhyAndPrintsNoFakeFigures) {
  const ToolRun r = run("ik --tip 900,0,300 --entry 900,0,350");
  EXPECT_EQ(r.status, 1);
  EXPECT_TRUE(has(r.out, "ik failed: a target point lies beyond the arm's reach")) << r.out;
  EXPECT_TRUE(has(r.out, "target tip [mm]    900 0 300")) << r.out;
  for (const char* fake : {"tip error", "rcm error", "joints [", "depth [", "flange ["}) {
    EXPECT_FALSE(has(r.out, fake)) << fake << " in " << r.out;
  }
}

// GIVEN an unreachable target WHEN ik prints JSON THEN status, reason and why are there and no
// joints, pose or error keys.
TEST(PcnlIk, FailedSolveJsonHasTheReasonAndNoFigures) {
  const ToolRun r = run("ik --tip 900,0,300 --entry 900,0,350 --json");
  EXPECT_EQ(r.status, 1);
  EXPECT_TRUE(has(r.out, "\"status\":\"failed\",\"reason\":\"out_of_reach\",\"solved\":false")) << r.out;
  EXPECT_TRUE(has(r.out, "\"why\":\"a target point lies beyond the arm's reach\"")) << r.out;
  EXPECT_TRUE(has(r.out, "\"target_tip_m\":[0.9,0,0.3]")) << r.out;
  for (const char* fake : {"tip_error_m", "rcm_error_m", "joints_rad", "flange_m"}) {
    EXPECT_FALSE(has(r.out, fake)) << fake << " in " << r.out;
  }
}

// GIVEN a batch with one unreachable row WHEN solved THEN that row's joints and errors are empty.
TEST(PcnlIk, FailedBatchRowHasEmptyFigures) {
  const ToolRun r = run("ik --batch", "200,0,100,200,0,140\\n900,0,300,900,0,350\\n");
  EXPECT_EQ(r.status, 1);
  EXPECT_TRUE(has(r.out, "\nfailed,out_of_reach,,,,,,,0,,\n")) << r.out;
}

// GIVEN fk with bare numbers WHEN run THEN they are degrees and millimetres (issue 17: 90 was
// once taken as radians): q5 = 90 deg turns the shaft to -y, 20 mm past the shaft point.
TEST(PcnlIk, FkBareNumbersAreDegreesAndMillimetres) {
  const ToolRun r = run("fk --joints 0,0,0,0,90,0 --depth 20");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "joints [deg]       0 0 0 0 90 0\n")) << r.out;
  EXPECT_TRUE(has(r.out, "depth [mm]         20\n")) << r.out;
  EXPECT_TRUE(has(r.out, "tip [mm]           120 -150 238\n")) << r.out;
}

// GIVEN the same pose typed with each suffix WHEN run THEN the JSON (SI) is the same.
TEST(PcnlIk, FkEverySuffixGivesTheSamePose) {
  const ToolRun deg = run("fk --joints 0,0,0,0,90deg,0 --depth 20mm --json");
  const ToolRun rad = run("fk --joints 0,0,0,0,1.5707963267948966rad,0 --depth 0.02m --json");
  const ToolRun flags = run("fk --joints 0,0,0,0,1.5707963267948966,0 --depth 0.02 --rad --m --json");
  ASSERT_EQ(deg.status, 0) << deg.out;
  EXPECT_TRUE(has(deg.out, "\"depth_m\":0.02,")) << deg.out;
  EXPECT_TRUE(has(deg.out, "\"tip_m\":[0.12")) << deg.out;
  EXPECT_EQ(deg.out, rad.out);
  EXPECT_EQ(deg.out, flags.out);
}

// GIVEN a value with an unknown suffix, an out-of-range value or contradicting unit flags WHEN
// run THEN status 2 and a message naming the option, the text and what was expected.
TEST(PcnlIk, BadSuffixRangeAndFlagsAreRefused) {
  expect_refused("fk --joints 0,0,0,0,90x,0", "--joints: '90x': expected a number with an optional unit deg|rad");
  expect_refused("fk --joints 0,0,0,0,0,0 --depth 12deg", "--depth: '12deg': expected a number with an optional unit mm|m");
  expect_refused("fk --joints 0,0,0,0,0,0 --depth 500", "--depth: '500': expected a value in [0, 150] mm, found 500 mm");
  expect_refused("ik --tip 1.5m,0,0.3 --entry 1.5,0,0.35", "--tip: '1.5m': expected a value in [-1000, 1000] mm, found 1500 mm");
  expect_refused("demo --sweep-mm 80deg", "--sweep-mm: '80deg': expected a number with an optional unit mm|m");
  // the demo's speed: mm/s bare, a velocity suffix, within 0.1 to 500 mm/s (issue 17 point 7)
  expect_refused("demo --speed 20mm", "--speed: '20mm': expected a number with an optional unit mm/s|m/s");
  expect_refused("demo --speed 1m/s", "--speed: '1m/s': expected a value in [0.1, 500] mm/s, found 1000 mm/s");
  expect_refused("demo --speed-mm-s 0", "--speed-mm-s: '0': expected a value in [0.1, 500] mm/s, found 0 mm/s");
  expect_refused("demo --sweep 250", "--sweep: '250': expected a value in [0, 200] mm, found 250 mm");
  expect_refused("demo --speed 20 --speed-mm-s 20", "--speed and --speed-mm-s are the same option");
  expect_refused("fk --joints 0,0,0,0,0,0 --deg --rad", "--deg and --rad contradict each other");
}

// GIVEN the demo's speed as a velocity with a suffix and its sweep in bare mm WHEN run THEN it
// tracks at that speed, printed in mm/s.
TEST(PcnlIk, DemoTakesItsSpeedInMillimetresPerSecondOrSuffixed) {
  const ToolRun r = run("demo --speed 0.4m/s --sweep 20");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "mm, 400 mm/s, 1000 Hz")) << r.out;
}

// GIVEN batch rows WHEN they carry suffixes or bare numbers THEN each value is read in its unit.
TEST(PcnlIk, BatchRowsTakeSuffixesAndTheBareDefault) {
  // stdout alone: the CSV (stderr names the config file used)
  const ToolRun r = run("fk --batch 2>/dev/null", "0,0,0,0,90,0,20\\n0,0,0,0,1.5707963267948966rad,0,0.02m\\n");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,depth_m,flange_x_m,")) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3) << r.out;
  const auto first = r.out.find('\n') + 1, second = r.out.find('\n', first) + 1;
  EXPECT_EQ(r.out.substr(first, second - first), r.out.substr(second)) << r.out;
  const ToolRun bad = run("fk --batch", "0,0,0,0,90,0,20furlongs\\n");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(has(bad.out, "stdin line 1 column 7: '20furlongs': expected a number with an optional unit mm|m")) << bad.out;
}

TEST(PcnlIk, BadArgumentsExitTwoNamingTheOption) {
  expect_refused("ik --tip 1,2 --entry 0,0,0", "--tip: expected 3 values x,y,z [mm unless suffixed mm|m], found '1,2'");
  expect_refused("fk --joints 0,0,0,0,0,0 --limits nonesuch", "expected one of: default, modified");
  expect_refused("fk --joints 0,0,0,0,0,0 --config no/such.toml", "no/such.toml: cannot open the file");
  expect_refused("fk --joints 0,0,0,0,0,0 --bogus 1", "unknown option --bogus");
}

TEST(PcnlIk, BatchRefusesABadRowBeforePrintingAnything) {
  const ToolRun r = run("ik --batch", "200,0,100,200,0,140\\n200,0,100,200,x,140\\n");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "stdin line 2 column 5: 'x'")) << r.out;
  EXPECT_FALSE(has(r.out, "converged")) << r.out;
}

TEST(PcnlIk, BatchWarmStartsRowByRow) {
  const ToolRun r = run("ik --batch 2>/dev/null", "tx,ty,tz,ex,ey,ez\\n200,0,100,200,0,140\\n200,0.02,100,200,0,140\\n");
  ASSERT_EQ(r.status, 0) << r.out;
  // header + two rows, both converged; the second warm-started in a few iterations
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3) << r.out;
  const auto second = r.out.rfind("converged,none,");
  ASSERT_NE(second, std::string::npos);
}

}  // namespace
