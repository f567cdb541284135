// pcnl-log as a user runs it: info and csv of a log written by the telemetry writer, a log cut
// mid-record (exit 1, read up to the cut), and a file that is not a log (exit 2).
#include <unistd.h>

#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "hal/telemetry/log_writer.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun tool(const std::string& args) { return pcnl::testing::run_tool("pcnl-log", args); }
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string write_log(const std::string& name, int n) {
  const std::string file = ::testing::TempDir() + "/" + name;
  pcnl::hal::TelemetryLog log;
  std::string err;
  EXPECT_TRUE(log.open(file, 0, err)) << err;
  for (int k = 0; k < n; ++k) {
    pcnl::telemetry::TickRecord r;
    r.t_ns = static_cast<std::int64_t>(k) * 1'000'000;
    r.tick = static_cast<std::uint64_t>(k);
    r.phase = static_cast<std::uint8_t>(k < n / 2 ? 1 : 2);
    r.interlocks = k >= n - 10 ? 0x8u : 0u;
    while (!log.record(r)) usleep(100);
  }
  log.close();
  return file;
}

TEST(PcnlLog, InfoAndCsvOfAWrittenLog) {
  const std::string file = write_log("cli-run.log", 1000);
  const ToolRun info = tool("info " + file + " --json");
  ASSERT_EQ(info.status, 0) << info.out;
  EXPECT_TRUE(has(info.out, "\"records\":1000")) << info.out;
  EXPECT_TRUE(has(info.out, "\"phase_changes\":1"));
  EXPECT_TRUE(has(info.out, "\"interlock_trips\":1"));
  EXPECT_TRUE(has(info.out, "\"end\":\"clean\""));
  const std::string csv = ::testing::TempDir() + "/cli-run.csv";
  const ToolRun c = tool("csv " + file + " --out " + csv);
  ASSERT_EQ(c.status, 0) << c.out;
  std::ifstream in(csv);
  std::string head, line;
  std::getline(in, head);
  EXPECT_EQ(head.rfind("t_s,tick,state,phase", 0), 0u);
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 1000);
}

TEST(PcnlLog, ACutLogReadsUpToTheCutAndABadFileIsRefused) {
  const std::string file = write_log("cli-cut.log", 100);
  truncate(file.c_str(), static_cast<off_t>(pcnl::telemetry::kHeaderBytes + 50 * pcnl::telemetry::kRecordBytes + 100));
  const ToolRun r = tool("info " + file);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "torn last record at byte")) << r.out;
  EXPECT_TRUE(has(r.out, "read 50 records up to it")) << r.out;
  const std::string junk = ::testing::TempDir() + "/junk.log";
  std::ofstream(junk) << "this is not a log at all, just some text that is long enough";
  const ToolRun j = tool("csv " + junk);
  EXPECT_EQ(j.status, 2);
  EXPECT_TRUE(has(j.out, "junk.log: not a pcnl log")) << j.out;
  EXPECT_EQ(tool("info").status, 2);
  EXPECT_TRUE(has(tool("--help").out, "pcnl-log info LOG"));
}

}  // namespace
