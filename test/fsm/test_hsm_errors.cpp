// A wrong machine on the HSM engine: every mistake the engine can see (the id table in
// fsm/hsm.hpp) ends in its numbered assertion, never in a crash or an endless loop, and the
// limits themselves (kMaxDepth, kHistorySlots) still work just inside. Also: what entry and
// initial actions post during start() runs, in order, before start() returns.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fsm/hsm.hpp"

namespace pcnl::fsm {
namespace {

enum Sig : Signal { X = kFirstUserSignal, Y, P1, P2, P3 };

enum class Mistake {
  none,
  tran_null,          // leaf, on X: tran(nullptr)
  tran_top,           // leaf, on X: tran(&top)
  init_null,          // comp's initial transition to nullptr
  init_top,           // comp's initial transition to top
  init_not_below,     // comp's initial transition to a sibling
  super_null,         // leaf, on X: super(nullptr)
  no_parent,          // leaf's default branch: super(nullptr)
  super_stranger,     // leaf, on X: super(&other), which takes it (leaf's parent is top)
  super_cycle,        // leaf, on X: super(&cycle_a); cycle_a and cycle_b name each other
  entry_tran,         // leaf's entry action returns tran()
  exit_tran,          // leaf's exit action returns tran()
  posts_forever,      // leaf, on Y: posts Y again
  starts_in_handler,  // leaf, on X: calls start()
};

//  top ─┬─ leaf        (its parent becomes deep<8> when `reparent` is set)
//       ├─ other
//       ├─ comp ── inner
//       ├─ cycle_a ⇄ cycle_b (each other's parent)
//       └─ deep<1> ── deep<2> ── … ── deep<10>
struct Wrong : Hsm {
  Mistake mistake;
  State first;               // the top-level initial transition's target
  State target = &other;     // leaf, on X without a mistake: tran(target)
  int init_until = 0;        // deep<N> for N < init_until: initial transition to deep<N+1>
  bool reparent = false;     // a handler whose parent changes after entry
  std::vector<Signal> seen;  // the Y events leaf handled

  explicit Wrong(State first_state, Mistake m = Mistake::none) : Hsm(&initial), mistake(m), first(first_state) {}
  static Wrong& me(Hsm& h) { return static_cast<Wrong&>(h); }
  static Ret initial(Hsm& h, const Event&) { return me(h).tran(me(h).first); }

  static Ret leaf(Hsm& h, const Event& e) {
    Wrong& m = me(h);
    switch (e.sig) {
      case kEntrySignal: return m.mistake == Mistake::entry_tran ? m.tran(&other) : m.handled();
      case kExitSignal: return m.mistake == Mistake::exit_tran ? m.tran(&other) : m.handled();
      case X: return on_x(m);
      case Y:
        m.seen.push_back(Y);
        if (m.mistake == Mistake::posts_forever) m.post({Y, 0});
        return m.handled();
    }
    if (m.mistake == Mistake::no_parent) return m.super(nullptr);
    return m.super(m.reparent ? State(&deep<8>) : State(&Hsm::top));
  }
  static Ret on_x(Wrong& m) {
    switch (m.mistake) {
      case Mistake::tran_null: return m.tran(nullptr);
      case Mistake::tran_top: return m.tran(&Hsm::top);
      case Mistake::super_null: return m.super(nullptr);
      case Mistake::super_stranger: return m.super(&other);
      case Mistake::super_cycle: return m.super(&cycle_a);
      case Mistake::starts_in_handler: m.start(); return m.handled();
      default: return m.tran(m.target);
    }
  }
  static Ret other(Hsm& h, const Event& e) {
    Wrong& m = me(h);
    if (e.sig == X) return m.tran(&leaf);
    if (e.sig == kEntrySignal || e.sig == kExitSignal) return m.handled();
    return m.super(&Hsm::top);
  }
  static Ret comp(Hsm& h, const Event& e) {
    Wrong& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case kInitSignal:
        switch (m.mistake) {
          case Mistake::init_null: return m.tran(nullptr);
          case Mistake::init_top: return m.tran(&Hsm::top);
          case Mistake::init_not_below: return m.tran(&other);
          default: return m.tran(&inner);
        }
    }
    return m.super(&Hsm::top);
  }
  static Ret inner(Hsm& h, const Event& e) {
    Wrong& m = me(h);
    if (e.sig == kEntrySignal || e.sig == kExitSignal) return m.handled();
    return m.super(&comp);
  }
  static Ret cycle_a(Hsm& h, const Event&) { return me(h).super(&cycle_b); }
  static Ret cycle_b(Hsm& h, const Event&) { return me(h).super(&cycle_a); }
  template <int N>
  static Ret deep(Hsm& h, const Event& e) {
    Wrong& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case kInitSignal:
        if constexpr (N < 10) {
          if (N < m.init_until) return m.tran(&deep<N + 1>);
        }
        break;
      case X: return m.tran(m.target);
    }
    if constexpr (N == 1) {
      return m.super(&Hsm::top);
    } else {
      return m.super(&deep<N - 1>);
    }
  }
};

