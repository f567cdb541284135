// pcnld's run logs as a box keeps them (issue 18, point 2): without --log each start writes a
// new log named by its UTC start in [log] dir and points `latest` at it; SIGTERM to a running
// pcnld closes its log cleanly (every record written, flushed, the clean-close mark with the
// summary, exit 0); a run killed with SIGKILL has no mark, and the next start keeps its log and
// says so. The config is sim.toml copied beside the shipped files with [log] dir in a temp dir.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "hal/telemetry/log_files.hpp"
#include "src/telemetry/record.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::run_shell;
using pcnl::testing::ToolRun;
namespace fs = std::filesystem;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class PcnldLogs : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/pcnld-logs-" + std::to_string(getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    std::string text = pcnl::testing::repo_text("config/sim.toml");
    const std::string from = "dir = \"../out\"";
    ASSERT_NE(text.find(from), std::string::npos);
    text.replace(text.find(from), from.size(), "dir = \"" + dir_ + "\"");
    config_ = pcnl::testing::repo_path("config") + "/.test-pcnld-logs-" + std::to_string(getpid()) + ".toml";
    std::ofstream(config_) << text;
  }
  void TearDown() override {
    fs::remove(config_);
    fs::remove_all(dir_);
  }

  /// pcnld on real time until its loop runs, then SIGNAL; its output and "exit N".
  ToolRun run_until(const std::string& signal) const {
    const std::string out = dir_ + ".out";
    return run_shell(pcnl::testing::bin_dir() + "/pcnld --config " + config_ + " --no-realtime --socket '' > " + out +
                     " 2>&1 & pid=$!; for i in $(seq 600); do grep -q 'loop at' " + out +
                     " && break; sleep 0.1; done; sleep 1; kill -" + signal + " $pid; wait $pid; echo \"exit $?\"; cat " + out +
                     "; rm -f " + out);
  }

  std::string dir_, config_;
};

std::string read_text(const std::string& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST_F(PcnldLogs, GivenSigtermToARunningPcnldThenItsRunLogIsClosedCleanlyMarkedAndLinkedAsLatest) {
  const ToolRun r = run_until("TERM");
  EXPECT_TRUE(has(r.out, "exit 0")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: SIGTERM: stopping")) << r.out;
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(r.out, m, std::regex("log (\\S+/pcnld-[0-9]{8}T[0-9]{6}Z\\.log) \\(([0-9]+) records, 0 dropped[;)]")))
      << r.out;
  const std::string log = m[1];
  EXPECT_EQ(fs::path(log).parent_path(), fs::path(dir_));
  EXPECT_TRUE(fs::equivalent(dir_ + "/latest", log));

  // Every record the summary counted is in the file, the last one whole (a clean end).
  const pcnl::telemetry::LogContents c = pcnl::telemetry::read_log(log);
  EXPECT_EQ(c.end, pcnl::telemetry::LogEnd::clean) << c.problem;
  EXPECT_EQ(c.records.size(), std::stoul(m[2])) << "the final records written before the close";
  ASSERT_GT(c.records.size(), 100u);
  ASSERT_TRUE(pcnl::hal::closed_cleanly(log));
  EXPECT_TRUE(has(read_text(log + ".closed"), "stopped in ")) << "the mark holds the run's summary";
}

TEST_F(PcnldLogs, GivenARunKilledWithSigkillThenTheNextStartWritesANewLogAndKeepsTheFailedOne) {
  const ToolRun killed = run_until("KILL");
  ASSERT_TRUE(has(killed.out, "exit 137")) << killed.out;
  fs::path failed;
  for (const auto& e : fs::directory_iterator(dir_))
    if (e.path().extension() == ".log") failed = e.path();
  ASSERT_FALSE(failed.empty()) << killed.out;
  EXPECT_FALSE(pcnl::hal::closed_cleanly(failed.string())) << "killed: no clean-close mark";
  const auto failed_size = fs::file_size(failed);
  sleep(1);  // a later second, or the _2 suffix: either way a new name

  const ToolRun next = run_until("TERM");
  EXPECT_TRUE(has(next.out, "exit 0")) << next.out;
  EXPECT_TRUE(has(next.out, "pcnld: log: kept " + failed.filename().string() + ", the last run that did not close cleanly"))
      << next.out;
  EXPECT_TRUE(fs::exists(failed));
  EXPECT_EQ(fs::file_size(failed), failed_size) << "the failed run's log is not reopened";
  EXPECT_FALSE(fs::equivalent(dir_ + "/latest", failed)) << "latest is the new run's";
}

}  // namespace
