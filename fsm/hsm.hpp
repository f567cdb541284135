// A hierarchical state machine engine with UML statechart semantics, in the style of QP/C++:
// every state is one handler function `Ret s(Hsm&, const Event&)` that switches on the signal
// and returns handled(), tran(target), super(parent) or unhandled(). No heap, no exceptions;
// events posted while an event is being processed wait in a fixed-capacity queue and run to
// completion one after the other.
//
// Transition order (as QP): the handler that takes the transition runs its action *before* the
// exit chain, then the engine exits from the active leaf up to the least common ancestor (LCA)
// of source and target, enters down to the target, and follows initial transitions to a leaf.
// A self-transition exits and re-enters its state; handled() is an internal transition (no exit,
// no entry). Guards are plain conditions in the handler: a handler whose guard fails returns
// super(parent) so the event bubbles up, as in UML. Shallow history: history(composite) is the
// direct substate that was active when `composite` was last exited.
//
// Programming errors (nesting deeper than kMaxDepth, a full queue, a transition out of entry or
// exit, an initial transition that does not go to a substate) are numbered assertions ("hsm", n).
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
  static constexpr int kMaxDepth = 8;        ///< nesting levels below top
  static constexpr int kQueueCapacity = 16;  ///< events posted during one dispatch
  static constexpr int kHistorySlots = 16;   ///< composite states with shallow history

  /// `initial` is the top-level initial transition's handler: it must return tran(...).
  explicit Hsm(State initial) : state_(&Hsm::top), initial_(initial) {}

  /// Runs the top-most initial transition (entry actions down to the first leaf).
  void start();
  /// Processes `e` to completion, then every event posted meanwhile.
  void dispatch(const Event& e);
  /// Queues `e` to run after the current event (from handlers); a full queue is fatal.
  void post(const Event& e);

  State state() const { return state_; }  ///< the active leaf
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
  void enter_to(State target, State from);  // enters from below `from` down to `target`
  void drill_down(State s);                 // follows initial transitions from s
  void transition(State source, State target);
  void record_history(State composite, State child);
  void run(const Event& e);
  void trace(TraceKind k, State s, Signal sig) const {
    if (trace_) trace_(trace_ctx_, k, s, sig);
  }

  State state_;
  State initial_;
  State temp_ = nullptr;
  bool busy_ = false;
  bool in_entry_exit_ = false;
  std::array<Event, kQueueCapacity> queue_{};
  int head_ = 0, count_ = 0, queue_high_water_ = 0;
  std::array<State, kHistorySlots> history_owner_{}, history_child_{};
  TraceHook trace_ = nullptr;
  void* trace_ctx_ = nullptr;
};

}  // namespace pcnl::fsm
