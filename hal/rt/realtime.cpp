#include "hal/rt/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstring>

namespace pcnl::hal {

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

namespace {

std::string why(int err) {
  return std::string(std::strerror(err)) +
         (err == EPERM ? " (needs root or CAP_SYS_NICE / CAP_IPC_LOCK, or limits in /etc/security/limits.d)" : "");
}

}  // namespace

RealtimeReport apply_realtime(const RealtimeRequest& r) {
  RealtimeReport rep;
  if (r.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      rep.memory_locked = true;
    } else {
      rep.notes.push_back("memory not locked: mlockall: " + why(errno) + "; page faults may delay ticks");
    }
  }
  if (r.priority > 0) {
    sched_param p{};
    p.sched_priority = r.priority;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    if (e == 0) {
      rep.fifo = true;
    } else {
      rep.notes.push_back("SCHED_FIFO " + std::to_string(r.priority) + " refused: " + why(e) +
                          "; running with normal scheduling");
    }
  }
  if (r.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(r.cpu), &set);
    const int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (e == 0) {
      rep.pinned = true;
    } else {
      rep.notes.push_back("not pinned to CPU " + std::to_string(r.cpu) + ": " + why(e));
    }
  }
  return rep;
}

Pacer::Pacer(double period, std::size_t record)
    : period_ns_(static_cast<std::int64_t>(std::llround(period * 1e9))), next_ns_(monotonic_ns()), record_(record) {
  stats_.lateness.reserve(record_);
}

void Pacer::start() noexcept { next_ns_ = monotonic_ns(); }

std::vector<std::string> Pacer::prepare_thread(const RealtimeRequest& r, bool requested) {
  if (!requested) return {"real time: not requested (--no-realtime): normal scheduling, memory not locked"};
  const RealtimeReport rr = apply_realtime(r);
  std::vector<std::string> lines;
  for (const std::string& n : rr.notes) lines.push_back("real time: " + n + "; carrying on");
  lines.push_back(std::string("real time: memory ") + (rr.memory_locked ? "locked" : "not locked") + ", scheduler " +
                  (rr.fifo ? "SCHED_FIFO" : "normal") + ", cpu " + (rr.pinned ? "pinned" : "not pinned"));
  return lines;
}

std::int64_t Pacer::now() const noexcept { return monotonic_ns(); }

std::int64_t Pacer::wait() noexcept {
  next_ns_ += period_ns_;
  ++stats_.ticks;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(next_ns_ / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(next_ns_ % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {}
  const std::int64_t woke = monotonic_ns();
  const double late = static_cast<double>(woke - next_ns_) * 1e-9;
  if (late > stats_.max_lateness) stats_.max_lateness = late;
  if (stats_.lateness.size() < record_) stats_.lateness.push_back(late);
  if (woke > next_ns_ + period_ns_) {
    // Missed a whole period: count it and re-anchor, rather than firing a burst of late ticks.
    ++stats_.overruns;
    next_ns_ = woke;
  }
  return next_ns_;
}

}  // namespace pcnl::hal
