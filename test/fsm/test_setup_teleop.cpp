// Setup's motion by the Falcon (specs/registration.md §5.3; fsm/phase_controllers.hpp "Setup
// teleop"), [setup] of config/registration.toml, `register goto N` and `calibrate show`'s axis.
//
// The handle is scripted: the whole controller (runner, phase controllers, session, console) over
// the fake HAL — an ideal position-servo arm, a scripted Falcon and safety node — because the
// simulated box's hand is the simulated operator's (hal/sim), which a test cannot steer. `register
// goto` against a true fiducial runs on the simulated box (its phantom truth).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fsm/controller.hpp"
#include "fsm/states.hpp"
#include "fsm/system.hpp"
#include "hal/clock.hpp"
#include "hal/fake/fake_devices.hpp"
#include "src/config/config_error.hpp"
#include "src/reg/setup_config.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/procedure_env.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

using PM = ProcedureMachine;
constexpr double kDt = 1e-3;

/// Events into a fixed array (no allocation in the tick).
struct EventSink final : TelemetrySink {
  std::array<telemetry::EventRecord, 256> events{};
  int n = 0;
  bool record(const telemetry::TickRecord&) noexcept override { return true; }
  void request_flush() noexcept override {}
  bool event(const telemetry::EventRecord& e) noexcept override {
    if (n >= static_cast<int>(events.size())) return false;
    events[static_cast<std::size_t>(n++)] = e;
    return true;
  }
  int count(telemetry::SetupAction a) const {
    int c = 0;
    for (int k = 0; k < n; ++k) {
      const telemetry::EventRecord& e = events[static_cast<std::size_t>(k)];
      c += e.kind == telemetry::EventKind::setup && e.subject == static_cast<std::uint8_t>(a);
    }
    return c;
  }
};

/// The controller over the fake HAL, in Setup/ToolCalibration/Collecting, the tip 40 mm above a
/// point in front of the arm with the shaft pointing down.
struct TeleopBox {
  const config::RobotConfig& cfg = testing::robot_config();
  kin::JointLimits limits = *cfg.find_limits("default");
  hal::fake::FakeHaptic haptic;
  hal::fake::FakeArm arm;
  hal::fake::FakeSafetyNode node;
  hal::ManualClock clock;
  EventSink sink;
  std::unique_ptr<Controller> ctrl;
  std::int64_t now_ns = 1'000'000'000;
  kin::Vec3 hand = kin::Vec3(0.0, 0.0, 0.11);  ///< [m] device frame, what the handle reports
  std::uint8_t buttons = 0;
  std::array<reg::SessionFiducial, 5> fid{};

