// The emulated Meca500 in virtual time, exchange by exchange as the spec's transcripts show
// them: the connect sequence, activation and homing, a move to a checkpoint with end of block,
// SyncCmdQueue before a get, velocity streaming and its timeout, the joint limits, errors and
// their reset, pause on a dropped client, the monitoring stream and its clock, the check
// values of the flange pose, the injected faults, and every command of the table against every
// kind of malformed argument.
#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/meca500/codec.hpp"
#include "src/meca500/robot_model.hpp"

namespace pcnl::meca500 {
namespace {

bool is_monitoring(const std::string& f) {
  for (const char* c : {"[2026]", "[2027]", "[2200]", "[2201]", "[2210]", "[2230]"}) {
    if (f.rfind(c, 0) == 0) return true;
  }
  return false;
}

struct Session {
  RobotModel robot;
  std::int64_t t = 1'000'000;
  std::string out;
  explicit Session(RobotConfig cfg = {}) : robot(std::move(cfg)) { robot.connect(t, out); }
  /// Everything sent since the last call, frame by frame (monitoring left out unless asked).
  std::vector<std::string> take(bool with_monitoring = false) {
    std::vector<std::string> f;
    std::size_t a = 0;
    for (std::size_t b; (b = out.find('\0', a)) != std::string::npos; a = b + 1) {
      std::string frame = out.substr(a, b - a);
      if (with_monitoring || !is_monitoring(frame)) f.push_back(frame);
    }
    out.clear();
    return f;
  }
  void send(const std::string& c) { robot.command(c, t, out); }
  void run(double seconds) {
    const std::int64_t end = t + static_cast<std::int64_t>(seconds * 1e6);
    while (t < end) robot.advance(t += 1000, out);
  }
  void ready() {
    for (const char* c : {"", "GetRobotSerial", "GetFwVersionFull", "GetRealTimeMonitoring", "GetMonitoringInterval",
                          "SetRtc(1797179433)", "SetCtrlPortMonitoring(1)", "ActivateRobot", "Home"}) {
      send(c);
    }
    run(0.6);
    take();
  }
};

using Frames = std::vector<std::string>;

TEST(Meca500Model, AnswersTheConnectSequenceOfTheReferenceClient) {
  Session s;
  EXPECT_EQ(s.take(), Frames{"[3000][Connected to Meca500 R3 v9.1.0]"});
  s.send("");  // the lone NUL
  s.send("GetRobotSerial");
  s.send("GetFwVersionFull");
  s.send("GetRealTimeMonitoring");
  s.send("GetMonitoringInterval");
  s.send("SetRtc(1797179433)");
  EXPECT_EQ(s.take(), (Frames{"[2083][m500-emul]", "[2082][9.1.0.0-emulator]", "[2117][]", "[2116][0.016666]"}));
  s.send("SetCtrlPortMonitoring(1)");
  const Frames f = s.take(true);
  ASSERT_GE(f.size(), 3u);
  EXPECT_EQ(f[0], "[2096][Monitoring on control port enabled/disabled]");
  EXPECT_EQ(f[1], "[2007][0,0,0,0,0,1,1]");
  EXPECT_EQ(f.back().rfind("[2230][", 0), 0u) << "a monitoring cycle ends with 2230";
}

TEST(Meca500Model, ActivatesHomesAndReportsEveryStateChange) {
  Session s;
  s.send("SetCtrlPortMonitoring(1)");
  s.take();
  s.send("MoveJoints(1,2,3,4,5,6)");
  EXPECT_EQ(s.take(), Frames{"[1005][The robot is not activated.]"});
  s.send("ActivateRobot");
  EXPECT_EQ(s.take(), (Frames{"[2000][Motors activated.]", "[2007][1,0,0,0,0,1,1]"}));
  s.send("MoveJoints(1,2,3,4,5,6)");
  EXPECT_EQ(s.take(), Frames{"[1006][The robot is not homed.]"});
  s.send("Home");
  s.run(0.6);
  const Frames f = s.take();
  ASSERT_FALSE(f.empty());
  EXPECT_NE(std::find(f.begin(), f.end(), "[2002][Homing done.]"), f.end());
  EXPECT_EQ(f.back(), "[2007][1,1,0,0,0,1,1]");
  s.send("DeactivateRobot");
  EXPECT_EQ(s.take(), (Frames{"[2004][Motors deactivated.]", "[2007][0,0,0,0,0,1,1]"}));
}

TEST(Meca500Model, MovesToACheckpointThenEndOfBlock) {
  Session s;
  s.ready();
  s.send("SetJointVel(50)");
  s.send("MoveJoints(10,-20,30,0,15,0)");
  s.send("SetCheckpoint(8001)");
  s.run(1.0);
  Frames f = s.take();
  // the transcript of spec §6.3, with the flag changes in between
  const auto cp = std::find(f.begin(), f.end(), "[3030][8001]");
  ASSERT_NE(cp, f.end());
  ASSERT_NE(cp + 1, f.end());
  EXPECT_EQ(*(cp + 1), "[3012][End of block.]");
  EXPECT_EQ(f.back(), "[2007][1,1,0,0,0,1,1]");
  const Joints6 want{10, -20, 30, 0, 15, 0};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s.robot.joints()[i], want[i], 1e-9);
  // 20° at 50 % of 150 °/s takes at least 0.27 s: not instantaneous
  s.send("MoveJoints(30,-20,30,0,15,0)");
  s.run(0.1);
  EXPECT_GT(s.robot.joints()[0], 10.0);
  EXPECT_LT(s.robot.joints()[0], 30.0);
  s.run(1.0);
  EXPECT_NEAR(s.robot.joints()[0], 30.0, 1e-9);
}

TEST(Meca500Model, SyncCmdQueueIsAnsweredBeforeTheGet) {
  Session s;
  s.ready();
  s.send("-SyncCmdQueue(1)");
  s.send("-GetRtTargetJointPos");
  const Frames f = s.take(true);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0], "[2097][1]");
  EXPECT_EQ(f[1].rfind("[2200][", 0), 0u);
  double v[8];
  int code;
  std::string_view p;
  ASSERT_TRUE(parse_reply(f[1], code, p));
  EXPECT_EQ(parse_numbers(p, v, 8), 7) << "t and six joints";
}

