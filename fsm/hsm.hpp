// A hierarchical state machine engine with UML statechart semantics, in the style of QP/C++'s
// QHsm: every state is one handler function `Ret s(Hsm&, const Event&)` that switches on the
// signal and returns handled(), tran(target), super(parent) or unhandled(). No heap, no
// exceptions, every loop bounded; events posted while an event is being processed wait in a
// fixed-capacity queue and run to completion one after the other.
//
// Transition order (as QP): the handler that takes the transition runs its action *before* the
// exit chain, then the engine exits from the active leaf up to the source (the state whose
// handler took it), from there up to the least common ancestor (LCA) of source and target, enters
// down to the target, and follows initial transitions to a leaf. The LCA is the lowest state that
// is an ancestor-or-self of both, with two consequences:
//   - a transition to a substate of the source does not exit the source;
//   - a transition to an ancestor of the source is *local* (QP, UML local transitions): the
//     ancestor is neither exited nor re-entered; the engine exits down to it and runs its
//     initial transition.
// A self-transition exits and re-enters its state; handled() is an internal transition (no exit,
// no entry). Guards are plain conditions in the handler: a handler whose guard fails returns
// super(parent) (or unhandled()) so the event bubbles up, as in UML. Shallow history:
// history(composite) is the direct substate that was active when `composite` was last exited.
// test/fsm/test_qhsmtst.cpp runs QP's QHsmTst machine on this engine against its reference trace.
//
// Events posted (or dispatched) from handlers — also from entry and initial actions during
// start() — run after the current step, in order, before start() or dispatch() returns.
//
// Depth: top is level 0, its children level 1; no state may lie deeper than kMaxDepth. Every
// path that walks parents (start, transitions, initial transitions, is_in, active_path, history)
// checks it, so a parent cycle is fatal too, never an endless loop.
//
// A wrong machine is a programming error: a numbered assertion PCNL_ASSERT_ID("hsm", n) (see
// fsm/assert.hpp; the default fatal handler prints "pcnl: fatal: assertion hsm:n failed").
//   id  what is wrong
//    1  a handler named no parent: super(nullptr), or a reply other than super() to the empty
//       signal the engine sends to ask for the parent (the default branch must return super())
//    2  the active configuration (leaf and its parents) is deeper than kMaxDepth or its parents
//       form a cycle: a handler's parent changed after entry (is_in, active_path, exit chains)
//    3  history: more composite states were exited than kHistorySlots (no slot for one)
//    4  an initial transition's target is not a proper substate of its state
//    5  an entry action returned tran()
//    6  an initial transition (top-level or nested) leads deeper than kMaxDepth
//    7  start() called twice, or from a handler
//    8  the top-level initial handler is null or does not return tran()
//    9  an exit action returned tran()
//   10  a transition's target lies deeper than kMaxDepth (or its parents form a cycle)
//   11  an event bubbled through more than kMaxDepth + 1 handlers (a super() cycle)
//   12  queue overflow: more than kQueueCapacity events waiting
//   13  dispatch() before start()
//   14  a null target: tran(nullptr) from an event, an initial transition or the top-level initial
//   15  top as a target: tran(&Hsm::top) (top is never entered; it has no initial transition)
//   16  run-to-completion never settles: more than kMaxRunsPerStep posted events run within
//       one dispatch() or start() (a handler that posts without end)
//   17  history() of null, of top, or of a state deeper than kMaxDepth
//   18  the state that took a transition is not an ancestor of the active leaf (its super() for
//       the event names another state than its parent)
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace pcnl::fsm {

using Signal = std::uint16_t;

/// Signals the engine sends; machines number their own from kFirstUserSignal.
enum ReservedSignal : Signal {
  kEntrySignal = 1,
  kExitSignal = 2,
  kInitSignal = 3,
  kFirstUserSignal = 8,
};

struct Event {
  Signal sig = 0;
  std::int32_t arg = 0;
};

enum class Ret : std::uint8_t { handled, unhandled, transition, super, ignored };

class Hsm;
using State = Ret (*)(Hsm&, const Event&);

/// What the trace hook is told about.
enum class TraceKind : std::uint8_t { dispatch, entry, exit, init, transition, ignored };
using TraceHook = void (*)(void* ctx, TraceKind kind, State state, Signal sig);

class Hsm {
 public:
  static constexpr int kMaxDepth = 8;                          ///< nesting levels below top
  static constexpr int kQueueCapacity = 16;                    ///< events waiting at once
  static constexpr int kHistorySlots = 16;                     ///< composite states with shallow history
  static constexpr int kMaxRunsPerStep = 64 * kQueueCapacity;  ///< posted events per dispatch()/start()

  /// `initial` is the top-level initial transition's handler: it must return tran(...).
  explicit Hsm(State initial) : state_(&Hsm::top), initial_(initial) {}

  /// Runs the top-most initial transition (entry actions down to the first leaf), then every
  /// event posted meanwhile.
  void start();
  /// Processes `e` to completion, then every event posted meanwhile. From inside a handler it
  /// posts `e` instead.
  void dispatch(const Event& e);
  /// Queues `e` to run after the current event (from handlers); a full queue is fatal.
  void post(const Event& e);

  State state() const { return state_; }  ///< the active leaf (top before start())
  bool is_in(State s) const;              ///< s is the active leaf or one of its ancestors
  /// The active configuration from top's child to the leaf; returns its depth.
  int active_path(std::array<State, kMaxDepth>& out) const;
  /// Shallow history of `composite`, or `fallback` if it was never exited.
  State history(State composite, State fallback) const;
  /// The state `s`'s handler names with super() (nullptr for top): how a test checks a table
  /// of states against the handlers.
  State super_of(State s) const;

  void set_trace(TraceHook hook, void* ctx) { trace_ = hook, trace_ctx_ = ctx; }
  int queue_high_water() const { return queue_high_water_; }

  /// The root of every machine: ignores everything.
  static Ret top(Hsm&, const Event&) { return Ret::ignored; }

 protected:
  Ret handled() { return Ret::handled; }
  Ret unhandled() { return Ret::unhandled; }
  Ret tran(State target) {
    temp_ = target;
    return Ret::transition;
  }
  Ret super(State parent) {
    temp_ = parent;
    return Ret::super;
  }

 private:
  Ret call(State s, Signal sig);
  State parent_of(State s);
  State query_parent(State s) const;                  // parent_of for the const queries: keeps temp_
  void enter(const State* path, int n);               // enters path[n-1] down to path[0]
  int enter_to(State target, State from, int depth);  // from (at depth) down to target: its depth
  State exit_state(State s);                          // returns its parent
  void drill_down(State s, int depth);                // follows initial transitions from s
  void transition(State source, State target);
  void record_history(State composite, State child);
  void run(const Event& e);
  void run_queue();
  void trace(TraceKind k, State s, Signal sig) const {
    if (trace_) trace_(trace_ctx_, k, s, sig);
  }

  State state_;
  State initial_;
  State temp_ = nullptr;
  bool busy_ = false;  // inside start() or dispatch(): dispatch() from a handler posts
  std::array<Event, kQueueCapacity> queue_{};
  int head_ = 0, count_ = 0, queue_high_water_ = 0;
  std::array<State, kHistorySlots> history_owner_{}, history_child_{};
  TraceHook trace_ = nullptr;
  void* trace_ctx_ = nullptr;
};

}  // namespace pcnl::fsm
