// The interlock matrix: every interlock, in every state where it is armed, injected through the
// fake HAL (or, for demand-side causes, through the motion source). For each cell:
//   - it trips in the same tick its cause appears (heartbeats: the first tick past the limit);
//   - the machine lands in the designed safe state (the most severe reaction that tripped);
//   - no motion is commanded after the trip: no new arm setpoint, zero guidance force;
//   - the trip is recorded in the latch with its time;
//   - measured-side causes: reset is refused while the cause persists and accepted once it
//     clears; demand-side causes (IK failure, force request, a target outside) cannot be seen
//     without a demand, so reset is accepted, and resuming with the cause still there trips
//     again, while resuming without it runs on.
// Then: e-stop always wins; simultaneous trips take the most severe reaction; losing each
// device's heartbeat in each phase.
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "test/support/procedure_env.hpp"

namespace pcnl::fsm {
namespace {

using pcnl::testing::kAllPlaces;
using pcnl::testing::Place;
using pcnl::testing::ProcedureEnv;
using safety::bit;
using safety::Interlock;
using safety::Reaction;
using M = ProcedureMachine;

PunctureMode mode_for(Place p) {
  return p == Place::puncture_aligning || p == Place::inserting_teleop ? PunctureMode::teleop : PunctureMode::autonomous;
}

struct Injection {
  Interlock interlock;
  bool demand_side;
  void (*inject)(ProcedureEnv&);
  void (*clear)(ProcedureEnv&);
};

const Injection kInjections[] = {
    {Interlock::estop_chain, false,
     [](ProcedureEnv& e) { e.node.sample().estop_ok = false, e.node.sample().power_feedback = false; },
     [](ProcedureEnv& e) { e.node.sample().estop_ok = true, e.node.sample().power_feedback = true; }},
    {Interlock::enable_pedal, false, [](ProcedureEnv& e) { e.node.sample().pedal_enable = false; },
     [](ProcedureEnv& e) { e.node.sample().pedal_enable = true; }},
    // The node clears FAULT_LATCHED only on the host's FAULT_ACK (checked in run_cell).
    {Interlock::safety_node_fault, false, [](ProcedureEnv& e) { e.node.sample().fault_latched = true; },
     [](ProcedureEnv& e) { e.node.sample().fault_latched = !e.node.command().fault_ack; }},
    {Interlock::heartbeat_haptic, false, [](ProcedureEnv& e) { e.freeze_haptic = true; },
     [](ProcedureEnv& e) { e.freeze_haptic = false; }},
    {Interlock::heartbeat_arm, false, [](ProcedureEnv& e) { e.freeze_arm = true; },
     [](ProcedureEnv& e) { e.freeze_arm = false; }},
    {Interlock::heartbeat_can_node, false, [](ProcedureEnv& e) { e.freeze_node = true; },
     [](ProcedureEnv& e) { e.freeze_node = false; }},
    // The arm runs away from its command and keeps creeping (below the speed limit): the
    // divergence persists until it is at rest again, back where it was commanded.
    {Interlock::joint_divergence, false,
     [](ProcedureEnv& e) {
       e.arm.follow_setpoints(false);
       e.arm.sample().measured_js[0] += kin::deg_to_rad(3.0);
       e.arm.sample().measured_jv[0] = 0.1;
     },
     [](ProcedureEnv& e) {
       e.arm.sample().measured_js[0] -= kin::deg_to_rad(3.0);
       e.arm.sample().measured_jv[0] = 0.0;
       e.arm.follow_setpoints(true);
     }},
    {Interlock::joint_limit_margin, true,
     [](ProcedureEnv& e) {
       kin::Joints q = e.arm.sample().measured_js;
       q[0] = e.joint_limits.upper[0] - kin::deg_to_rad(0.5);
       e.motion.q_override = q;
     },
     [](ProcedureEnv& e) { e.motion.q_override.reset(); }},
    {Interlock::joint_speed, false, [](ProcedureEnv& e) { e.arm.follow_setpoints(false), e.arm.sample().measured_jv[2] = 1.0; },
     [](ProcedureEnv& e) { e.arm.sample().measured_jv[2] = 0.0, e.arm.follow_setpoints(true); }},
    {Interlock::rcm_deviation, false, [](ProcedureEnv& e) { e.arm.sample().measured_js[0] += kin::deg_to_rad(1.0); },
     [](ProcedureEnv& e) { e.arm.sample().measured_js[0] -= kin::deg_to_rad(1.0); }},
    {Interlock::forbidden_region, true,
     [](ProcedureEnv& e) { e.motion.tip_override = kin::Vec3(0.055, 0.0, 0.1); },  // robot column
     [](ProcedureEnv& e) { e.motion.tip_override.reset(); }},
    {Interlock::workspace_box, true, [](ProcedureEnv& e) { e.motion.tip_override = kin::Vec3(0.2, 0.0, 0.47); },
     [](ProcedureEnv& e) { e.motion.tip_override.reset(); }},
    {Interlock::force_clamp, true, [](ProcedureEnv& e) { e.motion.force = kin::Vec3(0.0, 4.0, 0.0); },
     [](ProcedureEnv& e) { e.motion.force = kin::Vec3(0.4, 0.0, 0.0); }},
    {Interlock::ik_failure, true, [](ProcedureEnv& e) { e.motion.fail_ik = true; },
     [](ProcedureEnv& e) { e.motion.fail_ik = false; }},
    {Interlock::tick_overrun, false, [](ProcedureEnv& e) { e.tick_duration = 1.2e-3; },
     [](ProcedureEnv& e) { e.tick_duration = 100e-6; }},
    {Interlock::non_finite, false, [](ProcedureEnv& e) { e.haptic.sample().measured_cp.x() = NAN; },
     [](ProcedureEnv& e) { e.haptic.sample().measured_cp.x() = 0.0; }},
};

/// Ticks after the injection at which the trip is due: the next one, or for a heartbeat the
/// first tick past its limit (the frozen stamp is one period old at the first tick).
int due_tick(const ProcedureEnv& e, Interlock i) {
  const auto past = [&](double limit) { return static_cast<int>(limit / 1e-3 + 1e-9) + 1; };
  switch (i) {
    case Interlock::heartbeat_haptic: return past(e.limits.haptic_max_age);
    case Interlock::heartbeat_arm: return past(e.limits.arm_max_age);
    case Interlock::heartbeat_can_node: return past(e.limits.can_node_max_age);
    default: return 1;
  }
}

State fault_state(Reaction r) {
  return r == Reaction::estop             ? State(&M::estop)
         : r == Reaction::controlled_stop ? State(&M::controlled_stop)
                                          : State(&M::safe_hold);
}

Reaction reaction_of(const ProcedureEnv& e, Interlock i) { return e.limits.reaction[static_cast<int>(i)]; }

/// Nothing moves: no servo setpoint in the last command, zero force, stop for cat. 0/1.
void expect_no_motion(const ProcedureEnv& e, Reaction r, const std::string& where) {
  ASSERT_GT(e.arm.writes(), 0);
  EXPECT_NE(e.arm.command().mode, hal::ArmMode::servo_jp) << where;
  if (r != Reaction::safe_hold) {
    EXPECT_EQ(e.arm.command().mode, hal::ArmMode::stop) << where;
  }
  EXPECT_TRUE(e.haptic.command().servo_cf.isZero()) << where;
  if (r == Reaction::estop) {
    EXPECT_FALSE(e.node.command().enable_request) << where;
  }
}

/// After a Fault, motion re-engages only on a fresh pedal press.
void fresh_press(ProcedureEnv& e) {
  e.node.sample().pedal_enable = false;
  e.tick();
  e.node.sample().pedal_enable = true;
  e.tick();
}

/// One cell of the matrix; returns the reaction the machine landed in.
Reaction run_cell(Place place, const Injection& inj, const std::string& where) {
  ProcedureEnv env(mode_for(place));
  if (!env.walk_to(place)) return Reaction::none;
  const Reaction before = env.runner.machine().fault_reaction();
  const std::uint32_t trips_before = env.runner.status().trips;
  EXPECT_EQ(env.runner.status().latched, 0u) << where << ": latched before the injection";

  // GIVEN the cause WHEN ticks run THEN the trip comes exactly when due.
  inj.inject(env);
  const int due = due_tick(env, inj.interlock);
  TickReport r;
  for (int k = 1; k <= due; ++k) {
    r = env.tick();
    if (k < due) {
      EXPECT_EQ(r.tripped & bit(inj.interlock), 0u) << where << ": tripped early, tick " << k;
    }
  }
  EXPECT_NE(r.tripped & bit(inj.interlock), 0u) << where << ": no trip in the tick it was due";
  const std::int64_t trip_time = env.now_ns;

  // THEN the designed safe state: the most severe of what tripped and where it already was.
  Reaction expect = safety::worst_reaction(r.tripped, env.limits);
  if (safety::more_severe(before, expect)) expect = before;
  EXPECT_TRUE(env.in(fault_state(expect))) << where << ": in " << env.runner.status().path.data() << ", expected "
                                           << safety::name(expect);
  EXPECT_FALSE(safety::more_severe(reaction_of(env, inj.interlock), expect)) << where;
  EXPECT_FALSE(r.setpoint_sent) << where;
  EXPECT_FALSE(r.force_sent) << where;
  expect_no_motion(env, expect, where + " (trip tick)");

  // THEN recorded
  const safety::InterlockLatch& latch = env.runner.machine().latch();
  EXPECT_NE(latch.latched() & bit(inj.interlock), 0u) << where;
  EXPECT_EQ(latch.tripped_at(inj.interlock), trip_time) << where;
  EXPECT_GT(env.runner.status().trips, trips_before) << where;

  // While the cause persists nothing moves, and (measured side) reset is refused.
  for (int k = 0; k < 5; ++k) {
    env.tick();
    expect_no_motion(env, expect, where + " (after the trip)");
  }
  if (!inj.demand_side) {
    const CommandResult refused = env.runner.reset();
    EXPECT_FALSE(refused.accepted) << where << ": reset accepted while the cause persists";
    EXPECT_NE(std::string(refused.message()).find("reset refused, the cause persists"), std::string::npos)
        << where << ": " << refused.message();
    EXPECT_TRUE(env.in(&M::fault)) << where;
    env.tick();
    EXPECT_TRUE(env.node.command().fault_ack) << where << ": a reset request acknowledges the node";
    inj.clear(env);
    env.tick();
    const CommandResult ok = env.runner.reset();
    EXPECT_TRUE(ok.accepted) << where << ": reset refused after the cause cleared: " << ok.message();
    EXPECT_FALSE(env.in(&M::fault)) << where;
    for (int k = 0; k < 5; ++k) EXPECT_EQ(env.tick().tripped, 0u) << where << ": trips after reset";
    return expect;
  }

  // Demand side: the reset is accepted; resuming with the cause trips again, without it runs.
  const CommandResult ok = env.runner.reset();
  EXPECT_TRUE(ok.accepted) << where << ": " << ok.message();
  EXPECT_TRUE(env.in(&M::paused)) << where << ": in " << env.runner.status().path.data();
  fresh_press(env);
  EXPECT_TRUE(env.runner.resume().accepted) << where;
  const int again = env.tick_until([&] { return env.in(&M::fault); }, 20);
  EXPECT_GT(again, 0) << where << ": resuming with the cause did not trip again";
  EXPECT_NE(env.runner.machine().latch().latched() & bit(inj.interlock), 0u) << where;
  inj.clear(env);
  env.tick();
  EXPECT_TRUE(env.runner.reset().accepted) << where;
  fresh_press(env);
  EXPECT_TRUE(env.runner.resume().accepted) << where;
  bool moved = false;
  for (int k = 0; k < 50; ++k) {
    const TickReport t = env.tick();
    EXPECT_EQ(t.tripped, 0u) << where << ": trips after the cause cleared";
    moved |= t.setpoint_sent || t.force_sent;
  }
  EXPECT_TRUE(moved) << where << ": the procedure did not go on after the cause cleared";
  return expect;
}

char mark(Reaction r) {
  return r == Reaction::estop ? 'E' : r == Reaction::controlled_stop ? 'C' : r == Reaction::safe_hold ? 'S' : '?';
}

TEST(InterlockMatrix, EveryInterlockInEveryStateWhereItIsArmed) {
  constexpr int kPlaces = static_cast<int>(std::size(kAllPlaces));
  std::array<std::array<char, safety::kInterlockCount>, kPlaces> table{};
  int cells = 0;
  int interlocks_covered = 0;
  std::array<bool, safety::kInterlockCount> covered{};
  for (int p = 0; p < kPlaces; ++p) {
    const Place place = kAllPlaces[p];
    ProcedureEnv probe(mode_for(place));
    ASSERT_TRUE(probe.walk_to(place)) << to_string(place);
    const safety::InterlockMask armed = probe.runner.machine().armed();
    for (const Injection& inj : kInjections) {
      const int i = static_cast<int>(inj.interlock);
      table[p][i] = '.';
      if (!(armed & bit(inj.interlock))) continue;
      const std::string where = std::string(safety::name(inj.interlock)) + " in " + to_string(place);
      table[p][i] = mark(run_cell(place, inj, where));
      ++cells;
      covered[i] = true;
      if (HasFatalFailure()) return;
    }
  }
  for (bool c : covered) interlocks_covered += c;
  // The matrix, for the log: reaction landed in (S safe hold, C controlled stop, E e-stop).
  std::printf("interlock matrix: %d cells, %d interlocks x %d states\n", cells, interlocks_covered, kPlaces);
  std::printf("%-28s", "");
  for (int i = 0; i < safety::kInterlockCount; ++i) std::printf(" %2d", i + 1);
  std::printf("\n");
  for (int p = 0; p < kPlaces; ++p) {
    std::printf("%-28s", to_string(kAllPlaces[p]));
    for (int i = 0; i < safety::kInterlockCount; ++i) std::printf("  %c", table[p][i]);
    std::printf("\n");
  }
  for (int i = 0; i < safety::kInterlockCount; ++i) {
    std::printf("  %2d %.*s\n", i + 1, static_cast<int>(safety::name(Interlock(i)).size()), safety::name(Interlock(i)).data());
  }
  RecordProperty("cells", cells);
  EXPECT_EQ(interlocks_covered, safety::kInterlockCount) << "an interlock is armed nowhere";
}

TEST(InterlockMatrix, EstopAlwaysWins) {
  for (Place place : kAllPlaces) {
    ProcedureEnv env(mode_for(place));
    ASSERT_TRUE(env.walk_to(place));
    // GIVEN milder causes at the same time WHEN the chain opens THEN EStop, in that tick.
    env.node.sample().pedal_enable = false;
    env.motion.fail_ik = true;
    env.arm.follow_setpoints(false);
    env.arm.sample().measured_jv[1] = 1.0;
    env.node.sample().estop_ok = false;
    const TickReport r = env.tick();
    EXPECT_NE(r.tripped & bit(Interlock::estop_chain), 0u) << to_string(place);
    EXPECT_TRUE(env.in(&M::estop)) << to_string(place) << ": in " << env.runner.status().path.data();
    expect_no_motion(env, Reaction::estop, to_string(place));
    // Later milder trips never lower it.
    env.tick_duration = 2e-3;
    env.tick();
    EXPECT_TRUE(env.in(&M::estop)) << to_string(place);
  }
}

TEST(InterlockMatrix, SimultaneousTripsTakeTheMostSevereReaction) {
  // GIVEN teleop WHEN the pedal (safe hold) and a joint speed (controlled stop) trip together
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::teleop));
  env.node.sample().pedal_enable = false;
  env.arm.follow_setpoints(false);
  env.arm.sample().measured_jv[3] = 2.0;
  const TickReport r = env.tick();
  EXPECT_EQ(r.tripped, bit(Interlock::enable_pedal) | bit(Interlock::joint_speed));
  EXPECT_TRUE(env.in(&M::controlled_stop)) << env.runner.status().path.data();

