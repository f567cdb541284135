// The whole controller on the simulated box, on virtual time, as the composition root builds
// it (fsm/system.hpp): the HAL factory's simulated
// backends behind their real drivers (the Meca500 model behind the TCP protocol code, the
// byte-level Falcon with a simulated operator, the CAN node over a socketpair), the phase
// controllers along a planned phantom path with bending compensation, and the telemetry log.
// The procedure reaches the stone and retracts; faults injected mid-phase end in the right
// safe state with the log intact; the tick allocates nothing over 10 000 ticks.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/telemetry/report.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

TEST(Controller, TheSimulatedProcedureReachesTheStoneAndRetracts) {
  testing::SimRig rig("procedure");
  ASSERT_TRUE(rig.walk_to_teleop());
  for (int k = 0; k < 6000; ++k) rig.tick();  // the operator steers to the stone
  EXPECT_TRUE(rig.ctrl->live().at_stone) << "tip " << (rig.ctrl->live().tip - rig.route.stone).norm() * 1e3
                                         << " mm from the stone";
  ASSERT_EQ(rig.command(control::CommandKind::step), "ok step: Procedure/Retraction/Withdrawing");
  ASSERT_TRUE(rig.run_until("Complete", 40000)) << rig.state();
  EXPECT_LT(rig.ctrl->live().depth, 0.0) << "the tool ends outside the body";
  const telemetry::LogContents c = rig.close_and_read();
  ASSERT_EQ(c.end, telemetry::LogEnd::clean) << c.problem;
  const double stone[3] = {rig.route.stone.x(), rig.route.stone.y(), rig.route.stone.z()};
  const telemetry::RunReport rep = telemetry::run_report(c.records, stone);
  EXPECT_EQ(rep.trips, 0);
  EXPECT_LE(rep.stone_closest, rig.cfg.phases.goal_radius);
  EXPECT_TRUE(rep.retracted);
  for (int p = 1; p <= 4; ++p) EXPECT_TRUE(rep.phase[static_cast<std::size_t>(p)].present) << "phase " << p;
  // Along the compensated route the estimated tip stays on the plan (the arm's lag only).
  EXPECT_LT(rep.phase[2].path_dev_max, 1e-3);
  EXPECT_LT(rep.phase[2].rcm_max, rig.safety.rcm_max_deviation);
  // The approach from the home pose is reported apart; incision's path deviation counts from
  // the route's start (the stand-off pose), not the hundreds of mm of the arm's way there.
  ASSERT_TRUE(rep.approach.present);
  EXPECT_GT(rep.approach.travel, 0.05) << "the arm travels from home to the stand-off pose";
  EXPECT_LT(rep.phase[1].path_dev_max, 2e-3) << "incision measured on the route only";
  const std::string text = telemetry::format_report(rep, [](std::uint32_t) noexcept { return ""; });
  EXPECT_NE(text.find("approach: "), std::string::npos) << text;
}

// The status speaks to the person: the loaded path file's candidate is named, step says what
// it will do, and depth and path deviation are null off the route.
TEST(Controller, TheStatusNamesTheCandidateWhatStepDoesAndHidesFiguresOffTheRoute) {
  testing::SimRig rig("status_words");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  auto status = [&] { return rig.command(control::CommandKind::status); };
  const std::string cand = std::to_string(testing::SimRig::kCandidate);
  std::string s = status();
  EXPECT_NE(s.find("\"why_not\":\"no path selected: select-path " + cand + " (the loaded path file's candidate)\""),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("\"next_step\":\"approach: the arm moves to the stand-off pose"), std::string::npos) << s;
  EXPECT_NE(s.find("\"depth_mm\":null,\"path_deviation_mm\":null"), std::string::npos) << "off the route: " << s;
  const std::string other = rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate + 1);
  EXPECT_NE(other.find("holds candidate " + cand + " only: select-path " + cand), std::string::npos) << other;
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  ASSERT_EQ(rig.command(control::CommandKind::step).rfind("ok", 0), 0u);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  s = status();
  EXPECT_NE(s.find("\"next_step\":\"puncture: the robot inserts the tool along the route"), std::string::npos) << s;
  EXPECT_EQ(s.find("\"depth_mm\":null"), std::string::npos) << "at the stand-off pose, on the route: " << s;
}

