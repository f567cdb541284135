// pcnl-log as a user runs it: info, csv and report of a log written by the telemetry writer
// (states and interlocks by name), a log cut mid-record (exit 1, read up to the cut), and a file
// that is not a log (exit 2).
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "hal/telemetry/log_writer.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/registration_file.hpp"
#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun tool(const std::string& args) { return pcnl::testing::run_tool("pcnl-log", args); }
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
double json(const std::string& s, const std::string& key) {
  const auto at = s.find("\"" + key + "\":");
  return at == std::string::npos ? std::nan("") : std::strtod(s.c_str() + at + key.size() + 3, nullptr);
}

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
    r.state = k < n / 2 ? 3u : k < n - 10 ? 6u : 13u;  // Approach, Inserting, then SafeHold
    r.interlocks = k >= n - 10 ? 0x8u : 0u;            // heartbeat_haptic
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
  EXPECT_TRUE(has(info.out, "\"tripped\":\"heartbeat_haptic\"")) << info.out;
  EXPECT_TRUE(has(info.out, "\"last_state\":\"Fault/SafeHold\"")) << info.out;
  EXPECT_NEAR(json(info.out, "duration_s"), 0.999, 1e-9) << "1000 ticks of 1 ms, in s\n" << info.out;
  EXPECT_GE(json(info.out, "max_tick_s"), 0.0) << info.out;
  const ToolRun text = tool("info " + file);
  EXPECT_TRUE(has(text.out, "last state Fault/SafeHold; interlocks tripped: heartbeat_haptic")) << text.out;
  const std::string csv = ::testing::TempDir() + "/cli-run.csv";
  const ToolRun c = tool("csv " + file + " --out " + csv);
  ASSERT_EQ(c.status, 0) << c.out;
  std::ifstream in(csv);
  std::string head, line;
  std::getline(in, head);
  EXPECT_EQ(head.rfind("t_s,tick,state,phase", 0), 0u);
  int rows = 0;
  std::string first, last;
  while (std::getline(in, line)) {
    if (rows++ == 0) first = line;
    last = line;
  }
  EXPECT_EQ(rows, 1000);
  // The state, phase and interlocks by name; their numbers at the end of the row
  EXPECT_TRUE(has(first, ",0,Procedure/Incision/Approach,incision,0,,")) << first;
  EXPECT_TRUE(has(last, ",999,Fault/SafeHold,puncture,0,heartbeat_haptic,")) << last;
  EXPECT_TRUE(last.ends_with(",13,8")) << last;
}

// GIVEN a log with known joints, tip, target, handle and force WHEN written as CSV THEN every
// figure's column names its unit (issue 17 point 7) and holds the SI value (rad, m, N).
TEST(PcnlLog, TheCsvColumnsNameTheirUnitsAndHoldSiValues) {
  const std::string file = ::testing::TempDir() + "/cli-units.log";
  {
    pcnl::hal::TelemetryLog log;
    std::string err;
    ASSERT_TRUE(log.open(file, 0, err)) << err;
    pcnl::telemetry::TickRecord r;
    r.q_measured = {0.5, 0, 0, 0, 0, 0};
    r.q_command = {0.25, 0, 0, 0, 0, 0};
    r.tip = {0.2, 0.01, 0.12};
    r.tip_target = {0.2, 0.0, 0.125};
    r.device = {0.001, 0.002, 0.003};
    r.force = {1.5, 0, 0};
    r.depth = 0.04;
    while (!log.record(r)) usleep(100);
  }
  const ToolRun c = tool("csv " + file);
  ASSERT_EQ(c.status, 0) << c.out;
  const std::string head = c.out.substr(0, c.out.find('\n'));
  EXPECT_EQ(head,
            "t_s,tick,state,phase,flags,interlocks,tick_us,ik_status,"
            "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,qc1_rad,qc2_rad,qc3_rad,qc4_rad,qc5_rad,qc6_rad,"
            "tip_x_m,tip_y_m,tip_z_m,target_x_m,target_y_m,target_z_m,device_x_m,device_y_m,device_z_m,f_x_n,f_y_n,f_z_n,"
            "rcm_deviation_m,tip_error_m,path_deviation_m,depth_m,state_id,interlock_mask");
  // The row's figures after ik_status: q1 0.5 rad, qc1 0.25 rad, tip 0.2 m, the handle 1 mm as
  // 0.001 m, 1.5 N, depth 0.04 m.
  const std::string row = c.out.substr(head.size() + 1);
  EXPECT_TRUE(has(row, ",0,0.5,0,0,0,0,0,0.25,0,0,0,0,0,0.2,0.01,0.12,0.2,0,0.125,0.001,0.002,0.003,1.5,0,0,")) << row;
  EXPECT_TRUE(has(row, ",0.04,")) << row;
}

