// The clocks of the box, injectable so that tests drive time exactly (59 ms: no fault, 61 ms:
// fault) and never sleep: the monotonic clock the HAL's timeouts read, and the clock the
// controller measures its tick's duration on (the box picks which, hal/box.hpp).
#pragma once

#include <cstdint>
#include <ctime>

namespace pcnl::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t now_ns() const noexcept = 0;
};

/// A POSIX clock: CLOCK_MONOTONIC, or the calling thread's CPU time.
template <clockid_t Id>
class PosixClock final : public Clock {
 public:
  std::int64_t now_ns() const noexcept override {
    timespec ts;
    clock_gettime(Id, &ts);
    return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
  }
};

/// CLOCK_MONOTONIC.
using SteadyClock = PosixClock<CLOCK_MONOTONIC>;
/// The calling thread's CPU time: a tick's duration without the host's preemption (virtual time
/// has no deadline, so a stall of the host says nothing about the tick).
using ThreadCpuClock = PosixClock<CLOCK_THREAD_CPUTIME_ID>;

/// Time that moves only when told to.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::int64_t start_ns = 1'000'000'000) : now_(start_ns) {}
  std::int64_t now_ns() const noexcept override { return now_; }
  void advance(std::int64_t ns) noexcept { now_ += ns; }

 private:
  std::int64_t now_;
};

}  // namespace pcnl::hal