// pcnld's shutdown (SIGTERM, the end of a script) holds only a box that moves: stopped while
// waiting for the incision it keeps that state (the log and the report say where it ended);
// stopped on the approach it holds.
TEST(Controller, TheShutdownHoldsAMovingArmAndLeavesAStillBoxInItsState) {
  testing::SimRig still("shutdown_still");
  ASSERT_TRUE(still.run_until("Standby", 3000)) << still.state();
  ASSERT_EQ(still.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  ASSERT_EQ(still.command(control::CommandKind::step), "ok step: Procedure/Incision/Approach");
  ASSERT_TRUE(still.run_until("AwaitIncision", 30000)) << still.state();
  still.sys->shutdown();
  EXPECT_EQ(still.state(), "Procedure/Incision/AwaitIncision");

  testing::SimRig moving("shutdown_moving");
  ASSERT_TRUE(moving.run_until("Standby", 3000)) << moving.state();
  ASSERT_EQ(moving.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  ASSERT_EQ(moving.command(control::CommandKind::step), "ok step: Procedure/Incision/Approach");
  for (int k = 0; k < 200; ++k) moving.tick();
  moving.sys->shutdown();
  EXPECT_EQ(moving.state(), "Paused") << "the approach is held";
}

/// Brackets and braces balance outside strings, and the text is one object.
bool balanced_json(const std::string& j) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const char c = j[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '{' || c == '[') ++depth;
    else if (c == '}' || c == ']') --depth;
    if (depth < 0) return false;
  }
  return depth == 0 && !in_string && !j.empty() && j.front() == '{' && j.back() == '}';
}

// The status stays one valid JSON object whatever is latched and however small the buffer: the
// latched details come last and are left out whole (and counted) when they do not fit.
TEST(Controller, TheStatusIsValidJsonWhenTheLatchedDetailsDoNotFit) {
  testing::SimRig rig("status_fit");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.sys->world().act("estop press"), hal::WorldStatus::ok);
  ASSERT_TRUE(rig.run_until("EStop", 2000)) << rig.state();
  std::vector<char> big(sizeof(Reply));
  rig.ctrl->status_json(big.data(), big.size());
  const std::string full = big.data();
  ASSERT_TRUE(balanced_json(full)) << full;
  EXPECT_NE(full.find("\"latched_detail_omitted\":0}"), std::string::npos) << full;
  EXPECT_NE(full.find("\"interlock\":\"estop_chain\""), std::string::npos) << full;
  const std::size_t detail = full.find(",\"latched_detail\":[");
  ASSERT_NE(detail, std::string::npos);
  int omitted_seen = 0;
  for (std::size_t size = detail + 64; size <= full.size() + 1; ++size) {
    std::vector<char> b(size);
    rig.ctrl->status_json(b.data(), size);
    const std::string j = b.data();
    ASSERT_TRUE(balanced_json(j)) << "size " << size << ": " << j;
    omitted_seen += j.find("\"latched_detail_omitted\":0}") == std::string::npos ? 1 : 0;
  }
  EXPECT_GT(omitted_seen, 0) << "some sizes leave an entry out";
}

