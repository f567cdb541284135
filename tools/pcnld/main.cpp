// pcnld: the controller daemon of the control box. See kUsage.
#include <grp.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fsm/controller.hpp"
#include "hal/box.hpp"
#include "hal/control/control_socket.hpp"
#include "hal/rt/realtime.hpp"
#include "hal/telemetry/log_writer.hpp"
#include "src/bend/bend_config.hpp"
#include "src/config/box_config.hpp"
#include "src/config/config_error.hpp"
#include "src/config/robot_config.hpp"
#include "src/field/field_file.hpp"
#include "src/field/field_lookup.hpp"
#include "src/plan/access.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/safety/safety_config.hpp"
#include "tools/common/cli.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(pcnld — the pcnl controller daemon: the 1 kHz control loop of the box

usage:
  pcnld --config FILE [options]

  --config FILE        the box config (config/box.toml on the box, config/sim.toml on a host):
                       which backend drives each device, the config files, the loop, teleop,
                       phases, the control socket and the log
  --path FILE          the planned path (pcnl-plan plan …/path.toml); overrides box.path
  --field FILE         the guidance field (pcnl-field build); overrides box.field
  --arm HOST:PORT      drive the Meca500 over TCP at HOST:PORT (the robot, or meca500-sim);
                       overrides [arm]
  --virtual-time       simulated time, as fast as the CPU allows (every device simulated)
  --operator SKILL     the simulated operator: expert or novice; overrides [operator]
  --seed N             the simulated operator's seed
  --puncture MODE      autonomous (default) or teleop
  --socket PATH        the control socket; overrides [control].socket ("" for none)
  --log FILE           the telemetry log (default: <log.dir>/pcnld.log)
  --demo-dir DIR       where `record start|stop` writes demonstrations (default <log.dir>)
  --script FILE        run these console lines between ticks, then exit: the commands of the
                       control socket, plus `wait TEXT [TIMEOUT_S]` (until the state path
                       contains TEXT), `sleep S`, and, on simulated devices, `sim pedal
                       press|release`, `sim estop press|release`, `sim drop-arm`,
                       `sim unplug-haptic`, `sim can-silence on|off`
  --duration S         stop after S seconds (box time)
  --no-realtime        do not lock memory or ask for SCHED_FIFO (a development host)
  --route-out FILE     write the prepared route (planned tip, IK targets, tilt, predicted
                       deflection per point) as CSV
  -h, --help           this text

On a control box it locks its memory, runs the loop under SCHED_FIFO on the configured CPU and
paces it with absolute deadlines; without those rights it says so and carries on. Console:
pcnl-step --socket PATH. SIGINT/SIGTERM stop the loop: the arm holds and stops, the Falcon
renders nothing, the log is flushed and closed.

examples:
  pcnld --config config/sim.toml --virtual-time --script tools/pcnld/demo.script
  pcnld --config /etc/pcnl/box.toml
)";

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

class LogSink final : public fsm::TelemetrySink {
 public:
  explicit LogSink(hal::TelemetryLog& log) : log_(log) {}
  bool record(const telemetry::TickRecord& r) noexcept override { return log_.record(r); }
  void request_flush() noexcept override { log_.request_flush(); }

 private:
  hal::TelemetryLog& log_;
};

// A command between the service thread and the loop: one at a time.
struct Mailbox {
  std::mutex m;
  bool pending = false, done = false;
  control::Command cmd;
  fsm::Reply reply{};
};

// Writes the demonstrations the tick records, one CSV file per `record start … stop`.
class DemoWriter {
 public:
  DemoWriter(fsm::Controller& c, std::string dir) : c_(c), dir_(std::move(dir)) {}
  void drain() {
    const std::uint32_t epoch = c_.recording_epoch();
    fsm::DemoSample s;
    while (c_.demo_ring().pop(s)) {
      if (!out_) open_next();
      if (s.t_ns <= last_t_) continue;  // the format needs strictly increasing time
      if (first_t_ < 0) first_t_ = s.t_ns;
      last_t_ = s.t_ns;
      std::fprintf(out_, "%.6f,%.7f,%.7f,%.7f\n", static_cast<double>(s.t_ns - first_t_) * 1e-9, s.tip.x(), s.tip.y(), s.tip.z());
      ++samples_;
    }
    if (epoch != epoch_) {
      epoch_ = epoch;
      if (epoch % 2 == 0 && out_) close();
    }
  }
  void close() {
    if (!out_) return;
    std::fclose(out_);
    out_ = nullptr;
    std::fprintf(stderr, "pcnld: demonstration %s: %zu samples\n", file_.c_str(), samples_);
  }
  ~DemoWriter() { close(); }

