#include "fsm/hsm.hpp"

#include "fsm/assert.hpp"

namespace pcnl::fsm {

namespace {
constexpr const char* kModule = "hsm";
constexpr Signal kEmptySignal = 0;  // asks a handler for its parent (QP's Q_EMPTY_SIG)
}  // namespace

Ret Hsm::call(State s, Signal sig) {
  temp_ = nullptr;
  return s(*this, Event{sig, 0});
}

State Hsm::parent_of(State s) {
  if (s == &Hsm::top) return nullptr;
  const Ret r = call(s, kEmptySignal);
  PCNL_ASSERT_ID(kModule, 1, r == Ret::super && temp_ != nullptr);  // default must be super()
  return temp_;
}

bool Hsm::is_in(State s) const {
  Hsm& self = const_cast<Hsm&>(*this);  // parent lookups only touch temp_
  const State saved = self.temp_;
  bool found = false;
  State p = state_;
  for (int d = 0; p && d <= kMaxDepth + 1; ++d) {
    if (p == s) {
      found = true;
      break;
    }
    p = self.parent_of(p);
  }
  self.temp_ = saved;
  return found;
}

State Hsm::super_of(State s) const {
  Hsm& self = const_cast<Hsm&>(*this);  // parent lookups only touch temp_
  const State saved = self.temp_;
  const State p = self.parent_of(s);
  self.temp_ = saved;
  return p;
}

int Hsm::active_path(std::array<State, kMaxDepth>& out) const {
  Hsm& self = const_cast<Hsm&>(*this);
  std::array<State, kMaxDepth + 1> up{};
  int n = 0;
  for (State p = state_; p && p != &Hsm::top; p = self.parent_of(p)) {
    PCNL_ASSERT_ID(kModule, 2, n < kMaxDepth);
    up[n++] = p;
  }
  for (int i = 0; i < n; ++i) out[i] = up[n - 1 - i];
  return n;
}

State Hsm::history(State composite, State fallback) const {
  for (int i = 0; i < kHistorySlots; ++i) {
    if (history_owner_[i] == composite) return history_child_[i];
  }
  return fallback;
}

void Hsm::record_history(State composite, State child) {
  if (!composite || composite == &Hsm::top) return;
  for (int i = 0; i < kHistorySlots; ++i) {
    if (history_owner_[i] == composite || history_owner_[i] == nullptr) {
      history_owner_[i] = composite;
      history_child_[i] = child;
      return;
    }
  }
  PCNL_ASSERT_ID(kModule, 3, false);  // more composite states than kHistorySlots
}

void Hsm::enter_to(State target, State from) {
  std::array<State, kMaxDepth + 1> path{};
  int n = 0;
  for (State p = target; p != from; p = parent_of(p)) {
    PCNL_ASSERT_ID(kModule, 4, p != nullptr && n <= kMaxDepth);  // target not below `from`
    path[n++] = p;
  }
  in_entry_exit_ = true;
  for (int i = n - 1; i >= 0; --i) {
    trace(TraceKind::entry, path[i], kEntrySignal);
    PCNL_ASSERT_ID(kModule, 5, call(path[i], kEntrySignal) != Ret::transition);
  }
  in_entry_exit_ = false;
}

void Hsm::drill_down(State s) {
  for (int d = 0; d <= kMaxDepth; ++d) {
    if (call(s, kInitSignal) != Ret::transition) {
      state_ = s;
      return;
    }
    const State target = temp_;
    trace(TraceKind::init, target, kInitSignal);
    enter_to(target, s);  // asserts that target lies below s
    s = target;
  }
  PCNL_ASSERT_ID(kModule, 6, false);  // initial transitions deeper than kMaxDepth
}

void Hsm::start() {
  PCNL_ASSERT_ID(kModule, 7, state_ == &Hsm::top);  // started twice
  const Ret r = initial_(*this, Event{kInitSignal, 0});
  PCNL_ASSERT_ID(kModule, 8, r == Ret::transition);
  const State target = temp_;
  trace(TraceKind::init, target, kInitSignal);
  enter_to(target, &Hsm::top);
  drill_down(target);
}

void Hsm::transition(State source, State target) {
  trace(TraceKind::transition, target, 0);
  auto exit_state = [this](State s) {
    const State parent = parent_of(s);
    trace(TraceKind::exit, s, kExitSignal);
    in_entry_exit_ = true;
    PCNL_ASSERT_ID(kModule, 9, call(s, kExitSignal) != Ret::transition);
    in_entry_exit_ = false;
    record_history(parent, s);
    return parent;
  };
  // Exit from the active leaf up to the state whose handler took the transition.
  for (State p = state_; p != source;) p = exit_state(p);

  if (source == target) {  // self-transition: exit and re-enter
    exit_state(source);
    enter_to(target, parent_of(target));
    drill_down(target);
    return;
  }
  // The LCA: the lowest ancestor-or-self of source that is a proper ancestor of target.
  std::array<State, kMaxDepth + 2> above_target{};
  int n = 0;
  for (State p = parent_of(target); p; p = parent_of(p)) {
    PCNL_ASSERT_ID(kModule, 10, n < kMaxDepth + 2);
    above_target[n++] = p;
  }
  auto is_above_target = [&](State s) {
    for (int i = 0; i < n; ++i) {
      if (above_target[i] == s) return true;
    }
    return false;
  };
  State p = source;
  while (!is_above_target(p)) p = exit_state(p);  // top is always above target: bounded
  enter_to(target, p);
  drill_down(target);
}

void Hsm::run(const Event& e) {
  trace(TraceKind::dispatch, state_, e.sig);
  State s = state_;
  for (int d = 0; d <= kMaxDepth + 1; ++d) {
    const Ret r = s(*this, e);
    switch (r) {
      case Ret::super: s = temp_; continue;
      case Ret::unhandled:  // a guard failed: offer the event to the parent
        s = parent_of(s);
        continue;
      case Ret::transition: transition(s, temp_); return;
      case Ret::ignored: trace(TraceKind::ignored, state_, e.sig); return;
      case Ret::handled: return;
    }
  }
  PCNL_ASSERT_ID(kModule, 11, false);  // deeper than kMaxDepth
}

void Hsm::post(const Event& e) {
  PCNL_ASSERT_ID(kModule, 12, count_ < kQueueCapacity);  // queue overflow
  queue_[(head_ + count_) % kQueueCapacity] = e;
  ++count_;
  if (count_ > queue_high_water_) queue_high_water_ = count_;
}

void Hsm::dispatch(const Event& e) {
  PCNL_ASSERT_ID(kModule, 13, state_ != &Hsm::top);  // not started
  if (busy_ || in_entry_exit_) {                     // from inside a handler: run to completion first
    post(e);
    return;
  }
  busy_ = true;
  run(e);
  // Each queued event runs once; handlers may post more, but never beyond the capacity.
  for (int guard = 0; count_ > 0 && guard < 64 * kQueueCapacity; ++guard) {
    const Event next = queue_[head_];
    head_ = (head_ + 1) % kQueueCapacity;
    --count_;
    run(next);
  }
  busy_ = false;
}

}  // namespace pcnl::fsm