TEST(Controller, GuidedTeleopPunctureFollowsTheRouteAndTheClutchDecouples) {
  testing::SimRig rig("teleop");
  ASSERT_TRUE(rig.ctrl->runner().set_puncture_mode(PunctureMode::teleop).accepted);
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  rig.command(control::CommandKind::step);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::step), "ok step: Procedure/Puncture/Aligning");
  ASSERT_TRUE(rig.run_until("Puncture/Inserting", 10000)) << "the handle is centred and still: " << rig.state();
  for (int k = 0; k < 8000; ++k) rig.tick();  // guided insertion, with the operator clutching to re-centre
  const double depth = rig.ctrl->live().depth;
  EXPECT_GT(depth, 0.005) << "the operator has pushed the needle in";
  EXPECT_LT(rig.ctrl->live().path_deviation, 0.002) << "the path spring keeps the tip near the route";
  EXPECT_GT(rig.ctrl->last_record().force[0] * rig.ctrl->last_record().force[0] +
                rig.ctrl->last_record().force[1] * rig.ctrl->last_record().force[1] +
                rig.ctrl->last_record().force[2] * rig.ctrl->last_record().force[2],
            0.0)
      << "guidance toward the route is rendered";

  // Clutched, the hand moves (the operator re-centres) but the tip holds.
  ASSERT_EQ(rig.sys->world().act("clutch press"), hal::WorldStatus::ok);
  for (int k = 0; k < 20; ++k) rig.tick();
  const kin::Vec3 held = rig.ctrl->live().planned;
  const kin::Vec3 hand = rig.sim().hand();
  for (int k = 0; k < 500; ++k) rig.tick();
  EXPECT_TRUE(rig.ctrl->live().clutch);
  EXPECT_LT((rig.ctrl->live().planned - held).norm(), 1e-6) << "the commanded tip holds while clutched";
  EXPECT_GT((rig.sim().hand() - hand).norm(), 1e-4) << "while the hand moved";
  ASSERT_EQ(rig.sys->world().act("clutch release"), hal::WorldStatus::ok);
  ASSERT_TRUE(rig.run_until("AtCalyx", 30000))
      << "the guided insertion reaches the calyx: " << rig.state() << ", depth " << rig.ctrl->live().depth * 1e3 << " mm";
  EXPECT_EQ(rig.ctrl->runner().machine().latch().trip_count(), 0u);
}

TEST(Controller, ConsoleCommandsReplyAndBadOnesChangeNothing) {
  testing::SimRig rig("console");
  ASSERT_TRUE(rig.run_until("Standby", 3000));
  EXPECT_EQ(rig.command(control::CommandKind::select_path, 3),
            "refused: select-path 3: the loaded path file holds candidate 7 only: select-path 7 (pcnl-plan choose writes "
            "another candidate's path file)");
  EXPECT_EQ(rig.command(control::CommandKind::record_stop), "refused: record stop: not recording");
  EXPECT_EQ(rig.command(control::CommandKind::step).rfind("refused: ", 0), 0u) << "no path selected yet";
  EXPECT_EQ(rig.state(), "Standby");
  EXPECT_EQ(rig.command(control::CommandKind::record_start).rfind("ok record start", 0), 0u);
  EXPECT_EQ(rig.command(control::CommandKind::record_start), "refused: record start: already recording");
  for (int k = 0; k < 10; ++k) rig.tick();
  EXPECT_TRUE(rig.ctrl->last_record().flags & telemetry::kRecording);
  const std::string st = rig.command(control::CommandKind::status);
  ASSERT_EQ(st.rfind("ok {\"state\":\"Standby\"", 0), 0u) << st;
  EXPECT_NE(st.find("\"recording\":true"), std::string::npos) << st;
  EXPECT_NE(st.find("\"safety_node\":{\"lifecycle\":\"active\""), std::string::npos) << st;
  EXPECT_EQ(st.back(), '}') << "not truncated: " << st.size() << " bytes";
  fsm::DemoSample sample;
  EXPECT_TRUE(rig.ctrl->demo_ring().pop(sample)) << "the tick recorded the tip";
}

struct Fault {
  const char* name;
  const char* action;  ///< the world's action (hal/world.hpp), as `pcnld --script` says `sim …`
  const char* safe_state;
  safety::Interlock why;
  bool device_down = false;  ///< seen as the device going down (its heartbeat's reaction), not a latch
};

class ControllerFault : public ::testing::TestWithParam<Fault> {};