TEST(Meca500Model, VelocityStreamingStopsByItselfWhenTheStreamStops) {
  Session s;
  s.ready();
  s.send("SetVelTimeout(0.05)");
  for (int k = 0; k < 100; ++k) {  // 0.5 s of 10 °/s on J1, a command every 5 ms
    s.send("MoveJointsVel(10,0,0,0,0,0)");
    s.run(0.005);
  }
  const double moved = s.robot.joints()[0];
  EXPECT_NEAR(moved, 5.0, 0.3);
  s.run(0.5);  // no more commands: the timeout stops it within about 50 ms
  EXPECT_NEAR(s.robot.joints()[0], moved, 0.6);
  EXPECT_EQ(s.robot.velocity()[0], 0.0);
  EXPECT_TRUE(s.robot.flags().eob);
  // beyond the maximum speed: clamped (R3 J1 150 °/s)
  for (int k = 0; k < 40; ++k) s.send("MoveJointsVel(1000,0,0,0,0,0)"), s.run(0.005);
  EXPECT_NEAR(s.robot.velocity()[0], 150.0, 1e-9);
}

TEST(Meca500Model, VelocityModeStopsShortOfTheLimitsPositionMovesBeyondThemAreErrors) {
  Session s;
  s.ready();
  for (int k = 0; k < 400; ++k) s.send("MoveJointsVel(0,150,0,0,0,0)"), s.run(0.005);  // J2 max +90°
  EXPECT_LT(s.robot.joints()[1], 90.0);
  EXPECT_GT(s.robot.joints()[1], 89.9);
  EXPECT_FALSE(s.robot.flags().error);
  s.run(0.2);
  s.take();
  s.send("MoveJoints(0,100,0,0,0,0)");
  const Frames f = s.take();
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0], "[1007][A joint angle is out of limits (joint 2).]");
  EXPECT_EQ(f[1], "[2007][1,1,0,1,1,1,1]");
}

