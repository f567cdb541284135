// The run logs' files (hal/telemetry/log_files.hpp) in a temporary directory: names by the UTC
// start, never an existing file, the `latest` link, retention oldest first by total size, and
// the two logs it never removes (the new run's and the last failed run's).
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "hal/telemetry/log_files.hpp"

namespace pcnl::hal {
namespace {

namespace fs = std::filesystem;

constexpr std::int64_t kSec = 1'000'000'000;
constexpr std::int64_t kT0 = 1797577512 * kSec + 250'000'000;  // 2026-12-18T07:05:12.25Z
constexpr std::uint64_t kMb = 1'000'000;

class LogFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/log-files-" + std::to_string(getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// A finished run's log of `mb` MB started at kT0 + k s, closed cleanly or not.
  std::string old_run(int k, std::uint64_t mb, bool clean) {
    const std::string name = run_log_name(kT0 + k * kSec);
    std::ofstream(dir_ + "/" + name, std::ios::binary) << std::string(mb * kMb, 'x');
    std::string why;
    if (clean) {
      EXPECT_TRUE(mark_clean_close(dir_ + "/" + name, "stopped in Standby", why)) << why;
    }
    return name;
  }
  bool here(const std::string& name) const { return fs::exists(dir_ + "/" + name); }

  std::string dir_;
};

TEST(LogFileNames, GivenAStartTimeThenTheNameIsItsUtcSecondSortableWithTheSuffixAfter) {
  EXPECT_EQ(run_log_name(kT0), "pcnld-20261218T070512Z.log");
  EXPECT_EQ(run_log_name(kT0, 2), "pcnld-20261218T070512Z_2.log");
  EXPECT_EQ(run_log_name(0), "pcnld-19700101T000000Z.log");
  EXPECT_EQ(run_log_name(-1), "pcnld-19691231T235959Z.log") << "floored, not truncated toward 0";
  RunLogId a, b, c;
  ASSERT_TRUE(parse_run_log_name(run_log_name(kT0), a));
  ASSERT_TRUE(parse_run_log_name(run_log_name(kT0, 2), b));
  ASSERT_TRUE(parse_run_log_name(run_log_name(kT0 + kSec), c));
  EXPECT_EQ(a.stamp, "20261218T070512Z");
  EXPECT_EQ(b.n, 2);
  EXPECT_TRUE(a < b && b < c) << "same second: the suffix orders; then the start";
}

TEST(LogFileNames, GivenAnyOtherNameThenItIsNotARunLog) {
  RunLogId id;
  for (const char* n : {"pcnld.log", "latest", "pcnld-20261218T070512Z.log.closed", "pcnld-20261218T070512.log",
                        "pcnld-2026121xT070512Z.log", "pcnld-20261218T070512Z_1.log", "pcnld-20261218T070512Z_02.log",
                        "pcnld-20261218T070512Z_x.log", "demo-001.csv", "xpcnld-20261218T070512Z.log"})
    EXPECT_FALSE(parse_run_log_name(n, id)) << n;
}

TEST_F(LogFiles, GivenAnEmptyDirectoryThenTheLogIsCreatedEmptyAndLatestPointsAtIt) {
  const RunLogStart s = start_run_log(dir_ + "/sub/dir", kT0, 100 * kMb);
  EXPECT_EQ(s.file, dir_ + "/sub/dir/pcnld-20261218T070512Z.log");
  EXPECT_TRUE(fs::is_regular_file(s.file));
  EXPECT_EQ(fs::file_size(s.file), 0u);
  EXPECT_EQ(fs::read_symlink(dir_ + "/sub/dir/latest"), "pcnld-20261218T070512Z.log") << "relative: the directory may move";
  EXPECT_TRUE(s.problems.empty());
  EXPECT_TRUE(s.last_failed.empty());
}

TEST_F(LogFiles, GivenALogOfTheSameSecondThenTheNewRunGetsTheNextSuffixAndTheOldIsUntouched) {
  std::ofstream(dir_ + "/pcnld-20261218T070512Z.log") << "the failed run";
  std::ofstream(dir_ + "/pcnld-20261218T070512Z_2.log") << "another";
  const RunLogStart s = start_run_log(dir_, kT0, 100 * kMb);
  EXPECT_EQ(s.file, dir_ + "/pcnld-20261218T070512Z_3.log");
  std::ifstream in(dir_ + "/pcnld-20261218T070512Z.log");
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "the failed run");
  EXPECT_EQ(fs::read_symlink(dir_ + "/latest"), "pcnld-20261218T070512Z_3.log");
}

TEST_F(LogFiles, GivenAnOlderLatestLinkThenItIsReplacedByTheNewRunsLink) {
  start_run_log(dir_, kT0, 100 * kMb);
  const RunLogStart s = start_run_log(dir_, kT0 + 60 * kSec, 100 * kMb);
  EXPECT_EQ(fs::read_symlink(dir_ + "/latest"), "pcnld-20261218T070612Z.log");
  EXPECT_TRUE(fs::equivalent(dir_ + "/latest", s.file));
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "no temporary link left";
}