TEST_P(ControllerFault, MidPhaseEndsInTheSafeStateWithTheLogIntact) {
  const Fault& f = GetParam();
  testing::SimRig rig(f.name);
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  rig.command(control::CommandKind::step);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  rig.command(control::CommandKind::step);
  for (int k = 0; k < 4000; ++k) rig.tick();  // mid-puncture: the needle is in the tissue
  ASSERT_TRUE(rig.state().find("Puncture/Inserting") != std::string::npos) << rig.state();
  const std::uint64_t before = rig.ctrl->ticks();
  ASSERT_EQ(rig.sys->world().act(f.action), hal::WorldStatus::ok) << f.action;
  ASSERT_TRUE(rig.run_until(f.safe_state, 500)) << f.name << ": " << rig.state();
  EXPECT_LE(rig.ctrl->ticks() - before, 200u) << "the fault is seen within the heartbeat limits";
  if (f.device_down) {
    EXPECT_EQ(rig.ctrl->runner().machine().fault_cause(), FaultCause::device_down) << f.name;
  } else {
    EXPECT_TRUE(rig.ctrl->runner().machine().latch().latched() & safety::bit(f.why)) << f.name;
  }
  for (int k = 0; k < 300; ++k) rig.tick();
  EXPECT_TRUE(rig.state().find(f.safe_state) != std::string::npos) << "stays safe: " << rig.state();
  const telemetry::LogContents c = rig.close_and_read();
  ASSERT_EQ(c.end, telemetry::LogEnd::clean) << c.problem;
  ASSERT_EQ(c.records.size(), rig.ctrl->ticks());
  EXPECT_TRUE(c.records.back().flags & telemetry::kFault);
  if (!f.device_down) {
    EXPECT_TRUE(c.records.back().interlocks & safety::bit(f.why));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Sim, ControllerFault,
    ::testing::Values(Fault{"emulator_drop", "drop-arm", "Fault/ControlledStop", safety::Interlock::heartbeat_arm, true},
                      Fault{"falcon_unplug", "unplug-haptic", "Fault/SafeHold", safety::Interlock::heartbeat_haptic},
                      Fault{"can_heartbeat_loss", "can-silence on", "Fault/ControlledStop",
                            safety::Interlock::heartbeat_can_node},
                      Fault{"estop", "estop press", "Fault/EStop", safety::Interlock::estop_chain}),
    [](const ::testing::TestParamInfo<Fault>& i) { return std::string(i.param.name); });

TEST(Controller, OnVirtualTimeTheOverrunInterlockSeesTheTickMeasuredOnTheInjectedClock) {
  // GIVEN a box whose tick budget (1 µs) no real tick meets
  testing::SimRig rig("overrun", true, [](config::BoxConfig& c) { c.loop.tick_budget = 1e-6; });
  ASSERT_DOUBLE_EQ(rig.safety.tick_budget, 1e-6);
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  // WHEN the procedure starts (the interlocks armed)
  rig.command(control::CommandKind::step);
  // THEN the tick's duration on the thread's CPU clock trips the overrun interlock
  ASSERT_TRUE(rig.run_until("Fault", 100)) << rig.state();
  EXPECT_GT(rig.ctrl->last_tick_seconds(), 1e-6);
  EXPECT_TRUE(rig.ctrl->runner().machine().latch().latched() & safety::bit(safety::Interlock::tick_overrun));
}

TEST(Controller, TenThousandTicksWithEverySimulatedBackendAllocateNothing) {
  testing::SimRig rig("alloc");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate);
  rig.command(control::CommandKind::step);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  rig.command(control::CommandKind::step);
  for (int k = 0; k < 50; ++k) rig.tick();  // the insertion under way
  // 10 000 ticks through insertion (and on to the calyx): only the tick itself is counted —
  // the simulated world is the devices' side, like the real backends' I/O threads.
  std::uint64_t allocations = 0;
  for (int k = 0; k < 10000; ++k) {
    const std::int64_t now = rig.sys->advance();
    testing::ThreadAllocationScope scope;
    rig.sys->tick(now);
    allocations += scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), 0u) << rig.state();
  EXPECT_GT(rig.ctrl->live().depth, 0.05) << "the 10 000 ticks went deep into the insertion";
}

}  // namespace
}  // namespace pcnl::fsm