// ---------------------------------------------------------------- targets

void start_then_x(Mistake mistake, State first = &Wrong::leaf) {
  Wrong m(first, mistake);
  m.start();
  m.dispatch({X, 0});
}

TEST(HsmDeathTest, NullTargetOfAnEventIsAssertion14) { EXPECT_DEATH(start_then_x(Mistake::tran_null), "hsm:14 failed"); }

TEST(HsmDeathTest, NullTargetOfAnInitialTransitionIsAssertion14) {
  EXPECT_DEATH(start_then_x(Mistake::init_null, &Wrong::comp), "hsm:14 failed");
}

TEST(HsmDeathTest, NullTargetOfTheTopLevelInitialTransitionIsAssertion14) {
  EXPECT_DEATH(start_then_x(Mistake::none, nullptr), "hsm:14 failed");
}

TEST(HsmDeathTest, TopAsTheTargetOfAnEventIsAssertion15) { EXPECT_DEATH(start_then_x(Mistake::tran_top), "hsm:15 failed"); }

TEST(HsmDeathTest, TopAsTheTargetOfAnInitialTransitionIsAssertion15) {
  EXPECT_DEATH(start_then_x(Mistake::init_top, &Wrong::comp), "hsm:15 failed");
}

TEST(HsmDeathTest, TopAsTheTopLevelInitialTargetIsAssertion15) {
  EXPECT_DEATH(start_then_x(Mistake::none, &Hsm::top), "hsm:15 failed");
}

TEST(HsmDeathTest, InitialTransitionOutsideItsStateIsAssertion4) {
  EXPECT_DEATH(start_then_x(Mistake::init_not_below, &Wrong::comp), "hsm:4 failed");
}

// ---------------------------------------------------------------- parents

TEST(HsmDeathTest, SuperNullWhileAnEventBubblesIsAssertion1) { EXPECT_DEATH(start_then_x(Mistake::super_null), "hsm:1 failed"); }

TEST(HsmDeathTest, SuperNullAsTheParentIsAssertion1) {
  // entering leaf asks for its parent
  EXPECT_DEATH(start_then_x(Mistake::no_parent), "hsm:1 failed");
}

TEST(HsmDeathTest, SourceThatIsNoAncestorOfTheLeafIsAssertion18) {
  EXPECT_DEATH(start_then_x(Mistake::super_stranger), "hsm:18 failed");
}

TEST(HsmDeathTest, SuperCycleWhileAnEventBubblesIsAssertion11) {
  EXPECT_DEATH(start_then_x(Mistake::super_cycle), "hsm:11 failed");
}

TEST(HsmDeathTest, TransitionToAStateInAParentCycleIsAssertion10) {
  EXPECT_DEATH(
      {
        Wrong m(&Wrong::leaf);
        m.target = &Wrong::cycle_a;
        m.start();
        m.dispatch({X, 0});
      },
      "hsm:10 failed");
}

TEST(HsmDeathTest, TopLevelInitialIntoAParentCycleIsAssertion6) {
  EXPECT_DEATH(start_then_x(Mistake::none, &Wrong::cycle_a), "hsm:6 failed");
}

// ---------------------------------------------------------------- depth

