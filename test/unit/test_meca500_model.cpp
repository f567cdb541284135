// The emulated Meca500 in virtual time, exchange by exchange as the spec's transcripts show
// them: the connect sequence, activation and homing, a move to a checkpoint with end of block,
// SyncCmdQueue before a get, velocity streaming and its timeout, the joint limits, errors and
// their reset, pause on a dropped client, the monitoring stream and its clock, the check
// values of the flange pose, and the injected faults.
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

}  // namespace
}  // namespace pcnl::meca500