TEST_F(LogFiles, GivenAFileNamedLatestThenItIsKeptAndTheProblemSaid) {
  std::ofstream(dir_ + "/latest") << "notes";
  const RunLogStart s = start_run_log(dir_, kT0, 100 * kMb);
  EXPECT_TRUE(fs::is_regular_file(s.file));
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(dir_ + "/latest")));
  ASSERT_EQ(s.problems.size(), 1u);
  EXPECT_NE(s.problems[0].find("not a symbolic link"), std::string::npos) << s.problems[0];
}

TEST_F(LogFiles, GivenMoreThanKeepThenTheOldestGoFirstWithTheirMarksUntilTheRestFits) {
  const std::string a = old_run(0, 3, true), b = old_run(10, 3, true), c = old_run(20, 3, true), d = old_run(30, 3, true);
  const RunLogStart s = start_run_log(dir_, kT0 + 40 * kSec, 7 * kMb);
  EXPECT_FALSE(here(a));
  EXPECT_FALSE(here(a + ".closed"));
  EXPECT_FALSE(here(b));
  EXPECT_TRUE(here(c));
  EXPECT_TRUE(here(d));
  EXPECT_EQ(s.removed, (std::vector<std::string>{a, b}));
  EXPECT_EQ(s.removed_bytes, 6 * kMb);
  EXPECT_EQ(s.kept_bytes, 6 * kMb);
}

TEST_F(LogFiles, GivenLessThanKeepThenNothingIsRemoved) {
  const std::string a = old_run(0, 2, true), b = old_run(10, 2, true);
  const RunLogStart s = start_run_log(dir_, kT0 + 20 * kSec, 4 * kMb);
  EXPECT_TRUE(here(a) && here(b));
  EXPECT_TRUE(s.removed.empty());
  EXPECT_EQ(s.kept_bytes, 4 * kMb);
}

TEST_F(LogFiles, GivenTheLastFailedRunIsTheOldestThenItIsKeptAndTheNextOldestGo) {
  const std::string failed = old_run(0, 5, false), a = old_run(10, 3, true), b = old_run(20, 3, true);
  const RunLogStart s = start_run_log(dir_, kT0 + 30 * kSec, 4 * kMb);
  EXPECT_EQ(s.last_failed, failed);
  EXPECT_TRUE(here(failed)) << "never the last failed run's log, whatever its size";
  EXPECT_FALSE(here(a));
  EXPECT_FALSE(here(b));
  EXPECT_TRUE(fs::exists(s.file)) << "never the current run's";
  EXPECT_EQ(s.kept_bytes, 5 * kMb) << "more than keep: only the two never-removed logs are left";
}

TEST_F(LogFiles, GivenTwoFailedRunsThenOnlyTheNewerIsProtected) {
  const std::string older = old_run(0, 3, false), newer = old_run(10, 3, false), clean = old_run(20, 3, true);
  const RunLogStart s = start_run_log(dir_, kT0 + 30 * kSec, 1 * kMb);
  EXPECT_EQ(s.last_failed, newer);
  EXPECT_FALSE(here(older));
  EXPECT_TRUE(here(newer));
  EXPECT_FALSE(here(clean));
}

TEST_F(LogFiles, GivenOtherFilesInTheDirectoryThenRetentionNeitherCountsNorRemovesThem) {
  std::ofstream(dir_ + "/demo-001.csv", std::ios::binary) << std::string(5 * kMb, 'd');
  std::ofstream(dir_ + "/pcnld.log", std::ios::binary) << std::string(5 * kMb, 'p');
  const std::string a = old_run(0, 1, true);
  const RunLogStart s = start_run_log(dir_, kT0 + 10 * kSec, 2 * kMb);
  EXPECT_TRUE(here("demo-001.csv") && here("pcnld.log") && here(a));
  EXPECT_TRUE(s.removed.empty());
}

TEST_F(LogFiles, GivenACleanCloseThenTheMarkHoldsTheSummaryAndTheLogCountsAsClean) {
  const RunLogStart s = start_run_log(dir_, kT0, 100 * kMb);
  EXPECT_FALSE(closed_cleanly(s.file));
  std::string why;
  ASSERT_TRUE(mark_clean_close(s.file, "stopped in Boot after 12 ticks", why)) << why;
  EXPECT_TRUE(closed_cleanly(s.file));
  std::ifstream in(s.file + ".closed");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "stopped in Boot after 12 ticks");
  const RunLogStart next = start_run_log(dir_, kT0 + kSec, 100 * kMb);
  EXPECT_TRUE(next.last_failed.empty()) << "a cleanly closed run is not a failed one";
}

TEST_F(LogFiles, GivenADirectoryThatCannotBeMadeThenTheErrorNamesIt) {
  std::ofstream(dir_ + "/file") << "x";
  try {
    start_run_log(dir_ + "/file/logs", kT0, 100 * kMb);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(dir_ + "/file/logs: cannot create the log directory"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pcnl::hal
