#include "fsm/hsm.hpp"

#include "fsm/assert.hpp"

namespace pcnl::fsm {

namespace {
constexpr const char* kModule = "hsm";
constexpr Signal kEmptySignal = 0;  // asks a handler for its parent (QP's Q_EMPTY_SIG)

// Every target of tran(), from an event or an initial transition.
void check_target(State t) {
  PCNL_ASSERT_ID(kModule, 14, t != nullptr);
  PCNL_ASSERT_ID(kModule, 15, t != &Hsm::top);
}
}  // namespace

Ret Hsm::call(State s, Signal sig) {
  temp_ = nullptr;
  return s(*this, Event{sig, 0});
}

State Hsm::parent_of(State s) {
  if (s == &Hsm::top) return nullptr;
  const Ret r = call(s, kEmptySignal);
  PCNL_ASSERT_ID(kModule, 1, r == Ret::super && temp_ != nullptr);  // default must be super(parent)
  return temp_;
}

State Hsm::query_parent(State s) const {
  Hsm& self = const_cast<Hsm&>(*this);  // parent lookups only touch temp_, which is kept
  const State saved = self.temp_;
  const State p = self.parent_of(s);
  self.temp_ = saved;
  return p;
}

bool Hsm::is_in(State s) const {
  State p = state_;
  for (int d = 0; p != s && p != &Hsm::top; ++d) {
    PCNL_ASSERT_ID(kModule, 2, d < kMaxDepth);
    p = query_parent(p);
  }
  return p == s;
}

State Hsm::super_of(State s) const { return s ? query_parent(s) : nullptr; }

int Hsm::active_path(std::array<State, kMaxDepth>& out) const {
  int n = 0;
  for (State p = state_; p != &Hsm::top; p = query_parent(p)) {
    PCNL_ASSERT_ID(kModule, 2, n < kMaxDepth);
    out[n++] = p;
  }
  for (int i = 0, j = n - 1; i < j; ++i, --j) {
    const State t = out[i];
    out[i] = out[j];
    out[j] = t;
  }
  return n;
}

State Hsm::history(State composite, State fallback) const {
  PCNL_ASSERT_ID(kModule, 17, composite != nullptr && composite != &Hsm::top);
  for (int i = 0; i < kHistorySlots; ++i) {
    if (history_owner_[i] == composite) return history_child_[i];
  }
  // Never exited: make sure it is a state this machine could ever have been in.
  State p = composite;
  for (int d = 0; p != &Hsm::top; ++d) {
    PCNL_ASSERT_ID(kModule, 17, d < kMaxDepth);
    p = query_parent(p);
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

void Hsm::enter(const State* path, int n) {
  for (int i = n - 1; i >= 0; --i) {
    trace(TraceKind::entry, path[i], kEntrySignal);
    PCNL_ASSERT_ID(kModule, 5, call(path[i], kEntrySignal) != Ret::transition);
  }
}

int Hsm::enter_to(State target, State from, int depth) {
  std::array<State, kMaxDepth> path{};
  int n = 0;
  for (State p = target; p != from; p = parent_of(p)) {
    PCNL_ASSERT_ID(kModule, 4, p != &Hsm::top);         // target not below `from`
    PCNL_ASSERT_ID(kModule, 6, depth + n < kMaxDepth);  // too deep (or a parent cycle)
    path[n++] = p;
  }
  enter(path.data(), n);
  return depth + n;
}

State Hsm::exit_state(State s) {
  const State parent = parent_of(s);
  trace(TraceKind::exit, s, kExitSignal);
  PCNL_ASSERT_ID(kModule, 9, call(s, kExitSignal) != Ret::transition);
  record_history(parent, s);
  return parent;
}

void Hsm::drill_down(State s, int depth) {
  // Each round goes at least one level deeper (4) and never below kMaxDepth (6).
  for (int round = 0; round <= kMaxDepth; ++round) {
    if (call(s, kInitSignal) != Ret::transition) {
      state_ = s;
      return;
    }
    const State target = temp_;
    check_target(target);
    PCNL_ASSERT_ID(kModule, 4, target != s);
    trace(TraceKind::init, target, kInitSignal);
    depth = enter_to(target, s, depth);
    s = target;
  }
  PCNL_ASSERT_ID(kModule, 6, false);
}

void Hsm::start() {
  PCNL_ASSERT_ID(kModule, 7, state_ == &Hsm::top && !busy_);  // started twice, or from a handler
  PCNL_ASSERT_ID(kModule, 8, initial_ != nullptr);
  busy_ = true;  // what entry and initial actions post or dispatch waits for the configuration
  temp_ = nullptr;
  const Ret r = initial_(*this, Event{kInitSignal, 0});
  PCNL_ASSERT_ID(kModule, 8, r == Ret::transition);
  const State target = temp_;
  check_target(target);
  trace(TraceKind::init, target, kInitSignal);
  drill_down(target, enter_to(target, &Hsm::top, 0));
  run_queue();
  busy_ = false;
}

void Hsm::transition(State source, State target) {
  check_target(target);
  trace(TraceKind::transition, target, 0);
  // The target and its ancestors, up to top: the entry path and the candidates for the LCA.
  std::array<State, kMaxDepth + 1> chain{};
  int n = 0;
  chain[n++] = target;
  for (State p = target; p != &Hsm::top;) {
    p = parent_of(p);
    PCNL_ASSERT_ID(kModule, 10, n <= kMaxDepth);
    chain[n++] = p;
  }
  auto index_in_chain = [&](State s) {
    for (int i = 0; i < n; ++i) {
      if (chain[i] == s) return i;
    }
    return -1;
  };
  // Exit from the active leaf up to the state whose handler took the transition.
  State p = state_;
  for (int d = 0; p != source; ++d) {
    PCNL_ASSERT_ID(kModule, 18, p != &Hsm::top);  // source not above the leaf
    PCNL_ASSERT_ID(kModule, 2, d < kMaxDepth);
    p = exit_state(p);
  }
  int lca = 1;             // chain[lca] is not entered; below it, down to the target, is
  if (source == target) {  // self-transition: exit and re-enter
    exit_state(source);
  } else {  // exit up to the lowest state above or at the target (top at worst)
    for (int d = 0; (lca = index_in_chain(p)) < 0; ++d) {
      PCNL_ASSERT_ID(kModule, 2, d < kMaxDepth);
      p = exit_state(p);
    }
  }
  enter(chain.data(), lca);
  drill_down(target, n - 1);
}

void Hsm::run(const Event& e) {
  trace(TraceKind::dispatch, state_, e.sig);
  State s = state_;
  for (int d = 0; d <= kMaxDepth + 1; ++d) {  // the leaf, its parents and top
    temp_ = nullptr;
    const Ret r = s(*this, e);
    switch (r) {
      case Ret::super:
        PCNL_ASSERT_ID(kModule, 1, temp_ != nullptr);  // super(nullptr)
        s = temp_;
        continue;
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

void Hsm::run_queue() {
  // Each queued event runs once, in order; handlers may post more, but a machine that never
  // stops posting never settles.
  for (int runs = 0; count_ > 0; ++runs) {
    PCNL_ASSERT_ID(kModule, 16, runs < kMaxRunsPerStep);
    const Event next = queue_[head_];
    head_ = (head_ + 1) % kQueueCapacity;
    --count_;
    run(next);
  }
}

void Hsm::dispatch(const Event& e) {
  if (busy_) {  // from inside a handler: run to completion first
    post(e);
    return;
  }
  PCNL_ASSERT_ID(kModule, 13, state_ != &Hsm::top);  // not started
  busy_ = true;
  run(e);
  run_queue();
  busy_ = false;
}

}  // namespace pcnl::fsm
