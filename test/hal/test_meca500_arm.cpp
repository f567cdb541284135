// The Meca500 backend's own contract, run against both its transports: the in-process
// simulation (virtual time) and the TCP driver talking to the meca500-sim emulator over loopback
// (real time; rigs in meca500_rigs.hpp). The same cases on both: lifecycle, stop and the paused
// robot, the robot's error state and its reset, a lost link, frozen monitoring, queued moves,
// and a second client refused. What every arm backend owes (the fake too) is the arm
// interface's suite, test_arm_contract.cpp (servoing and hold moved there).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "test/hal/meca500_rigs.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::hal::meca500 {
namespace {

using rigs::Rig;
using rigs::SimRig;
using rigs::TcpRig;

class Meca500ArmContract : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (std::string(GetParam()) == "sim") rig_ = std::make_unique<SimRig>();
    else rig_ = std::make_unique<TcpRig>();
    ASSERT_TRUE(rig_->ready()) << "the meca500-sim emulator did not start";
    arm_ = rig_->make_arm();
  }
  /// Ticks at 1 kHz for `seconds`, sending `cmd`; returns the last read status.
  ReadStatus tick(double seconds, const ArmCommand& cmd) {
    for (double t = 0; t < seconds; t += 0.001) {
      arm_->read(sample_);
      arm_->write(cmd);
      rig_->pass(0.001);
    }
    return arm_->read(sample_);
  }
  /// As tick(), with maintain() between ticks as the loop calls it; stops early once `until()`.
  template <class Until>
  bool maintained(double seconds, const ArmCommand& cmd, Until until) {
    for (double t = 0; t < seconds; t += 0.001) {
      arm_->maintain();
      if (until()) return true;
      arm_->read(sample_);
      arm_->write(cmd);
      rig_->pass(0.001);
    }
    return until();
  }
  static ArmCommand servo(int joint, double q) {
    ArmCommand c;
    c.mode = ArmMode::servo_jp;
    c.servo_jp = kin::Joints::Zero();
    c.servo_jp[joint] = q;
    return c;
  }
  void bring_up() {
    ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
    ASSERT_EQ(arm_->activate(), HalStatus::ok) << arm_->last_error();
  }
  std::unique_ptr<Rig> rig_;
  std::unique_ptr<Meca500Arm> arm_;
  ArmSample sample_;
};

TEST_P(Meca500ArmContract, LifecycleConnectsActivatesHomesAndDeactivates) {
  ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
  EXPECT_NE(arm_->read(sample_), ReadStatus::disconnected);
  EXPECT_FALSE(sample_.activated);
  ASSERT_EQ(arm_->activate(), HalStatus::ok) << arm_->last_error();
  rig_->pass(0.02);
  EXPECT_EQ(arm_->read(sample_) == ReadStatus::ok || arm_->read(sample_) == ReadStatus::no_new_sample, true);
  EXPECT_TRUE(sample_.activated);
  EXPECT_TRUE(sample_.homed);
  EXPECT_GT(sample_.stamp_ns, 0);
  ASSERT_EQ(arm_->deactivate(), HalStatus::ok) << arm_->last_error();
  rig_->pass(0.02);
  arm_->read(sample_);
  EXPECT_FALSE(sample_.activated);
  EXPECT_EQ(arm_->cleanup(), HalStatus::ok);
  EXPECT_EQ(arm_->read(sample_), ReadStatus::disconnected);
}

TEST_P(Meca500ArmContract, StopClearsMotionAndALostStreamStopsTheRobot) {
  bring_up();
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[0] = 1.0;
  tick(0.2, c);
  ArmCommand stop;
  stop.mode = ArmMode::stop;
  tick(0.2, stop);
  const double at = sample_.measured_js[0];
  tick(0.3, stop);
  EXPECT_NEAR(sample_.measured_js[0], at, 1e-4) << "still moving after stop";
  EXPECT_TRUE(arm_->state().flags().paused) << "ClearMotion pauses the robot";
  EXPECT_EQ(arm_->reset_fault(), HalStatus::ok) << arm_->last_error();  // ResumeMotion
  EXPECT_FALSE(arm_->state().flags().paused);
}

