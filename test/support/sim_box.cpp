#include "test/support/sim_box.hpp"

#include <unistd.h>

#include <cstring>
#include <ctime>

#include <gtest/gtest.h>

#include "src/plan/scenario.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::testing {

namespace {

std::filesystem::path rig_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("pcnl-ctrl-" + name + "-" + std::to_string(getpid()));
  std::filesystem::create_directories(d);
  return d;
}

std::unique_ptr<fsm::System> build(bool compensate, void (*edit)(config::BoxConfig&), const std::filesystem::path& dir) {
  config::BoxConfig cfg = config::load_box_config(repo_path("config/sim.toml"));
  EXPECT_EQ(config::override_box_config(cfg, "virtual-time", ""), "");
  EXPECT_EQ(config::check_box_overrides(cfg), "");
  cfg.phases.compensate = compensate;
  if (edit) edit(cfg);
  fsm::SystemOptions o;
  o.log_file = (dir / "run.log").string();
  o.planned = &phantom_path();
  auto sys = std::make_unique<fsm::System>(std::move(cfg), o);
  EXPECT_TRUE(sys->bring_up());
  return sys;
}

}  // namespace

namespace {

/// The phantom planned once per process (small population), and its knee.
struct PhantomPlan {
  plan::Scenario scenario;
  plan::PlanResult result;
  int knee = -1;
};

const PhantomPlan& phantom_plan() {
  static const PhantomPlan p = [] {
    PhantomPlan q{plan::load_scenario(repo_path("config/scenarios/phantom.toml")), {}, -1};
    plan::PlannerSettings o = q.scenario.planner;
    o.population = 60, o.generations = 60, o.seed = 3;
    q.result = plan::plan(q.scenario, 0, 0, o, 2);
    q.knee = plan::pick(q.result.front, plan::PickMode::knee);
    return q;
  }();
  return p;
}

}  // namespace

const plan::PlannedPath& phantom_path() {
  static const plan::PlannedPath path = [] {
    const PhantomPlan& q = phantom_plan();
    plan::PlannedPath p;
    p.candidate = SimRig::kCandidate;
    p.control = q.result.front[static_cast<std::size_t>(q.knee)].control;
    return p;
  }();
  return path;
}

int write_phantom_path_file(const std::string& file, int entry, int target) {
  const plan::Scenario s = plan::load_scenario(repo_path("config/scenarios/phantom.toml"));
  plan::PlannerSettings o = s.planner;
  o.population = 60, o.generations = 60, o.seed = 3;
  const plan::PlanResult r = plan::plan(s, entry, target, o, 2);
  const int k = plan::pick(r.front, plan::PickMode::knee);
  plan::write_path_file(file, s, r, k, "knee");
  return k;
}

SimRig::SimRig(const std::string& name, bool compensate, void (*edit)(config::BoxConfig&))
    : dir(rig_dir(name)),
      sys(build(compensate, edit, dir)),
      ctrl(&sys->controller()),
      cfg(sys->config()),
      safety(sys->safety()),
      route(*sys->route()) {
  sys->begin_loop();
}

SimRig::~SimRig() {
  sys.reset();
  std::filesystem::remove_all(dir);
}

void SimRig::tick() {
  const std::int64_t now = sys->advance();
  if (!tick_times) {
    sys->tick(now);
    return;
  }
  timespec a, b;
  clock_gettime(CLOCK_MONOTONIC, &a);
  sys->tick(now);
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

hal::sim::SimWorld& SimRig::sim() { return dynamic_cast<hal::sim::SimWorld&>(sys->world()); }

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
  sys->close_log();
  return telemetry::read_log((dir / "run.log").string());
}

}  // namespace pcnl::testing