  explicit TeleopBox(const reg::SetupConfig& sc = {}) {
    ctrl = std::make_unique<Controller>(RunnerDevices{haptic, arm, node}, cfg.chain, limits, cfg.ik, testing::safety_limits(),
                                        config::TeleopConfig{}, config::PhaseConfig{}, kDt, clock, &sink);
    // Fiducials in the base frame (image = base): F1–F3 where the tests touch, F4 reachable, F5
    // 2 m away (no joint solution).
    const kin::Vec3 at[5] = {{0.200, 0.0, 0.180}, {0.205, 0.0, 0.180}, {0.200, 0.005, 0.180}, {0.220, 0.020, 0.170}, {2.0, 0.0, 0.2}};
    for (int k = 0; k < 5; ++k) {
      std::snprintf(fid[static_cast<std::size_t>(k)].name.data(), fid[0].name.size(), "F%d", k + 1);
      fid[static_cast<std::size_t>(k)].image = at[k];
    }
    ctrl->configure_setup(reg::CalibrationLimits{}, reg::RegistrationLimits{}, reg::StillRule{}, fid.data(), 5, reg::TargetSet{},
                          cfg.chain);
    const kin::Vec3 up[5] = {kin::Vec3::UnitZ(), kin::Vec3::UnitZ(), kin::Vec3::UnitZ(), kin::Vec3::UnitZ(), kin::Vec3::UnitZ()};
    ctrl->configure_setup_motion(sc, up, 5);
    for (hal::Device* d : {static_cast<hal::Device*>(&haptic), static_cast<hal::Device*>(&arm), static_cast<hal::Device*>(&node)}) {
      EXPECT_EQ(d->configure(), hal::HalStatus::ok);
      EXPECT_EQ(d->activate(), hal::HalStatus::ok);
    }
    haptic.sample().homed = true;
    hal::ArmSample& a = arm.sample();
    a.activated = a.homed = true;
    const kin::RcmIk ik(cfg.chain, limits, cfg.ik);
    // The shaft 30° forward of vertical: away from the wrist's singularity (straight down).
    const kin::Vec3 tip(0.200, 0.0, 0.180), u(0.5, 0.0, -0.8660254037844386);
    const kin::IkResult r = ik.solve_cold({tip, tip - 0.03 * u, 0.03});
    EXPECT_TRUE(r.usable());
    a.measured_js = r.q;
    arm.follow_setpoints(true, kDt);
    hal::SafetyNodeSample& n = node.sample();
    n.operational = n.estop_ok = n.power_feedback = n.pedal_enable = true;
    n.tool_present = n.tool_sensor_ok = true;
    ctrl->start();
    for (int k = 0; k < 20 && !in(&PM::standby); ++k) tick();
    EXPECT_TRUE(in(&PM::standby)) << path();
    EXPECT_EQ(say(control::CommandKind::setup, "").rfind("ok", 0), 0u);
    tick();
    EXPECT_EQ(path(), "Setup/ToolCalibration/Collecting");
  }
  bool in(State s) const { return ctrl->runner().machine().is_in(s); }
  std::string path() const { return ctrl->runner().status().path.data(); }
  void tick() {
    now_ns += 1'000'000;
    clock.advance(1'000);
    haptic.sample().stamp_ns = now_ns;
    haptic.sample().measured_cp = hand;
    haptic.sample().buttons = buttons;
    arm.sample().stamp_ns = now_ns;
    node.sample().stamp_ns = node.sample().heartbeat_stamp_ns = now_ns;
    ctrl->tick(now_ns);
  }
  void ticks(int n) {
    for (int k = 0; k < n; ++k) tick();
  }
  std::string say(control::CommandKind k, const std::string& text) {
    control::Command c;
    c.kind = k;
    std::snprintf(c.text.data(), c.text.size(), "%s", text.c_str());
    Reply r{};
    ctrl->command(c, r);
    return r.data();
  }
  kin::ChainState fk() {
    kin::ChainState s;
    ctrl->runner().chain().forward(arm.sample().measured_js, 0.03, s);
    return s;
  }
  /// The handle from where it is by `d` [m] along a minimum-jerk path over `secs`; calls `each`
  /// after every tick.
  template <class F>
  void move_hand(const kin::Vec3& d, double secs, F each) {
    const kin::Vec3 from = hand;
    const int n = static_cast<int>(secs / kDt);
    for (int k = 1; k <= n; ++k) {
      const double x = static_cast<double>(k) / n;
      hand = from + d * (x * x * x * (10 - 15 * x + 6 * x * x));
      tick();
      each();
    }
  }
  void move_hand(const kin::Vec3& d, double secs) {
    move_hand(d, secs, [] {});
  }
  /// Into Setup/Registration/Touching with the design tool installed as calibrated.
  void calibrated() {
    reg::PivotResult p;
    p.status = reg::CalStatus::accepted;
    p.poses = 8;
    ctrl->session().install_calibration(std::move(p), cfg.chain.tool_frame());
    ctrl->install_tool(cfg.chain.tool_frame(), true);
    ASSERT_TRUE(ctrl->runner().command_signal(kCalibrated, 1).accepted);
    tick();
    ASSERT_EQ(path(), "Setup/Registration/Touching");
  }
  /// Waits until the controller says the tool may be recorded (at most `max` ticks).
  bool still(int max = 3000) {
    for (int k = 0; k < max; ++k) {
      tick();
      if (ctrl->setup_still()) return true;
    }
    return false;
  }
};

double deg(double rad) { return rad * 180.0 / M_PI; }

/// The fastest mean rate over any 50-tick window of a per-tick series (the IK's converged
/// tolerance, 1e-7 m, would be a 1 % noise on one tick's 10 µm step).
template <class F>
double fastest(const std::vector<kin::Vec3>& v, F dist) {
  constexpr std::size_t w = 50;
  double best = 0.0;
  for (std::size_t k = 0; k + w < v.size(); ++k) best = std::max(best, dist(v[k], v[k + w]) / (static_cast<double>(w) * kDt));
  return best;
}
double angle(const kin::Vec3& a, const kin::Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

// ------------------------------------------------------------------------------- translate

TEST(SetupTeleop, GivenSetupWhenTheHandleMoves10mmThenTheTipMoves2mmAtTheSetupScaleAndKeepsItsOrientation) {
  TeleopBox box;
  box.ticks(200);
  const kin::ChainState before = box.fk();
  box.move_hand(kin::Vec3(0.010, 0.0, 0.0), 2.0);  // ≤ 19 mm/s at the handle: ≤ 3.8 mm/s at the tip
  box.ticks(600);
  const kin::ChainState after = box.fk();
  const kin::Vec3 d = after.tip - before.tip;
  EXPECT_NEAR(d.x(), 0.002, 2e-5) << "scale 0.2: 10 mm of handle is 2 mm of tip";
  EXPECT_NEAR(d.y(), 0.0, 1e-5);
  EXPECT_NEAR(d.z(), 0.0, 1e-5);
  EXPECT_LT(deg(angle(before.shaft_direction, after.shaft_direction)), 0.01) << "translate mode keeps the orientation";
  EXPECT_FALSE(box.ctrl->runner().machine().latch().latched()) << "no interlock tripped";
  EXPECT_EQ(box.path(), "Setup/ToolCalibration/Collecting");
}

TEST(SetupTeleop, GivenTheScaleFromTheConfigWhenTheHandleMovesThenTheTipFollowsThatScale) {
  reg::SetupConfig sc;
  sc.teleop_scale = 0.5;
  TeleopBox box(sc);
  box.ticks(200);
  const kin::Vec3 before = box.fk().tip;
  box.move_hand(kin::Vec3(0.0, -0.008, 0.0), 2.0);
  box.ticks(600);
  EXPECT_NEAR((box.fk().tip - before).y(), -0.004, 2e-5);
}

TEST(SetupTeleop, GivenAFastHandleWhenItJumpsThenTheTipSpeedStaysUnderTheSetupLimit) {
  TeleopBox box;
  box.ticks(200);
  const kin::Vec3 start = box.fk().tip;
  std::vector<kin::Vec3> tips;
  tips.reserve(3000);
  box.move_hand(kin::Vec3(0.0, 0.0, 0.040), 0.1, [&] { tips.push_back(box.fk().tip); });  // 750 mm/s at the peak
  for (int k = 0; k < 2000; ++k) box.tick(), tips.push_back(box.fk().tip);
  const double top = fastest(tips, [](const kin::Vec3& a, const kin::Vec3& b) { return (b - a).norm(); });
  const kin::Vec3 last = tips.back();
  std::printf("[ figure ] fastest tip speed %.3f mm/s (limit 10), tip travel %.3f mm for 40 mm of handle\n", top * 1e3,
              (last - start).norm() * 1e3);
  EXPECT_LE(top, 0.010 * 1.001) << "max_tip_speed_mm_s = 10";
  EXPECT_GT(top, 0.009) << "the clamp, not a stall, limited it";
  EXPECT_GT((last - start).z(), 0.0005) << "the tip went the hand's way";
  EXPECT_LT((last - start).norm(), 0.008) << "the hand ran ahead: re-anchored, no lurch up to the full 8 mm later";
}

TEST(SetupTeleop, GivenAnIdleHandleWithTremorAndDriftThenTheToolHoldsStillAndMayBeRecorded) {
  TeleopBox box;
  box.ticks(100);
  const kin::Vec3 before = box.fk().tip;
  const kin::Vec3 home = box.hand;
  for (int k = 0; k < 4000; ++k) {  // 0.3 mm of 9 Hz tremor and 0.5 mm/s of drift, as the simulated novice
    const double t = k * kDt;
    box.hand = home + kin::Vec3(0.0005 * t + 0.0003 * std::sin(2 * M_PI * 9 * t), 0.0003 * std::sin(2 * M_PI * 11.7 * t + 1), 0);
    box.tick();
    ASSERT_FALSE(box.ctrl->live().teleop) << "engaged by tremor or drift at " << t << " s";
  }
  EXPECT_LT((box.fk().tip - before).norm(), 1e-9);
  EXPECT_TRUE(box.ctrl->setup_still());
  EXPECT_EQ(box.say(control::CommandKind::calibrate, "add").rfind("ok calibrate add", 0), 0u);
}

// ------------------------------------------------------------------------------- pivot mode

TEST(SetupTeleop, GivenPivotModeWhenTheHandleSwingsThenTheTipHoldsTheShaftTurnsAtTheRateLimitAndTogglesAreEvents) {
  TeleopBox box;
  box.ticks(200);
  box.buttons = 1u << 1;  // [setup] pivot_button = 1
  box.tick();
  box.buttons = 0;
  box.tick();
  EXPECT_TRUE(box.ctrl->live().pivot);
  EXPECT_EQ(box.sink.count(telemetry::SetupAction::pivot_mode), 1);
  const kin::ChainState start = box.fk();
  std::vector<kin::Vec3> shafts;
  shafts.reserve(4000);
  double worst_tip = 0.0;
  auto watch = [&] {
    const kin::ChainState s = box.fk();
    worst_tip = std::max(worst_tip, (s.tip - start.tip).norm());
    shafts.push_back(s.shaft_direction);
  };
  box.move_hand(kin::Vec3(0.0, 0.020, 0.0), 0.5, watch);  // 20 mm ⟂ the shaft at the 50 mm lever: 21.8°, faster than 10°/s
  for (int k = 0; k < 3000; ++k) box.tick(), watch();
  const double turned = deg(angle(start.shaft_direction, box.fk().shaft_direction));
  const double rate = deg(fastest(shafts, [](const kin::Vec3& a, const kin::Vec3& b) { return angle(a, b); }));
  std::printf("[ figure ] pivot: shaft turned %.2f deg, fastest %.3f deg/s (limit 10), tip moved %.2e mm\n", turned, rate,
              worst_tip * 1e3);
  EXPECT_NEAR(turned, deg(std::atan2(0.020, 0.050)), 0.05) << "the hand moves the shaft 50 mm behind the tip";
  EXPECT_LE(rate, 10.0 * 1.001) << "max_pivot_rate_deg_s = 10";
  EXPECT_GT(rate, 9.0);
  EXPECT_LT(worst_tip, 1e-5) << "the tip stays where pivot mode froze it (the model tip: the true one creeps by the TCP error)";
  // The shaft swung with the hand: its back (behind the tip) went +y, so it points −y.
  EXPECT_LT(box.fk().shaft_direction.y(), -0.3);
  box.buttons = 1u << 1;
  box.tick();
  box.buttons = 0;
  box.tick();
  EXPECT_FALSE(box.ctrl->live().pivot);
  ASSERT_EQ(box.sink.count(telemetry::SetupAction::pivot_mode), 2);
  int on = -1, off = -1;
  for (int k = 0; k < box.sink.n; ++k) {
    const telemetry::EventRecord& e = box.sink.events[static_cast<std::size_t>(k)];
    if (e.kind != telemetry::EventKind::setup || e.subject != static_cast<std::uint8_t>(telemetry::SetupAction::pivot_mode)) continue;
    (e.index == 1 ? on : off) = k;
    EXPECT_NE(std::string(e.text.data()).find("pivot mode"), std::string::npos) << e.text.data();
  }
  EXPECT_LT(on, off) << "on, then off";
  // Translate again: the handle moves the tip, the new orientation kept.
  const kin::ChainState t0 = box.fk();
  box.move_hand(kin::Vec3(0.0, 0.010, 0.0), 2.0);
  box.ticks(600);
  EXPECT_NEAR((box.fk().tip - t0.tip).y(), 0.002, 2e-5);
  EXPECT_LT(deg(angle(t0.shaft_direction, box.fk().shaft_direction)), 0.01);
}

// ------------------------------------------------------------------------------- console and recording

TEST(SetupTeleop, GivenTheHandleCommandingMotionWhenRecordingOrJoggingThenRefusedAndOnceItRestsBothWork) {
  TeleopBox box;
  box.ticks(200);
  std::string add, jog;
  box.move_hand(kin::Vec3(0.010, 0.0, 0.0), 1.0, [&] {
    if (box.ctrl->live().teleop && add.empty()) {
      add = box.say(control::CommandKind::calibrate, "add");
      jog = box.say(control::CommandKind::jog, "tip 0 0 1");
    }
  });
  EXPECT_NE(add.find("refused: calibrate add: the handle is commanding motion"), std::string::npos) << add;
  EXPECT_NE(jog.find("refused: jog: the handle is moving the tool"), std::string::npos) << jog;
  EXPECT_FALSE(box.ctrl->setup_still());
  ASSERT_TRUE(box.still()) << "the handle rests: still after its 0.3 s and the still window";
  EXPECT_FALSE(box.ctrl->live().teleop);
  EXPECT_EQ(box.say(control::CommandKind::calibrate, "add").rfind("ok calibrate add", 0), 0u);
  EXPECT_EQ(box.say(control::CommandKind::jog, "tip 0 0 1").rfind("ok jog tip", 0), 0u);
}

TEST(SetupTeleop, GivenAConsoleMoveUnderWayWhenTheHandleMovesThenTheMoveIgnoresItAndNothingJumpsAfter) {
  TeleopBox box;
  box.ticks(200);
  const kin::Vec3 start = box.fk().tip;
  ASSERT_EQ(box.say(control::CommandKind::jog, "tip 0 0 -3").rfind("ok jog tip", 0), 0u);
  box.move_hand(kin::Vec3(0.0, 0.015, 0.0), 0.3);
  for (int k = 0; k < 5000 && box.ctrl->runner().machine().is_in(&PM::setup) && !box.ctrl->setup_still(); ++k) box.tick();
  const kin::Vec3 end = box.fk().tip;
  EXPECT_NEAR((end - start).z(), -0.003, 1e-5) << "the jog's goal";
  EXPECT_NEAR((end - start).y(), 0.0, 1e-5) << "the handle did not drive during the move";
  box.ticks(1500);  // the handle holds still where it went: its anchors followed it
  EXPECT_LT((box.fk().tip - end).norm(), 1e-9);
}

TEST(SetupTeleop, GivenASolvedCalibrationWithoutASecondPointWhenTheHandleMovesThenTheToolHolds) {
  TeleopBox box;
  box.ticks(200);
  ASSERT_TRUE(box.ctrl->runner().command_signal(kCalibrated, 0).accepted);  // what calibrate solve posts
  box.tick();
  ASSERT_EQ(box.path(), "Setup/ToolCalibration/Solved");
  EXPECT_FALSE(box.ctrl->setup_teleop_allowed()) << "only Collecting/Touching (and the axis's second pose set)";
  const kin::Vec3 before = box.fk().tip;
  box.move_hand(kin::Vec3(0.010, 0.010, 0.0), 1.0);
  box.ticks(500);
  EXPECT_LT((box.fk().tip - before).norm(), 1e-9);
  EXPECT_FALSE(box.ctrl->live().teleop);
  box.ctrl->runner().command_signal(kCalReopen);  // calibrate invalidate's signal: back to Collecting
  box.tick();
  EXPECT_EQ(box.path(), "Setup/ToolCalibration/Collecting");
  EXPECT_TRUE(box.ctrl->setup_teleop_allowed());
  box.move_hand(kin::Vec3(-0.010, 0.0, 0.0), 2.0);
  box.ticks(600);
  EXPECT_NEAR((box.fk().tip - before).x(), -0.002, 2e-5) << "the handle drives again from where it rested";
}

// ------------------------------------------------------------------------------- heap

TEST(SetupTeleop, GivenTheHandleDrivingInBothModesWhenTickingThenTheSetupTickAllocatesNothing) {
  TeleopBox box;
  box.ticks(200);
  box.move_hand(kin::Vec3(0.002, 0.0, 0.0), 0.2);  // warm: every path touched once
  testing::ThreadAllocationScope scope;
  box.move_hand(kin::Vec3(0.010, 0.005, 0.0), 1.0);
  box.buttons = 1u << 1;
  box.ticks(2);
  box.buttons = 0;
  box.move_hand(kin::Vec3(-0.010, 0.0, 0.0), 1.0);
  box.ticks(500);
  box.buttons = 1u << 1;
  box.ticks(2);
  box.buttons = 0;
  box.ticks(500);
  EXPECT_EQ(scope.count(), 0u) << "teleop, pivot mode, toggles, their events";
  EXPECT_EQ(box.sink.count(telemetry::SetupAction::pivot_mode), 2);
}

// ------------------------------------------------------------------------------- register goto

TEST(RegisterGoto, GivenThreeFitTouchesWhenGotoAFourthThenTheToolStandsOff5mmAlongItsApproach) {
  TeleopBox box;
  box.calibrated();
  auto touch = [&](const char* name) {
    EXPECT_TRUE(box.still());
    const std::string r = box.say(control::CommandKind::reg, std::string("touch ") + name);
    EXPECT_EQ(r.rfind("ok register touch", 0), 0u) << r;
  };
  EXPECT_NE(box.say(control::CommandKind::reg, "goto F4").find("refused: register goto F4: a provisional fit needs 3 fit touches (have 0)"),
            std::string::npos);
  touch("F1");
  ASSERT_EQ(box.say(control::CommandKind::jog, "tip 5 0 0").rfind("ok", 0), 0u);
  touch("F2");
  ASSERT_EQ(box.say(control::CommandKind::jog, "tip -5 5 0").rfind("ok", 0), 0u);
  const std::string two = box.say(control::CommandKind::reg, "goto F4");
  EXPECT_NE(two.find("needs 3 fit touches (have 2)"), std::string::npos) << two;
  touch("F3");
  const std::string unknown = box.say(control::CommandKind::reg, "goto F9");
  EXPECT_NE(unknown.find("refused: register goto F9: fiducial unknown; the scenario has F1"), std::string::npos) << unknown;
  const std::string far = box.say(control::CommandKind::reg, "goto F5");
  EXPECT_NE(far.find("refused: register goto F5: no joint solution"), std::string::npos) << far;
  const std::string go = box.say(control::CommandKind::reg, "goto F4");
  ASSERT_EQ(go.rfind("ok register goto F4: moving", 0), 0u) << go;
  EXPECT_NE(go.find("then register touch F4"), std::string::npos) << go;
  EXPECT_NE(box.say(control::CommandKind::reg, "goto F4").find("still moving"), std::string::npos);
  ASSERT_TRUE(box.still(60000));
  const kin::ChainState s = box.fk();
  const kin::Vec3 f4(0.220, 0.020, 0.170);
  std::printf("[ figure ] goto F4 (fake arm, exact touches): tip %.4f mm from the fiducial, shaft %.4f deg from its approach\n",
              (s.tip - f4).norm() * 1e3, deg(angle(s.shaft_direction, -kin::Vec3::UnitZ())));
  EXPECT_NEAR((s.tip - f4).norm(), 0.005, 1e-5);
  EXPECT_NEAR((s.tip - f4).z(), 0.005, 1e-5) << "out along its approach (+z: it is touched from above)";
  EXPECT_LT(deg(angle(s.shaft_direction, -kin::Vec3::UnitZ())), 0.01);
}

TEST(RegisterGoto, GivenToolCalibrationWhenGotoThenRefusedNamingWhereItWorks) {
  TeleopBox box;
  const std::string r = box.say(control::CommandKind::reg, "goto F4");
  EXPECT_NE(r.find("refused: register goto F4: only in Setup/Registration/Touching or Setup/Verification/Touching (the procedure is in "
                   "Setup/ToolCalibration/Collecting)"),
            std::string::npos)
      << r;
}

// ------------------------------------------------------------------------------- calibrate show

TEST(CalibrateShow, GivenAToolFileWithATwoPointAxisInUseThenShowSaysTheFilesAxisNotTheDesign) {
  TeleopBox box;
  kin::ToolFrame tool = box.cfg.chain.tool_frame();
  const kin::Vec3 x = tool.x_in_flange;
  tool.axis_in_flange = (Eigen::AngleAxisd(kin::deg_to_rad(0.5), x) * tool.axis_in_flange).normalized();
  reg::PivotResult p;
  p.status = reg::CalStatus::accepted;
  p.poses = 8;
  box.ctrl->session().install_calibration(std::move(p), tool);
  box.ctrl->install_tool(tool, true);  // what calibrate use installs (fsm/system_setup.cpp)
  const std::string r = box.say(control::CommandKind::calibrate, "show");
  EXPECT_NE(r.find("two-point axis 0.500° from the design (calibration file)"), std::string::npos) << r;
  EXPECT_EQ(r.find("design axis"), std::string::npos) << r;
  // The design tool's own frame reads as the design axis.
  box.ctrl->install_tool(box.cfg.chain.tool_frame(), true);
  EXPECT_NE(box.say(control::CommandKind::calibrate, "show").find("; design axis"), std::string::npos);
}

// ------------------------------------------------------------------------------- [setup]

constexpr const char* kFile = "config/registration.toml";

std::string setup_error(const std::string& text) {
  try {
    reg::parse_setup_config(text, kFile);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SetupConfig, GivenTheShippedFileWhenLoadedThenTheSpecDefaultsInSI) {
  const reg::SetupConfig c = reg::load_setup_config(testing::repo_path(kFile));
  EXPECT_DOUBLE_EQ(c.teleop_scale, 0.2);
  EXPECT_DOUBLE_EQ(c.max_tip_speed, 0.010);
  EXPECT_NEAR(c.max_pivot_rate, kin::deg_to_rad(10), 1e-15);
  EXPECT_EQ(c.pivot_button, 1);
  EXPECT_FALSE(c.allow_base_frame_scenario);
  const reg::SetupConfig d;
  EXPECT_DOUBLE_EQ(d.max_pivot_rate, c.max_pivot_rate) << "the struct's defaults are the file's";
  EXPECT_EQ(setup_error("[calibration]\nmin_poses = 4\n"), "(no error)") << "a file without [setup]: the defaults";
}

TEST(SetupConfig, GivenABadValueWhenLoadedThenFileLineColKeyRangeAndValueAreNamed) {
  const std::string shipped = testing::repo_text(kFile);
  struct Bad {
    const char* from;
    const char* to;
    const char* expect;
  } const bad[] = {
      {"teleop_scale = 0.2", "teleop_scale = 1.5", "setup.teleop_scale: expected a value in [0.05, 1], found 1.5"},
      {"max_tip_speed_mm_s = 10", "max_tip_speed_mm_s = 25", "setup.max_tip_speed_mm_s: expected a value in [1, 20] mm/s, found 25"},
      {"max_pivot_rate_deg_s = 10", "max_pivot_rate_deg_s = nan", "setup.max_pivot_rate_deg_s: expected a value in [1, 20] deg/s, found"},
      {"pivot_button = 1", "pivot_button = 8", "setup.pivot_button: expected a whole number in [0, 7], found 8"},
      {"allow_base_frame_scenario = false", "allow_base_frame_scenario = 1", "setup.allow_base_frame_scenario: expected true or false"},
      {"allow_base_frame_scenario = false", "", "setup.allow_base_frame_scenario: expected true or false, found nothing"},
      {"teleop_scale = 0.2", "teleop_scael = 0.2", "setup.teleop_scael: unknown key (did you mean 'teleop_scale'?)"},
  };
  for (const Bad& b : bad) {
    const std::string text = testing::replaced(shipped, b.from, b.to);
    const std::string msg = setup_error(text);
    EXPECT_EQ(msg.rfind(std::string(kFile) + ":", 0), 0u) << msg;
    EXPECT_NE(msg.find(b.expect), std::string::npos) << b.to << ": " << msg;
  }
  const std::string extra = setup_error(shipped + "\n[setup.more]\n");
  EXPECT_NE(extra.find("unknown key"), std::string::npos) << extra;
}

/// The notes pcnld prints at start for sim.toml with registration.toml's allow_base_frame_scenario.
std::vector<std::string> start_notes(bool allow, bool& skip) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / (allow ? "pcnl-setup-allow" : "pcnl-setup-deny");
  std::filesystem::create_directories(dir);
  const std::string reg = testing::replaced(testing::repo_text(kFile), "allow_base_frame_scenario = false",
                                            allow ? "allow_base_frame_scenario = true" : "allow_base_frame_scenario = false");
  std::FILE* f = std::fopen((dir / "registration.toml").string().c_str(), "w");
  std::fputs(reg.c_str(), f);
  std::fclose(f);
  config::BoxConfig cfg = config::load_box_config(testing::repo_path("config/sim.toml"));
  EXPECT_EQ(config::override_box_config(cfg, "virtual-time", ""), "");
  std::filesystem::copy_file(testing::repo_path("config/sim.toml"), dir / "sim.toml", std::filesystem::copy_options::overwrite_existing);
  cfg.file = (dir / "sim.toml").string();  // registration.toml is read beside the box config (its paths stay the repo's)
  std::vector<std::string> notes;
  SystemOptions o;
  o.log_file = (dir / "run.log").string();
  o.report = [&](const std::string& line) { notes.push_back(line); };
  System sys(std::move(cfg), o);
  skip = sys.controller().base_frame_skip();
  return notes;
}

TEST(SetupConfig, GivenAllowBaseFrameScenarioWhenPcnldStartsThenItSaysSoAndSkipsRegistrationForABaseFrameScenario) {
  bool skip = false;
  auto said = [](const std::vector<std::string>& notes) {
    for (const std::string& n : notes)
      if (n.find("allow_base_frame_scenario = true") != std::string::npos) return true;
    return false;
  };
  const std::vector<std::string> allowed = start_notes(true, skip);
  EXPECT_TRUE(said(allowed));
  EXPECT_TRUE(skip);
  const std::vector<std::string> denied = start_notes(false, skip);
  EXPECT_FALSE(said(denied)) << "false is the default: nothing to say";
}

// ------------------------------------------------------------------------------- on the simulated box

/// The phantom in its image frame (as test_setup_sim.cpp does).
std::string g_image_scenario;
void image_scenario(config::BoxConfig& cfg) { cfg.scenario = g_image_scenario; }
std::string write_image_phantom(const std::filesystem::path& dir) {
  // Every line of [frame] but its name and convention, which become the image frame's.
  std::string out, line;
  const std::string text = testing::repo_text("config/scenarios/phantom.toml");
  bool frame = false, had = false;
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t nl = text.find('\n', at);
    line = text.substr(at, nl == std::string::npos ? std::string::npos : nl - at);
    at = nl == std::string::npos ? text.size() : nl + 1;
    if (!line.empty() && line[0] == '[') frame = line == "[frame]";
    if (frame && (line.rfind("name", 0) == 0 || line.rfind("convention", 0) == 0)) continue;
    out += line + "\n";
    if (line == "[frame]") out += "name = \"image\"\nconvention = \"LPS\"\n", had = true;
  }
  if (!had) out += "\n[frame]\nname = \"image\"\nconvention = \"LPS\"\n";
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "phantom-image.toml").string();
  std::FILE* f = std::fopen(file.c_str(), "w");
  std::fputs(out.c_str(), f);
  std::fclose(f);
  return file;
}