 private:
  void open_next() {
    std::filesystem::create_directories(dir_);
    ++n_;
    char name[64];
    std::snprintf(name, sizeof name, "demo-%03d.csv", n_);
    file_ = (std::filesystem::path(dir_) / name).string();
    out_ = std::fopen(file_.c_str(), "w");
    if (!out_) throw std::runtime_error("cannot write the demonstration " + file_ + ": " + std::strerror(errno));
    std::fprintf(out_, "# pcnld demonstration: the tool tip in the robot base frame\n%s\n", field::kDemoHeader);
    samples_ = 0, first_t_ = -1, last_t_ = -1;
  }
  fsm::Controller& c_;
  std::string dir_, file_;
  std::FILE* out_ = nullptr;
  std::uint32_t epoch_ = 0;
  int n_ = 0;
  std::size_t samples_ = 0;
  std::int64_t first_t_ = -1, last_t_ = -1;
};

bool bring_up(hal::Device& d, const char* what, hal::SimWorld* sim) {
  const auto t0 = std::chrono::steady_clock::now();
  if (d.configure() != hal::HalStatus::ok || d.activate() != hal::HalStatus::ok) {
    std::fprintf(stderr, "pcnld: %s did not come up: %s\n", what, d.last_error());
    return false;
  }
  if (sim) sim->sync_clock();
  std::fprintf(stderr, "pcnld: %s up (%.2f s)\n", what,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return true;
}

// The scripted console (--script): one line per call when its wait is over.
class Script {
 public:
  Script(const std::string& file) : file_(file) {
    std::ifstream in(file);
    if (!in) throw cli::UsageError("--script " + file + ": cannot read it");
    for (std::string l; std::getline(in, l);) lines_.push_back(l);
  }
  bool done() const { return next_ >= lines_.size() && !waiting_; }
  bool failed() const { return failed_; }

  /// Called after each tick; returns false when the script failed.
  bool step(fsm::Controller& c, hal::SimWorld* sim, std::int64_t now) {
    if (waiting_) {
      fsm::RunnerStatus st = c.runner().status();
      if (std::strstr(st.path.data(), wait_for_.c_str())) {
        waiting_ = false;
      } else if (now >= deadline_) {
        std::fprintf(stderr, "pcnld: %s:%zu: wait %s: timed out in %s (%s)\n", file_.c_str(), next_, wait_for_.c_str(),
                     st.path.data(), st.why_not[0] ? st.why_not.data() : "no step pending");
        return fail();
      } else {
        return true;
      }
    }
    if (now < sleep_until_) return true;
    while (next_ < lines_.size()) {
      std::string line = lines_[next_++];
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.erase(hash);
      while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
      std::size_t b = 0;
      while (b < line.size() && std::isspace(static_cast<unsigned char>(line[b]))) ++b;
      line.erase(0, b);
      if (line.empty()) continue;
      std::printf("> %s\n", line.c_str());
      std::fflush(stdout);
      char word[32] = "", arg[96] = "";
      double num = -1;
      std::sscanf(line.c_str(), "%31s %95s %lf", word, arg, &num);
      if (!std::strcmp(word, "wait")) {
        wait_for_ = arg;
        deadline_ = now + static_cast<std::int64_t>((num > 0 ? num : 60.0) * 1e9);
        waiting_ = true;
        return step(c, sim, now);
      }
      if (!std::strcmp(word, "sleep")) {
        sleep_until_ = now + static_cast<std::int64_t>(std::atof(arg) * 1e9);
        return true;
      }
      if (!std::strcmp(word, "sim")) {
        if (!sim) return fail("sim: no simulated devices in this box");
        const std::string rest = line.substr(4);
        if (rest == "pedal press") sim->press_pedal(true);
        else if (rest == "pedal release") sim->press_pedal(false);
        else if (rest == "estop press") sim->press_estop(true);
        else if (rest == "estop release") sim->press_estop(false);
        else if (rest == "drop-arm") sim->drop_arm_link();
        else if (rest == "unplug-haptic") sim->unplug_haptic();
        else if (rest == "can-silence on") sim->silence_node_heartbeat(true);
        else if (rest == "can-silence off") sim->silence_node_heartbeat(false);
        else return fail(("sim " + rest + ": expected pedal press|release, estop press|release, drop-arm, unplug-haptic, can-silence on|off").c_str());
        continue;
      }
      const control::Parsed p = control::parse_command(line);
      if (!p.ok) return fail(p.error.data());
      fsm::Reply reply{};
      c.command(p.command, reply);
      std::printf("%s\n", reply.data());
      std::fflush(stdout);
      if (std::strncmp(reply.data(), "ok", 2) != 0) return fail();
      return true;  // one command per tick
    }
    return true;
  }

 private:
  bool fail(const char* why = nullptr) {
    if (why) std::fprintf(stderr, "pcnld: %s:%zu: %s\n", file_.c_str(), next_, why);
    failed_ = true;
    return false;
  }
  std::string file_;
  std::vector<std::string> lines_;
  std::size_t next_ = 0;
  bool waiting_ = false, failed_ = false;
  std::string wait_for_;
  std::int64_t deadline_ = 0, sleep_until_ = 0;
};

// The simulated surgeon's intent: a point moving along the task's reference at the operator's pace.
class Intent {
 public:
  /// The route's tips, gathered here so that the loop never allocates for the operator.
  explicit Intent(const plan::AccessRoute* route) {
    if (route)
      for (const auto& p : route->route) tips_.push_back(p.tip);
  }
  hal::OperatorView view(const fsm::Controller& c, const plan::AccessRoute* route, double pace, double dt) {
    hal::OperatorView v;
    const fsm::PhaseLive& l = c.live();
    v.tip = l.tip;
    const fsm::MotionMode mode = c.runner().machine().motion_mode();
    if (l.aligning || mode == fsm::MotionMode::align) {
      v.task = hal::OperatorView::Task::centre_handle;
      active_ = false;
      return v;
    }
    if (!route || (mode != fsm::MotionMode::teleop && mode != fsm::MotionMode::insert_teleop)) {
      active_ = false;
      return v;
    }
    v.task = hal::OperatorView::Task::follow;
    const std::vector<kin::Vec3>& ref = mode == fsm::MotionMode::teleop ? route->nav : tips_;
    if (!active_ || mode != mode_) {
      active_ = true, mode_ = mode, seg_ = 0, u_ = 0;
      double best = 1e300;
      for (std::size_t i = 0; i < ref.size(); ++i)
        if ((ref[i] - l.tip).norm() < best) best = (ref[i] - l.tip).norm(), seg_ = i;
    }
    double step = pace * dt;
    while (step > 0 && seg_ + 1 < ref.size()) {
      const double len = (ref[seg_ + 1] - ref[seg_]).norm();
      const double left = (1 - u_) * len;
      if (step < left) { u_ += step / len; step = 0; }
      else { step -= left; ++seg_; u_ = 0; }
    }
    v.aim = seg_ + 1 < ref.size() ? kin::Vec3(ref[seg_] + u_ * (ref[seg_ + 1] - ref[seg_])) : ref.back();
    return v;
  }

 private:
  bool active_ = false;
  fsm::MotionMode mode_ = fsm::MotionMode::none;
  std::size_t seg_ = 0;
  double u_ = 0;
  std::vector<kin::Vec3> tips_;
};

int run(int argc, char** argv) {
  const cli::Args args(argc, argv, 1,
                       {"config", "path", "field", "arm", "operator", "seed", "puncture", "socket", "log", "demo-dir", "script",
                        "duration", "route-out"},
                       {"virtual-time", "no-realtime"});
  const auto config_file = args.value("config");
  if (!config_file) throw cli::UsageError("--config FILE is required (config/sim.toml on a host)");
  config::BoxConfig cfg = config::load_box_config(*config_file);
  if (auto v = args.value("path")) cfg.path = *v;
  if (auto v = args.value("field")) cfg.field = *v;
  if (auto v = args.value("arm")) {
    const auto colon = v->rfind(':');
    if (colon == std::string::npos) throw cli::UsageError("--arm " + *v + ": expected HOST:PORT");
    cfg.arm.backend = config::ArmBackend::tcp;
    cfg.arm.host = v->substr(0, colon);
    const double port = std::atof(v->c_str() + colon + 1);
    if (!(port >= 1 && port <= 65535)) throw cli::UsageError("--arm " + *v + ": expected a port 1 to 65535");
    cfg.arm.port = static_cast<int>(port);
  }
  if (args.flag("virtual-time")) cfg.loop.virtual_time = true;
  if (cfg.loop.virtual_time) cfg.loop.stall_tolerance = 0;  // simulated time never stalls: the real deadlines
  if (auto v = args.value("operator")) {
    if (*v != "expert" && *v != "novice") throw cli::UsageError("--operator " + *v + ": expected expert or novice");
    cfg.op.skill = *v;
  }
  cfg.op.seed = static_cast<unsigned>(args.number_or("seed", cfg.op.seed));
  if (cfg.loop.virtual_time && (cfg.arm.backend != config::ArmBackend::sim || cfg.haptic.backend != config::HapticBackend::sim ||
                                cfg.node.backend != config::NodeBackend::sim))
    throw cli::UsageError("--virtual-time needs every device simulated in-process (the arm too: drop --arm)");
  const std::string puncture = args.value_or("puncture", "autonomous");
  if (puncture != "autonomous" && puncture != "teleop") throw cli::UsageError("--puncture " + puncture + ": expected autonomous or teleop");
  if (auto v = args.value("socket")) cfg.socket = *v;
  const double duration = args.number_or("duration", 0);

  // ---- everything the loop needs, loaded and checked before it starts
  const config::RobotConfig robot = config::load_robot_config(cfg.robot);
  const kin::JointLimits* limits = robot.find_limits(cfg.limits);
  if (!limits) throw cli::UsageError(cfg.file + ": box.limits: no set \"" + cfg.limits + "\" in " + robot.file + " (it has " + robot.limit_names() + ")");
  safety::SafetyLimits safety = safety::load_safety_limits(cfg.safety);
  if (cfg.loop.tick_budget > 0) {
    std::fprintf(stderr, "pcnld: tick budget %.1f ms from %s (safety.toml says %.1f ms): a host without real-time guarantees\n",
                 cfg.loop.tick_budget * 1e3, cfg.file.c_str(), safety.tick_budget * 1e3);
    safety.tick_budget = cfg.loop.tick_budget;
  }
  if (cfg.loop.stall_tolerance > 0) {
    const double t = cfg.loop.stall_tolerance;
    std::fprintf(stderr,
                 "pcnld: device deadlines at least %.0f ms from %s (safety.toml: haptic %.0f, arm %.0f, CAN node %.0f ms): "
                 "a simulated box on a host without real-time guarantees\n",
                 t * 1e3, cfg.file.c_str(), safety.haptic_max_age * 1e3, safety.arm_max_age * 1e3, safety.can_node_max_age * 1e3);
    safety.haptic_max_age = std::max(safety.haptic_max_age, t);
    safety.arm_max_age = std::max(safety.arm_max_age, t);
    safety.can_node_max_age = std::max(safety.can_node_max_age, t);
  }
  const bend::BendConfig bend_cfg = bend::load_bend_config(cfg.bending);
  const bend::ToolParams* tool = bend_cfg.find_tool(cfg.phases.tool);
  if (!tool) throw cli::UsageError(cfg.file + ": phases.tool: no tool \"" + cfg.phases.tool + "\" in " + bend_cfg.file + " (it has " + bend_cfg.tool_keys() + ")");

  std::unique_ptr<plan::AccessRoute> route;
  int candidate = -1;
  if (!cfg.path.empty()) {
    if (cfg.scenario.empty()) throw cli::UsageError(cfg.file + ": box.scenario is needed to check the path " + cfg.path);
    const plan::Scenario scenario = plan::load_scenario(cfg.scenario);
    const plan::PlannedPath path = plan::load_path_file(cfg.path, scenario);
    candidate = path.candidate;
    plan::AccessOptions ao;
    ao.standoff = cfg.phases.standoff;
    ao.calyx_back_off = cfg.phases.calyx_back_off;
    const bend::BeamModel model(*tool, bend_cfg.tissue, bend_cfg.elements);
    if (cfg.phases.compensate) {
      ao.model = &model;
      ao.comp = bend_cfg.compensation;
      ao.comp.max_offset = std::min(ao.comp.max_offset, 0.5 * safety.rcm_max_deviation);  // stay inside the RCM interlock
    }
    const kin::RcmIk ik(robot.chain, *limits, robot.ik);
    route = std::make_unique<plan::AccessRoute>(
        plan::prepare_access(plan::sample_path(path.control, 400), scenario.skin.normal, ik, ao));
    std::fprintf(stderr,
                 "pcnld: path #%d %s → %s: route of %zu points (%.1f mm to the calyx), %s\n",
                 candidate, path.entry.c_str(), path.target.c_str(), route->route.size(), route->route.back().s * 1e3,
                 route->compensated ? "bending-compensated" : "rigid tool");
    if (auto dump = args.value("route-out")) {
      std::FILE* f = std::fopen(dump->c_str(), "w");
      if (!f) throw std::runtime_error("--route-out " + *dump + ": " + std::strerror(errno));
      std::fprintf(f, "s_m,tip_x,tip_y,tip_z,ik_tip_x,ik_tip_y,ik_tip_z,shaft_x,shaft_y,shaft_z,tilt_deg,deflection_m,inside\n");
      for (const plan::RoutePoint& p : route->route) {
        const kin::Vec3 d = (p.target.tip - p.target.shaft_point).normalized();
        std::fprintf(f, "%.5f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.3f,%.6f,%d\n", p.s, p.tip.x(), p.tip.y(), p.tip.z(),
                     p.target.tip.x(), p.target.tip.y(), p.target.tip.z(), p.target.shaft_point.x(), p.target.shaft_point.y(),
                     p.target.shaft_point.z(), std::acos(std::clamp(d.dot(route->axis), -1.0, 1.0)) * 180 / M_PI,
                     p.deflection.norm(), p.inside ? 1 : 0);
      }
      std::fclose(f);
    }
    if (route->compensated)
      std::fprintf(stderr, "pcnld:   compensation: largest predicted deflection %.2f mm, pivot offset %.2f mm, model error %.3f mm\n",
                   route->max_deflection * 1e3, route->max_offset * 1e3, route->max_model_error * 1e3);
  } else {
    std::fprintf(stderr, "pcnld: no path loaded (box.path or --path): the procedure cannot start\n");
  }
  field::FieldGrid grid;
  std::unique_ptr<field::FieldLookup> lookup;
  if (!cfg.field.empty()) {
    grid = field::load_field(cfg.field);
    lookup = std::make_unique<field::FieldLookup>(grid, field::OutsidePolicy::zero_force, 0.9 * safety.guidance_force_max);
    std::fprintf(stderr, "pcnld: guidance field %s\n", cfg.field.c_str());
  }

  hal::Box box = hal::make_box(cfg);
  for (const std::string& b : box.backends) std::fprintf(stderr, "pcnld: %s\n", b.c_str());

  const std::string log_file = args.value_or("log", (std::filesystem::path(cfg.log_dir) / "pcnld.log").string());
  std::filesystem::create_directories(std::filesystem::path(log_file).parent_path().empty() ? "." : std::filesystem::path(log_file).parent_path());
  hal::TelemetryLog log;
  std::string why;
  if (!log.open(log_file, box.clock->now_ns(), why)) throw std::runtime_error(why);
  LogSink sink(log);

  fsm::Controller ctrl({*box.haptic, *box.arm, *box.node}, robot.chain, *limits, robot.ik, safety, cfg.teleop, cfg.phases,
                       cfg.loop.period, &sink);
  ctrl.set_route(route.get(), candidate);
  ctrl.set_field(lookup.get());
  ctrl.measure_cpu_time(cfg.loop.virtual_time);
  if (puncture == "teleop") ctrl.runner().set_puncture_mode(fsm::PunctureMode::teleop);

  if (!bring_up(*box.arm, "arm", box.sim.get()) || !bring_up(*box.haptic, "haptic", box.sim.get()) ||
      !bring_up(*box.node, "safety node", box.sim.get()))
    return 1;
  if (box.sim) box.sim->sync_clock();
  ctrl.start();

  std::unique_ptr<Script> script;
  if (auto s = args.value("script")) script = std::make_unique<Script>(*s);

  // ---- the control socket and the demonstrations, on the service thread
  hal::ControlSocket sock;
  Mailbox mail;
  const bool serve = !cfg.socket.empty() && !script;
  if (serve) {
    hal::ControlSocketConfig sc;
    sc.path = cfg.socket;
    if (!cfg.socket_group.empty()) {
      const group* g = getgrnam(cfg.socket_group.c_str());
      if (!g) throw std::runtime_error("control.group: no group \"" + cfg.socket_group + "\" on this machine (create it: groupadd " + cfg.socket_group + ")");
      sc.group = g->gr_gid;
    }
    std::filesystem::create_directories(std::filesystem::path(cfg.socket).parent_path());
    if (!sock.open(sc, why)) throw std::runtime_error(why);
    std::fprintf(stderr, "pcnld: control socket %s (pcnl-step --socket %s)\n", cfg.socket.c_str(), cfg.socket.c_str());
  }
  DemoWriter demos(ctrl, args.value_or("demo-dir", cfg.log_dir));
  std::atomic<bool> service_run{true};
  std::thread service([&] {
    while (service_run) {
      if (serve) {
        sock.poll([&](const control::Command& c, const hal::Peer&) {
          {
            std::lock_guard<std::mutex> l(mail.m);
            mail.cmd = c, mail.pending = true, mail.done = false;
          }
          for (int k = 0; k < 5000 && service_run; ++k) {  // the loop answers within a tick
            {
              std::lock_guard<std::mutex> l(mail.m);
              if (mail.done) return std::string(mail.reply.data());
            }
            std::this_thread::sleep_for(std::chrono::microseconds(200));
          }
          return std::string("error: the control loop did not answer");
        }, 5);
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      demos.drain();
    }
    demos.drain();
  });

  // ---- real time
  if (!cfg.loop.virtual_time && args.flag("no-realtime")) {
    std::fprintf(stderr, "pcnld: real time: not requested (--no-realtime): normal scheduling, memory not locked\n");
  } else if (!cfg.loop.virtual_time) {
    hal::RealtimeRequest rq{cfg.loop.lock_memory, cfg.loop.priority, cfg.loop.cpu};
    const hal::RealtimeReport rr = hal::apply_realtime(rq);
    for (const std::string& n : rr.notes) std::fprintf(stderr, "pcnld: real time: %s; carrying on\n", n.c_str());
    std::fprintf(stderr, "pcnld: real time: memory %s, scheduler %s, cpu %s\n", rr.memory_locked ? "locked" : "not locked",
                 rr.fifo ? "SCHED_FIFO" : "normal", rr.pinned ? "pinned" : "not pinned");
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  std::fprintf(stderr, "pcnld: loop at %.0f Hz on %s time; log %s\n", 1.0 / cfg.loop.period,
               cfg.loop.virtual_time ? "virtual" : "real", log_file.c_str());

  hal::Pacer pacer(cfg.loop.period, cfg.loop.virtual_time);
  Intent intent(route.get());
  const std::int64_t period_ns = static_cast<std::int64_t>(cfg.loop.period * 1e9);
  const std::int64_t t_start = box.clock->now_ns();
  int rc = 0;
  while (!g_stop) {
    if (cfg.loop.virtual_time) box.clock->set(box.clock->now_ns() + period_ns);
    else pacer.wait();
    const std::int64_t now = box.clock->now_ns();
    if (box.sim) box.sim->step(intent.view(ctrl, route.get(), cfg.op.pace, cfg.loop.period));
    ctrl.tick(now);
    {
      std::unique_lock<std::mutex> l(mail.m, std::try_to_lock);  // never wait on the console
      if (l.owns_lock() && mail.pending) {
        ctrl.command(mail.cmd, mail.reply);
        mail.pending = false, mail.done = true;
      }
    }
    if (script) {
      if (!script->step(ctrl, box.sim.get(), now)) { rc = 1; break; }
      if (script->done()) break;
    }
    if (duration > 0 && now - t_start >= static_cast<std::int64_t>(duration * 1e9)) break;
  }

  // ---- shut down: the arm holds then stops, the Falcon renders nothing, the log is closed
  ctrl.runner().hold();
  for (int k = 0; k < 20; ++k) {
    if (cfg.loop.virtual_time) box.clock->set(box.clock->now_ns() + period_ns);
    else pacer.wait();
    if (box.sim) box.sim->step({});
    ctrl.tick(box.clock->now_ns());
  }
  service_run = false;
  service.join();
  box.haptic->deactivate();
  box.arm->deactivate();
  box.node->deactivate();
  log.close();
  const fsm::RunnerStatus st = ctrl.runner().status();
  std::fprintf(stderr, "pcnld: stopped in %s after %llu ticks (%.1f s); tick max %.1f µs, %llu over budget; log %s (%llu records, %llu dropped)\n",
               st.path.data(), static_cast<unsigned long long>(ctrl.ticks()),
               static_cast<double>(box.clock->now_ns() - t_start) * 1e-9, ctrl.max_tick_seconds() * 1e6,
               static_cast<unsigned long long>(ctrl.overruns()), log_file.c_str(),
               static_cast<unsigned long long>(log.written()), static_cast<unsigned long long>(log.dropped()));
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  return pcnl::cli::run_main("pcnld", kUsage, argc, argv, [&] { return run(argc, argv); });
}
