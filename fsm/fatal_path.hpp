// The fatal path (DESIGN.md, safety concept): where every failed numbered assertion
// (fsm/assert.hpp) and every fatal signal (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) ends, on
// whichever thread it happens. In a bounded time it puts each device in its safe state and
// leaves a record of why:
//
//   1. the gate closes: fatal_engaged() turns true, so a loop that still runs (the fault was on
//      another thread) writes nothing more to any device;
//   2. each device's panic_stop() in turn — the Falcon zero torque, the arm's velocity zero and
//      PauseMotion, the CAN node's enable request dropped with the host heartbeat "stopped"
//      (the node's own heartbeat watchdog is the backstop if even that does not get out);
//   3. the last telemetry record: the controller's last tick record flagged kFatal, with the
//      cause (telemetry::fatal_cause_*), written by the log's writer after everything it still
//      held, and flushed to the disk (fdatasync); directly with write() if the writer is gone;
//   4. on a simulated box, what the simulated devices received last (hal::World::witness());
//   5. one line on stderr with the cause and the time the path took, and _exit(): 70
//      (EX_SOFTWARE) after an assertion, 128 + the signal's number after a signal.
// Everything here is async-signal-safe: write(), clock_gettime(), nanosleep(), atomics; no
// allocation, no locks, no stdio. A fault inside the path itself exits at once. The systemd unit
// does not restart pcnld (tools/install/pcnld.service): a box that died is restarted by a person,
// into Boot, never into motion.
#pragma once

#include <cstdint>

#include "hal/device.hpp"
#include "hal/telemetry/log_writer.hpp"
#include "hal/world.hpp"

namespace pcnl::fsm {

class Controller;

/// What the path acts on; every pointer must outlive the process's loop (pcnld's System does).
struct FatalTargets {
  hal::Device* devices[hal::kDeviceCount] = {};  ///< in the order they are stopped: haptic, arm, node
  hal::TelemetryLog* log = nullptr;
  const Controller* controller = nullptr;  ///< for its last tick record
  hal::World* world = nullptr;             ///< for the simulated devices' witness
};

/// Installs the path for this process: the assertion handler and the signal handlers (on an
/// alternate stack, so that a stack overflow still reaches it). Once, before the loop.
void install_fatal_path(const FatalTargets& targets);

/// True once the fatal path has begun: nothing may write to a device any more.
bool fatal_engaged() noexcept;

/// The path itself: signo > 0 for a signal, else an assertion (module, id). Never returns.
[[noreturn]] void run_fatal_path(int signo, const char* module, int id) noexcept;

}  // namespace pcnl::fsm
