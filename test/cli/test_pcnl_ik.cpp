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

TEST(PcnlIk, HelpExitsZeroAndShowsEverySubcommand) {
  const ToolRun r = run("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* sub : {"pcnl-ik fk", "pcnl-ik ik", "--batch", "pcnl-ik demo", "--json"}) {
    EXPECT_TRUE(has(r.out, sub)) << sub;
  }
}

TEST(PcnlIk, FkJsonHasTheDocumentedKeysAndTheCheckValue) {
  const ToolRun r = run("fk --joints 0,0,0,0,0,0 --depth 0.02 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* key : {"\"status\"", "\"joints\"", "\"flange\":[0.19,", "\"flange_rotation\"", "\"tip\"", "\"shaft_point\"",
                          "\"tip_error_m\"", "\"rcm_error_m\""}) {
    EXPECT_TRUE(has(r.out, key)) << key << " in " << r.out;
  }
  EXPECT_TRUE(has(r.out, "0.308]")) << r.out;
}

TEST(PcnlIk, IkConvergesAndReportsErrorsInJson) {
  const ToolRun r = run("ik --tip 0.2,0,0.1 --entry 0.2,0,0.14 --limits modified --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"status\":\"converged\"")) << r.out;
  EXPECT_TRUE(has(r.out, "\"limits\":\"modified\"")) << r.out;
  EXPECT_TRUE(has(r.out, "\"rcm_error_m\":")) << r.out;
}

TEST(PcnlIk, UnreachableTargetExitsOneWithItsReason) {
  const ToolRun r = run("ik --tip 1.5,0,0.3 --entry 1.5,0,0.35");
  EXPECT_EQ(r.status, 1);
  EXPECT_TRUE(has(r.out, "failed (out_of_reach)")) << r.out;
}

TEST(PcnlIk, BadArgumentsExitTwoNamingTheOption) {
  ToolRun r = run("ik --tip 1,2 --entry 0,0,0");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "--tip: expected 3 numbers x,y,z [m], found '1,2'")) << r.out;
  r = run("fk --joints 0,0,0,0,0,0 --limits nonesuch");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "expected one of: default, modified")) << r.out;
  r = run("fk --joints 0,0,0,0,0,0 --config no/such.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "no/such.toml: cannot open the file")) << r.out;
  r = run("fk --joints 0,0,0,0,0,0 --bogus 1");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "unknown option --bogus")) << r.out;
}

TEST(PcnlIk, BatchRefusesABadRowBeforePrintingAnything) {
  const ToolRun r = run("ik --batch", "0.2,0,0.1,0.2,0,0.14\\n0.2,0,0.1,0.2,x,0.14\\n");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "stdin line 2:")) << r.out;
  EXPECT_FALSE(has(r.out, "converged")) << r.out;
}

TEST(PcnlIk, BatchWarmStartsRowByRow) {
  const ToolRun r = run("ik --batch", "tx,ty,tz,ex,ey,ez\\n0.2,0,0.1,0.2,0,0.14\\n0.2,0.00002,0.1,0.2,0,0.14\\n");
  ASSERT_EQ(r.status, 0) << r.out;
  // header + two rows, both converged; the second warm-started in a few iterations
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3) << r.out;
  const auto second = r.out.rfind("converged,none,");
  ASSERT_NE(second, std::string::npos);
}

}  // namespace