TEST_P(Meca500ArmContract, TheRobotsErrorStateIsReportedAndResetRecovers) {
  bring_up();
  rig_->fault("error");
  rig_->pass(0.05);
  EXPECT_EQ(arm_->read(sample_), ReadStatus::error);
  EXPECT_TRUE(sample_.in_error);
  ASSERT_EQ(arm_->reset_fault(), HalStatus::ok) << arm_->last_error();
  rig_->pass(0.02);
  EXPECT_NE(arm_->read(sample_), ReadStatus::error);
  EXPECT_FALSE(sample_.in_error);
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[1] = 0.05;
  tick(0.8, c);
  EXPECT_NEAR(sample_.measured_js[1], 0.05, 0.003) << "no motion after the reset";
}

TEST_P(Meca500ArmContract, ALostLinkOrFrozenMonitoringIsDisconnected) {
  bring_up();
  rig_->fault("freeze on");
  ArmCommand hold;
  EXPECT_EQ(tick(0.4, hold), ReadStatus::disconnected) << "no monitoring for 0.25 s";
  rig_->fault("freeze off");
  arm_->transport().close();  // give the emulator a moment to see this client go
  rig_->pass(0.05);
  arm_ = rig_->make_arm();  // a fresh robot for the drop case
  bring_up();
  rig_->fault("drop");
  EXPECT_EQ(tick(0.05, hold), ReadStatus::disconnected);
  EXPECT_NE(arm_->write(hold), WriteStatus::ok);
}

TEST_P(Meca500ArmContract, AStuckJointKeepsReportingWhereItIs) {
  // The HAL reports the truth; the joint-divergence interlock above it decides.
  bring_up();
  rig_->fault("stick 1");
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[0] = 0.1;
  c.servo_jp[1] = 0.05;
  EXPECT_NE(tick(0.8, c), ReadStatus::disconnected);
  EXPECT_NEAR(sample_.measured_js[0], 0.0, 1e-6) << "the stuck joint moved";
  EXPECT_NEAR(sample_.measured_js[1], 0.05, 0.003) << "the others follow";
}

TEST_P(Meca500ArmContract, DelayedRepliesLongerThanTheMonitoringTimeoutAreADisconnectThenRecover) {
  if (!rig_->supports("delay")) GTEST_SKIP() << "reply delay is not supported by the in-process backend";
  bring_up();
  // A 5 s delay: from 0.25 s after the last cycle on, the link must read as down; no timing
  // window to hit, so a busy host cannot make this flaky.
  rig_->fault("delay 5000");
  ArmCommand hold;
  bool down = false;
  for (int k = 0; k < 3000 && !down; ++k) down = tick(0.001, hold) == ReadStatus::disconnected;
  EXPECT_TRUE(down) << "no monitoring cycle for more than 0.25 s was not a disconnect";
  rig_->fault("delay 0");
  bool back = false;
  for (int k = 0; k < 3000 && !back; ++k) back = tick(0.001, hold) != ReadStatus::disconnected;
  EXPECT_TRUE(back) << "the stream came back";
}

TEST_P(Meca500ArmContract, QueuedMovesReportTheirCheckpoints) {
  bring_up();
  ArmCommand m;
  m.mode = ArmMode::move_jp;
  m.goal = kin::Joints::Zero();
  m.goal[0] = 0.2;
  m.checkpoint = 7;
  tick(0.05, m);  // written every tick, queued once
  EXPECT_NE(sample_.checkpoint, 7u) << "reached before it could move";
  m.goal[0] = 0.25;  // same id: ignored
  tick(2.0, m);
  EXPECT_EQ(sample_.checkpoint, 7u);
  EXPECT_NEAR(sample_.measured_js[0], 0.2, 1e-5);
  m.checkpoint = 8;
  tick(2.0, m);
  EXPECT_EQ(sample_.checkpoint, 8u);
  EXPECT_NEAR(sample_.measured_js[0], 0.25, 1e-5);
}