TEST(RegisterGoto, GivenTheSimulatedPhantomWhenGotoAfterThreeTouchesThenTheTrueTipStands5mmFromTheTrueFiducial) {
  g_image_scenario = write_image_phantom(std::filesystem::temp_directory_path() / "pcnl-setup-goto");
  testing::SimRig rig("setup-goto", true, &image_scenario);
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  Reply r{};
  control::Command c;
  c.kind = control::CommandKind::setup;
  rig.ctrl->command(c, r);
  ASSERT_EQ(std::string(r.data()).rfind("ok", 0), 0u) << r.data();
  // GIVEN the true tool installed as the calibration (the calibration's own accuracy is
  // test_setup_sim's), in Registration.
  hal::PhantomTruth truth;
  ASSERT_TRUE(rig.sys->world().truth(truth));
  reg::PivotResult p;
  p.status = reg::CalStatus::accepted;
  p.poses = 8;
  rig.ctrl->session().install_calibration(std::move(p), truth.tool);
  rig.ctrl->install_tool(truth.tool, true);
  ASSERT_TRUE(rig.ctrl->runner().command_signal(kCalibrated, 1).accepted);
  rig.tick();
  ASSERT_EQ(rig.state(), "Setup/Registration/Touching");
  auto still = [&] {
    for (int k = 0; k < 400000; ++k) {
      rig.tick();
      if (rig.ctrl->setup_still()) return true;
    }
    return false;
  };
  const plan::Scenario& scen = *rig.sys->scenario();
  std::vector<const plan::Fiducial*> fit;
  for (const plan::Fiducial& f : scen.fiducials)
    if (f.role == plan::Fiducial::Role::fit) fit.push_back(&f);
  ASSERT_GE(fit.size(), 4u);
  auto reg_say = [&](const std::string& text) {
    control::Command k;
    k.kind = control::CommandKind::reg;
    std::snprintf(k.text.data(), k.text.size(), "%s", text.c_str());
    Reply out{};
    rig.ctrl->command(k, out);
    return std::string(out.data());
  };
  for (int i = 0; i < 3; ++i) {
    Reply out{};
    rig.ctrl->sim_touch(rig.sys->world(), ("touch " + fit[static_cast<std::size_t>(i)]->name).c_str(), out);
    ASSERT_EQ(std::string(out.data()).rfind("ok", 0), 0u) << out.data();
    ASSERT_TRUE(still()) << fit[static_cast<std::size_t>(i)]->name;
    const std::string t = reg_say("touch " + fit[static_cast<std::size_t>(i)]->name);
    ASSERT_EQ(t.rfind("ok register touch", 0), 0u) << t;
  }
  const plan::Fiducial& f = *fit[3];
  const std::string go = reg_say("goto " + f.name);
  ASSERT_EQ(go.rfind("ok register goto", 0), 0u) << go;
  EXPECT_NE(go.find("along its approach"), std::string::npos) << go;
  ASSERT_TRUE(still()) << "never still after " << go;
  kin::ChainState fk;
  rig.ctrl->runner().chain().forward(rig.ctrl->runner().snapshot().q_measured, 0.0, fk);
  const kin::Vec3 true_tip = fk.flange_rotation * truth.tool.tip_in_flange + fk.flange_position;
  const kin::Vec3 true_fid = truth.base_from_image(f.position);
  const kin::Vec3 away = truth.base_from_image.rotation * f.approach;
  const double dist = (true_tip - true_fid).norm();
  std::printf("[ figure ] sim goto %s: true tip %.3f mm from the true fiducial (stand-off 5), %.3f mm off its approach line\n",
              f.name.c_str(), dist * 1e3, ((true_tip - true_fid) - (true_tip - true_fid).dot(away) * away).norm() * 1e3);
  EXPECT_NEAR(dist, 0.005, 0.0005);
  EXPECT_GT((true_tip - true_fid).dot(away), 0.004) << "on the approach side";
}

}  // namespace
}  // namespace pcnl::fsm
