// The layering rules of DESIGN.md, checked over the tree (run from the repository's root):
//   1. fsm/ includes only hal/'s interface headers and its factory (hal/*.hpp, and the
//      telemetry services hal/telemetry/log_writer.hpp and log_files.hpp, not devices) — never a
//      device backend (hal/falcon/, hal/meca500/, hal/can/, hal/sim/, …);
//   2. src/ includes neither hal/ nor fsm/;
//   3. fsm/, src/ and tools/pcnld/ never test for simulation (virtual_time, is_virtual,
//      any_simulated, SimWorld, ArmBackend::sim, hal::sim, …) — config parsing in src/config
//      reads those keys and is allowed;
//   4. src/ starts no threads and reads no clocks, except src/parallel/ (the one parallel-for).
// A failure names the file, the line and the rule.
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/kin_fixtures.hpp"

namespace {

namespace fs = std::filesystem;

struct Violation {
  std::string file;
  int line = 0;
  const char* rule = "";
  std::string text;
};

bool under(const std::string& file, const char* dir) { return file.rfind(dir, 0) == 0; }

const std::regex kInclude(R"re(^\s*#\s*include\s*"([^"]+)")re");
const std::regex kHalInterface(R"re(^hal/([^/]+\.hpp|telemetry/log_(writer|files)\.hpp)$)re");
const std::regex kSimulation(
    R"re(\b(virtual_time|is_virtual|any_simulated|SimWorld|VirtualClock|VirtualPacer|NullWorld)\b|Backend::sim\b|\bhal::sim\b|"hal/sim/)re");
const std::regex kThreadOrClock(
    R"re(\bstd::(j?thread|async)\b|#\s*include\s*<(thread|chrono)>|\b(steady_clock|system_clock|high_resolution_clock|clock_gettime|gettimeofday)\b|\bstd::time\s*\()re");

const char* kRule1 = "fsm/ may include only hal/'s interface headers and its factory (hal/*.hpp), not a device backend";
const char* kRule2 = "src/ is numerics and parsing: it includes neither hal/ nor fsm/";
const char* kRule3 = "fsm/, src/ and tools/pcnld/ never ask whether the box is simulated (only hal/ and src/config may)";
const char* kRule4 = "src/ starts no threads and reads no clocks (only src/parallel/ runs threads)";

std::string code_of(const std::string& line) {
  const auto c = line.find("//");
  return c == std::string::npos ? line : line.substr(0, c);
}

std::vector<Violation> check(const std::string& file, const std::string& text) {
  std::vector<Violation> out;
  const bool in_fsm = under(file, "fsm/"), in_src = under(file, "src/"), in_pcnld = under(file, "tools/pcnld/");
  const bool sim_rule = in_fsm || in_pcnld || (in_src && !under(file, "src/config/"));
  const bool clock_rule = in_src && !under(file, "src/parallel/");
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    const std::string code = code_of(line);
    std::smatch m;
    if (std::regex_search(code, m, kInclude)) {
      const std::string inc = m[1];
      if (in_fsm && under(inc, "hal/") && !std::regex_match(inc, kHalInterface)) out.push_back({file, n, kRule1, line});
      if (in_src && (under(inc, "hal/") || under(inc, "fsm/"))) out.push_back({file, n, kRule2, line});
    }
    if (sim_rule && std::regex_search(code, kSimulation)) out.push_back({file, n, kRule3, line});
    if (clock_rule && std::regex_search(code, kThreadOrClock)) out.push_back({file, n, kRule4, line});
  }
  return out;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string describe(const std::vector<Violation>& v) {
  std::string s;
  for (const Violation& x : v) s += x.file + ":" + std::to_string(x.line) + ": " + x.rule + "\n    " + x.text + "\n";
  return s;
}

TEST(Layering, TheTreeKeepsTheLayersAndSimulationBelowHal) {
  std::vector<Violation> all;
  int files = 0;
  for (const char* dir : {"fsm", "src", "tools/pcnld"}) {
    const fs::path root = pcnl::testing::repo_path(dir);
    ASSERT_TRUE(fs::is_directory(root)) << root << ": run the tests from the repository's root";
    for (const auto& e : fs::recursive_directory_iterator(root)) {
      const std::string ext = e.path().extension().string();
      if (!e.is_regular_file() || (ext != ".cpp" && ext != ".hpp")) continue;
      const std::string rel = (fs::path(dir) / fs::relative(e.path(), root)).generic_string();
      const std::vector<Violation> v = check(rel, read(e.path()));
      all.insert(all.end(), v.begin(), v.end());
      ++files;
    }
  }
  EXPECT_GT(files, 50) << "the scan found the sources";
  EXPECT_TRUE(all.empty()) << all.size() << " layering violation(s):\n" << describe(all);
}

TEST(Layering, FsmIncludingADeviceBackendIsCaught) {
  const auto v =
      check("fsm/x.cpp", "#include \"hal/box.hpp\"\n#include \"hal/world.hpp\"\n#include \"hal/falcon/sim_falcon.hpp\"\n");
  ASSERT_EQ(v.size(), 1u) << describe(v);
  EXPECT_EQ(v[0].line, 3);
  EXPECT_EQ(v[0].rule, kRule1);
  EXPECT_EQ(check("fsm/y.hpp", "#include \"hal/telemetry/log_writer.hpp\"\n#include \"hal/sim/sim_world.hpp\"\n").size(), 2u)
      << "hal/sim/ is a backend (rule 1) and a test for simulation (rule 3)";
}

TEST(Layering, SrcIncludingHalOrFsmIsCaught) {
  const auto v =
      check("src/plan/x.cpp", "#include \"src/kinematics/types.hpp\"\n#include \"hal/clock.hpp\"\n#include \"fsm/hsm.hpp\"\n");
  ASSERT_EQ(v.size(), 2u) << describe(v);
  EXPECT_EQ(v[0].rule, kRule2);
  EXPECT_EQ(v[1].line, 3);
}

TEST(Layering, TestingForSimulationAboveHalIsCaughtButConfigParsingMayReadTheKeys) {
  EXPECT_EQ(check("tools/pcnld/main.cpp", "  if (cfg.loop.virtual_time) x();\n").size(), 1u);
  EXPECT_EQ(check("fsm/system.cpp", "  if (cfg_.arm.backend == config::ArmBackend::sim) y();\n").size(), 1u);
  EXPECT_EQ(check("fsm/a.cpp", "  if (box.clock->is_virtual()) z();\n").size(), 1u);
  EXPECT_EQ(check("src/plan/a.cpp", "  bool s = c.any_simulated();\n").size(), 1u);
  EXPECT_TRUE(check("src/config/box_config.cpp", "  c.loop.virtual_time = t.boolean_or(\"virtual_time\", false);\n").empty());
  EXPECT_TRUE(check("fsm/a.cpp", "  // on virtual_time the pacer advances the clock\n").empty()) << "comments may say it";
}

TEST(Layering, ThreadsAndClocksInSrcAreCaughtOutsideSrcParallel) {
  const std::string text = "#include <thread>\n  const auto t0 = std::chrono::steady_clock::now();\n  std::thread t(f);\n";
  EXPECT_EQ(check("src/field/new.cpp", text).size(), 3u);
  EXPECT_TRUE(check("src/parallel/parallel_for.cpp", text).empty());
  EXPECT_TRUE(check("fsm/system.cpp", text).empty()) << "rule 4 is src/'s";
}

}  // namespace