TEST(PcnlLog, TheReportNamesTheInterlocksTrippedAndTheLastState) {
  const std::string file = write_log("cli-report.log", 1000);
  const ToolRun r = tool("report " + file);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "incision")) << r.out;
  EXPECT_TRUE(has(r.out, "interlocks tripped: heartbeat_haptic")) << r.out;
  EXPECT_TRUE(has(r.out, "ends in: Fault/SafeHold")) << r.out;
}

// GIVEN a log whose tip stays at the origin WHEN the report is given the stone bare (mm) or with
// suffixes THEN the closest approach is the same 5 mm; a bad suffix or count is refused.
TEST(PcnlLog, TheStoneIsTypedInMillimetresOrWithASuffix) {
  const std::string file = write_log("cli-stone.log", 100);
  for (const char* stone : {"3,4,0", "3mm,0.004m,0", "0.003m,4mm,0mm"}) {
    const ToolRun r = tool("report " + file + " --stone-mm " + stone);
    ASSERT_EQ(r.status, 0) << stone << "\n" << r.out;
    EXPECT_TRUE(has(r.out, "stone: closest approach 5.00 mm")) << stone << "\n" << r.out;
  }
  ToolRun bad = tool("report " + file + " --stone-mm 3,4,0x");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(has(bad.out, "--stone-mm: '0x': expected a number with an optional unit mm|m")) << bad.out;
  bad = tool("report " + file + " --stone-mm 3,4");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(has(bad.out, "--stone-mm: expected 3 values X,Y,Z")) << bad.out;
  bad = tool("report " + file + " --stone-mm 3,4,2m");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(has(bad.out, "--stone-mm: '2m': expected a value in [-1000, 1000] mm, found 2000 mm")) << bad.out;
}

// GIVEN a log whose tip stays at the origin and a registration that takes the planned stone to the
// origin WHEN the report is given the path, its scenario and the registration THEN the stone is
// measured in the base frame (0 mm); a registration made for another scenario is refused, naming
// both hashes, and --registration without --path is a usage error.
TEST(PcnlLog, GivenARegistrationTheStoneIsMeasuredInTheBaseFrameAndAnotherScenariosIsRefused) {
  const pcnl::testing::PlanFixture& plan = pcnl::testing::small_plan("pcnl-log-registration");
  const std::string scen_file = std::string(std::getenv("PCNL_CONFIG_DIR")) + "/scenarios/phantom.toml";
  const pcnl::plan::Scenario scen = pcnl::plan::load_scenario(scen_file);
  const pcnl::plan::PlannedPath path = pcnl::plan::load_path_file(plan.path, scen);
  const pcnl::kin::Vec3 stone(path.control.back()[0], path.control.back()[1], path.control.back()[2]);
  const std::string log = write_log("cli-registration.log", 100);
  const std::string base = "report " + log + " --path " + plan.path + " --scenario " + scen_file;

  const ToolRun plain = tool(base);
  ASSERT_EQ(plain.status, 0) << plain.out;
  char far[64];
  std::snprintf(far, sizeof far, "stone: closest approach %.2f mm", stone.norm() * 1e3);
  EXPECT_TRUE(has(plain.out, far)) << far << "\n" << plain.out;

  pcnl::reg::RegistrationRecord rec;
  rec.created = "2026-12-18T09:00:00Z";
  rec.scenario = scen.name;
  rec.scenario_hash = scen.hash;
  rec.base_from_image.translation = -stone;
  int k = 0;
  for (const auto& x : {std::array<double, 3>{100, 0, 0}, {0, 100, 0}, {0, 0, 100}, {100, 100, 50}}) {
    pcnl::reg::RegistrationFiducialRecord f;
    f.name = "F" + std::to_string(++k);
    f.image_mm = x;
    for (int i = 0; i < 3; ++i) f.robot_mm[i] = x[i] - stone[i] * 1e3;
    rec.fiducials.push_back(f);
  }
  const std::string good = ::testing::TempDir() + "/cli-registration.toml";
  pcnl::reg::write_registration(good, rec);
  const ToolRun placed = tool(base + " --registration " + good);
  ASSERT_EQ(placed.status, 0) << placed.out;
  EXPECT_TRUE(has(placed.out, "stone: closest approach 0.00 mm")) << placed.out;

  rec.scenario_hash = scen.hash ^ 1u;
  const std::string other = ::testing::TempDir() + "/cli-registration-other.toml";
  pcnl::reg::write_registration(other, rec);
  const ToolRun refused = tool(base + " --registration " + other);
  EXPECT_EQ(refused.status, 2) << refused.out;
  EXPECT_TRUE(has(refused.out, "a registration for another scenario")) << refused.out;
  EXPECT_TRUE(has(refused.out, pcnl::plan::hash_hex(scen.hash))) << refused.out;
  EXPECT_TRUE(has(refused.out, pcnl::plan::hash_hex(scen.hash ^ 1u))) << refused.out;

  const ToolRun usage = tool("report " + log + " --registration " + good);
  EXPECT_EQ(usage.status, 2) << usage.out;
  EXPECT_TRUE(has(usage.out, "--registration needs --path and --scenario")) << usage.out;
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
