#include "test/support/sim_box.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <ctime>

#include <gtest/gtest.h>

#include "src/bend/bend_config.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::testing {

const std::vector<kin::Vec3>& phantom_path() {
  static const std::vector<kin::Vec3> path = [] {
    const plan::Scenario s = plan::load_scenario(repo_path("config/scenarios/phantom.toml"));
    plan::PlannerSettings o = s.planner;
    o.population = 60, o.generations = 60, o.seed = 3;
    const plan::PlanResult r = plan::plan(s, 0, 0, o, 2);
    const int k = plan::pick(r.front, plan::PickMode::knee);
    return plan::sample_path(r.front[static_cast<std::size_t>(k)].control, 400);
  }();
  return path;
}

SimRig::SimRig(const std::string& name, bool compensate) {
  cfg = config::load_box_config(repo_path("config/sim.toml"));
  cfg.loop.virtual_time = true;
  cfg.loop.stall_tolerance = 0;  // the real deadlines: virtual time never stalls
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
  ctrl = std::make_unique<fsm::Controller>(fsm::RunnerDevices{*box.haptic, *box.arm, *box.node}, robot.chain,
                                           *robot.find_limits("default"), robot.ik, safety, cfg.teleop, cfg.phases,
                                           cfg.loop.period, &sink);
  ctrl->measure_cpu_time(true);
  ctrl->set_route(&route, kCandidate);
  for (hal::Device* d : {static_cast<hal::Device*>(box.arm.get()), static_cast<hal::Device*>(box.haptic.get()),
                         static_cast<hal::Device*>(box.node.get())}) {
    EXPECT_EQ(d->configure(), hal::HalStatus::ok) << d->last_error();
    EXPECT_EQ(d->activate(), hal::HalStatus::ok) << d->last_error();
    box.sim->sync_clock();
  }
  ctrl->start();
}

SimRig::~SimRig() {
  log.close();
  std::filesystem::remove_all(dir);
}

void SimRig::tick() {
  box.clock->set(box.clock->now_ns() + 1'000'000);
  hal::OperatorView v;
  const fsm::PhaseLive& l = ctrl->live();
  v.tip = l.tip;
  const fsm::MotionMode m = ctrl->runner().machine().motion_mode();
  if (m == fsm::MotionMode::align) v.task = hal::OperatorView::Task::centre_handle;
  if (m == fsm::MotionMode::teleop) {  // the operator steers toward the stone at 6 mm/s
    v.task = hal::OperatorView::Task::follow;
    const kin::Vec3 d = route.stone - aim;
    aim = d.norm() < 6e-6 ? route.stone : kin::Vec3(aim + 6e-6 * d.normalized());
    v.aim = aim;
  } else if (m == fsm::MotionMode::insert_teleop) {  // along the planned route at 6 mm/s
    v.task = hal::OperatorView::Task::follow;
    if (!inserting) inserting = true, aim_s = 0;
    aim_s = std::min(route.route.back().s, aim_s + 6e-6);
    std::size_t i = 0;
    while (i + 1 < route.route.size() && route.route[i + 1].s <= aim_s) ++i;
    const plan::RoutePoint& a = route.route[i];
    const plan::RoutePoint& b = route.route[std::min(i + 1, route.route.size() - 1)];
    const double u = b.s > a.s ? (aim_s - a.s) / (b.s - a.s) : 0.0;
    aim = a.tip + u * (b.tip - a.tip);
    v.aim = aim;
  } else {
    aim = l.tip;
  }
  box.sim->step(v);
  if (!tick_times) {
    ctrl->tick(box.clock->now_ns());
    return;
  }
  timespec a, b;
  clock_gettime(CLOCK_MONOTONIC, &a);
  ctrl->tick(box.clock->now_ns());
  clock_gettime(CLOCK_MONOTONIC, &b);
  tick_times->push_back(static_cast<double>(b.tv_sec - a.tv_sec) + static_cast<double>(b.tv_nsec - a.tv_nsec) * 1e-9);
}

bool SimRig::run_until(const char* s, int max_ticks) {
  for (int k = 0; k < max_ticks; ++k) {
    tick();
    if (std::strstr(ctrl->runner().status().path.data(), s)) return true;
  }
  return false;
}

std::string SimRig::command(control::CommandKind k, int arg) {
  fsm::Reply r{};
  ctrl->command(control::Command{k, arg}, r);
  return r.data();
}

std::string SimRig::state() const { return ctrl->runner().status().path.data(); }

bool SimRig::walk_to_teleop() {
  bool ok = run_until("Standby", 3000);
  EXPECT_TRUE(ok) << state();
  ok = ok && command(control::CommandKind::select_path, kCandidate).rfind("ok", 0) == 0;
  ok = ok && command(control::CommandKind::step) == "ok step: Procedure/Incision/Approach";
  ok = ok && run_until("AwaitIncision", 30000);
  ok = ok && command(control::CommandKind::step).rfind("ok", 0) == 0;
  ok = ok && run_until("AtCalyx", 30000);
  ok = ok && command(control::CommandKind::step).rfind("ok", 0) == 0;
  ok = ok && run_until("Navigation/Teleop", 20000);
  EXPECT_TRUE(ok) << "walking to Navigation/Teleop stopped in " << state();
  return ok;
}

telemetry::LogContents SimRig::close_and_read() {
  log.close();
  return telemetry::read_log((dir / "run.log").string());
}

}  // namespace pcnl::testing
