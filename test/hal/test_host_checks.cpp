// The preflight's host measurements (hal/rt/host_checks.hpp): the kernel's CPU-list syntax,
// the lateness quantiles against a closed form, the isolation and PREEMPT_RT readers on files
// written here, and the latency measurement's deadline count. No timing figure is asserted.
#include <pthread.h>
#include <sched.h>

#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hal/rt/host_checks.hpp"

namespace pcnl::hal {
namespace {

std::string write(const std::string& name, const std::string& text) {
  const std::string f = ::testing::TempDir() + "/host-checks-" + name;
  std::ofstream(f) << text;
  return f;
}

TEST(HostChecks, ACpuListIsReadAsTheKernelWritesIt) {
  EXPECT_TRUE(cpu_in_list("1\n", 1));
  EXPECT_TRUE(cpu_in_list("0,2-3,6", 3));
  EXPECT_TRUE(cpu_in_list("0,2-3,6", 6));
  EXPECT_FALSE(cpu_in_list("0,2-3,6", 4));
  EXPECT_FALSE(cpu_in_list("\n", 0)) << "an empty list isolates nothing";
  EXPECT_FALSE(cpu_in_list("3-1", 2)) << "a reversed range is malformed";
  EXPECT_FALSE(cpu_in_list("1x", 1)) << "trailing text is malformed";
}

TEST(HostChecks, IsolationIsReadFromTheFileAndAMissingFileSaysSo) {
  const CpuIsolation yes = cpu_isolation(2, write("isolated", "2-3\n"));
  EXPECT_TRUE(yes.readable && yes.isolated);
  EXPECT_EQ(yes.list, "2-3");
  const CpuIsolation no = cpu_isolation(1, write("isolated", "2-3\n"));
  EXPECT_FALSE(no.isolated);
  EXPECT_FALSE(cpu_isolation(1, "/nonexistent/isolated").readable);
}

TEST(HostChecks, AKernelWhoseRealtimeFileSaysOneIsPreemptRt) {
  const KernelRealtime k = kernel_realtime(write("realtime", "1\n"));
  EXPECT_TRUE(k.rt);
  EXPECT_NE(k.evidence.find("= 1"), std::string::npos) << k.evidence;
  // Without the file the evidence is uname's version, whatever it says.
  EXPECT_NE(kernel_realtime("/nonexistent/realtime").evidence.find("uname -v"), std::string::npos);
}

TEST(HostChecks, LatenessQuantilesAreTheNearestRanks) {
  // GIVEN 1000 lateness values 1..1000 µs in reverse order, THEN the nearest-rank median is the
  // 500th, p99 the 990th, p99.9 the 999th and the max the 1000th.
  std::vector<double> v;
  for (int k = 1000; k >= 1; --k) v.push_back(k * 1e-6);
  const LatencySummary s = summarize_lateness(v);
  EXPECT_EQ(s.ticks, 1000u);
  EXPECT_DOUBLE_EQ(s.median, 500e-6);
  EXPECT_DOUBLE_EQ(s.p99, 990e-6);
  EXPECT_DOUBLE_EQ(s.p999, 999e-6);
  EXPECT_DOUBLE_EQ(s.max, 1000e-6);
  EXPECT_EQ(summarize_lateness({}).ticks, 0u);
}

TEST(HostChecks, TheLatencyMeasurementWaitsForEveryDeadlineOfItsSpan) {
  const LatencySummary s = measure_wakeup_latency(1e-3, 0.1);
  EXPECT_EQ(s.ticks, 100u);
  EXPECT_GE(s.max, s.p999);
  EXPECT_GE(s.p99, s.median);
  EXPECT_GE(s.median, 0.0) << "a wake-up is never before its deadline";
}

TEST(HostChecks, TheClockNeverStepsBackAndARightEitherIsGrantedOrSaysWhyNot) {
  const ClockCheck c = check_monotonic_clock(10'000);
  EXPECT_EQ(c.reads, 10'000u);
  EXPECT_EQ(c.backward, 0u);
  EXPECT_GT(c.resolution, 0.0);
  const RightCheck f = check_fifo(10);
  EXPECT_TRUE(f.requested);
  EXPECT_FALSE(f.detail.empty());
  if (!f.granted) {
    EXPECT_NE(f.detail.find("RLIMIT_RTPRIO"), std::string::npos) << f.detail;
  }
  EXPECT_FALSE(check_fifo(0).requested);
  EXPECT_FALSE(check_memory_lock(false).requested);
  EXPECT_FALSE(check_pinning(-1).requested);
  sched_param p{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &p);  // back to normal for the other tests
}

}  // namespace
}  // namespace pcnl::hal