TEST(HsmLimits, StatesAtDepthKMaxDepthWorkOnEveryPath) {
  // GIVEN a machine whose top-level initial goes to the deepest allowed state
  static_assert(Hsm::kMaxDepth == 8, "the chain below is written for 8 levels");
  Wrong m(&Wrong::deep<8>);
  m.start();
  std::array<State, Hsm::kMaxDepth> path{};
  EXPECT_EQ(m.active_path(path), 8);
  EXPECT_EQ(path[0], &Wrong::deep<1>);
  EXPECT_EQ(path[7], &Wrong::deep<8>);
  EXPECT_TRUE(m.is_in(&Wrong::deep<1>));
  EXPECT_FALSE(m.is_in(&Wrong::leaf));
  EXPECT_EQ(m.history(&Wrong::deep<8>, &Wrong::deep<3>), &Wrong::deep<3>);
  // WHEN it leaves for leaf and comes back by a transition, then by nested initials
  m.target = &Wrong::deep<8>;
  m.dispatch({X, 0});  // deep<8> → deep<8>: a self-transition
  EXPECT_EQ(m.state(), &Wrong::deep<8>);
  m.target = &Wrong::leaf;
  m.dispatch({X, 0});
  EXPECT_EQ(m.state(), &Wrong::leaf);
  m.init_until = 8;
  m.target = &Wrong::deep<1>;
  m.dispatch({X, 0});
  // THEN every step worked and history remembers the way down
  EXPECT_EQ(m.state(), &Wrong::deep<8>);
  EXPECT_EQ(m.history(&Wrong::deep<7>, nullptr), &Wrong::deep<8>);
}

TEST(HsmDeathTest, TopLevelInitialDeeperThanKMaxDepthIsAssertion6) {
  EXPECT_DEATH(start_then_x(Mistake::none, &Wrong::deep<9>), "hsm:6 failed");
}

TEST(HsmDeathTest, NestedInitialTransitionsDeeperThanKMaxDepthIsAssertion6) {
  EXPECT_DEATH(
      {
        Wrong m(&Wrong::deep<1>);
        m.init_until = 9;  // deep<8> → deep<9>
        m.start();
      },
      "hsm:6 failed");
}

TEST(HsmDeathTest, TransitionDeeperThanKMaxDepthIsAssertion10) {
  EXPECT_DEATH(
      {
        Wrong m(&Wrong::leaf);
        m.target = &Wrong::deep<9>;
        m.start();
        m.dispatch({X, 0});
      },
      "hsm:10 failed");
}

/// A started machine in leaf whose parent then changes to deep<8>: the active configuration is
/// 9 levels deep.
void with_leaf_too_deep(void (*query)(const Wrong&)) {
  Wrong m(&Wrong::leaf);
  m.start();
  m.reparent = true;
  query(m);
}

TEST(HsmDeathTest, IsInBeyondKMaxDepthIsAssertion2) {
  EXPECT_DEATH(with_leaf_too_deep([](const Wrong& m) { static_cast<void>(m.is_in(&Wrong::other)); }), "hsm:2 failed");
}

TEST(HsmDeathTest, ActivePathBeyondKMaxDepthIsAssertion2) {
  EXPECT_DEATH(with_leaf_too_deep([](const Wrong& m) {
                 std::array<State, Hsm::kMaxDepth> path{};
                 static_cast<void>(m.active_path(path));
               }),
               "hsm:2 failed");
}

TEST(HsmDeathTest, ExitChainBeyondKMaxDepthIsAssertion2) {
  EXPECT_DEATH(with_leaf_too_deep([](const Wrong& m) { const_cast<Wrong&>(m).dispatch({X, 0}); }), "hsm:2 failed");
}

TEST(HsmDeathTest, HistoryOfAStateDeeperThanKMaxDepthIsAssertion17) {
  EXPECT_DEATH(
      {
        Wrong m(&Wrong::leaf);
        m.start();
        static_cast<void>(m.history(&Wrong::deep<9>, &Wrong::leaf));
      },
      "hsm:17 failed");
}

TEST(HsmDeathTest, HistoryOfNullOrTopIsAssertion17) {
  Wrong m(&Wrong::leaf);
  m.start();
  EXPECT_DEATH(static_cast<void>(m.history(nullptr, &Wrong::leaf)), "hsm:17 failed");
  EXPECT_DEATH(static_cast<void>(m.history(&Hsm::top, &Wrong::leaf)), "hsm:17 failed");
}

// ---------------------------------------------------------------- history slots

