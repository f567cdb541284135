#include "fsm/fatal_path.hpp"

#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstring>

#include "fsm/assert.hpp"
#include "fsm/controller.hpp"

namespace pcnl::fsm {

namespace {

FatalTargets g_targets;
std::atomic<bool> g_engaged{false};
std::atomic<long> g_owner{0};
constexpr std::int64_t kLogBudgetNs = 500'000'000;  // the writer's drain and fdatasync
constexpr int kSignals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT};
alignas(16) char g_alt_stack[64 * 1024];

std::int64_t now_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

// stderr without stdio.
void say(const char* s) noexcept {
  const std::size_t n = std::strlen(s);
  for (std::size_t off = 0; off < n;) {
    const ssize_t w = ::write(STDERR_FILENO, s + off, n - off);
    if (w <= 0) return;
    off += static_cast<std::size_t>(w);
  }
}
void say_num(long v) noexcept {
  char d[24];
  int k = 23;
  d[k] = 0;
  const bool neg = v < 0;
  unsigned long u = neg ? 0ul - static_cast<unsigned long>(v) : static_cast<unsigned long>(v);
  for (bool first = true; (first || u) && k > 1; first = false) {
    d[--k] = static_cast<char>('0' + u % 10);
    u /= 10;
  }
  if (neg) d[--k] = '-';
  say(d + k);
}

const char* signal_name(int s) noexcept {
  switch (s) {
    case SIGSEGV: return "SIGSEGV";
    case SIGBUS: return "SIGBUS";
    case SIGFPE: return "SIGFPE";
    case SIGILL: return "SIGILL";
    case SIGABRT: return "SIGABRT";
  }
  return "a fatal signal";
}

void on_signal(int signo) { run_fatal_path(signo, nullptr, 0); }
void on_assert(const char* module, int id) { run_fatal_path(0, module, id); }

}  // namespace

bool fatal_engaged() noexcept { return g_engaged.load(std::memory_order_acquire); }

void install_fatal_path(const FatalTargets& targets) {
  g_targets = targets;
  set_fatal_handler(&on_assert);
  stack_t ss{};
  ss.ss_sp = g_alt_stack;
  ss.ss_size = sizeof g_alt_stack;
  sigaltstack(&ss, nullptr);
  struct sigaction sa {};
  sa.sa_handler = &on_signal;
  sa.sa_flags = SA_ONSTACK | SA_NODEFER;
  sigemptyset(&sa.sa_mask);
  for (int s : kSignals) sigaction(s, &sa, nullptr);
}

void run_fatal_path(int signo, const char* module, int id) noexcept {
  const long me = static_cast<long>(gettid());
  long expected = 0;
  if (!g_owner.compare_exchange_strong(expected, me)) {
    if (expected == me) _exit(signo ? 128 + signo : 70);  // a fault inside the path itself
    for (;;) pause();                                     // another thread is on the path: it exits
  }
  const std::int64_t t0 = now_ns();
  g_engaged.store(true, std::memory_order_release);  // 1. the loop writes nothing more

  say("pcnld: fatal: ");
  if (signo) {
    say(signal_name(signo));
  } else {
    say("assertion ");
    say(module ? module : "?");
    say(":");
    say_num(id);
  }
  say(": stopping the devices\n");

  for (hal::Device* d : g_targets.devices)  // 2. each device's last bytes
    if (d) d->panic_stop();
  const std::int64_t t_devices = now_ns();

  bool logged = false;  // 3. the last record, on the disk
  if (g_targets.log) {
    telemetry::TickRecord r = g_targets.controller ? g_targets.controller->last_record() : telemetry::TickRecord{};
    r.flags = static_cast<std::uint16_t>(r.flags | telemetry::kFatal);
    r.tick_ns = signo ? static_cast<std::uint32_t>(signo) : telemetry::kFatalAssertion + static_cast<std::uint32_t>(id);
    logged = g_targets.log->fatal_record(r, kLogBudgetNs);
  }
  const std::int64_t t_end = now_ns();

  char witness[256];  // 4. a simulated box says what its devices received
  if (g_targets.world && g_targets.world->witness(witness, sizeof witness) > 0) {
    say("pcnld: fatal: the simulated devices received last: ");
    say(witness);
    say("\n");
  }
  say("pcnld: fatal: devices stopped in ");  // 5. how long it took, then out
  say_num((t_devices - t0) / 1000);
  say(" us, log record ");
  say(logged ? "written and flushed" : "NOT written");
  say(", path done in ");
  say_num((t_end - t0) / 1000);
  say(" us; exiting\n");
  _exit(signo ? 128 + signo : 70);
}

}  // namespace pcnl::fsm
