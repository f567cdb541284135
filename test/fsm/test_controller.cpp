// The whole controller on the simulated box, on virtual time: the HAL factory's simulated
// backends behind their real drivers (the Meca500 model behind the TCP protocol code, the
// byte-level Falcon with a simulated operator, the CAN node over a socketpair), the phase
// controllers along a planned phantom path with bending compensation, and the telemetry log.
// The procedure reaches the stone and retracts; faults injected mid-phase end in the right
// safe state with the log intact; the tick allocates nothing over 10 000 ticks.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <memory>

#include <gtest/gtest.h>

#include "fsm/controller.hpp"
#include "hal/box.hpp"
#include "hal/telemetry/log_writer.hpp"
#include "src/bend/bend_config.hpp"
#include "src/config/box_config.hpp"
#include "src/config/robot_config.hpp"
#include "src/plan/access.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/safety/safety_config.hpp"
#include "src/telemetry/report.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::fsm {
namespace {

using namespace std::string_literals;

class LogSink final : public TelemetrySink {
 public:
  explicit LogSink(hal::TelemetryLog& l) : l_(l) {}
  bool record(const telemetry::TickRecord& r) noexcept override { return l_.record(r); }
  void request_flush() noexcept override { l_.request_flush(); }
  hal::TelemetryLog& l_;
};

// The phantom path, planned once for the whole suite (a small population: this is about the
// controller, not the planner).
const std::vector<kin::Vec3>& phantom_path() {
  static const std::vector<kin::Vec3> path = [] {
    const plan::Scenario s = plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml"));
    plan::PlannerSettings o = s.planner;
    o.population = 60, o.generations = 60, o.seed = 3;
    const plan::PlanResult r = plan::plan(s, 0, 0, o, 2);
    const int k = plan::pick(r.front, plan::PickMode::knee);
    return plan::sample_path(r.front[static_cast<std::size_t>(k)].control, 400);
  }();
  return path;
}

struct Rig {
  explicit Rig(const std::string& name, bool compensate = true) {
    cfg = config::load_box_config(testing::repo_path("config/sim.toml"));
    cfg.loop.virtual_time = true;
    robot = config::load_robot_config(cfg.robot);
    safety = safety::load_safety_limits(cfg.safety);
    const bend::BendConfig bc = bend::load_bend_config(cfg.bending);
    model = std::make_unique<bend::BeamModel>(*bc.find_tool("needle"), bc.tissue, bc.elements);
    plan::AccessOptions ao;
    if (compensate) {
      ao.model = model.get();
      ao.comp = bc.compensation;
      ao.comp.max_offset = 0.5 * safety.rcm_max_deviation;
    }
    const kin::RcmIk ik(robot.chain, *robot.find_limits("default"), robot.ik);
    route = plan::prepare_access(phantom_path(), kin::Vec3::UnitZ(), ik, ao);
    box = hal::make_box(cfg);
    dir = std::filesystem::temp_directory_path() / ("pcnl-ctrl-" + name + "-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    std::string why;
    EXPECT_TRUE(log.open((dir / "run.log").string(), box.clock->now_ns(), why)) << why;
    ctrl = std::make_unique<Controller>(RunnerDevices{*box.haptic, *box.arm, *box.node}, robot.chain,
                                        *robot.find_limits("default"), robot.ik, safety, cfg.teleop, cfg.phases,
                                        cfg.loop.period, &sink);
    ctrl->measure_cpu_time(true);
    ctrl->set_route(&route, 7);
    for (hal::Device* d : {static_cast<hal::Device*>(box.arm.get()), static_cast<hal::Device*>(box.haptic.get()),
                           static_cast<hal::Device*>(box.node.get())}) {
      EXPECT_EQ(d->configure(), hal::HalStatus::ok) << d->last_error();
      EXPECT_EQ(d->activate(), hal::HalStatus::ok) << d->last_error();
      box.sim->sync_clock();
    }
    ctrl->start();
  }
  ~Rig() {
    log.close();
    std::filesystem::remove_all(dir);
  }
  /// One loop iteration: the world, then the tick.
  void tick() {
    box.clock->set(box.clock->now_ns() + 1'000'000);
    hal::OperatorView v;
    const PhaseLive& l = ctrl->live();
    v.tip = l.tip;
    const MotionMode m = ctrl->runner().machine().motion_mode();
    if (m == MotionMode::align) v.task = hal::OperatorView::Task::centre_handle;
    if (m == MotionMode::teleop) {  // the operator steers toward the stone
      v.task = hal::OperatorView::Task::follow;
      const kin::Vec3 d = route.stone - aim;
      aim = d.norm() < 6e-6 ? route.stone : kin::Vec3(aim + 6e-6 * d.normalized());
      v.aim = aim;
    } else {
      aim = l.tip;
    }
    box.sim->step(v);
    ctrl->tick(box.clock->now_ns());
  }
  bool run_until(const char* state, int max_ticks) {
    for (int k = 0; k < max_ticks; ++k) {
      tick();
      if (std::strstr(ctrl->runner().status().path.data(), state)) return true;
    }
    return false;
  }
  std::string command(control::CommandKind k, int arg = 0) {
    Reply r{};
    ctrl->command(control::Command{k, arg}, r);
    return r.data();
  }
  std::string state() const { return ctrl->runner().status().path.data(); }
  /// Standby → select → step to the given place.
  void walk_to_teleop() {
    ASSERT_TRUE(run_until("Standby", 3000)) << state();
    ASSERT_EQ(command(control::CommandKind::select_path, 7).rfind("ok", 0), 0u);
    ASSERT_EQ(command(control::CommandKind::step), "ok step: Procedure/Incision/Approach");
    ASSERT_TRUE(run_until("AwaitIncision", 30000)) << state();
    ASSERT_EQ(command(control::CommandKind::step).rfind("ok", 0), 0u);
    ASSERT_TRUE(run_until("AtCalyx", 30000)) << state();
    ASSERT_EQ(command(control::CommandKind::step).rfind("ok", 0), 0u);
    ASSERT_TRUE(run_until("Navigation/Teleop", 20000)) << state();
  }
  telemetry::LogContents close_and_read() {
    log.close();
    return telemetry::read_log((dir / "run.log").string());
  }

  config::BoxConfig cfg;
  config::RobotConfig robot;
  safety::SafetyLimits safety;
  std::unique_ptr<bend::BeamModel> model;
  plan::AccessRoute route;
  hal::Box box;
  std::filesystem::path dir;
  hal::TelemetryLog log;
  LogSink sink{log};
  std::unique_ptr<Controller> ctrl;
  kin::Vec3 aim = kin::Vec3::Zero();
};

TEST(Controller, TheSimulatedProcedureReachesTheStoneAndRetracts) {
  Rig rig("procedure");
  rig.walk_to_teleop();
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
}

struct Fault {
  const char* name;
  void (*inject)(hal::SimWorld&);
  const char* safe_state;
  safety::Interlock why;
  bool device_down = false;  ///< seen as the device going down (its heartbeat's reaction), not a latch
};

class ControllerFault : public ::testing::TestWithParam<Fault> {};

TEST_P(ControllerFault, MidPhaseEndsInTheSafeStateWithTheLogIntact) {
  const Fault& f = GetParam();
  Rig rig(f.name);
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, 7).rfind("ok", 0), 0u);
  rig.command(control::CommandKind::step);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  rig.command(control::CommandKind::step);
  for (int k = 0; k < 4000; ++k) rig.tick();  // mid-puncture: the needle is in the tissue
  ASSERT_TRUE(rig.state().find("Puncture/Inserting") != std::string::npos) << rig.state();
  const std::uint64_t before = rig.ctrl->ticks();
  f.inject(*rig.box.sim);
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
  if (!f.device_down) EXPECT_TRUE(c.records.back().interlocks & safety::bit(f.why));
}

