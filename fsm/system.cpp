#include "fsm/system.hpp"

#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "fsm/fatal_path.hpp"
#include "hal/telemetry/log_files.hpp"
#include "src/config/config_error.hpp"
#include "src/config/format_text.hpp"
#include "src/field/field_config.hpp"
#include "src/field/field_file.hpp"
#include "src/plan/anatomy_regions.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/setup_config.hpp"
#include "src/safety/box_rules.hpp"

namespace pcnl::fsm {

namespace {

double seconds_since(const hal::Clock& c, std::int64_t t0) { return static_cast<double>(c.now_ns() - t0) * 1e-9; }

}  // namespace

class System::Sink final : public TelemetrySink {
 public:
  explicit Sink(hal::TelemetryLog& log) : log_(log) {}
  bool record(const telemetry::TickRecord& r) noexcept override { return log_.record(r); }
  void request_flush() noexcept override { log_.request_flush(); }
  bool event(const telemetry::EventRecord& e) noexcept override { return log_.event(e); }

 private:
  hal::TelemetryLog& log_;
};

System::System(config::BoxConfig cfg, SystemOptions options) : cfg_(std::move(cfg)), opt_(std::move(options)) {
  load_limits();
  prepare_route(opt_.planned);
  load_field();
  box_ = hal::make_box(cfg_);
  for (const std::string& b : box_.backends) note(b);
  log_.set_listener(opt_.journal);
  open_log(opt_.log_file);
  log_loaded_files();
  sink_ = std::make_unique<Sink>(log_);
  ctrl_ = std::make_unique<Controller>(RunnerDevices{*box_.haptic, *box_.arm, *box_.node}, robot_.chain, *limits_, robot_.ik,
                                       safety_, cfg_.teleop, cfg_.phases, cfg_.loop.period, *box_.tick_clock, sink_.get());
  if (plan_) ctrl_->set_route(plan_->route.get(), plan_->candidate);
  ctrl_->set_field(lookup_.get());
  if (opt_.puncture == PunctureMode::teleop) ctrl_->runner().set_puncture_mode(PunctureMode::teleop);
  if (scenario_) {  // the anatomy guarded at run time (src/plan/anatomy_regions.hpp)
    anatomy_ = std::make_unique<safety::Anatomy>(plan::anatomy_regions(*scenario_, safety_.region_query.max_iterations));
    anatomy_->guard_shaft = !plan_;  // tip only along a planned (curved) route: see guard_shaft
    ctrl_->runner().set_anatomy(anatomy_.get());
    note(config::format_text("anatomy: %d structures of %s guarded in the tick", anatomy_->count, cfg_.scenario.c_str()));
  }
  if (plan_ && plan_->route) box_.world->set_reference(plan_->reference);
  configure_setup();
  configure_setup_motion();
}

// [setup] of registration.toml beside the box config (src/reg/setup_config.hpp): the setup
// teleop, each fiducial's approach for `register goto`, and allow_base_frame_scenario — a
// base-frame scenario skips registration on real devices only when it is true, said at start.
void System::configure_setup_motion() {
  const std::string file = (std::filesystem::path(cfg_.file).parent_path() / "registration.toml").string();
  const reg::SetupConfig sc = std::filesystem::exists(file) ? reg::load_setup_config(file) : reg::SetupConfig{};
  std::vector<kin::Vec3> approaches;
  if (scenario_)
    for (const plan::Fiducial& f : scenario_->fiducials) approaches.push_back(f.approach);
  ctrl_->configure_setup_motion(sc, approaches.data(), static_cast<int>(approaches.size()));
  if (!sc.allow_base_frame_scenario) return;
  note("setup: [setup] allow_base_frame_scenario = true (" + file +
       "): a base-frame scenario is used without calibration or registration, on real devices too");
  if (!(scenario_ && scenario_->frame == plan::Frame::image)) ctrl_->set_base_frame_skip(true);
}

System::~System() { shutdown(); }

void System::note(const std::string& line) const {
  if (opt_.report) opt_.report(line);
}

// The robot, its joint-limit set, the safety limits with the box's allowances, the tool.
void System::load_limits() {
  robot_ = config::load_robot_config(cfg_.robot);
  limits_ = robot_.find_limits(cfg_.limits);
  if (!limits_)
    throw config::ConfigError(cfg_.file, "box.limits", 0, 0,
                              "no set \"" + cfg_.limits + "\" in " + robot_.file + " (it has " + robot_.limit_names() + ")");
  safety_ = safety::load_safety_limits(cfg_.safety);
  const safety::SafetyLimits file = safety_;
  if (safety::apply_tick_budget(safety_, cfg_.loop.tick_budget))
    note(config::format_text("tick budget %.1f ms from %s (safety.toml says %.1f ms): a host without real-time guarantees",
                safety_.tick_budget * 1e3, cfg_.file.c_str(), file.tick_budget * 1e3));
  if (safety::apply_stall_tolerance(safety_, cfg_.loop.stall_tolerance))
    note(
        config::format_text("device deadlines at least %.0f ms from %s (safety.toml: haptic %.0f, arm %.0f, CAN node %.0f ms): "
               "a simulated box on a host without real-time guarantees",
               cfg_.loop.stall_tolerance * 1e3, cfg_.file.c_str(), file.haptic_max_age * 1e3, file.arm_max_age * 1e3,
               file.can_node_max_age * 1e3));
  bend_ = bend::load_bend_config(cfg_.bending);
  tool_ = bend_.find_tool(cfg_.phases.tool);
  if (!tool_)
    throw config::ConfigError(cfg_.file, "phases.tool", 0, 0,
                              "no tool \"" + cfg_.phases.tool + "\" in " + bend_.file + " (it has " + bend_.tool_keys() + ")");
}

// The planned path, checked against its scenario, and the access route along it.
void System::prepare_route(const plan::PlannedPath* planned) {
  if (!cfg_.scenario.empty()) scenario_ = std::make_unique<plan::Scenario>(plan::load_scenario(cfg_.scenario));
  if (cfg_.path.empty() && !planned) {
    note("no path loaded (box.path, --path, or load-plan FILE on the console in Standby): the procedure cannot start yet");
    return;
  }
  if (!scenario_) throw config::ConfigError(cfg_.file, "box.scenario", 0, 0, "needed to check the path " + cfg_.path);
  const plan::PlannedPath path = planned ? *planned : plan::load_path_file(cfg_.path, *scenario_);
  const std::string file = planned ? "" : cfg_.path;
  // An image-frame path is in the patient's coordinates: its access route (IK along it, the
  // stand-off pose, the bending compensation) exists only once the registration has placed it
  // in the robot's frame (prepare_registered_geometry); until then the plan is the checked path.
  plan_ = scenario_->frame == plan::Frame::image ? unprepared_plan(path, file) : make_plan(path, file);
  for (const std::string& line : plan_->lines) note(line);
}

std::unique_ptr<LoadedPlan> System::unprepared_plan(const plan::PlannedPath& path, const std::string& file) const {
  auto p = std::make_unique<LoadedPlan>();
  p->path = path;
  p->file = file, p->candidate = path.candidate, p->entry = path.entry, p->target = path.target;
  p->lines.push_back(config::format_text("path #%d %s → %s: checked against %s (image frame); its access route is prepared once the "
                                         "registration has placed it in the robot's frame",
                                         p->candidate, path.entry.c_str(), path.target.c_str(), cfg_.scenario.c_str()));
  return p;
}

// The access route along a checked path (timed here: preparation is numerics and reads no
// clock) and the simulated operator's reference along it.
std::unique_ptr<LoadedPlan> System::make_plan(const plan::PlannedPath& path, const std::string& file) const {
  return make_plan(path, file, *scenario_, robot_.chain);
}

std::unique_ptr<LoadedPlan> System::make_plan(const plan::PlannedPath& path, const std::string& file,
                                              const plan::Scenario& scenario, const kin::ChainParams& chain) const {
  auto p = std::make_unique<LoadedPlan>();
  p->path = path;
  p->file = file, p->candidate = path.candidate, p->entry = path.entry, p->target = path.target;
  plan::AccessOptions ao;
  ao.standoff = cfg_.phases.standoff;
  ao.calyx_back_off = cfg_.phases.calyx_back_off;
  const bend::BeamModel model(*tool_, bend_.tissue, bend_.elements);
  if (cfg_.phases.compensate) {
    ao.model = &model;
    ao.comp = bend_.compensation;
    ao.comp.max_offset = safety::pivot_offset_limit(ao.comp.max_offset, safety_);
  }
  const kin::RcmIk ik(chain, *limits_, robot_.ik);
  const hal::SteadyClock wall;
  const std::int64_t t0 = wall.now_ns();
  p->route = std::make_unique<plan::AccessRoute>(
      plan::prepare_access(plan::sample_path(path.control, 400), scenario.skin.normal, ik, ao));
  const plan::AccessRoute& r = *p->route;
  p->lines.push_back(config::format_text("path #%d %s → %s: route of %zu points (%.1f mm to the calyx), %s; prepared in %.3f s", p->candidate,
                            path.entry.c_str(), path.target.c_str(), r.route.size(), r.route.back().s * 1e3,
                            r.compensated ? "bending-compensated" : "rigid tool", seconds_since(wall, t0)));
  if (r.compensated)
    p->lines.push_back(config::format_text("  compensation: largest predicted deflection %.2f mm, pivot offset %.2f mm, model error %.3f mm",
                              r.max_deflection * 1e3, r.max_offset * 1e3, r.max_model_error * 1e3));
  p->tips.reserve(r.route.size());
  for (const plan::RoutePoint& q : r.route) p->tips.push_back(q.tip);
  p->reference = {p->tips, r.nav};
  return p;
}

std::unique_ptr<LoadedPlan> System::prepare_plan(const std::string& file) const {
  if (!scenario_)
    throw config::ConfigError(cfg_.file, "box.scenario", 0, 0,
                              "load-plan " + file + ": this box has no scenario to check a plan against");
  // After a verified registration the plan goes into the base frame with the calibrated tool,
  // as the registration's own re-preparation did (fsm/system_setup.cpp). The geometry is copied
  // under the lock, which the loop only ever takes with try_lock.
  bool registered = false, calibrated = false;
  reg::Rigid t;
  kin::ToolFrame tool;
  std::uint64_t reg_hash = 0;
  {
    std::lock_guard<std::mutex> lock(geometry_mutex_);
    registered = geometry_registered_, calibrated = tool_calibrated_, t = geometry_from_scenario_, tool = tool_in_use_;
    reg_hash = registration_hash_;
  }
  const plan::PlannedPath path = plan::load_path_file(file, *scenario_);
  std::unique_ptr<LoadedPlan> p = registered ? make_registered_plan(path, file, t, tool, calibrated) : make_plan(path, file);
  p->registration_hash = registered ? reg_hash : 0;
  p->hash = telemetry::file_hash(file);
  if (lookup_) check_field_along(*p, p->lines);
  return p;
}

void System::install_plan(std::unique_ptr<LoadedPlan>& plan, Reply& out) noexcept {
  if (!plan || !plan->route) {
    std::snprintf(out.data(), out.size(), "error: load-plan: no plan was prepared");
    return;
  }
  if (!ctrl_->replace_route(plan->route.get(), plan->candidate, out)) return;
  box_.world->set_reference(plan->reference);
  if (anatomy_) anatomy_->guard_shaft = false;  // along a planned route: as the constructor's
  plan_.swap(plan);
  update_path_tre();
  const LoadedPlan& p = *plan_;
  std::snprintf(out.data(), out.size(),
                "ok load-plan: path #%d %s → %s from %s, re-checked against %s; route of %zu points (%.1f mm to the calyx): "
                "select-path %d",
                p.candidate, p.entry.c_str(), p.target.c_str(), p.file.c_str(), cfg_.scenario.c_str(), p.route->route.size(),
                p.route->route.back().s * 1e3, p.candidate);
}

telemetry::EventRecord plan_loaded_event(const LoadedPlan& p) {
  telemetry::EventRecord e;
  e.kind = telemetry::EventKind::plan;
  e.hash = p.hash;
  e.say("path %s (load-plan, candidate %d)", p.file.c_str(), p.candidate);
  return e;
}

// The guidance field, refused unless it covers the navigation route (calyx → stone, where the
// teleop phase renders it) with config/field.toml's [load] margin beside the box config, and
// unless its forces there at rest stay within force_factor × safety guidance_max_n (a field
// built from a demonstration in millimetres reads kilonewtons).
void System::load_field() {
  if (cfg_.field.empty()) return;
  grid_ = field::load_field(cfg_.field);
  field_cfg_file_ = (std::filesystem::path(cfg_.file).parent_path() / "field.toml").string();
  if (!std::filesystem::exists(field_cfg_file_))
    throw config::ConfigError(
        cfg_.file, "box.field", 0, 0,
        "the field " + cfg_.field + " is checked with [load] of " + field_cfg_file_ + ", which does not exist");
  field_cfg_ = field::load_field_config(field_cfg_file_);
  lookup_ = std::make_unique<field::FieldLookup>(grid_, field::OutsidePolicy::zero_force, 0.9 * safety_.guidance_force_max);
  if (!plan_ || !plan_->route) {
    note("guidance field " + cfg_.field + (plan_ ? " (no route to check it along before the registration: it is checked then)"
                                                 : " (no route to check it along yet: load-plan checks it)"));
    return;
  }
  check_field_along(*plan_, plan_->lines);
  note(plan_->lines.back());
}

// The field along a plan's navigation route: refused (ConfigError) unless it covers it with
// the margin and its forces there stay within the clamp; the line saying so into `lines`.
void System::check_field_along(const LoadedPlan& p, std::vector<std::string>& lines) const {
  const double limit = field_cfg_.force_factor * safety_.guidance_force_max;
  const field::RouteCheck c = field::check_route(grid_, p.route->nav, field_cfg_.route_margin, limit);
  const std::string route = config::format_text("the navigation route of path #%d in %s (%zu points, calyx → stone)", p.candidate,
                                   p.file.empty() ? "the given plan" : p.file.c_str(), p.route->nav.size());
  const std::string at =
      config::format_text("point %zu (%.1f, %.1f, %.1f) mm", c.index, c.point.x() * 1e3, c.point.y() * 1e3, c.point.z() * 1e3);
  if (c.fault == field::RouteCheck::Fault::outside)
    throw config::ConfigError(
        cfg_.field, "", 0, 0,
        config::format_text("does not cover %s with the %.1f mm margin (%s [load] route_margin_mm): %s is %.1f mm inside "
               "the grid",
               route.c_str(), field_cfg_.route_margin * 1e3, field_cfg_file_.c_str(), at.c_str(), c.depth * 1e3));
  if (c.fault == field::RouteCheck::Fault::force)
    throw config::ConfigError(
        cfg_.field, "", 0, 0,
        config::format_text("expected forces along %s at most %.1f N (%s [load] force_factor %.3g × the clamp guidance_max_n %.3g N of "
               "%s), found %.4g N at %s: built in the wrong units?",
               route.c_str(), limit, field_cfg_file_.c_str(), field_cfg_.force_factor, safety_.guidance_force_max,
               cfg_.safety.c_str(), c.largest_force, at.c_str()));
  lines.push_back(config::format_text("guidance field %s: covers %s with %.1f mm to spare, largest |F| %.2f N", cfg_.field.c_str(),
                         route.c_str(), c.depth * 1e3, c.largest_force));
}

// `--log FILE` names the one file (created or truncated); otherwise a new run log in [log] dir
// with its `latest` link and retention (hal/telemetry/log_files.hpp), each step said.
void System::open_log(const std::string& file) {
  if (file.empty()) {
    const hal::RunLogStart s = hal::start_run_log(cfg_.log_dir, static_cast<std::uint64_t>(cfg_.log_keep));
    log_file_ = s.file;
    run_log_ = true;
    if (!s.last_failed.empty()) note("log: kept " + s.last_failed + ", the last run that did not close cleanly");
    if (!s.removed.empty())
      note(config::format_text("log: removed the %zu oldest run logs (%.0f MB, %s to %s) to keep [log] keep_mb %.0f MB", s.removed.size(),
                  static_cast<double>(s.removed_bytes) * 1e-6, s.removed.front().c_str(), s.removed.back().c_str(),
                  cfg_.log_keep * 1e-6));
    for (const std::string& p : s.problems) note("log: " + p);
  } else {
    log_file_ = file;
    const std::filesystem::path dir = std::filesystem::path(file).parent_path();
    std::filesystem::create_directories(dir.empty() ? "." : dir);
  }
  std::string why;
  if (!log_.open(log_file_, box_.clock->now_ns(), why)) throw std::runtime_error(why);
}

void System::post_event(telemetry::EventRecord e) {
  e.t_ns = box_.clock->now_ns();
  log_.post(e);
}

// The files this box was made from, each with the FNV-1a 64 of its bytes: a log names exactly
// what it ran with.
void System::log_loaded_files() {
  const struct {
    const std::string& file;
    const char* role;
    telemetry::EventKind kind;
  } files[] = {{cfg_.file, "box config", telemetry::EventKind::config}, {cfg_.robot, "robot", telemetry::EventKind::config},
               {cfg_.safety, "safety", telemetry::EventKind::config},   {cfg_.bending, "bending", telemetry::EventKind::config},
               {cfg_.scenario, "scenario", telemetry::EventKind::plan}, {cfg_.path, "path", telemetry::EventKind::plan},
               {cfg_.field, "field", telemetry::EventKind::plan}};
  for (const auto& [file, role, kind] : files) {
    if (file.empty()) continue;
    telemetry::EventRecord e;
    e.kind = kind;
    e.hash = telemetry::file_hash(file);
    e.say("%s %s", role, file.c_str());
    post_event(e);
  }
  if (opt_.planned && cfg_.path.empty()) {
    telemetry::EventRecord e;
    e.kind = telemetry::EventKind::plan;
    e.say("path planned in-process, candidate %d (no file)", plan_ ? plan_->candidate : -1);
    post_event(e);
  }
}

namespace {

struct NamedDevice {
  hal::Device* d;
  const char* what;
};

/// One lifecycle step on every device, each reported; the names of those that failed
/// ("haptic, safety node"), "" when all succeeded.
template <typename Step, typename Note, typename Failed>
std::string on_each(const NamedDevice (&devices)[hal::kDeviceCount], hal::World& world, Step step, const char* done,
                    const Note& note, const Failed& failed_one) {
  const hal::SteadyClock wall;
  std::string failed;
  for (const auto& [d, what] : devices) {
    const std::int64_t t0 = wall.now_ns();
    if (step(*d) != hal::HalStatus::ok) {
      note(config::format_text("%s did not come up: %s", what, d->last_error()));
      failed_one(*d);
      failed += (failed.empty() ? "" : ", ") + std::string(what);
      continue;
    }
    world.settle();
    note(config::format_text("%s %s (%.2f s)", what, done, seconds_since(wall, t0)));
  }
  return failed;
}

/// After a failed bring-up: every device back to unconfigured (motion stopped, links closed).
void release(const NamedDevice (&devices)[hal::kDeviceCount]) {
  for (const auto& [d, what] : devices) {
    if (d->lifecycle() == hal::Lifecycle::active) d->deactivate();
    if (d->lifecycle() == hal::Lifecycle::inactive || d->lifecycle() == hal::Lifecycle::error) d->cleanup();
  }
}

}  // namespace

// Every device is probed (configured: connected, firmware loaded; nothing moves) and each
// result reported, so that one start names everything missing; only when all answered are they
// activated (the arm and the Falcon home), again each reported.
bool System::bring_up() {
  const NamedDevice devices[hal::kDeviceCount] = {
      {box_.arm.get(), "arm"}, {box_.haptic.get(), "haptic"}, {box_.node.get(), "safety node"}};
  auto report = [this](const std::string& line) { note(line); };
  auto down = [this](hal::Device& d) {  // the event log names each device that failed
    telemetry::EventRecord e;
    e.kind = telemetry::EventKind::device_down;
    e.subject = static_cast<std::uint8_t>(&d == box_.haptic.get() ? 0 : &d == box_.arm.get() ? 1 : 2);
    e.say("did not come up: %s", d.last_error());
    post_event(e);
  };
  std::string failed = on_each(
      devices, *box_.world, [](hal::Device& d) { return d.configure(); }, "found", report, down);
  if (!failed.empty()) {
    release(devices);
    note("not started: " + failed + " did not come up (every device was probed; none was activated)");
    return false;
  }
  failed = on_each(
      devices, *box_.world, [](hal::Device& d) { return d.activate(); }, "up", report, down);
  if (!failed.empty()) {
    release(devices);
    note("not started: " + failed + " did not come up when activated (the others were stopped and released)");
    return false;
  }
  box_.world->settle();
  ctrl_->start();
  started_ = true;
  return true;
}

void System::install_fatal_path() {
  FatalTargets t;
  t.devices[0] = box_.haptic.get(), t.devices[1] = box_.arm.get(), t.devices[2] = box_.node.get();
  t.log = &log_, t.controller = ctrl_.get(), t.world = box_.world.get();
  fsm::install_fatal_path(t);
}

std::vector<std::string> System::prepare_loop_thread(bool requested) {
  const hal::RealtimeRequest rq{cfg_.loop.lock_memory, cfg_.loop.priority, cfg_.loop.cpu};
  return box_.pacer->prepare_thread(rq, requested);
}

void System::begin_loop() noexcept {
  box_.pacer->start();
  t_start_ = box_.clock->now_ns();
}

std::int64_t System::advance() noexcept {
  box_.pacer->wait();
  const std::int64_t now = box_.clock->now_ns();
  // Between ticks: each device's upkeep (a lost link reconnecting, a requested activation).
  box_.arm->maintain(), box_.haptic->maintain(), box_.node->maintain();
  box_.world->step(ctrl_->cue());
  return now;
}

std::int64_t System::iterate() noexcept {
  const std::int64_t now = advance();
  tick(now);
  return now;
}

void System::shutdown() {
  if (shut_) return;
  shut_ = true;
  if (started_) {
    // Hold only what moves or pushes: a box stopped in Standby, AwaitIncision or Complete
    // (nothing moving) ends in that state, which the summary and the log then name.
    const MotionMode mode = ctrl_->runner().machine().motion_mode();
    if (moves(mode) || renders_force(mode)) ctrl_->runner().hold();
    for (int k = 0; k < 20; ++k) {
      box_.pacer->wait();
      box_.world->step({});
      ctrl_->tick(box_.clock->now_ns());
    }
    box_.haptic->deactivate();
    box_.arm->deactivate();
    box_.node->deactivate();
  }
  log_.close();
}

std::string System::loop_line() const {
  return config::format_text("loop at %.0f Hz on %s time; log %s", 1.0 / cfg_.loop.period, box_.pacer->time_base(), log_file_.c_str());
}

std::string System::summary() const {
  const RunnerStatus st = ctrl_->runner().status();
  return config::format_text(
      "stopped in %s after %llu ticks (%.1f s); tick max %.1f µs, %llu over budget; log %s (%llu records, %llu dropped; "
      "%llu events, %llu dropped)",
      st.path.data(), static_cast<unsigned long long>(ctrl_->ticks()), seconds_since(*box_.clock, t_start_),
      ctrl_->max_tick_seconds() * 1e6, static_cast<unsigned long long>(ctrl_->overruns()), log_file_.c_str(),
      static_cast<unsigned long long>(log_.written()), static_cast<unsigned long long>(log_.dropped()),
      static_cast<unsigned long long>(log_.events_written()), static_cast<unsigned long long>(log_.events_dropped()));
}

}  // namespace pcnl::fsm