TEST_P(Meca500ArmContract, PauseKeepsTheQueueAndResumeFinishesIt) {
  bring_up();
  ArmCommand m;
  m.mode = ArmMode::move_jp;
  m.goal = kin::Joints::Zero();
  m.goal[1] = 0.3;
  m.checkpoint = 1;
  tick(0.1, m);
  ASSERT_EQ(arm_->pause_motion(), WriteStatus::ok);
  tick(0.1, m);
  const double at = sample_.measured_js[1];
  tick(0.3, m);
  EXPECT_TRUE(sample_.paused);
  EXPECT_NEAR(sample_.measured_js[1], at, 1e-6) << "moved while paused";
  ASSERT_EQ(arm_->resume_motion(), WriteStatus::ok);
  tick(2.5, m);
  EXPECT_EQ(sample_.checkpoint, 1u);
  EXPECT_NEAR(sample_.measured_js[1], 0.3, 1e-5);
}

TEST_P(Meca500ArmContract, ALostLinkIsADeviceErrorAndTheLifecycleReconnects) {
  bring_up();
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[0] = 0.3;
  tick(0.1, c);  // moving when the link drops
  rig_->fault("drop");
  EXPECT_EQ(tick(0.05, c), ReadStatus::disconnected);
  EXPECT_EQ(arm_->lifecycle(), Lifecycle::error);
  rig_->fault("restore");  // the link is back
  ASSERT_EQ(arm_->cleanup(), HalStatus::ok);
  ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
  ASSERT_EQ(arm_->activate(), HalStatus::ok) << arm_->last_error();  // ClearMotion + ResumeMotion
  tick(1.5, c);
  EXPECT_NEAR(sample_.measured_js[0], 0.3, 0.003) << "no servoing after reconnecting";
}

/// Cases only the in-process backend can show (allocation counting needs one thread).
class SimulatedArm : public Meca500ArmContract {};