TEST(Meca500Model, ErrorResetPausedResume) {
  Session s;
  s.ready();
  s.send("MoveJoints(1,2,3)");  // argument count
  Frames f = s.take();
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].rfind("[1003]", 0), 0u);
  EXPECT_EQ(f[1], "[2007][1,1,0,1,1,1,1]");
  s.send("MoveJoints(1,2,3,4,5,6)");
  EXPECT_EQ(s.take(), Frames{"[1011][The robot is already in error.]"});
  s.send("-GetStatusRobot");  // queries still work in error
  EXPECT_EQ(s.take(), Frames{"[2007][1,1,0,1,1,1,1]"});
  s.send("ResetError");
  EXPECT_EQ(s.take(), (Frames{"[2005][The error was reset.]", "[2007][1,1,0,0,1,1,1]"}));
  s.send("ResetError");
  EXPECT_EQ(s.take(), Frames{"[2006][There was no error to reset.]"});
  s.send("MoveJoints(5,0,0,0,0,0)");
  s.run(0.5);
  EXPECT_EQ(s.robot.joints()[0], 0.0) << "paused: queued, not moving";
  s.send("ResumeMotion");
  s.run(1.0);
  EXPECT_NEAR(s.robot.joints()[0], 5.0, 1e-9);
  s.take();
  s.send("Foo(1)");
  EXPECT_EQ(s.take(), Frames{"[1001][Empty command or command unrecognized. - Command: 'Foo(1)']"});
  EXPECT_FALSE(s.robot.flags().error) << "an unknown command does not put the robot in error";
}

TEST(Meca500Model, ClearMotionFlushesAndPauses) {
  Session s;
  s.ready();
  s.send("MoveJoints(60,0,0,0,0,0)");
  s.send("SetCheckpoint(5)");
  s.run(0.1);
  s.take();
  s.send("ClearMotion");
  const Frames f = s.take();
  EXPECT_EQ(f.front(), "[2044][The motion was cleared.]");
  EXPECT_EQ(f.back(), "[2007][1,1,0,0,1,1,1]");
  EXPECT_EQ(s.robot.queued(), 0);
  const double at = s.robot.joints()[0];
  s.run(0.5);
  EXPECT_EQ(s.robot.joints()[0], at);
  for (const std::string& x : s.take()) EXPECT_NE(x, "[3030][5]") << "a cleared checkpoint is never reached";
}

TEST(Meca500Model, ADroppedClientWhileMovingPausesMotion) {
  Session s;
  s.ready();
  s.send("MoveJoints(90,0,0,0,0,0)");
  s.run(0.1);
  s.robot.disconnect(s.t);
  s.run(0.5);
  const double at = s.robot.joints()[0];
  s.take();
  s.robot.connect(s.t, s.out);
  s.send("SetCtrlPortMonitoring(1)");
  Frames f = s.take();
  ASSERT_GE(f.size(), 3u);
  EXPECT_EQ(f[2], "[2007][1,1,0,0,1,0,1]") << "the next client sees pm = 1 (queue kept)";
  s.run(0.5);
  EXPECT_EQ(s.robot.joints()[0], at);
  s.send("ResumeMotion");
  s.run(3.0);
  EXPECT_NEAR(s.robot.joints()[0], 90.0, 1e-9);
}

TEST(Meca500Model, MonitoringStreamsCyclesWithAMonotonicMicrosecondClock) {
  RobotConfig cfg;
  cfg.monitoring_interval = 0.01;
  Session s(cfg);
  s.send("SetCtrlPortMonitoring(1)");
  s.take();
  s.run(0.1);
  std::vector<long long> stamps;
  int cycles = 0;
  for (const std::string& f : s.take(true)) {
    if (f.rfind("[2230][", 0) == 0) {
      ++cycles;
      stamps.push_back(std::stoll(f.substr(7)));
    }
    if (is_monitoring(f)) {
      EXPECT_EQ(f.find_first_of("eEn"), std::string::npos) << "no exponent, inf or nan: " << f;
    }
  }
  EXPECT_GE(cycles, 9);
  EXPECT_LE(cycles, 11);
  for (std::size_t i = 1; i < stamps.size(); ++i) EXPECT_NEAR(double(stamps[i] - stamps[i - 1]), 10000.0, 1000.0);
  s.robot.freeze_monitoring(true);
  s.run(0.1);
  for (const std::string& f : s.take(true)) EXPECT_NE(f.rfind("[2230][", 0), 0u) << "frozen";
}

TEST(Meca500Model, FlangePoseCheckValuesOfTheSpec) {
  struct Row {
    Joints6 q;
    double p[6];
  };
  const Row rows[] = {{{0, 0, 0, 0, 0, 0}, {190, 0, 308, 0, 90, 0}},
                      {{0, -60, 60, 0, 0, 0}, {73.087, 0, 240.5, 0, 90, 0}},
                      {{30, 20, -10, 40, 50, 60}, {163.009, 133.914, 230.177, -134.898, 12.343, -137.046}}};
  for (const Row& r : rows) {
    double p[6];
    flange_pose(r.q, p);
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(p[i], r.p[i], 2e-3) << i;
  }
  double p[6];
  flange_pose({0, 0, 0, 0, 90, 0}, p);
  EXPECT_NEAR(p[0], 120, 1e-9);
  EXPECT_NEAR(p[2], 238, 1e-9);
}

