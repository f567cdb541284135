// The events of a run as a lab engineer reads them: pcnld on the simulated box with the e-stop
// pressed from a script writes each trip and state change as one journal line on stderr, and
// `pcnl-log events` lists the trip with what it measured and its limit, the state changes, the
// commands and the configs with their hashes; `pcnl-log info` counts the trip from the events.
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "test/support/process.hpp"
#include "tools/pcnl-step/status.hpp"

namespace {

using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

struct EstopRun {
  std::string log;
  ToolRun daemon;
};

// Once per process: Standby, the e-stop pressed, released, reset, Standby again.
const EstopRun& estop_run() {
  static const EstopRun r = [] {
    EstopRun e;
    const std::string dir = ::testing::TempDir() + "/pcnld-events";
    std::filesystem::create_directories(dir);
    const std::string script = dir + "/estop.script";
    std::ofstream(script) << "wait Standby 10\nsim estop press\nwait EStop 5\nsleep 0.5\nsim estop release\nsleep 0.2\n"
                             "reset\nwait Standby 10\nstatus\n";
    e.log = dir + "/run.log";
    e.daemon = run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --log " + e.log + " --script " + script);
    return e;
  }();
  return r;
}

TEST(PcnldEvents, GIVEN_the_estop_pressed_in_Standby_WHEN_pcnld_runs_THEN_the_journal_has_the_trip_and_each_state_change) {
  const EstopRun& r = estop_run();
  ASSERT_EQ(r.daemon.status, 0) << r.daemon.out;
  const std::string& out = r.daemon.out;
  EXPECT_TRUE(std::regex_search(out, std::regex("pcnld: t [0-9.]+ s: trip estop_chain: e-stop chain open"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("pcnld: t [0-9.]+ s: state Standby -> Fault/EStop\n"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("pcnld: t [0-9.]+ s: state Fault/EStop -> Standby\n"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("pcnld: t [0-9.]+ s: latch_cleared latch cleared \\(was estop_chain\\)"))) << out;
  EXPECT_TRUE(has(out, "\"trips\":1")) << out;
}

TEST(PcnldEvents, GIVEN_that_run_WHEN_pcnl_log_events_THEN_it_lists_the_trip_with_value_and_limit_and_the_state_changes) {
  const EstopRun& r = estop_run();
  ASSERT_EQ(r.daemon.status, 0) << r.daemon.out;
  const ToolRun ev = run_tool("pcnl-log", "events " + r.log);
  ASSERT_EQ(ev.status, 0) << ev.out;
  const std::string& o = ev.out;
  EXPECT_TRUE(
      std::regex_search(o, std::regex(" +[0-9.]+  trip +estop_chain: e-stop chain open \\[value 0, limit 1 SI, index 0\\]")))
      << o;
  EXPECT_TRUE(std::regex_search(o, std::regex("state +Standby -> Fault/EStop"))) << o;
  EXPECT_TRUE(std::regex_search(o, std::regex("fault +entered Fault/EStop: estop_chain"))) << o;
  EXPECT_TRUE(std::regex_search(o, std::regex("command +script: sim estop press -> ok sim estop press"))) << o;
  EXPECT_TRUE(std::regex_search(o, std::regex("command +script: reset -> ok reset: Standby"))) << o;
  EXPECT_TRUE(std::regex_search(o, std::regex("config +box config config/sim.toml \\(fnv1a64 [0-9a-f]{16}\\)"))) << o;
  EXPECT_TRUE(std::regex_search(o, std::regex("device_up +arm"))) << o;
  // In time order: the trip before the state it caused, the reset before the way back.
  EXPECT_LT(o.find("trip "), o.find("Standby -> Fault/EStop"));
  EXPECT_LT(o.find("script: reset"), o.find("Fault/EStop -> Standby"));

  const ToolRun js = run_tool("pcnl-log", "events " + r.log + " --json");
  ASSERT_EQ(js.status, 0) << js.out;
  EXPECT_TRUE(has(js.out, "\"kind\":\"trip\"")) << js.out;
  EXPECT_TRUE(has(js.out, "\"interlock\":\"estop_chain\",\"value_si\":0,\"limit_si\":1,\"index\":0")) << js.out;
  EXPECT_TRUE(has(js.out, "\"kind\":\"state\"")) << js.out;
  EXPECT_TRUE(has(js.out, "\"from\":\"Standby\",\"to\":\"Fault/EStop\"")) << js.out;

  const ToolRun info = run_tool("pcnl-log", "info " + r.log + " --json");
  EXPECT_TRUE(has(info.out, "\"interlock_trips\":1,\"tripped\":\"estop_chain\"")) << info.out;
}

// GIVEN a status with latched interlocks and their detail WHEN shown THEN each latched one is on
// its own line with what tripped it and its limit; a status without the detail (an older pcnld)
// still reads.
TEST(PcnldEvents, GIVEN_latched_detail_in_the_status_WHEN_pcnl_step_shows_it_THEN_each_value_and_limit_is_listed) {
  const std::string base =
      R"({"state":"Fault/SafeHold","mode":"hold","phase":"puncture","why_not":"x","next_step":"","latched":["heartbeat_arm"],)";
  const std::string rest =
      R"("trips":1,"t_s":1.0,"ticks":1000,"puncture_mode":"autonomous","selected_path":7,"recording":false,"completed":0,)"
      R"("devices":{},"live":{"tip_error_mm":0,"rcm_deviation_mm":0,"guidance_force_n":0,"depth_mm":0,"path_deviation_mm":0},)"
      R"("loop":{"overruns":0,"tick_us_max":5,"log_dropped":0}})";
  const std::string detail = R"("latched_detail":[{"interlock":"heartbeat_arm","value_si":0.127,"limit_si":0.025,"index":-1,)"
                             R"("text":"heartbeat_arm: newest sample 127.0 ms old, limit 25.0 ms"}],)";
  const auto with = pcnl::step::parse_status_json(base + detail + rest);
  ASSERT_TRUE(with.ok) << with.error;
  const std::string shown = pcnl::step::format_status(with.status, {});
  EXPECT_TRUE(has(shown, "latched    heartbeat_arm\n           heartbeat_arm: newest sample 127.0 ms old, limit 25.0 ms\n"))
      << shown;
  const auto without = pcnl::step::parse_status_json(base + rest);
  ASSERT_TRUE(without.ok) << without.error;
  EXPECT_TRUE(without.status.latched_detail.empty());
}

}  // namespace