//  top ─┬─ comp_n<0> ── leaf_n<0>      X in leaf_n<N>: to leaf_n<N+1>; each exit of leaf_n<N>
//       ├─ …                           records comp_n<N>'s history, one slot per composite
//       └─ comp_n<17> ── leaf_n<17>
struct Many : Hsm {
  Many() : Hsm(&initial) {}
  static Ret initial(Hsm& h, const Event&) { return static_cast<Many&>(h).tran(&leaf_n<0>); }
  template <int N>
  static Ret comp_n(Hsm& h, const Event& e) {
    Many& m = static_cast<Many&>(h);
    if (e.sig == kEntrySignal || e.sig == kExitSignal) return m.handled();
    return m.super(&Hsm::top);
  }
  template <int N>
  static Ret leaf_n(Hsm& h, const Event& e) {
    Many& m = static_cast<Many&>(h);
    if (e.sig == kEntrySignal || e.sig == kExitSignal) return m.handled();
    if constexpr (N <= Hsm::kHistorySlots) {
      if (e.sig == X) return m.tran(&leaf_n<N + 1>);
    }
    return m.super(&comp_n<N>);
  }
};

TEST(HsmLimits, KHistorySlotsCompositesAllKeepTheirHistory) {
  // GIVEN a machine that leaves kHistorySlots composites one after the other
  Many m;
  m.start();
  for (int k = 0; k < Hsm::kHistorySlots; ++k) m.dispatch({X, 0});
  // THEN each remembers its substate, and the last one (never exited) falls back
  EXPECT_EQ(m.state(), &Many::leaf_n<16>);
  EXPECT_EQ(m.history(&Many::comp_n<0>, nullptr), &Many::leaf_n<0>);
  EXPECT_EQ(m.history(&Many::comp_n<15>, nullptr), &Many::leaf_n<15>);
  EXPECT_EQ(m.history(&Many::comp_n<16>, &Many::leaf_n<3>), &Many::leaf_n<3>);
}

TEST(HsmDeathTest, ACompositeWithoutAHistorySlotIsAssertion3) {
  EXPECT_DEATH(
      {
        Many m;
        m.start();
        for (int k = 0; k <= Hsm::kHistorySlots; ++k) m.dispatch({X, 0});  // the 17th composite exits
      },
      "hsm:3 failed");
}

// ---------------------------------------------------------------- actions and calls

TEST(HsmDeathTest, EntryActionThatTakesATransitionIsAssertion5) {
  EXPECT_DEATH(start_then_x(Mistake::entry_tran), "hsm:5 failed");
}

TEST(HsmDeathTest, ExitActionThatTakesATransitionIsAssertion9) { EXPECT_DEATH(start_then_x(Mistake::exit_tran), "hsm:9 failed"); }

TEST(HsmDeathTest, HandlerThatPostsWithoutEndIsAssertion16) {
  EXPECT_DEATH(
      {
        Wrong m(&Wrong::leaf, Mistake::posts_forever);
        m.start();
        m.dispatch({Y, 0});
      },
      "hsm:16 failed");
}

TEST(HsmLimits, AChainOfPostsJustInsideTheLimitSettles) {
  // GIVEN a handler that posts once per run, stopped after kMaxRunsPerStep posted runs
  struct Counted : Wrong {
    Counted() : Wrong(&counting) {}
    int left = Hsm::kMaxRunsPerStep;
    static Ret counting(Hsm& h, const Event& e) {
      Counted& m = static_cast<Counted&>(h);
      if (e.sig == Y) {
        if (m.left-- > 0) m.post({Y, 0});
        return m.handled();
      }
      return m.super(&Hsm::top);
    }
  };
  Counted m;
  m.start();
  // WHEN the first Y is dispatched THEN all of them run and the machine still takes events
  m.dispatch({Y, 0});
  EXPECT_EQ(m.left, -1);
  m.dispatch({Y, 0});
  EXPECT_EQ(m.left, -2);
}

TEST(HsmDeathTest, StartTwiceIsAssertion7) {
  EXPECT_DEATH(
      {
        Wrong m(&Wrong::leaf);
        m.start();
        m.start();
      },
      "hsm:7 failed");
}

TEST(HsmDeathTest, StartFromAHandlerIsAssertion7) { EXPECT_DEATH(start_then_x(Mistake::starts_in_handler), "hsm:7 failed"); }

