// The one table of states (fsm/states.hpp) against the machine it describes: every parent in
// the table is the parent its handler returns with super(), every handler is listed once, the
// telemetry ids are pinned to their paths (a log-format contract: renumbering fails here), and
// every leaf shows, when the machine is driven into it, the table's path and the motion mode
// written out below independently of the table.
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "fsm/states.hpp"
#include "test/support/procedure_env.hpp"

namespace pcnl::fsm {
namespace {

using pcnl::testing::Place;
using pcnl::testing::ProcedureEnv;
using M = ProcedureMachine;

std::array<safety::Reaction, safety::kInterlockCount> all_safe_hold() {
  std::array<safety::Reaction, safety::kInterlockCount> r{};
  r.fill(safety::Reaction::safe_hold);
  return r;
}

TEST(StateTable, EveryParentIsTheOneItsHandlerReturnsWithSuper) {
  // GIVEN the machine (not started: super() does not depend on the active state)
  const ProcedureMachine m(all_safe_hold());
  for (const StateInfo& s : kStates) {
    // WHEN the handler is asked for its parent THEN it names the table's parent
    const StateInfo* parent = state_info(s.parent);
    const State expected = parent ? parent->handler : State(&Hsm::top);
    EXPECT_EQ(m.super_of(s.handler), expected) << s.path << " (" << s.name << ")";
  }
}

TEST(StateTable, ListsEveryHandlerOnceAndEachPathIsTheChainOfSuperCallsNames) {
  const ProcedureMachine m(all_safe_hold());
  std::set<State> handlers;
  for (const StateInfo& s : kStates) {
    EXPECT_TRUE(handlers.insert(s.handler).second) << s.name << " listed twice";
    // Walk the handlers themselves up to Root, joining the table's names: the path text
    std::string path;
    int depth = 0;
    for (State p = s.handler; p != &M::root && p != &Hsm::top; p = m.super_of(p)) {
      ASSERT_LT(++depth, Hsm::kMaxDepth) << s.name;
      const StateInfo* info = state_info(p);
      ASSERT_NE(info, nullptr) << "a parent of " << s.name << " is not in the table";
      path = path.empty() ? std::string(info->name) : std::string(info->name) + "/" + path;
    }
    EXPECT_EQ(path, s.path) << s.name;
  }
  EXPECT_EQ(handlers.size(), 33u) << "the 33 handlers ProcedureMachine declares";
}

TEST(StateTable, TelemetryIdsArePinnedToTheirPaths) {
  // The log-format contract of src/telemetry/record.hpp: old logs must read the same.
  struct Pin {
    std::uint32_t id;
    State handler;
    const char* path;
  };
  const Pin pins[] = {
      {1, &M::connecting, "Boot/Connecting"},
      {2, &M::standby, "Standby"},
      {3, &M::approach, "Procedure/Incision/Approach"},
      {4, &M::await_incision, "Procedure/Incision/AwaitIncision"},
      {5, &M::puncture_aligning, "Procedure/Puncture/Aligning"},
      {6, &M::inserting, "Procedure/Puncture/Inserting"},
      {7, &M::at_calyx, "Procedure/Puncture/AtCalyx"},
      {8, &M::navigation_aligning, "Procedure/Navigation/Aligning"},
      {9, &M::teleop, "Procedure/Navigation/Teleop"},
      {10, &M::withdrawing, "Procedure/Retraction/Withdrawing"},
      {11, &M::complete, "Procedure/Retraction/Complete"},
      {12, &M::paused, "Paused"},
      {13, &M::safe_hold, "Fault/SafeHold"},
      {14, &M::controlled_stop, "Fault/ControlledStop"},
      {15, &M::estop, "Fault/EStop"},
      {16, &M::boot, "Boot"},
      {17, &M::root, ""},
      {18, &M::procedure, "Procedure"},
      {19, &M::incision, "Procedure/Incision"},
      {20, &M::puncture, "Procedure/Puncture"},
      {21, &M::navigation, "Procedure/Navigation"},
      {22, &M::retraction, "Procedure/Retraction"},
      {23, &M::fault, "Fault"},
      {24, &M::setup, "Setup"},
      {25, &M::tool_calibration, "Setup/ToolCalibration"},
      {26, &M::cal_collecting, "Setup/ToolCalibration/Collecting"},
      {27, &M::cal_solved, "Setup/ToolCalibration/Solved"},
      {28, &M::registration, "Setup/Registration"},
      {29, &M::reg_touching, "Setup/Registration/Touching"},
      {30, &M::reg_solved, "Setup/Registration/Solved"},
      {31, &M::verification, "Setup/Verification"},
      {32, &M::ver_touching, "Setup/Verification/Touching"},
      {33, &M::verified, "Setup/Verification/Verified"},
  };
  ASSERT_EQ(std::size(pins), kStateCount);
  for (const Pin& p : pins) {
    EXPECT_EQ(state_id(p.handler), p.id) << p.path;
    EXPECT_STREQ(state_path_of_id(p.id), p.path) << p.id;
  }
  EXPECT_EQ(state_id(&Hsm::top), 0u);
  EXPECT_STREQ(state_path_of_id(0), "none");
  EXPECT_STREQ(state_path_of_id(34), "?") << "an id from a newer build";
}

struct Leaf {
  const char* path;
  MotionMode mode;
};

/// What each place shows, written out here (not read from the table).
Leaf expected(Place p) {
  switch (p) {
    case Place::standby: return {"Standby", MotionMode::hold};
    case Place::approach: return {"Procedure/Incision/Approach", MotionMode::approach};
    case Place::await_incision: return {"Procedure/Incision/AwaitIncision", MotionMode::hold};
    case Place::puncture_aligning: return {"Procedure/Puncture/Aligning", MotionMode::align};
    case Place::inserting: return {"Procedure/Puncture/Inserting", MotionMode::insert_auto};
    case Place::inserting_teleop: return {"Procedure/Puncture/Inserting", MotionMode::insert_teleop};
    case Place::at_calyx: return {"Procedure/Puncture/AtCalyx", MotionMode::hold};
    case Place::navigation_aligning: return {"Procedure/Navigation/Aligning", MotionMode::align};
    case Place::teleop: return {"Procedure/Navigation/Teleop", MotionMode::teleop};
    case Place::withdrawing: return {"Procedure/Retraction/Withdrawing", MotionMode::retract};
    case Place::complete: return {"Procedure/Retraction/Complete", MotionMode::hold};
    case Place::paused_outside:
    case Place::paused_inside: return {"Paused", MotionMode::hold};
    case Place::safe_hold: return {"Fault/SafeHold", MotionMode::hold};
    case Place::estop: return {"Fault/EStop", MotionMode::stop};
  }
  return {"?", MotionMode::none};
}

void expect_leaf(const ProcedureEnv& env, const Leaf& want, const std::string& where) {
  const ProcedureMachine& m = env.runner.machine();
  const StateInfo* info = state_info(m.state());
  ASSERT_NE(info, nullptr) << where;
  EXPECT_STREQ(env.runner.status().path.data(), want.path) << where;
  EXPECT_STREQ(info->path, want.path) << where;
  EXPECT_EQ(m.motion_mode(), want.mode) << where;
  EXPECT_EQ(env.runner.status().mode, want.mode) << where;
}

TEST(StateTable, EveryLeafShowsItsPathAndModeWhenTheMachineIsInIt) {
  for (Place p : pcnl::testing::kAllPlaces) {
    // GIVEN a machine walked to the place WHEN it is there THEN path and mode are as written
    ProcedureEnv env(p == Place::puncture_aligning || p == Place::inserting_teleop ? PunctureMode::teleop
                                                                                   : PunctureMode::autonomous);
    ASSERT_TRUE(env.walk_to(p)) << pcnl::testing::to_string(p);
    expect_leaf(env, expected(p), pcnl::testing::to_string(p));
  }
  // The two leaves no place names: Connecting (devices still down) and ControlledStop (the
  // arm lost mid-procedure)
  ProcedureEnv boot;
  boot.runner.start();
  boot.tick();
  expect_leaf(boot, {"Boot/Connecting", MotionMode::none}, "connecting");
  ProcedureEnv lost;
  ASSERT_TRUE(lost.walk_to(Place::teleop));
  lost.arm.inject_error("motor fault");
  lost.tick();
  expect_leaf(lost, {"Fault/ControlledStop", MotionMode::stop}, "controlled stop");
  // Setup's six leaves, each reached by the signal the controller posts when its check passed
  ProcedureEnv setup;
  ASSERT_TRUE(setup.walk_to(Place::standby));
  auto& r = setup.runner;
  ASSERT_TRUE(r.command_signal(kSetup).accepted);
  expect_leaf(setup, {"Setup/ToolCalibration/Collecting", MotionMode::setup}, "collecting");
  ASSERT_TRUE(r.command_signal(kCalibrated).accepted);
  expect_leaf(setup, {"Setup/ToolCalibration/Solved", MotionMode::setup}, "calibration solved");
  ASSERT_TRUE(r.step().accepted);
  expect_leaf(setup, {"Setup/Registration/Touching", MotionMode::setup}, "touching");
  ASSERT_TRUE(r.command_signal(kRegSolved).accepted);
  expect_leaf(setup, {"Setup/Registration/Solved", MotionMode::setup}, "registration solved");
  ASSERT_TRUE(r.step().accepted);
  expect_leaf(setup, {"Setup/Verification/Touching", MotionMode::setup}, "verification touching");
  ASSERT_TRUE(r.command_signal(kVerified).accepted);
  expect_leaf(setup, {"Setup/Verification/Verified", MotionMode::setup}, "verified");
}

TEST(StateTable, PhasesFollowTheProcedureSubtrees) {
  using telemetry::Phase;
  for (const StateInfo& s : kStates) {
    const std::string path = s.path;
    const Phase want = path.rfind("Procedure/Incision", 0) == 0     ? Phase::incision
                       : path.rfind("Procedure/Puncture", 0) == 0   ? Phase::puncture
                       : path.rfind("Procedure/Navigation", 0) == 0 ? Phase::navigation
                       : path.rfind("Procedure/Retraction", 0) == 0 ? Phase::retraction
                                                                    : Phase::none;
    EXPECT_EQ(s.phase, want) << s.path;
  }
}

}  // namespace
}  // namespace pcnl::fsm
