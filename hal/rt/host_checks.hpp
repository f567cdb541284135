// What the preflight (pcnld --check) measures of the host the loop would run on: the
// CLOCK_MONOTONIC clock (resolution, never stepping back), each real-time right on its own
// (SCHED_FIFO at a priority, mlockall, pinning to a CPU, each refused step with its reason and
// the resource limit that refused it), whether that CPU is isolated from the scheduler
// (/sys/devices/system/cpu/isolated), whether the kernel is PREEMPT_RT (/sys/kernel/realtime,
// else uname's version), and the loop's wake-up latency: the real-time Pacer (realtime.hpp) run
// at the loop's period with absolute deadlines for a while, its lateness summarised. Each
// function reads the host as it is; the rights are applied to the calling thread (as the loop
// would), so a preflight runs them on the thread it measures on. None is for the tick.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hal/pacer.hpp"

namespace pcnl::hal {

struct ClockCheck {
  double resolution = 0;       ///< [s] clock_getres(CLOCK_MONOTONIC)
  std::uint64_t reads = 0;     ///< back-to-back reads made
  std::uint64_t backward = 0;  ///< reads earlier than the one before (a steady clock has none)
  double largest_step = 0;     ///< [s] the largest gap between two consecutive reads
};
/// Reads CLOCK_MONOTONIC `reads` times back to back.
ClockCheck check_monotonic_clock(std::uint64_t reads);

/// One right: granted, or why not.
struct RightCheck {
  bool requested = false, granted = false;
  std::string detail;  ///< what was granted, or the refusal with its errno text and the limit
};
/// SCHED_FIFO at `priority` (0: not requested) for the calling thread; a refusal names
/// RLIMIT_RTPRIO.
RightCheck check_fifo(int priority);
/// mlockall(MCL_CURRENT | MCL_FUTURE) (`lock` false: not requested); a refusal names
/// RLIMIT_MEMLOCK.
RightCheck check_memory_lock(bool lock);
/// Pins the calling thread to `cpu` (-1: not requested).
RightCheck check_pinning(int cpu);

/// Whether `cpu` is in a kernel CPU list ("1", "2-3,6"; "" or "\n": none). False for a malformed
/// list.
bool cpu_in_list(const std::string& list, int cpu);
struct CpuIsolation {
  bool readable = false, isolated = false;
  std::string list;  ///< /sys/devices/system/cpu/isolated as read, trimmed ("" when none)
};
CpuIsolation cpu_isolation(int cpu, const std::string& file = "/sys/devices/system/cpu/isolated");

struct KernelRealtime {
  bool rt = false;
  std::string evidence;  ///< "/sys/kernel/realtime = 1", or "uname -v: #1 SMP PREEMPT_DYNAMIC …"
};
KernelRealtime kernel_realtime(const std::string& file = "/sys/kernel/realtime");

struct LatencySummary {
  std::uint64_t ticks = 0, overruns = 0;          ///< deadlines waited for; wake-ups after the next deadline
  double median = 0, p99 = 0, p999 = 0, max = 0;  ///< [s] wake-up after the deadline
};
/// The quantiles of `lateness` [s] (nearest rank; all 0 when empty); ticks = its size.
LatencySummary summarize_lateness(std::vector<double> lateness);
/// Waits for round(seconds / period) absolute deadlines `period` [s] apart on CLOCK_MONOTONIC,
/// as the loop does (hal::Pacer), and summarises each wake-up's lateness. Blocks for `seconds`.
LatencySummary measure_wakeup_latency(double period, double seconds);

}  // namespace pcnl::hal
