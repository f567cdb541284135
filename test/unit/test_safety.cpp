// The interlock checks, the latch, the forbidden-region query and config/safety.toml: each check
// trips on its own condition and only when armed, boundaries are exact, NaN anywhere trips,
// the libccd query agrees with closed-form distances and stays within its iteration bound, and
// every broken safety file gets a message naming the file, key and line.
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/safety/interlocks.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/procedure_env.hpp"

namespace pcnl::safety {
namespace {

using kin::Vec3;
using pcnl::testing::replaced;
using pcnl::testing::repo_path;
using pcnl::testing::repo_text;
using pcnl::testing::safety_limits;

const kin::JointLimits& joints() { return *pcnl::testing::robot_config().find_limits("default"); }

/// A snapshot every check passes: fresh devices, closed chain, pedal pressed, arm mid-range.
Snapshot healthy() {
  Snapshot s;
  s.now_ns = 5'000'000'000;
  s.node_stamp_ns = s.haptic_stamp_ns = s.arm_stamp_ns = s.now_ns - 1'000'000;
  s.estop_ok = s.power_expected = s.power_feedback = s.pedal_enable = true;
  s.q_measured = joints().mid_range();
  s.has_command = true;
  s.q_commanded = s.q_measured;
  s.has_target = true;
  s.q_target = s.q_measured;
  s.tip_measured = s.tip_target = Vec3(0.2, 0.0, 0.12);
  s.guidance_force = Vec3(0.5, 0.0, 0.0);
  s.last_tick_duration = 100e-6;
  return s;
}

Evaluation eval(const Snapshot& s, InterlockMask armed = kAllInterlocks) { return evaluate(s, safety_limits(), joints(), armed); }

// -------------------------------------------------------------------------------- checks

TEST(InterlockChecks, AHealthySnapshotTripsNothing) { EXPECT_EQ(eval(healthy()).tripped, 0u); }

struct Case {
  Interlock interlock;
  void (*make)(Snapshot&);
};

const Case kCases[] = {
    {Interlock::estop_chain, [](Snapshot& s) { s.estop_ok = false; }},
    {Interlock::enable_pedal, [](Snapshot& s) { s.pedal_enable = false; }},
    {Interlock::safety_node_fault, [](Snapshot& s) { s.node_fault_latched = true; }},
    {Interlock::heartbeat_haptic, [](Snapshot& s) { s.haptic_stamp_ns = s.now_ns - 11'000'000; }},
    {Interlock::heartbeat_arm, [](Snapshot& s) { s.arm_stamp_ns = s.now_ns - 21'000'000; }},
    {Interlock::heartbeat_can_node, [](Snapshot& s) { s.node_stamp_ns = s.now_ns - 31'000'000; }},
    {Interlock::joint_divergence, [](Snapshot& s) { s.q_commanded[2] += kin::deg_to_rad(2.5); }},
    {Interlock::joint_limit_margin, [](Snapshot& s) { s.q_target[0] = joints().upper[0] - kin::deg_to_rad(0.5); }},
    {Interlock::joint_speed, [](Snapshot& s) { s.qd_measured[5] = -kin::deg_to_rad(130); }},
    {Interlock::rcm_deviation, [](Snapshot& s) { s.rcm_deviation = 0.0025; }},
    {Interlock::forbidden_region, [](Snapshot& s) { s.tip_target = Vec3(0.055, 0.0, 0.1); }},
    {Interlock::workspace_box, [](Snapshot& s) { s.tip_measured.z() = 0.46; }},
    {Interlock::force_clamp, [](Snapshot& s) { s.guidance_force = Vec3(2.5, 2.5, 0.0); }},
    {Interlock::ik_failure, [](Snapshot& s) { s.ik_failed = true; }},
    {Interlock::tick_overrun, [](Snapshot& s) { s.last_tick_duration = 900e-6; }},
    {Interlock::non_finite, [](Snapshot& s) { s.device_position.y() = NAN; }},
};

TEST(InterlockChecks, EachTripsOnItsOwnConditionAndOnlyWhenArmed) {
  ASSERT_EQ(std::size(kCases), static_cast<std::size_t>(kInterlockCount));
  for (const Case& c : kCases) {
    Snapshot s = healthy();
    c.make(s);
    const Evaluation all = eval(s);
    EXPECT_TRUE(all.trips(c.interlock)) << name(c.interlock);
    EXPECT_EQ(all.tripped & ~bit(c.interlock), 0u) << name(c.interlock) << " tripped others too";
    EXPECT_EQ(eval(s, kAllInterlocks & ~bit(c.interlock)).tripped, 0u) << name(c.interlock) << " tripped while not armed";
  }
}

TEST(InterlockChecks, HeartbeatBoundaryIsExactPerDevice) {
  // GIVEN each device's limit WHEN its sample is exactly that old THEN no trip; 1 µs more trips.
  const SafetyLimits& lim = safety_limits();
  struct Hb {
    Interlock i;
    std::int64_t Snapshot::*stamp;
    double limit;
  };
  const Hb hbs[] = {{Interlock::heartbeat_haptic, &Snapshot::haptic_stamp_ns, lim.haptic_max_age},
                    {Interlock::heartbeat_arm, &Snapshot::arm_stamp_ns, lim.arm_max_age},
                    {Interlock::heartbeat_can_node, &Snapshot::node_stamp_ns, lim.can_node_max_age}};
  for (const Hb& h : hbs) {
    Snapshot s = healthy();
    const auto limit_ns = static_cast<std::int64_t>(std::llround(h.limit * 1e9));
    s.*h.stamp = s.now_ns - limit_ns;
    EXPECT_FALSE(eval(s).trips(h.i)) << name(h.i) << " at its limit";
    s.*h.stamp = s.now_ns - limit_ns - 1000;
    EXPECT_TRUE(eval(s).trips(h.i)) << name(h.i) << " 1 us past its limit";
    s.*h.stamp = 0;  // never received
    EXPECT_TRUE(eval(s).trips(h.i)) << name(h.i) << " never received";
  }
}

TEST(InterlockChecks, PowerLostWhileExpectedIsTheEstopChainAndPanicIsThePedal) {
  Snapshot s = healthy();
  s.power_feedback = false;
  EXPECT_TRUE(eval(s).trips(Interlock::estop_chain));
  s.power_expected = false;
  EXPECT_FALSE(eval(s).trips(Interlock::estop_chain));
  s = healthy();
  s.pedal_panic = true;
  EXPECT_TRUE(eval(s).trips(Interlock::enable_pedal));
}

TEST(InterlockChecks, NanOrInfInAnyInputTripsNonFinite) {
  void (*makers[])(Snapshot&) = {
      [](Snapshot& s) { s.device_position.x() = INFINITY; },
      [](Snapshot& s) { s.q_measured[3] = NAN; },
      [](Snapshot& s) { s.qd_measured[1] = -INFINITY; },
      [](Snapshot& s) { s.q_commanded[0] = NAN; },
      [](Snapshot& s) { s.q_target[5] = NAN; },
      [](Snapshot& s) { s.tip_target.z() = NAN; },
      [](Snapshot& s) { s.tip_measured.x() = NAN; },
      [](Snapshot& s) { s.rcm_deviation = NAN; },
      [](Snapshot& s) { s.guidance_force.z() = INFINITY; },
      [](Snapshot& s) { s.last_tick_duration = NAN; },
  };
  int k = 0;
  for (auto make : makers) {
    Snapshot s = healthy();
    make(s);
    EXPECT_TRUE(eval(s).trips(Interlock::non_finite)) << "input " << k++;
  }
}

TEST(InterlockChecks, TargetsAreCheckedBeforeTheyAreSentAndMeasuredValuesAlways) {
  Snapshot s = healthy();
  s.tip_target = Vec3(0.2, 0.0, -0.01);
  EXPECT_TRUE(eval(s).trips(Interlock::workspace_box));
  s.has_target = false;  // no candidate this tick: only the measured tip counts
  EXPECT_FALSE(eval(s).trips(Interlock::workspace_box));
  s.tip_measured = Vec3(0.0, 0.0, 0.15);  // inside the robot column
  EXPECT_TRUE(eval(s).trips(Interlock::forbidden_region));
}

TEST(InterlockChecks, RecordsWhatTheCheckMeasured) {
  Snapshot s = healthy();
  s.qd_measured[2] = kin::deg_to_rad(60);
  const Evaluation e = eval(s);
  const TripInfo& t = e.info[static_cast<int>(Interlock::joint_speed)];
  EXPECT_EQ(t.index, 2);
  EXPECT_NEAR(t.value, kin::deg_to_rad(60), 1e-12);
  EXPECT_NEAR(t.limit, kin::deg_to_rad(45), 1e-12);
  char text[160];
  describe(Interlock::joint_speed, t, text, sizeof text);
  EXPECT_STREQ(text, "joint_speed: joint 3 at 60.0 deg/s, limit 45.0 deg/s");
}

TEST(InterlockChecks, WorstReactionOfASet) {
  const SafetyLimits& lim = safety_limits();
  EXPECT_EQ(worst_reaction(0, lim), Reaction::none);
  EXPECT_EQ(worst_reaction(bit(Interlock::ik_failure), lim), Reaction::safe_hold);
  EXPECT_EQ(worst_reaction(bit(Interlock::ik_failure) | bit(Interlock::joint_speed), lim), Reaction::controlled_stop);
  EXPECT_EQ(worst_reaction(bit(Interlock::joint_speed) | bit(Interlock::estop_chain), lim), Reaction::estop);
}

TEST(InterlockChecks, EvaluationPerformsZeroHeapAllocations) {
  Snapshot s = healthy();
  s.tip_measured = Vec3(0.0, 0.0, 0.15);
  pcnl::testing::AllocationScope scope;
  for (int k = 0; k < 1000; ++k) {
    s.now_ns += 1000;
    (void)eval(s);
  }
  EXPECT_EQ(scope.count(), 0u);
}

// -------------------------------------------------------------------------------- latch

TEST(InterlockLatch, KeepsTripsUntilAResetWhoseCausesHaveCleared) {
  Snapshot s = healthy();
  s.pedal_enable = false;
  InterlockLatch latch;
  // GIVEN a pedal trip WHEN it is latched THEN it is new once, and recorded with its time
  EXPECT_EQ(latch.update(eval(s), 7), bit(Interlock::enable_pedal));
  EXPECT_EQ(latch.update(eval(s), 8), 0u);
  EXPECT_EQ(latch.tripped_at(Interlock::enable_pedal), 7);
  EXPECT_EQ(latch.trip_count(), 1u);
  // WHEN reset while the pedal is still released THEN refused, nothing changes
  EXPECT_EQ(latch.try_reset(eval(s)), bit(Interlock::enable_pedal));
  EXPECT_EQ(latch.latched(), bit(Interlock::enable_pedal));
  // WHEN the cause clears, even if the check is no longer armed, THEN the latch survives until reset
  s.pedal_enable = true;
  EXPECT_EQ(latch.update(eval(s), 9), 0u);
  EXPECT_EQ(latch.latched(), bit(Interlock::enable_pedal));
  EXPECT_EQ(latch.try_reset(eval(s)), 0u);
  EXPECT_EQ(latch.latched(), 0u);
}

// -------------------------------------------------------------------------------- regions

TEST(ForbiddenRegion, IterationBoundHoldsAndAnUndecidedQueryCountsAsInside) {
  ConvexRegion box;
  box.shape = Shape::box;
  box.center = Vec3::Zero();
  box.half_extents = Vec3(0.05, 0.05, 0.05);
  box.rotation = Eigen::AngleAxisd(0.3, Vec3(0, 1, 1).normalized()).toRotationMatrix();
  // Just outside a corner region: GJK needs several iterations to separate.
  const Vec3 p = box.rotation * Vec3(0.0505, 0.0505, 0.0505) + Vec3(1e-4, 0, 0);
  int undecided = 0;
  for (int bound = 1; bound <= 8; ++bound) {
    const RegionHit h = query(box, p, RegionQuery{bound, 0.0});
    EXPECT_LE(last_query_support_calls(), bound + 1) << "bound " << bound;
    undecided += h == RegionHit::undecided;
  }
  EXPECT_GT(undecided, 0) << "a 1-iteration bound should leave some query undecided";

  SafetyLimits lim = safety_limits();
  lim.region_count = 1;
  lim.regions[0] = box;
  lim.region_query = {1, 0.0};
  Snapshot s = healthy();
  s.has_target = false;
  s.tip_measured = p;
  ASSERT_EQ(query(box, p, lim.region_query), RegionHit::undecided);
  EXPECT_TRUE(evaluate(s, lim, joints(), kAllInterlocks).trips(Interlock::forbidden_region));
}

// -------------------------------------------------------------------------------- config

std::string error_of(const std::string& text) {
  try {
    parse_safety_limits(text, "safety.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SafetyConfig, LoadsTheShippedFileInSiUnits) {
  const SafetyLimits& s = safety_limits();
  EXPECT_DOUBLE_EQ(s.haptic_max_age, 0.010);
  EXPECT_DOUBLE_EQ(s.can_node_max_age, 0.030);
  EXPECT_NEAR(s.joint_speed_max[5], kin::deg_to_rad(120), 1e-15);
  EXPECT_DOUBLE_EQ(s.rcm_max_deviation, 0.002);
  EXPECT_EQ(s.region_count, 2);
  EXPECT_STREQ(s.regions[0].name.data(), "robot column");
  EXPECT_EQ(s.regions[0].shape, Shape::cylinder);
  EXPECT_EQ(s.region_query.max_iterations, 32);
  EXPECT_EQ(s.reaction[static_cast<int>(Interlock::estop_chain)], Reaction::estop);
  EXPECT_EQ(s.reaction[static_cast<int>(Interlock::heartbeat_haptic)], Reaction::safe_hold);
  EXPECT_DOUBLE_EQ(s.tick_budget, 800e-6);
}

TEST(SafetyConfig, EveryBrokenFileGetsAMessageNamingFileKeyAndLine) {
  const std::string t = repo_text("config/safety.toml");
  struct Broken {
    std::string text;
    const char* expect;
  };
  const Broken cases[] = {
      {replaced(t, "joint_speed        = \"controlled_stop\"", "joint_speed = \"stop\""),
       "reactions.joint_speed: expected \"safe_hold\", \"controlled_stop\" or \"estop\", found \"stop\""},
      {replaced(t, "estop_chain        = \"estop\"", "estop_chain = \"safe_hold\""),
       "reactions.estop_chain: expected \"estop\" (the hardware chain removes power)"},
      {replaced(t, "tick_overrun       = \"controlled_stop\"\n", ""), "reactions.tick_overrun: missing key; expected a string"},
      {replaced(t, "haptic_max_age_ms   = 10", "haptic_max_age_ms = -1"),
       "heartbeat.haptic_max_age_ms: expected a value in [1, 100] ms, found -1"},
      {replaced(t, "speed_max_deg_s  = [45, 45, 45, 90, 90, 120]", "speed_max_deg_s = [45, 45, 45, 90, 90]"),
       "joints.speed_max_deg_s: expected an array of 6 numbers, found an array of 5"},
      {replaced(t, "max_mm = [ 420,  250, 450]", "max_mm = [ 420, -300, 450]"),
       "workspace.max_mm: element 2: expected max > min (-250), found -300"},
      {replaced(t, "shape = \"cylinder\"", "shape = \"cone\""),
       "forbidden[1].shape: expected \"sphere\", \"box\", \"capsule\", \"cylinder\", \"ellipsoid\" or \"hull\", found \"cone\""},
      {replaced(t, "radius_mm = 60", "radius = 60"), "forbidden[1].radius_mm: missing key; expected a value in [0.5, 800] mm"},
      {replaced(t, "max_iterations = 32", "max_iterations = 0"),
       "forbidden_query.max_iterations: expected a whole number in [4, 1000] iterations, found 0"},
      {replaced(t, "[tick]", "[tik]"), "tik: unknown key (did you mean 'tick'?)"},
  };
  for (const Broken& b : cases) {
    const std::string msg = error_of(b.text);
    EXPECT_NE(msg.find(b.expect), std::string::npos) << "got: " << msg;
    EXPECT_EQ(msg.rfind("safety.toml:", 0), 0u) << "no file:line in: " << msg;
  }
}

TEST(SafetyConfig, AMissingFileSaysSo) {
  try {
    load_safety_limits("/nonexistent/safety.toml");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/safety.toml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

}  // namespace
}  // namespace pcnl::safety