TEST(Meca500Model, InjectedFaults) {
  Session s;
  s.ready();
  s.robot.inject_error(s.t, s.out);
  Frames f = s.take();
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].rfind("[3005]", 0), 0u);
  EXPECT_EQ(f[1], "[2007][1,1,0,1,1,1,1]");
  s.send("ResetError");
  s.send("ResumeMotion");
  s.robot.stick_joint(2);
  s.send("MoveJoints(10,10,10,0,0,0)");
  s.run(1.0);
  EXPECT_NEAR(s.robot.joints()[0], 10, 1e-9);
  EXPECT_EQ(s.robot.joints()[2], 0.0) << "the stuck joint never moved";
}

TEST(Meca500Model, EveryCommandOfTheTableIsKnown) {
  // GIVEN the names of the command table (each once)
  const auto names = RobotModel::command_names();
  ASSERT_GE(names.size(), 70u);
  std::set<std::string_view> unique(names.begin(), names.end());
  EXPECT_EQ(unique.size(), names.size()) << "a name appears twice in the table";
  for (const char* n : {"activaterobot", "home", "movejoints", "movejointsvel", "getrtjointpos", "synccmdqueue", "movelin"}) {
    EXPECT_EQ(unique.count(n), 1u) << n;
  }
  for (const std::string_view n : names) {
    // WHEN a ready robot gets each, without arguments and with one
    for (const std::string args : {"", "(1)"}) {
      Session s;
      s.ready();
      s.send(std::string(n) + args);
      s.run(0.01);
      // THEN none is refused as unrecognized
      for (const std::string& f : s.take()) EXPECT_NE(f.rfind("[1001]", 0), 0u) << n << args << ": " << f;
    }
  }
}

TEST(Meca500Model, AnUnknownCommandIsRefusedAndChangesNothing) {
  // GIVEN a ready robot
  Session s;
  s.ready();
  const StatusFlags before = s.robot.flags();
  // WHEN it gets names outside the table (one looks like a Get query)
  s.send("Foo(1)");
  s.send("GetNothing");
  s.send("MoveJointsPlease(1,2,3,4,5,6)");
  // THEN each gets [1001] quoting the frame, and the state is as it was
  EXPECT_EQ(s.take(), (Frames{"[1001][Empty command or command unrecognized. - Command: 'Foo(1)']",
                              "[1001][Empty command or command unrecognized. - Command: 'GetNothing']",
                              "[1001][Empty command or command unrecognized. - Command: 'MoveJointsPlease(1,2,3,4,5,6)']"}));
  EXPECT_EQ(s.robot.flags(), before);
  EXPECT_EQ(s.robot.queued(), 0);
}

// ---------------------------------------------------------------- malformed arguments

/// `name(a1,...,an)` with n arguments, each `good` except `bad` at position `at` (-1: none).
std::string call(std::string_view name, int n, const std::string& good, int at = -1, const std::string& bad = "") {
  std::string s(name);
  s += '(';
  for (int i = 0; i < n; ++i) s += (i ? "," : "") + (i == at ? bad : good);
  return s + ')';
}