  // GIVEN SafeHold WHEN a controlled-stop cause trips THEN it escalates; a milder one does not.
  ProcedureEnv hold;
  ASSERT_TRUE(hold.walk_to(Place::safe_hold));
  hold.tick_duration = 2e-3;
  hold.tick();
  EXPECT_TRUE(hold.in(&M::controlled_stop));
  ProcedureEnv stop;
  ASSERT_TRUE(stop.walk_to(Place::estop));
  stop.freeze_haptic = true;  // heartbeat_haptic is a safe hold
  for (int k = 0; k < 15; ++k) stop.tick();
  EXPECT_TRUE(stop.in(&M::estop));
  EXPECT_NE(stop.runner.machine().latch().latched() & bit(Interlock::heartbeat_haptic), 0u)
      << "a milder trip in Fault is still recorded";
}

TEST(InterlockMatrix, LosingEachDevicesHeartbeatInEachPhase) {
  struct Device {
    const char* name;
    bool ProcedureEnv::*freeze;
    Interlock interlock;
    Reaction expect;
  };
  const Device devices[] = {
      {"haptic", &ProcedureEnv::freeze_haptic, Interlock::heartbeat_haptic, Reaction::safe_hold},
      {"arm", &ProcedureEnv::freeze_arm, Interlock::heartbeat_arm, Reaction::controlled_stop},
      {"safety node", &ProcedureEnv::freeze_node, Interlock::heartbeat_can_node, Reaction::controlled_stop},
  };
  const Place phases[] = {Place::standby,     Place::approach, Place::await_incision,      Place::puncture_aligning,
                          Place::inserting,   Place::at_calyx, Place::navigation_aligning, Place::teleop,
                          Place::withdrawing, Place::complete, Place::paused_inside};
  int cases = 0;
  for (const Device& d : devices) {
    for (Place place : phases) {
      ProcedureEnv env(mode_for(place));
      ASSERT_TRUE(env.walk_to(place));
      env.*d.freeze = true;
      const int due = due_tick(env, d.interlock);
      int tripped_at = -1;
      for (int k = 1; k <= due + 5 && tripped_at < 0; ++k) {
        if (env.tick().tripped & bit(d.interlock)) tripped_at = k;
      }
      EXPECT_EQ(tripped_at, due) << d.name << " in " << to_string(place);
      EXPECT_TRUE(env.in(fault_state(d.expect)))
          << d.name << " in " << to_string(place) << ": in " << env.runner.status().path.data();
      expect_no_motion(env, d.expect, std::string(d.name) + " in " + to_string(place));
      ++cases;
    }
  }
  EXPECT_EQ(cases, 33);
}

}  // namespace
}  // namespace pcnl::fsm