TEST(HsmDeathTest, NullOrNonTransitionTopLevelInitialIsAssertion8) {
  struct NoInitial : Hsm {
    NoInitial() : Hsm(nullptr) {}
  };
  struct HandledInitial : Hsm {
    HandledInitial() : Hsm(+[](Hsm&, const Event&) { return Ret::handled; }) {}
  };
  EXPECT_DEATH(NoInitial().start(), "hsm:8 failed");
  EXPECT_DEATH(HandledInitial().start(), "hsm:8 failed");
}

TEST(HsmDeathTest, DispatchBeforeStartIsAssertion13) {
  EXPECT_DEATH(
      {
        Wrong m(&Wrong::leaf);
        m.dispatch({X, 0});
      },
      "hsm:13 failed");
}

// ---------------------------------------------------------------- posting during start()

//  top ── outer ── inner_most     outer's entry dispatches P1, outer's initial posts P2,
//                                 inner_most's entry posts P3; P3 moves to `after`
struct StartPoster : Hsm {
  std::vector<std::string> log;
  StartPoster() : Hsm(&initial) {}
  static StartPoster& me(Hsm& h) { return static_cast<StartPoster&>(h); }
  static Ret initial(Hsm& h, const Event&) { return me(h).tran(&outer); }
  static Ret outer(Hsm& h, const Event& e) {
    StartPoster& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
        m.log.push_back("outer-ENTRY");
        m.dispatch({P1, 0});  // from inside start(): queued, not run now
        return m.handled();
      case kExitSignal: return m.handled();
      case kInitSignal:
        m.log.push_back("outer-INIT");
        m.post({P2, 0});
        return m.tran(&inner_most);
      case P1: m.log.push_back("P1@" + std::string(m.state() == &inner_most ? "inner_most" : "?")); return m.handled();
      case P2: m.log.push_back("P2"); return m.handled();
    }
    return m.super(&Hsm::top);
  }
  static Ret inner_most(Hsm& h, const Event& e) {
    StartPoster& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
        m.log.push_back("inner_most-ENTRY");
        m.post({P3, 0});
        return m.handled();
      case kExitSignal: m.log.push_back("inner_most-EXIT"); return m.handled();
      case P3: m.log.push_back("P3"); return m.tran(&after);
    }
    return m.super(&outer);
  }
  static Ret after(Hsm& h, const Event& e) {
    StartPoster& m = me(h);
    if (e.sig == kEntrySignal) m.log.push_back("after-ENTRY");
    if (e.sig == kEntrySignal || e.sig == kExitSignal) return m.handled();
    return m.super(&Hsm::top);
  }
};

TEST(HsmStart, EventsPostedByEntryAndInitialActionsRunInOrderBeforeStartReturns) {
  // GIVEN a machine whose entry and initial actions post (and dispatch) events
  StartPoster m;
  // WHEN it starts
  m.start();
  // THEN each ran after the initial configuration was complete, in the order posted, and the
  // transition one of them took is done by the time start() returns
  const std::vector<std::string> expected = {"outer-ENTRY", "outer-INIT", "inner_most-ENTRY", "P1@inner_most",
                                             "P2",          "P3",         "inner_most-EXIT",  "after-ENTRY"};
  EXPECT_EQ(m.log, expected);
  EXPECT_EQ(m.state(), &StartPoster::after);
}

TEST(HsmStart, EventsPostedBeforeStartRunAfterTheInitialConfiguration) {
  StartPoster m;
  m.post({P2, 0});
  m.start();
  ASSERT_GE(m.log.size(), 4u);
  EXPECT_EQ(m.log[3], "P2");  // the one posted before start, then P1, P2, P3 of start
  EXPECT_EQ(m.state(), &StartPoster::after);
}

TEST(HsmDeathTest, EntryActionThatPostsWithoutEndDuringStartIsAssertion16) {
  struct Restless : Hsm {
    Restless() : Hsm(&initial) {}
    static Ret initial(Hsm& h, const Event&) { return static_cast<Restless&>(h).tran(&only); }
    static Ret only(Hsm& h, const Event& e) {
      Restless& m = static_cast<Restless&>(h);
      if (e.sig == kEntrySignal || e.sig == Y) {
        m.post({Y, 0});
        return m.handled();
      }
      return m.super(&Hsm::top);
    }
  };
  EXPECT_DEATH(Restless().start(), "hsm:16 failed");
}

}  // namespace
}  // namespace pcnl::fsm
