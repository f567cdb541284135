// Virtual time, the simulated box's clock and pacer: time moves only when the pacer advances
// it, one period per tick, so a run goes as fast as the CPU allows and is the same on every
// host. A blocking bring-up may move it on (the simulated devices' waits); it never goes back.
#pragma once

#include <cmath>
#include <cstdint>

#include "hal/clock.hpp"
#include "hal/pacer.hpp"

namespace pcnl::hal::sim {

class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(std::int64_t start_ns = 1'000'000'000) : now_(start_ns) {}
  std::int64_t now_ns() const noexcept override { return now_; }
  /// Moves to t (never backwards).
  void set(std::int64_t t) noexcept {
    if (t > now_) now_ = t;
  }

 private:
  std::int64_t now_;
};

/// Advances the virtual clock one period per wait, without sleeping.
class VirtualPacer final : public LoopPacer {
 public:
  VirtualPacer(VirtualClock& clock, double period)
      : clock_(clock), period_ns_(static_cast<std::int64_t>(std::llround(period * 1e9))) {}
  void start() noexcept override {}
  std::int64_t wait() noexcept override {
    clock_.set(clock_.now_ns() + period_ns_);
    return clock_.now_ns();
  }
  /// Nothing to prepare: virtual time has no deadlines to meet.
  std::vector<std::string> prepare_thread(const RealtimeRequest&, bool) override { return {}; }
  const char* time_base() const noexcept override { return "virtual"; }

 private:
  VirtualClock& clock_;
  std::int64_t period_ns_;
};

}  // namespace pcnl::hal::sim
