#include "hal/rt/host_checks.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/utsname.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "hal/rt/realtime.hpp"

namespace pcnl::hal {

namespace {

std::string limit_text(int resource, const char* name, const char* unit) {
  rlimit l{};
  if (getrlimit(resource, &l) != 0) return "";
  const auto v = [](rlim_t x) { return x == RLIM_INFINITY ? std::string("unlimited") : std::to_string(x); };
  return std::string("; ") + name + " soft " + v(l.rlim_cur) + ", hard " + v(l.rlim_max) + unit;
}

// apply_realtime() with only one step requested: its note is that step's refusal.
RightCheck one_step(const RealtimeRequest& r, bool RealtimeReport::*granted, const std::string& yes, const std::string& limit) {
  const RealtimeReport rep = apply_realtime(r);
  RightCheck c;
  c.requested = true;
  c.granted = rep.*granted;
  c.detail = c.granted ? yes : (rep.notes.empty() ? "refused" : rep.notes.front()) + limit;
  return c;
}

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

ClockCheck check_monotonic_clock(std::uint64_t reads) {
  ClockCheck c;
  timespec res{};
  clock_getres(CLOCK_MONOTONIC, &res);
  c.resolution = static_cast<double>(res.tv_sec) + static_cast<double>(res.tv_nsec) * 1e-9;
  std::int64_t last = monotonic_ns(), largest = 0;
  for (std::uint64_t k = 0; k < reads; ++k) {
    const std::int64_t t = monotonic_ns();
    if (t < last) ++c.backward;
    largest = std::max(largest, t - last);
    last = t;
  }
  c.reads = reads;
  c.largest_step = static_cast<double>(largest) * 1e-9;
  return c;
}

RightCheck check_fifo(int priority) {
  if (priority <= 0) return {false, false, "not requested (loop.priority = 0)"};
  return one_step({false, priority, -1}, &RealtimeReport::fifo, "SCHED_FIFO " + std::to_string(priority) + " granted",
                  limit_text(RLIMIT_RTPRIO, "RLIMIT_RTPRIO", ""));
}

RightCheck check_memory_lock(bool lock) {
  if (!lock) return {false, false, "not requested (loop.lock_memory = false)"};
#if defined(__SANITIZE_ADDRESS__)
  // MCL_CURRENT | MCL_FUTURE would lock AddressSanitizer's shadow memory (terabytes reserved).
  return {true, false, "not tried: an AddressSanitizer build (mlockall would lock its shadow memory)"};
#endif
  return one_step({true, 0, -1}, &RealtimeReport::memory_locked, "memory locked (mlockall)",
                  limit_text(RLIMIT_MEMLOCK, "RLIMIT_MEMLOCK", " bytes"));
}

RightCheck check_pinning(int cpu) {
  if (cpu < 0) return {false, false, "not requested (loop.cpu = -1)"};
  return one_step({false, 0, cpu}, &RealtimeReport::pinned, "pinned to CPU " + std::to_string(cpu), "");
}

bool cpu_in_list(const std::string& list, int cpu) {
  std::istringstream in(trimmed(list));
  std::string part;
  while (std::getline(in, part, ',')) {
    int lo = 0, hi = 0;
    char dash = 0, extra = 0;
    std::istringstream p(part);
    if (!(p >> lo)) return false;
    hi = lo;
    if (p >> dash) {
      if (dash != '-' || !(p >> hi) || hi < lo) return false;
    }
    if (p >> extra) return false;
    if (cpu >= lo && cpu <= hi) return true;
  }
  return false;
}

CpuIsolation cpu_isolation(int cpu, const std::string& file) {
  CpuIsolation c;
  std::ifstream in(file);
  if (!in) return c;
  std::ostringstream s;
  s << in.rdbuf();
  c.readable = true;
  c.list = trimmed(s.str());
  c.isolated = cpu >= 0 && cpu_in_list(c.list, cpu);
  return c;
}

KernelRealtime kernel_realtime(const std::string& file) {
  KernelRealtime k;
  std::ifstream in(file);
  std::string v;
  if (in && std::getline(in, v)) {
    k.rt = trimmed(v) == "1";
    k.evidence = file + " = " + trimmed(v);
    if (k.rt) return k;
  }
  utsname u{};
  if (uname(&u) == 0) {
    const std::string version = u.version;
    k.rt = version.find("PREEMPT_RT") != std::string::npos;
    k.evidence = (k.evidence.empty() ? file + " absent" : k.evidence) + "; uname -v: " + version;
  }
  return k;
}

LatencySummary summarize_lateness(std::vector<double> lateness) {
  LatencySummary s;
  s.ticks = lateness.size();
  if (lateness.empty()) return s;
  std::sort(lateness.begin(), lateness.end());
  const auto rank = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(lateness.size())));
    return lateness[std::min(lateness.size() - 1, i == 0 ? 0 : i - 1)];
  };
  s.median = rank(0.5), s.p99 = rank(0.99), s.p999 = rank(0.999), s.max = lateness.back();
  return s;
}

LatencySummary measure_wakeup_latency(double period, double seconds) {
  const auto n = static_cast<std::size_t>(std::llround(seconds / period));
  Pacer pacer(period, n);
  pacer.start();
  for (std::size_t k = 0; k < n; ++k) pacer.wait();
  LatencySummary s = summarize_lateness(pacer.stats().lateness);
  s.overruns = pacer.stats().overruns;
  return s;
}

}  // namespace pcnl::hal
