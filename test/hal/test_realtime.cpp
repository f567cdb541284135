// Real-time set-up and pacing: refusals are reported, not fatal; virtual time runs back to back;
// real time keeps absolute deadlines (no timing window is asserted: the host may be busy).
#include <pthread.h>
#include <sys/mman.h>

#include <gtest/gtest.h>

#include "hal/rt/realtime.hpp"
#include "hal/sim/virtual_time.hpp"

namespace pcnl::hal {
namespace {

TEST(Realtime, EachStepEitherTakesEffectOrSaysWhyNot) {
  // Memory locking is left out here: under AddressSanitizer MCL_FUTURE would lock its shadow.
  const RealtimeReport r = apply_realtime({false, 10, 0});
  EXPECT_FALSE(r.memory_locked);
  EXPECT_EQ(r.notes.size(), static_cast<std::size_t>(!r.fifo + !r.pinned));
  for (const std::string& n : r.notes) EXPECT_FALSE(n.empty());
  // Back to normal scheduling for the rest of the tests.
  sched_param p{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &p);
}

TEST(Pacer, VirtualTimeAdvancesOnePeriodPerTickWithoutSleeping) {
  // GIVEN the simulated box's virtual clock and pacer, WHEN it waits 100 000 times, THEN the
  // clock has moved exactly 100 s, and no wall time was slept (100 s would time the test out).
  sim::VirtualClock clock(0);
  sim::VirtualPacer p(clock, 1e-3);
  p.start();
  std::int64_t t = 0;
  for (int i = 0; i < 100000; ++i) t = p.wait();
  EXPECT_EQ(t, 100000LL * 1'000'000);
  EXPECT_EQ(clock.now_ns(), t);
  EXPECT_STREQ(p.time_base(), "virtual");
}

TEST(Pacer, RealTimeKeepsAbsoluteDeadlines) {
  // No timing window is asserted (the host may be busy): each deadline is exactly one period
  // after the previous one, unless that wait overran a whole period (then it is re-anchored
  // later, never earlier), and no wake-up ever comes before its deadline.
  Pacer p(1e-3, 200);
  std::int64_t prev = p.wait();
  for (int i = 1; i < 200; ++i) {
    const std::uint64_t overruns = p.stats().overruns;
    const std::int64_t d = p.wait();
    if (p.stats().overruns == overruns) {
      EXPECT_EQ(d - prev, 1'000'000) << "tick " << i;
    } else {
      EXPECT_GT(d - prev, 1'000'000) << "tick " << i;
    }
    EXPECT_GE(p.now(), d);
    prev = d;
  }
  EXPECT_EQ(p.stats().ticks, 200u);
  EXPECT_EQ(p.stats().lateness.size(), 200u);
  for (double l : p.stats().lateness) EXPECT_GE(l, 0.0) << "never woken before its deadline";
}

}  // namespace
}  // namespace pcnl::hal
