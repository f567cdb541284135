// Real-time set-up of the control box and the tick's pacing.
//
// On the box the controller locks its memory (mlockall), asks for SCHED_FIFO at a priority and
// pins itself to a CPU; on a host without those rights each step says why it was refused and
// the controller carries on with normal scheduling. The pacer runs the tick at absolute
// deadlines (clock_nanosleep TIMER_ABSTIME on CLOCK_MONOTONIC, so lateness never accumulates)
// (the box's hal::LoopPacer on real time; hal/box.hpp). A virtual-time box paces with hal/sim's
// VirtualPacer instead.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hal/pacer.hpp"

namespace pcnl::hal {

struct RealtimeReport {
  bool memory_locked = false, fifo = false, pinned = false;
  std::vector<std::string> notes;  ///< one line per step that was refused, and why
};

/// CLOCK_MONOTONIC now [ns], the pacer's time base.
std::int64_t monotonic_ns() noexcept;

/// Applies what it can; never fails the caller.
RealtimeReport apply_realtime(const RealtimeRequest& r);

struct PacerStats {
  std::uint64_t ticks = 0, overruns = 0;  ///< overrun: woke after the next deadline had passed
  double max_lateness = 0;                ///< [s] wake-up after the deadline, worst
  std::vector<double> lateness;           ///< [s] per tick when recording (bounded)
};

class Pacer final : public LoopPacer {
 public:
  /// period [s]; `record` ticks' lateness are kept in stats() (reserved here, not in the loop).
  explicit Pacer(double period, std::size_t record = 0);
  void start() noexcept override;
  /// Waits for the next deadline (real time) and returns its time [ns].
  std::int64_t wait() noexcept override;
  /// apply_realtime(r) when requested, as report lines.
  std::vector<std::string> prepare_thread(const RealtimeRequest& r, bool requested) override;
  const char* time_base() const noexcept override { return "real"; }
  std::int64_t now() const noexcept;
  const PacerStats& stats() const { return stats_; }

 private:
  std::int64_t period_ns_, next_ns_;
  std::size_t record_;
  PacerStats stats_;
};

}  // namespace pcnl::hal