std::string number_text(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

/// A value the rule accepts: 1 when it can, else the lower bound.
std::string good_value(const ArgRule& r) { return number_text(r.lo <= 1 && 1 <= r.hi ? 1.0 : r.lo); }

struct Malformed {
  std::string frame, kind;
};

/// Every kind of malformed argument list for a command's rule: the wrong count either side,
/// and in the last position: empty, not a number, NaN, ±infinity, beyond double, out of range
/// either side, fractional where an integer is due.
std::vector<Malformed> malformed_calls(std::string_view name, const ArgRule& r) {
  const std::string good = good_value(r);
  std::vector<Malformed> m{{call(name, r.max + 1, good), "one argument too many"}};
  if (r.min > 0) m.push_back({call(name, r.min - 1, good), "one argument too few"});
  if (r.max == 0) return m;
  const int n = r.max, at = r.max - 1;
  for (const std::string bad : {"", "abc", "1x", "nan", "NaN", "inf", "-inf", "1e400"}) {
    if (bad.empty() && n == 1 && r.min == 0) continue;  // `Name()`: no argument, which is allowed
    m.push_back({call(name, n, good, at, bad), bad.empty() ? "empty" : bad});
  }
  if (std::isfinite(r.hi))
    m.push_back({call(name, n, good, at, number_text(r.hi + std::max(1.0, std::abs(r.hi)))), "above range"});
  if (std::isfinite(r.lo))
    m.push_back({call(name, n, good, at, number_text(r.lo - std::max(1.0, std::abs(r.lo)))), "below range"});
  if (r.kind == ArgRule::Kind::integer) {
    m.push_back({call(name, n, good, at, number_text(r.lo + 0.5)), "fractional"});
    m.push_back({call(name, n, good, at, "1e300"), "1e300"});
  }
  return m;
}

TEST(Meca500Arguments, EveryCommandRefusesEveryKindOfMalformedArgumentWith1003) {
  int cases = 0;
  for (const std::string_view name : RobotModel::command_names()) {
    const ArgRule* rule = RobotModel::argument_rule(name);
    ASSERT_NE(rule, nullptr) << name;
    if (rule->kind == ArgRule::Kind::text) continue;  // LogTrace, SetRealTimeMonitoring: below
    for (const Malformed& bad : malformed_calls(name, *rule)) {
      // GIVEN a ready robot WHEN it gets the command with a malformed argument list
      Session s;
      s.ready();
      const StatusFlags before = s.robot.flags();
      s.send(bad.frame);
      const Frames f = s.take();
      ++cases;
      // THEN the first reply is [1003] naming what was wrong and quoting the frame
      ASSERT_FALSE(f.empty()) << bad.frame << " (" << bad.kind << "): no reply";
      EXPECT_EQ(f[0].rfind("[1003][Argument error (", 0), 0u) << bad.frame << " (" << bad.kind << "): " << f[0];
      EXPECT_NE(f[0].find("expected"), std::string::npos) << f[0];
      EXPECT_NE(f[0].find("- Command: '" + bad.frame.substr(0, 80) + "'"), std::string::npos) << f[0];
      if (RobotModel::is_queued(name)) {
        // AND a queued command is a motion error: es = 1, pm = 1, nothing queued
        ASSERT_EQ(f.size(), 2u) << bad.frame;
        EXPECT_EQ(f[1], "[2007][1,1,0,1,1,1,1]") << bad.frame;
        EXPECT_EQ(s.robot.queued(), 0) << bad.frame;
      } else {
        // AND anything else changes nothing
        EXPECT_EQ(f.size(), 1u) << bad.frame << ": " << (f.size() > 1 ? f[1] : "");
        EXPECT_EQ(s.robot.flags(), before) << bad.frame;
      }
    }
  }
  EXPECT_GT(cases, 400) << "every row, every kind";
}

TEST(Meca500Arguments, EveryCommandTakesTheArgumentsItsRuleAllows) {
  // The counterpart: the rules do not refuse what a client may send.
  for (const std::string_view name : RobotModel::command_names()) {
    const ArgRule* rule = RobotModel::argument_rule(name);
    if (rule->kind == ArgRule::Kind::text) continue;
    for (int n = rule->min; n <= rule->max; ++n) {
      // GIVEN a ready robot WHEN it gets the command with n well-formed arguments
      Session s;
      s.ready();
      const std::string frame = n == 0 ? std::string(name) : call(name, n, good_value(*rule));
      s.send(frame);
      // THEN it is not an argument error
      for (const std::string& f : s.take()) EXPECT_NE(f.rfind("[1003]", 0), 0u) << frame << ": " << f;
    }
  }
}

TEST(Meca500Arguments, SyncCmdQueueEchoesOnlyWholeNumbersOfItsRange) {
  // GIVEN a robot WHEN SyncCmdQueue gets what once answered garbage or success
  Session s;
  s.take();
  for (const char* bad : {"1e300", "nan", "-1", "1.5", "4294967296", "inf", "abc", ""}) {
    s.send(std::string("SyncCmdQueue(") + bad + ")");
    const Frames f = s.take();
    // THEN each is refused, never echoed, and the robot stays out of error
    ASSERT_EQ(f.size(), 1u) << bad;
    EXPECT_EQ(f[0].rfind("[1003]", 0), 0u) << bad << ": " << f[0];
  }
  s.send("SyncCmdQueue(1e300)");
  EXPECT_EQ(s.take(), Frames{"[1003][Argument error (argument 1: expected an integer from 0 to 4294967295, found '1e300'). - "
                             "Command: 'SyncCmdQueue(1e300)']"});
  s.send("SyncCmdQueue");
  EXPECT_EQ(s.take(), Frames{"[1003][Argument error (expected 1 argument, found 0). - Command: 'SyncCmdQueue']"});
  EXPECT_FALSE(s.robot.flags().error);
  // AND whole numbers within 0 to 2^32 - 1 come back as plain integers
  for (const char* c : {"SyncCmdQueue(0)", "SyncCmdQueue(7.0)", "SyncCmdQueue(1E3)", "SyncCmdQueue(4294967295)"}) s.send(c);
  EXPECT_EQ(s.take(), (Frames{"[2097][0]", "[2097][7]", "[2097][1000]", "[2097][4294967295]"}));
}

TEST(Meca500Arguments, ACheckpointIsAWholeNumberFrom1To8191) {
  // GIVEN a ready robot WHEN SetCheckpoint gets a fraction
  Session s;
  s.ready();
  s.send("SetCheckpoint(1.5)");
  // THEN it is a motion error, not a checkpoint 1
  EXPECT_EQ(s.take(), (Frames{"[1003][Argument error (argument 1: expected an integer from 1 to 8191, found '1.5'). - "
                              "Command: 'SetCheckpoint(1.5)']",
                              "[2007][1,1,0,1,1,1,1]"}));
  s.run(0.1);
  for (const std::string& f : s.take()) EXPECT_NE(f.rfind("[3030]", 0), 0u) << f;
  // AND the bounds themselves are checkpoints
  s.send("ResetError");
  s.send("ResumeMotion");
  s.send("SetCheckpoint(1)");
  s.send("SetCheckpoint(8191)");
  s.run(0.1);
  const Frames f = s.take();
  EXPECT_NE(std::find(f.begin(), f.end(), "[3030][1]"), f.end());
  EXPECT_NE(std::find(f.begin(), f.end(), "[3030][8191]"), f.end());
}

TEST(Meca500Arguments, ARefusedImmediateSettingKeepsItsValue) {
  // GIVEN a robot with the default monitoring interval
  Session s;
  s.take();
  // WHEN SetMonitoringInterval gets values outside 1 ms to 1 s, or not numbers
  for (const char* bad : {"0", "5", "nan", "-0.01", "fast"}) s.send(std::string("SetMonitoringInterval(") + bad + ")");
  // THEN each is a [1003], the interval is unchanged and the robot is not in error
  const Frames f = s.take();
  ASSERT_EQ(f.size(), 5u);
  for (const std::string& x : f) EXPECT_EQ(x.rfind("[1003]", 0), 0u) << x;
  EXPECT_DOUBLE_EQ(s.robot.config().monitoring_interval, 0.016666);
  EXPECT_FALSE(s.robot.flags().error);
}

TEST(Meca500Arguments, RealTimeMonitoringTakesMessageCodesOrAll) {
  Session s;
  s.take();
  // GIVEN a robot WHEN real-time monitoring is asked for codes, all, nothing, or junk
  s.send("SetRealTimeMonitoring(2210)");
  s.send("SetRealTimeMonitoring()");
  s.send("SetRealTimeMonitoring(all)");
  s.send("SetRealTimeMonitoring(2211, 2210)");
  s.send("SetRealTimeMonitoring(nan)");
  s.send("SetRealTimeMonitoring(2210.5)");
  // THEN codes and all are taken, the rest is a [1003] that keeps the last setting
  const Frames f = s.take();
  ASSERT_EQ(f.size(), 6u);
  EXPECT_EQ(f[0], "[2117][2210]");
  EXPECT_EQ(f[1], "[2117][]");
  EXPECT_EQ(f[2], "[2117][2210]");
  EXPECT_EQ(f[3], "[2117][2210]");
  EXPECT_EQ(f[4].rfind("[1003][Argument error (argument 1: expected a real-time message code or all, found 'nan')", 0), 0u)
      << f[4];
  EXPECT_EQ(f[5].rfind("[1003]", 0), 0u) << f[5];
  s.send("GetRealTimeMonitoring");
  EXPECT_EQ(s.take(), Frames{"[2117][2210]"});
}

}  // namespace
}  // namespace pcnl::meca500