TEST_P(SimulatedArm, TheTickNeverAllocates) {
  bring_up();
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  tick(0.2, c);  // warm up: buffers reach their working size
  pcnl::testing::ThreadAllocationScope scope;
  for (int k = 0; k < 2000; ++k) {
    c.servo_jp[0] = 0.1 * std::sin(k * 0.003);
    arm_->read(sample_);
    arm_->write(c);
    rig_->pass(0.001);  // the simulated robot and its monitoring stream run here too
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST_P(Meca500ArmContract, ASecondClientIsRefused) {
  rig_->fault("busy");
  EXPECT_EQ(arm_->configure(), HalStatus::failed);
  EXPECT_NE(std::string(arm_->last_error()).find("another client"), std::string::npos) << arm_->last_error();
}

// ---- recovery (issue 16): the stop undone, the robot's error reset, the link back, re-activation

TEST_P(Meca500ArmContract, AfterAStopTheNextCommandResumesTheRobotAndItFollowsTheSetpointAgain) {
  // GIVEN a robot our stop paused (ClearMotion)
  bring_up();
  tick(0.2, servo(0, 0.1));
  ArmCommand stop;
  stop.mode = ArmMode::stop;
  tick(0.2, stop);
  ASSERT_TRUE(sample_.paused) << "ClearMotion pauses the robot";
  // WHEN the caller holds, then servoes again
  ArmCommand hold;
  tick(0.1, hold);
  EXPECT_FALSE(sample_.paused) << "the first command after the stop resumes the robot";
  const double from = sample_.measured_js[0];
  tick(1.5, servo(0, from + 0.2));
  // THEN it moves and the measured position follows the setpoint (no divergence)
  EXPECT_NEAR(sample_.measured_js[0], from + 0.2, 0.003) << "no motion after the stop";
  EXPECT_FALSE(sample_.in_error);
}

TEST_P(Meca500ArmContract, AStoppedRobotThatWentIntoErrorMovesAgainAfterTheRequestedReset) {
  // GIVEN a stopped robot that is in error: the next command does not resume it (that would be
  // refused with [1011]); the reset does
  bring_up();
  ArmCommand stop;
  stop.mode = ArmMode::stop;
  tick(0.05, stop);
  rig_->fault("error");
  tick(0.05, stop);
  ArmCommand hold;
  tick(0.1, hold);
  ASSERT_TRUE(sample_.in_error);
  EXPECT_TRUE(sample_.paused);
  // WHEN the reset is requested THEN the robot leaves error and pause and servoes
  arm_->request_fault_reset();
  tick(0.1, hold);
  EXPECT_FALSE(sample_.in_error);
  EXPECT_FALSE(sample_.paused);
  tick(1.0, servo(1, 0.05));
  EXPECT_NEAR(sample_.measured_js[1], 0.05, 0.003) << "no motion after the reset";
}

TEST_P(Meca500ArmContract, RequestFaultResetLeavesTheErrorWithoutBlockingAndMotionWorks) {
  // GIVEN a robot in error (es = 1, pm = 1)
  bring_up();
  rig_->fault("error");
  ArmCommand hold;
  tick(0.05, hold);
  ASSERT_TRUE(sample_.in_error);
  // WHEN the operator's reset is requested between ticks
  arm_->request_fault_reset();
  // THEN a few monitoring cycles later it is neither in error nor paused, and it servoes
  tick(0.1, hold);
  EXPECT_FALSE(sample_.in_error);
  EXPECT_FALSE(sample_.paused) << "ResetError leaves pm = 1: ResumeMotion must follow";
  tick(1.0, servo(1, 0.05));
  EXPECT_NEAR(sample_.measured_js[1], 0.05, 0.003) << "no motion after the reset";
}

TEST_P(Meca500ArmContract, RequestFaultResetResumesARobotOurStopPaused) {
  bring_up();
  ArmCommand stop;
  stop.mode = ArmMode::stop;
  tick(0.1, stop);
  ASSERT_TRUE(sample_.paused);
  arm_->request_fault_reset();
  EXPECT_FALSE((tick(0.1, stop), sample_.paused));
}

TEST_P(Meca500ArmContract, ADroppedLinkReconnectsInMaintainAndOnlyTheRequestedActivationMovesItAgain) {
  // GIVEN an arm moving when the link drops (the robot pauses, spec §1.4)
  bring_up();
  tick(0.1, servo(0, 0.3));
  rig_->fault("drop");
  ArmCommand hold;
  if (rig_->supports("down")) {  // the link stays down until restored: attempts fail meanwhile
    EXPECT_FALSE(maintained(0.2, hold, [&] { return arm_->lifecycle() == Lifecycle::inactive; })) << "reconnected to a dead link";
    EXPECT_EQ(arm_->lifecycle(), Lifecycle::error);
    EXPECT_NE(std::string(arm_->recovery_text()).find("reconnecting to"), std::string::npos) << arm_->recovery_text();
  }
  // WHEN the link is back and the loop keeps calling maintain(), never blocking
  rig_->fault("restore");
  double longest = 0;
  const bool back = maintained(20.0, hold, [&] {
    const auto t0 = std::chrono::steady_clock::now();
    arm_->maintain();
    longest = std::max(longest, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return arm_->lifecycle() == Lifecycle::inactive;
  });
  // THEN it is inactive again; the robot kept its activation and homing, stays paused, nothing moves
  ASSERT_TRUE(back) << arm_->last_error() << " / " << arm_->recovery_text();
  EXPECT_LT(longest, 0.5) << "maintain() blocked";
  RecordProperty("longest_maintain_us", static_cast<int>(longest * 1e6));
  tick(0.05, hold);
  EXPECT_TRUE(sample_.activated && sample_.homed && sample_.paused);
  EXPECT_NE(std::string(arm_->recovery_text()).find("motion paused"), std::string::npos) << arm_->recovery_text();
  const double at = sample_.measured_js[0];
  EXPECT_EQ(arm_->write(servo(0, 0.3)), WriteStatus::dropped) << "an inactive arm takes no motion";
  tick(0.2, servo(0, 0.3));
  EXPECT_NEAR(sample_.measured_js[0], at, 1e-4) << "moved before the activation was requested";
  // WHEN the operator requests the activation THEN maintain() brings it to active and it servoes
  ASSERT_EQ(arm_->request_activation(), HalStatus::ok);
  ASSERT_TRUE(maintained(20.0, hold, [&] { return arm_->lifecycle() == Lifecycle::active; })) << arm_->last_error();
  EXPECT_STREQ(arm_->recovery_text(), "");
  tick(1.5, servo(0, 0.3));
  EXPECT_NEAR(sample_.measured_js[0], 0.3, 0.003) << "no servoing after the re-activation";
  EXPECT_FALSE(sample_.paused);
}

TEST_P(Meca500ArmContract, RequestedActivationActivatesAndHomesAnInactiveArm) {
  ASSERT_EQ(arm_->request_activation(), HalStatus::invalid_state) << "unconfigured";
  ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
  ASSERT_EQ(arm_->request_activation(), HalStatus::ok);
  bool said = false;
  ArmCommand hold;
  ASSERT_TRUE(maintained(30.0, hold, [&] {
    said = said || std::string(arm_->recovery_text()).rfind("activating: waiting for ", 0) == 0;
    return arm_->lifecycle() == Lifecycle::active;
  })) << arm_->last_error();
  EXPECT_TRUE(said) << "recovery_text() did not say what the activation waits for";
  tick(0.05, hold);
  EXPECT_TRUE(sample_.activated);
  EXPECT_TRUE(sample_.homed);
  EXPECT_EQ(arm_->request_activation(), HalStatus::invalid_state) << "already active";
}

TEST_P(Meca500ArmContract, AReconnectedRobotInErrorIsResetByTheRequestedActivation) {
  bring_up();
  rig_->fault("error");
  tick(0.05, ArmCommand{});
  rig_->fault("drop");
  rig_->fault("restore");
  ArmCommand hold;
  ASSERT_TRUE(maintained(20.0, hold, [&] { return arm_->lifecycle() == Lifecycle::inactive; })) << arm_->last_error();
  tick(0.05, hold);
  ASSERT_TRUE(sample_.in_error) << "the robot's error survives the reconnect";
  ASSERT_EQ(arm_->request_activation(), HalStatus::ok);
  ASSERT_TRUE(maintained(20.0, hold, [&] { return arm_->lifecycle() == Lifecycle::active; })) << arm_->last_error();
  tick(1.0, servo(2, 0.05));
  EXPECT_FALSE(sample_.in_error);
  EXPECT_NEAR(sample_.measured_js[2], 0.05, 0.003);
}

TEST_P(SimulatedArm, ALinkLostDuringARequestedActivationIsReconnectedAgain) {
  // GIVEN an activation under way
  ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
  ASSERT_EQ(arm_->request_activation(), HalStatus::ok);
  ArmCommand hold;
  maintained(0.002, hold, [] { return false; });
  ASSERT_EQ(arm_->lifecycle(), Lifecycle::inactive);
  // WHEN the link drops THEN the activation is abandoned: error, and reconnecting
  static_cast<SimRig&>(*rig_).transport().drop();
  maintained(0.05, hold, [] { return false; });
  EXPECT_EQ(arm_->lifecycle(), Lifecycle::error);
  EXPECT_EQ(std::string(arm_->recovery_text()).rfind("reconnecting to the simulated robot", 0), 0u) << arm_->recovery_text();
  EXPECT_EQ(arm_->request_activation(), HalStatus::invalid_state) << "not inactive";
  // WHEN it is back THEN inactive, and a new request completes the activation
  static_cast<SimRig&>(*rig_).transport().restore();
  ASSERT_TRUE(maintained(5.0, hold, [&] { return arm_->lifecycle() == Lifecycle::inactive; })) << arm_->last_error();
  ASSERT_EQ(arm_->request_activation(), HalStatus::ok);
  ASSERT_TRUE(maintained(5.0, hold, [&] { return arm_->lifecycle() == Lifecycle::active; })) << arm_->last_error();
}

TEST_P(SimulatedArm, AReconnectRefusedByAnotherClientIsRetried) {
  bring_up();
  auto& sim = static_cast<SimRig&>(*rig_).transport();
  sim.drop();
  sim.refuse_next_connect();  // the first attempt gets [3001]
  sim.restore();
  ArmCommand hold;
  bool refused = false;
  EXPECT_TRUE(maintained(5.0, hold, [&] {
    refused = refused || std::string(arm_->last_error()).find("another client") != std::string::npos;
    return arm_->lifecycle() == Lifecycle::inactive;
  })) << arm_->last_error();
  EXPECT_TRUE(refused) << "the refusal was not the reason of a failed attempt";
}

/// The fatal path's bytes, exactly (both NULs).
constexpr std::string_view kPanicBytes{"MoveJointsVel(0,0,0,0,0,0)\0PauseMotion\0", 39};

TEST_P(SimulatedArm, ReconnectAttemptsBackOffFromATenthOfASecondToTwoSeconds) {
  // GIVEN a link that drops and stays down for 10 s (virtual time)
  bring_up();
  auto& sim = static_cast<SimRig&>(*rig_).transport();
  sim.drop();
  ArmCommand hold;
  maintained(10.0, hold, [] { return false; });
  // THEN the attempts were at 0, 0.1, 0.3, 0.7, 1.5, 3.1, then every 2 s: 9, the 10th is next
  int next = 0;
  double in = -1;
  ASSERT_EQ(std::sscanf(arm_->recovery_text(), "reconnecting to the simulated robot: attempt %d, next in %lf s", &next, &in), 2)
      << arm_->recovery_text();
  EXPECT_EQ(next, 10);
  EXPECT_LE(in, 2.0);
  EXPECT_NE(std::string(arm_->last_error()).find("down"), std::string::npos)
      << "why the last attempt failed: " << arm_->last_error();
  EXPECT_EQ(arm_->lifecycle(), Lifecycle::error);
}

TEST_P(SimulatedArm, CleanupCancelsAReconnect) {
  bring_up();
  static_cast<SimRig&>(*rig_).transport().drop();
  ArmCommand hold;
  maintained(0.5, hold, [] { return false; });
  ASSERT_EQ(arm_->cleanup(), HalStatus::ok);
  static_cast<SimRig&>(*rig_).transport().restore();
  maintained(1.0, hold, [] { return false; });
  EXPECT_EQ(arm_->lifecycle(), Lifecycle::unconfigured);
  EXPECT_STREQ(arm_->recovery_text(), "");
}

TEST_P(SimulatedArm, PanicStopHandsTheTransportVelocityZeroThenPause) {
  bring_up();
  tick(0.05, servo(0, 0.2));
  arm_->panic_stop();
  EXPECT_EQ(static_cast<SimRig&>(*rig_).transport().panic_bytes(), kPanicBytes);
}

TEST_P(SimulatedArm, MaintainNeverAllocatesWhileThereIsNothingToDo) {
  bring_up();
  ArmCommand hold;
  tick(0.1, hold);
  pcnl::testing::ThreadAllocationScope scope;
  maintained(0.5, hold, [] { return false; });
  EXPECT_EQ(scope.count(), 0u);
}

TEST(Meca500PanicStop, SendsExactlyItsBytesOnTheOpenSocket) {
  // GIVEN an arm whose transport is connected to a local listening socket
  const int ls = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(bind(ls, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(listen(ls, 1), 0);
  socklen_t len = sizeof a;
  getsockname(ls, reinterpret_cast<sockaddr*>(&a), &len);
  Meca500Arm arm(std::make_unique<TcpTransport>("127.0.0.1", ntohs(a.sin_port), 2.0));
  std::string why;
  ASSERT_TRUE(arm.transport().open(why)) << why;
  const int peer = accept(ls, nullptr, nullptr);
  ASSERT_GE(peer, 0);
  // WHEN the fatal path stops the arm
  arm.panic_stop();
  // THEN exactly the pre-encoded velocity zero and pause arrive
  std::string got;
  char b[128];
  timeval tv{2, 0};
  setsockopt(peer, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  while (got.size() < kPanicBytes.size()) {
    const ssize_t r = recv(peer, b, sizeof b, 0);
    if (r <= 0) break;
    got.append(b, static_cast<std::size_t>(r));
  }
  EXPECT_EQ(got, kPanicBytes);
  close(peer);
  close(ls);
}

/// Cases only the TCP backend can show: the emulator process itself goes and comes back.
class EmulatedArm : public Meca500ArmContract {};

TEST_P(EmulatedArm, PanicStopStopsAndPausesTheRobot) {
  bring_up();
  tick(0.2, servo(0, 1.0));
  ASSERT_GT(std::abs(sample_.measured_jv[0]), 0.01) << "not moving before the panic stop";
  arm_->panic_stop();
  rig_->pass(0.2);
  for (int k = 0; k < 50; ++k) arm_->read(sample_), rig_->pass(0.002);  // no write: the loop is dead
  EXPECT_TRUE(sample_.paused);
  EXPECT_NEAR(sample_.measured_jv[0], 0.0, 1e-3);
}

TEST_P(EmulatedArm, TheEmulatorKilledAndRestartedOnItsPortIsReconnectedAndReactivated) {
  // GIVEN a servoing arm whose robot (the emulator process) goes away
  bring_up();
  auto& tcp = static_cast<TcpRig&>(*rig_);
  const int port = tcp.port();
  tick(0.1, servo(0, 0.2));
  tcp.kill();
  ArmCommand hold;
  maintained(1.0, hold, [] { return false; });
  EXPECT_EQ(arm_->lifecycle(), Lifecycle::error);
  EXPECT_NE(std::string(arm_->recovery_text()).find("reconnecting to 127.0.0.1:" + std::to_string(port)), std::string::npos)
      << arm_->recovery_text();
  // WHEN it is restarted on the same port THEN maintain() reconnects (a fresh robot: not activated)
  tcp.start(port);
  ASSERT_EQ(tcp.port(), port) << "the emulator did not restart on its port";
  ASSERT_TRUE(maintained(30.0, hold, [&] { return arm_->lifecycle() == Lifecycle::inactive; }))
      << arm_->last_error() << " / " << arm_->recovery_text();
  tick(0.05, hold);
  EXPECT_FALSE(sample_.activated);
  // WHEN the operator requests the activation THEN it activates, homes, and servoes
  ASSERT_EQ(arm_->request_activation(), HalStatus::ok);
  ASSERT_TRUE(maintained(60.0, hold, [&] { return arm_->lifecycle() == Lifecycle::active; })) << arm_->last_error();
  tick(1.5, servo(0, 0.2));
  EXPECT_NEAR(sample_.measured_js[0], 0.2, 0.003) << "no servoing after the reconnect";
}

TEST_P(EmulatedArm, AReconnectStepWithoutItsReplyTimesOutSaysWhyAndIsRetried) {
  // GIVEN an arm with a short connect timeout whose robot goes away, and in its place a port
  // that accepts connections but never greets
  auto& tcp = static_cast<TcpRig&>(*rig_);
  const int port = tcp.port();
  Meca500Options opt;
  opt.connect_timeout = 0.3;
  arm_ = std::make_unique<Meca500Arm>(std::make_unique<TcpTransport>("127.0.0.1", port, 2.0), opt);
  bring_up();
  tcp.kill();
  const int mute = socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  setsockopt(mute, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(bind(mute, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(listen(mute, 16), 0);  // the kernel completes the connects; nobody answers
  // WHEN maintain() keeps trying THEN each attempt times out waiting for the greeting, and says so
  ArmCommand hold;
  EXPECT_FALSE(maintained(1.5, hold, [&] { return arm_->lifecycle() == Lifecycle::inactive; }));
  EXPECT_NE(std::string(arm_->last_error()).find("no greeting within 0.3"), std::string::npos) << arm_->last_error();
  // WHEN the robot is back on its port THEN an attempt completes
  close(mute);
  tcp.start(port);
  ASSERT_EQ(tcp.port(), port);
  EXPECT_TRUE(maintained(30.0, hold, [&] { return arm_->lifecycle() == Lifecycle::inactive; })) << arm_->last_error();
}

INSTANTIATE_TEST_SUITE_P(OverTcp, EmulatedArm, ::testing::Values("tcp"), [](const auto& p) { return std::string(p.param); });

INSTANTIATE_TEST_SUITE_P(InProcess, SimulatedArm, ::testing::Values("sim"), [](const auto& p) { return std::string(p.param); });
INSTANTIATE_TEST_SUITE_P(Backends, Meca500ArmContract, ::testing::Values("sim", "tcp"),
                         [](const auto& p) { return std::string(p.param); });

}  // namespace
}  // namespace pcnl::hal::meca500
