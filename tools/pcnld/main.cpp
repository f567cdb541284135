// pcnld: the controller daemon of the control box. See kUsage. The box is built by the
// composition root (fsm/system.hpp); this file parses the flags, runs the loop and says how it
// ended. The console service, the script runner, the demonstrations, the route CSV and the
// preflight (--check) are in their own units beside it.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "fsm/system.hpp"
#include "hal/telemetry/log_files.hpp"
#include "src/config/box_config.hpp"
#include "tools/common/cli.hpp"
#include "tools/pcnld/console.hpp"
#include "tools/pcnld/preflight.hpp"
#include "tools/pcnld/route_csv.hpp"
#include "tools/pcnld/script.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(pcnld — the pcnl controller daemon: the 1 kHz control loop of the box

usage:
  pcnld [--config FILE] [options]

  --config FILE        the box config (box.toml on the box, config/sim.toml on a host; default
                       box.toml by the search order below): which backend drives each device,
                       the config files (relative names beside the box config), the loop,
                       teleop, phases, the control socket and the log
  --path FILE          the planned path (pcnl-plan plan …/path.toml); overrides box.path
  --field FILE         the guidance field (pcnl-field build); overrides box.field
  --arm HOST:PORT      drive the Meca500 over TCP at HOST:PORT (the robot, or meca500-sim);
                       overrides [arm]
  --virtual-time       simulated time, as fast as the CPU allows (every device simulated)
  --operator SKILL     the simulated operator: expert or novice; overrides [operator]
  --seed N             the simulated operator's seed
  --puncture MODE      autonomous (default) or teleop
  --socket PATH        the control socket; overrides [control].socket ("" for none)
  --log FILE           the telemetry log, exactly this file (default: a new log per run in
                       [log] dir, pcnld-<UTC start>.log, with the link `latest` and the oldest
                       removed beyond [log] keep_mb)
  --demo-dir DIR       where `record start|stop` writes demonstrations (default <log.dir>)
  --script FILE        run these console lines between ticks, then exit: the commands of the
                       control socket (load-plan FILE relative to the working directory), plus `wait TEXT [TIMEOUT_S]` (until the state path
                       contains TEXT), `sleep S`, and, on simulated devices, `sim pedal
                       press|release`, `sim estop press|release`, `sim clutch press|release`,
                       `sim drop-arm`, `sim restore-arm`, `sim arm-error`, `sim unplug-haptic`,
                       `sim replug-haptic`, `sim can-silence on|off`, `sim touch NAME [K]` (Setup:
                       the tool to the phantom's divot pose K or fiducial NAME at setup speed),
                       `sim truth` (the estimates against the phantom's truth), `wait still [S]`
                       (until the Setup tool may record); and `crash assert|segv`
                       (the fatal path's test trigger: only with PCNL_TEST_HOOKS=1 on a
                       simulated box)
  --duration S         stop after S seconds of box time, 0 to 1e7 (default 0: until stopped)
  --no-realtime        do not lock memory or ask for SCHED_FIFO (a development host)
  --route-out FILE     write the prepared route at start and the route in use at the end (an
                       image-frame plan has one only once registered): planned tip, IK targets, tilt, predicted
                       deflection per point) as CSV in SI, each column naming its unit
                       (s_m, tip_x_m, ik_tip_x_m, shaft_x_m, tilt_rad, deflection_m, inside)
  --check              the preflight: do not start the procedure; load the config and every file
                       it names (path and SHA-256 each, the path checked against its scenario's
                       hash), bring each device up and back down to its safe state, check
                       CLOCK_MONOTONIC, the real-time rights (SCHED_FIFO at loop.priority,
                       mlockall, loop.cpu pinned and isolated in /sys/devices/system/cpu/isolated,
                       a PREEMPT_RT kernel) and measure the loop's wake-up latency at loop.period_ms
                       with absolute deadlines against the tick budget; print a pass/warn/fail
                       table. Exit 0: nothing failed, 1: a row failed, 2: usage. A missing
                       right (or a kernel without PREEMPT_RT, a CPU not isolated) is "warn" when
                       every device is simulated (a shared host), "fail" with any real device.
                       Takes --config and its overrides (--path, --field, --arm, --virtual-time,
                       --operator, --seed, --socket), not the options that run the loop
  --check-seconds S    how long --check measures the latency, 0.1 to 600 s (default 5)
  -h, --help           this text

On a control box it locks its memory, runs the loop under SCHED_FIFO on the configured CPU and
paces it with absolute deadlines; without those rights it says so and carries on. Console:
pcnl-step --socket PATH. SIGINT/SIGTERM (from the start on) stop the loop: a moving arm is
held (a box standing still keeps its state) and stops, the Falcon renders nothing, the log's last records are written, flushed and closed, and
a run log gets its clean-close mark FILE.closed (the run's summary; only on exit 0).

examples:
  pcnld --config config/sim.toml --virtual-time --path out/run/plan/path.toml --script out/run/demo.script
  pcnld --config /etc/pcnl/box.toml --check --check-seconds 30
  pcnld --config /etc/pcnl/box.toml
)";

std::atomic<int> g_stop{0};  // the signal that asked for the stop, 0 until one did
void on_signal(int signo) { g_stop = signo; }

// SIGINT/SIGTERM only ask the loop to stop (the shutdown holds the arm and closes the log);
// installed before the box is built, so that no stop request kills the process with its log open.
void catch_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = &on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void say(const std::string& line) { std::fprintf(stderr, "pcnld: %s\n", line.c_str()); }

// After an orderly shutdown that exits 0: the run log's clean-close mark (see log_files.hpp).
void mark_closed(const fsm::System& sys) {
  std::string why;
  if (sys.run_log() && !hal::mark_clean_close(sys.log_file(), sys.summary(), why)) say(why);
}

// --config and the flags that override it (each flag's meaning and checks: src/config).
config::BoxConfig load_config(const cli::Args& args) {
  config::BoxConfig cfg = config::load_box_config(cli::config_file("pcnld", args, "config", "box.toml"));
  std::string why;
  for (const char* f : config::kOverrideValues)
    if (auto v = args.value(f); v && why.empty()) why = config::override_box_config(cfg, f, *v);
  for (const char* f : config::kOverrideFlags)
    if (args.flag(f) && why.empty()) why = config::override_box_config(cfg, f, "");
  if (why.empty()) why = config::check_box_overrides(cfg);
  if (!why.empty()) throw cli::UsageError(why);
  return cfg;
}

fsm::SystemOptions options(const cli::Args& args) {
  const std::string puncture = args.value_or("puncture", "autonomous");
  if (puncture != "autonomous" && puncture != "teleop")
    throw cli::UsageError("--puncture " + puncture + ": expected autonomous or teleop");
  fsm::SystemOptions o;
  o.log_file = args.value_or("log", "");
  o.puncture = puncture == "teleop" ? fsm::PunctureMode::teleop : fsm::PunctureMode::autonomous;
  o.report = say;
  o.journal = pcnld::journal;  // each trip and state change, one line on stderr
  return o;
}

// The loop until a signal, the script's end or failure, or the duration [s of box time].
int loop(fsm::System& sys, pcnld::Console& console, pcnld::Script* script, double duration) {
  sys.begin_loop();
  const std::int64_t t_start = sys.box().clock->now_ns();
  while (!g_stop) {
    const std::int64_t now = sys.iterate();
    console.serve_pending();
    if (script) {
      if (!script->step(sys, now)) return 1;
      if (script->done()) return 0;
    }
    if (duration > 0 && now - t_start >= static_cast<std::int64_t>(duration * 1e9)) return 0;
  }
  return 0;
}

// --check: the preflight table on stdout (tools/pcnld/preflight.hpp); its exit status.
int check(const cli::Args& args) {
  for (const char* f : {"script", "duration", "route-out", "log", "demo-dir", "puncture"})
    if (args.value(f)) throw cli::UsageError(std::string("--check runs no procedure: --") + f + " does not apply");
  if (args.flag("no-realtime")) throw cli::UsageError("--check checks the real-time rights: --no-realtime does not apply");
  const double seconds = args.number_or("check-seconds", 5);
  if (!(seconds >= pcnld::kCheckSecondsMin && seconds <= pcnld::kCheckSecondsMax))
    throw cli::UsageError("--check-seconds: expected a value in [" + cli::num(pcnld::kCheckSecondsMin) + ", " +
                          cli::num(pcnld::kCheckSecondsMax) + "] s, found " + cli::num(seconds) + " s");
  if (!args.value("config")) throw cli::UsageError("--config FILE is required (config/sim.toml on a host)");
  pcnld::PreflightOptions o;
  o.config_file = *args.value("config");
  o.load = [&] { return load_config(args); };
  o.seconds = seconds;
  return pcnld::print_preflight(pcnld::run_preflight(o), stdout);
}

int run(int argc, char** argv) {
  const cli::Args args(argc, argv, 1,
                       {"config", "path", "field", "arm", "operator", "seed", "puncture", "socket", "log", "demo-dir", "script",
                        "duration", "route-out", "check-seconds"},
                       {"virtual-time", "no-realtime", "check"});
  if (args.flag("check")) return check(args);
  if (args.value("check-seconds")) throw cli::UsageError("--check-seconds S goes with --check");
  // Box time in s; capped where the tick count stays exact and duration * 1e9 fits in int64.
  const double duration = args.number_or("duration", 0);
  if (!(duration >= 0 && duration <= 1e7)) {
    throw cli::UsageError("--duration: expected a value in [0, 1e7] s (0: until stopped), found " + cli::num(duration) + " s");
  }
  catch_stop_signals();
  // The script is checked whole before the box is built: a bad line changes nothing.
  std::unique_ptr<pcnld::Script> script;
  if (auto s = args.value("script")) script = std::make_unique<pcnld::Script>(*s);
  config::BoxConfig cfg = load_config(args);
  const std::string demo_dir = args.value_or("demo-dir", cfg.log_dir);
  fsm::System sys(std::move(cfg), options(args));
  sys.install_fatal_path();  // from here an assertion or a crash stops the devices first
  if (auto f = args.value("route-out"); f && sys.route()) pcnld::write_route_csv(*sys.route(), *f);
  if (!sys.bring_up()) return 1;

  pcnld::Console console(sys, !sys.config().socket.empty() && !script, demo_dir);
  for (const std::string& line : sys.prepare_loop_thread(!args.flag("no-realtime"))) say(line);
  say(sys.loop_line());

  const int rc = loop(sys, console, script.get(), duration);
  if (const int signo = g_stop) say(std::string(signo == SIGTERM ? "SIGTERM" : "SIGINT") + ": stopping");
  console.stop();
  sys.shutdown();
  console.finish();
  // The route in use at the end: an image-frame plan's route exists only once registered.
  if (auto f = args.value("route-out"); f && sys.route()) pcnld::write_route_csv(*sys.route(), *f);
  say(sys.summary());
  if (rc == 0) mark_closed(sys);
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  return pcnl::cli::run_main("pcnld", pcnl::cli::with_config_help(kUsage).c_str(), argc, argv, [&] { return run(argc, argv); });
}
