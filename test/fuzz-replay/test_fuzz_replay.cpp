// Every input under test/fuzz/regressions/<target>/ goes back through the fuzz target it once
// broke, in the normal build (no clang, no libFuzzer): the Makefile compiles each
// test/fuzz/<target>.cpp a second time with its LLVMFuzzerTestOneInput renamed
// pcnl_fuzz_<target>, so this suite calls exactly the parser entry points the fuzzer called, and
// the targets' own property checks (std::abort on a broken invariant) still apply. One test per
// file; a directory that names no target is a failure, not a silent skip, and so is a target with
// no input to replay (each has at least a seed). `make fuzz` writes new
// artefacts into these directories (-artifact_prefix), so a fresh crash becomes a regression by
// committing the file.
#include <algorithm>
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/kin_fixtures.hpp"

// Every target: X(name), one line per test/fuzz/<name>.cpp (a target missing here fails the
// EveryTargetIsReplayed test below, so a new one cannot be forgotten).
#define PCNL_FUZZ_TARGETS(X) \
  X(bend_config)             \
  X(box_config)              \
  X(calibration_file)        \
  X(can_frames)              \
  X(control_commands)        \
  X(demonstration_csv)       \
  X(falcon_packets)          \
  X(field_config)            \
  X(field_loader)            \
  X(meca500_parser)          \
  X(pareto_file)             \
  X(path_file)               \
  X(registration_file)       \
  X(robot_config)            \
  X(safety_config)           \
  X(scenario)                \
  X(telemetry_log)

#define PCNL_DECLARE(n) extern "C" int pcnl_fuzz_##n(const std::uint8_t* data, std::size_t size);
PCNL_FUZZ_TARGETS(PCNL_DECLARE)
#undef PCNL_DECLARE

namespace {

namespace fs = std::filesystem;
using Target = int (*)(const std::uint8_t*, std::size_t);

struct Named {
  const char* name;
  Target run;
};
#define PCNL_ENTRY(n) Named{#n, pcnl_fuzz_##n},
constexpr Named kTargets[] = {PCNL_FUZZ_TARGETS(PCNL_ENTRY)};
#undef PCNL_ENTRY

/// The fuzz targets by the name of their source file (test/fuzz/<name>.cpp).
Target target_named(const std::string& name) {
  for (const Named& t : kTargets) {
    if (name == t.name) return t.run;
  }
  return nullptr;
}

std::string target_list() {
  std::string out;
  for (const Named& t : kTargets) out += (out.empty() ? "" : ", ") + std::string(t.name);
  return out;
}

const std::string kRegressions = "test/fuzz/regressions";

/// "<target>/<file>" for every regular file under the regressions directory, sorted.
std::vector<std::string> regression_files() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(pcnl::testing::repo_path(kRegressions), ec)) {
    if (!e.is_regular_file() || e.path().filename().string().front() == '.') continue;
    out.push_back(fs::relative(e.path(), pcnl::testing::repo_path(kRegressions)).generic_string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::uint8_t> bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class FuzzRegression : public ::testing::TestWithParam<std::string> {};

TEST_P(FuzzRegression, ReplaysThroughItsTargetWithoutACrash) {
  // GIVEN an input a fuzz target once crashed on, filed under that target's name
  const std::string rel = GetParam();
  const auto slash = rel.find('/');
  ASSERT_NE(slash, std::string::npos) << rel << ": file it under test/fuzz/regressions/<target>/";
  const Target run = target_named(rel.substr(0, slash));
  ASSERT_NE(run, nullptr) << rel << ": '" << rel.substr(0, slash) << "' is not a fuzz target (" << target_list() << ")";
  const std::vector<std::uint8_t> in = bytes_of(pcnl::testing::repo_path(kRegressions + "/" + rel));
  // WHEN it goes through the target once more THEN the target returns (its own checks abort)
  EXPECT_EQ(run(in.data(), in.size()), 0) << rel;
}

TEST(FuzzRegressions, TheDirectoryHoldsTheKnownCrashes) {
  // GIVEN the repository WHEN its regressions are listed THEN there are some (a wrong working
  // directory would otherwise pass this suite with nothing replayed)
  EXPECT_FALSE(regression_files().empty()) << "no files under " << pcnl::testing::repo_path(kRegressions)
                                           << " (run the tests from the repository root)";
}

TEST(FuzzRegressions, EveryTargetIsReplayed) {
  // GIVEN every fuzz target's source file test/fuzz/<name>.cpp
  std::vector<std::string> sources;
  for (const auto& e : fs::directory_iterator(pcnl::testing::repo_path("test/fuzz"))) {
    if (e.path().extension() == ".cpp") sources.push_back(e.path().stem().string());
  }
  ASSERT_FALSE(sources.empty());
  const std::vector<std::string> files = regression_files();
  for (const std::string& name : sources) {
    // WHEN its name is looked up THEN the replay knows it and has at least one input for it
    EXPECT_NE(target_named(name), nullptr) << name << ": add it to PCNL_FUZZ_TARGETS";
    const bool has_input =
        std::any_of(files.begin(), files.end(), [&](const std::string& f) { return f.rfind(name + "/", 0) == 0; });
    EXPECT_TRUE(has_input) << name << ": no input under " << kRegressions << "/" << name << "/ (add a seed)";
  }
}

std::string test_name(const ::testing::TestParamInfo<std::string>& p) {
  std::string n;
  for (char c : p.param) n += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return n;
}

INSTANTIATE_TEST_SUITE_P(Files, FuzzRegression, ::testing::ValuesIn(regression_files()), test_name);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(FuzzRegression);

}  // namespace
