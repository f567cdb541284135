// The one-command mailbox between a service thread (the control socket's) and the control loop:
// the service thread posts a request and waits for the answer; the loop, between ticks, takes
// the request, runs it and answers, never waiting on anything. A request the loop has not taken
// by the service thread's deadline is cancelled, and taking and cancelling are one atomic
// compare-and-swap each on the same state, so a cancelled request can never run later (the
// daemon must not report a command as failed and then carry it out).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

namespace pcnl::hal {

enum class Asked : std::uint8_t {
  answered,   ///< the loop took the request and answered
  cancelled,  ///< the loop did not take it by the deadline (or the service stopped): it never runs
  busy,       ///< an earlier request is not settled: this one was not posted
};

template <typename Request, typename Answer>
class CommandMailbox {
 public:
  /// Service thread: posts r and waits, polling every 200 µs, for the answer; cancels r when the
  /// loop has not taken it within `deadline` or `run` turns false. A request taken just before
  /// its deadline is waited for (the loop answers within its turn between two ticks).
  Asked ask(const Request& r, Answer& out, std::chrono::milliseconds deadline, const std::atomic<bool>& run) {
    if (!post(r)) return Asked::busy;
    const auto until = std::chrono::steady_clock::now() + deadline;
    while (run && std::chrono::steady_clock::now() < until) {
      if (collect(out)) return Asked::answered;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (cancel()) return Asked::cancelled;
    while (!collect(out)) std::this_thread::sleep_for(std::chrono::microseconds(200));
    return Asked::answered;
  }

  /// Service thread: puts a request in the empty box. False (and nothing changes) while the
  /// previous one is not settled (answered and collected, or cancelled).
  bool post(const Request& r) {
    if (state_.load(std::memory_order_acquire) != State::empty) return false;
    request_ = r;
    state_.store(State::posted, std::memory_order_release);
    return true;
  }

  /// Loop: takes a posted request, runs f(request, answer) and publishes the answer. False
  /// when nothing was posted (or it was cancelled). Never blocks.
  template <typename F>
  bool serve(F&& f) noexcept {
    State expected = State::posted;
    if (!state_.compare_exchange_strong(expected, State::taken, std::memory_order_acq_rel)) return false;
    f(static_cast<const Request&>(request_), answer_);
    state_.store(State::answered, std::memory_order_release);
    return true;
  }

  /// Service thread: withdraws a request the loop has not taken. True: it will never run and
  /// the box is empty. False: the loop took it already (wait for its answer) or nothing was posted.
  bool cancel() {
    State expected = State::posted;
    return state_.compare_exchange_strong(expected, State::empty, std::memory_order_acq_rel);
  }

  /// Service thread: true with the answer copied out (and the box empty again) once the loop
  /// has answered.
  bool collect(Answer& out) {
    if (state_.load(std::memory_order_acquire) != State::answered) return false;
    out = answer_;
    state_.store(State::empty, std::memory_order_release);
    return true;
  }

 private:
  enum class State : std::uint8_t { empty, posted, taken, answered };
  std::atomic<State> state_{State::empty};
  Request request_{};
  Answer answer_{};
};

}  // namespace pcnl::hal
