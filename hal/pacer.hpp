// The loop's pacer: what the control loop waits on before each tick. On a real box the
// absolute-deadline pacer on CLOCK_MONOTONIC (hal/rt/realtime.hpp); on virtual time one that
// advances the box's virtual clock by one period and returns at once (hal/sim/). The loop
// neither knows nor asks which it has; the pacer also prepares the loop thread for its kind
// of time (memory lock, SCHED_FIFO, CPU pinning on real time; nothing on virtual time).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pcnl::hal {

struct RealtimeRequest {
  bool lock_memory = true;
  int priority = 80;  ///< SCHED_FIFO 1..99; 0: leave the scheduler alone
  int cpu = -1;       ///< pin to this CPU; -1: no pinning
};

class LoopPacer {
 public:
  virtual ~LoopPacer() = default;
  /// Re-anchors the deadlines at now: call once, just before the loop's first wait.
  virtual void start() noexcept = 0;
  /// Waits for the next deadline and returns its time [ns] on the box clock's time base.
  virtual std::int64_t wait() noexcept = 0;
  /// Prepares the calling (loop) thread; returns one line per step taken or refused, for the
  /// operator (none where the time base needs nothing). `requested` false: the user declined
  /// real-time scheduling on a development host. Never fails the caller.
  virtual std::vector<std::string> prepare_thread(const RealtimeRequest& r, bool requested) = 0;
  /// "real" or "virtual", for the start-up line.
  virtual const char* time_base() const noexcept = 0;
};

}  // namespace pcnl::hal