INSTANTIATE_TEST_SUITE_P(
    Sim, ControllerFault,
    ::testing::Values(Fault{"emulator_drop", [](hal::SimWorld& w) { w.drop_arm_link(); }, "Fault/ControlledStop",
                            safety::Interlock::heartbeat_arm, true},
                      Fault{"falcon_unplug", [](hal::SimWorld& w) { w.unplug_haptic(); }, "Fault/SafeHold",
                            safety::Interlock::heartbeat_haptic},
                      Fault{"can_heartbeat_loss", [](hal::SimWorld& w) { w.silence_node_heartbeat(true); },
                            "Fault/ControlledStop", safety::Interlock::heartbeat_can_node},
                      Fault{"estop", [](hal::SimWorld& w) { w.press_estop(true); }, "Fault/EStop",
                            safety::Interlock::estop_chain}),
    [](const ::testing::TestParamInfo<Fault>& i) { return std::string(i.param.name); });

TEST(Controller, TenThousandTicksWithEverySimulatedBackendAllocateNothing) {
  Rig rig("alloc");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  rig.command(control::CommandKind::select_path, 7);
  rig.command(control::CommandKind::step);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  rig.command(control::CommandKind::step);
  for (int k = 0; k < 50; ++k) rig.tick();  // the insertion under way
  // 10 000 ticks through insertion (and on to the calyx): only the tick itself is counted —
  // the simulated world is the devices' side, like the real backends' I/O threads.
  std::uint64_t allocations = 0;
  for (int k = 0; k < 10000; ++k) {
    rig.box.clock->set(rig.box.clock->now_ns() + 1'000'000);
    rig.box.sim->step({});
    testing::ThreadAllocationScope scope;
    rig.ctrl->tick(rig.box.clock->now_ns());
    allocations += scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), 0u) << rig.state();
  EXPECT_GT(rig.ctrl->live().depth, 0.05) << "the 10 000 ticks went deep into the insertion";
}

}  // namespace
}  // namespace pcnl::fsm
