// Conformance of the HSM engine: a torture machine covering nested initial transitions, exits
// to the LCA, self-transitions, internal transitions, guards, transitions to a substate and to
// an ancestor (local: the ancestor stays active), shallow history, run-to-completion posting and
// ignored events, with the expected trace written out event by event. QP's own QHsmTst is in
// test_qhsmtst.cpp, the numbered assertions of a wrong machine in test_hsm_errors.cpp.
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "fsm/hsm.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::fsm {
namespace {

enum Sig : Signal { A = kFirstUserSignal, B, C, D, E, F, G, H, I, P, R, Q, O, Z };

const char* sig_name(Signal s) {
  static const char* names[] = {"A", "B", "C", "D", "E", "F", "G", "H", "I", "P", "R", "Q", "O", "Z"};
  return s >= A && s <= Z ? names[s - A] : "?";
}

//  top ─┬─ s ─┬─ s1 ── s11          s: init → s11
//       │     └─ s2 ── s21 ── s211  s2: init → s211 (two levels at once), s21: init → s211
//       └─ paused                   R in paused returns to history(s)
struct Torture : Hsm {
  bool foo = false;
  Torture() : Hsm(&initial) {}
  static Torture& me(Hsm& h) { return static_cast<Torture&>(h); }

  static Ret initial(Hsm& h, const Event&) { return me(h).tran(&s2); }

  static Ret s(Hsm& h, const Event& e) {
    Torture& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case kInitSignal: return m.tran(&s11);
      case E: return m.tran(&s11);
      case I:
        if (m.foo) {
          m.foo = false;
          return m.handled();
        }
        break;
      case P: return m.tran(&paused);
    }
    return m.super(&Hsm::top);
  }
  static Ret s1(Hsm& h, const Event& e) {
    Torture& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case kInitSignal: return m.tran(&s11);
      case A: return m.tran(&s1);
      case B: return m.tran(&s11);
      case C: return m.tran(&s2);
      case D:
        if (!m.foo) {
          m.foo = true;
          return m.tran(&s);
        }
        break;
      case F: return m.tran(&s211);
      case I: return m.handled();
    }
    return m.super(&s);
  }
  static Ret s11(Hsm& h, const Event& e) {
    Torture& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case D:
        if (m.foo) {
          m.foo = false;
          return m.tran(&s1);
        }
        return m.unhandled();
      case G: return m.tran(&s211);
      case H: return m.tran(&s);
    }
    return m.super(&s1);
  }
  static Ret s2(Hsm& h, const Event& e) {
    Torture& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case kInitSignal: return m.tran(&s211);
      case C: return m.tran(&s1);
      case F: return m.tran(&s11);
      case I:
        if (!m.foo) {
          m.foo = true;
          return m.handled();
        }
        break;
    }
    return m.super(&s);
  }
  static Ret s21(Hsm& h, const Event& e) {
    Torture& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case kInitSignal: return m.tran(&s211);
      case A: return m.tran(&s21);
      case B: return m.tran(&s211);
      case G: return m.tran(&s1);
    }
    return m.super(&s2);
  }
  static Ret s211(Hsm& h, const Event& e) {
    Torture& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case D: return m.tran(&s21);
      case H: return m.tran(&s);
      case Q:
        m.post({A, 0});
        m.post({B, 0});
        return m.handled();
      case O:
        for (int k = 0; k <= kQueueCapacity; ++k) m.post({Z, 0});
        return m.handled();
    }
    return m.super(&s21);
  }
  static Ret paused(Hsm& h, const Event& e) {
    Torture& m = me(h);
    switch (e.sig) {
      case kEntrySignal:
      case kExitSignal: return m.handled();
      case R: return m.tran(m.history(&s, &s1));
    }
    return m.super(&Hsm::top);
  }
};

std::string name_of(State st) {
  static const std::map<State, std::string> names = {
      {&Torture::s, "s"},     {&Torture::s1, "s1"},     {&Torture::s11, "s11"},       {&Torture::s2, "s2"},
      {&Torture::s21, "s21"}, {&Torture::s211, "s211"}, {&Torture::paused, "paused"}, {&Hsm::top, "top"}};
  auto it = names.find(st);
  return it == names.end() ? "?" : it->second;
}

void record(void* ctx, TraceKind k, State st, Signal sig) {
  std::string& out = *static_cast<std::string*>(ctx);
  if (!out.empty()) out += ' ';
  switch (k) {
    case TraceKind::dispatch: out += std::string("dispatch:") + sig_name(sig) + "@" + name_of(st); break;
    case TraceKind::entry: out += "entry:" + name_of(st); break;
    case TraceKind::exit: out += "exit:" + name_of(st); break;
    case TraceKind::init: out += "init:" + name_of(st); break;
    case TraceKind::transition: out += "tran:" + name_of(st); break;
    case TraceKind::ignored: out += std::string("ignored:") + sig_name(sig); break;
  }
}

TEST(HsmConformance, TortureMachineTracesEveryRuleEventByEvent) {
  Torture m;
  std::string t;
  m.set_trace(&record, &t);
  m.start();
  EXPECT_EQ(t, "init:s2 entry:s entry:s2 init:s211 entry:s21 entry:s211");

  struct Step {
    Signal sig;
    const char* trace;
  };
  const Step steps[] = {
      // exit to the LCA (s), enter the target, follow its initial transition
      {G, "dispatch:G@s211 tran:s1 exit:s211 exit:s21 exit:s2 entry:s1 init:s11 entry:s11"},
      // internal transition: no exit, no entry
      {I, "dispatch:I@s11"},
      // self-transition exits and re-enters
      {A, "dispatch:A@s11 tran:s1 exit:s11 exit:s1 entry:s1 init:s11 entry:s11"},
      // transition to a substate of the source does not exit the source
      {B, "dispatch:B@s11 tran:s11 exit:s11 entry:s11"},
      // guard false in s11 (unhandled) bubbles to s1, whose guard holds; s1 → s is local
      {D, "dispatch:D@s11 tran:s exit:s11 exit:s1 init:s11 entry:s1 entry:s11"},
      // guard now true in s11; s11 → its parent s1 is local: s1 stays, its initial runs
      {D, "dispatch:D@s11 tran:s1 exit:s11 init:s11 entry:s11"},
      // initial transition two levels deep
      {C, "dispatch:C@s11 tran:s2 exit:s11 exit:s1 entry:s2 init:s211 entry:s21 entry:s211"},
      // transition taken by an ancestor exits the leaf up to it first
      {E, "dispatch:E@s211 tran:s11 exit:s211 exit:s21 exit:s2 entry:s1 entry:s11"},
      // transition to an ancestor is local (as QP): the ancestor is neither exited nor entered
      {H, "dispatch:H@s11 tran:s exit:s11 exit:s1 init:s11 entry:s1 entry:s11"},
      {F, "dispatch:F@s11 tran:s211 exit:s11 exit:s1 entry:s2 entry:s21 entry:s211"},
      // guarded internal transitions at two levels
      {I, "dispatch:I@s211"},
      {I, "dispatch:I@s211"},
      // leave s for paused, then come back through shallow history (s2, then its init)
      {P, "dispatch:P@s211 tran:paused exit:s211 exit:s21 exit:s2 exit:s entry:paused"},
      {R, "dispatch:R@paused tran:s2 exit:paused entry:s entry:s2 init:s211 entry:s21 entry:s211"},
      // events posted by a handler run to completion after it, in order
      {Q,
       "dispatch:Q@s211 dispatch:A@s211 tran:s21 exit:s211 exit:s21 entry:s21 init:s211 "
       "entry:s211 dispatch:B@s211 tran:s211 exit:s211 entry:s211"},
      // an event nobody handles reaches top and is ignored
      {Z, "dispatch:Z@s211 ignored:Z"},
  };
  int k = 0;
  for (const Step& st : steps) {
    t.clear();
    m.dispatch({st.sig, 0});
    EXPECT_EQ(t, st.trace) << "step " << k << " (" << sig_name(st.sig) << ")";
    ++k;
  }
  std::array<State, Hsm::kMaxDepth> path{};
  ASSERT_EQ(m.active_path(path), 4);
  EXPECT_EQ(path[0], &Torture::s);
  EXPECT_EQ(path[3], &Torture::s211);
  EXPECT_TRUE(m.is_in(&Torture::s2));
  EXPECT_FALSE(m.is_in(&Torture::s1));
  EXPECT_EQ(m.queue_high_water(), 2);
}

TEST(HsmConformance, HistoryFallsBackBeforeTheCompositeWasEverExited) {
  Torture m;
  m.start();
  EXPECT_EQ(m.history(&Torture::s, &Torture::s1), &Torture::s1);
}

TEST(HsmConformance, SuperOfNamesTheParentEachHandlerReturnsWithoutDisturbingTheMachine) {
  // GIVEN a started machine in s211
  Torture m;
  m.start();
  ASSERT_EQ(m.state(), &Torture::s211);
  // WHEN asking for parents, of the active leaf and of states that are not active
  // THEN each is what the handler's super() names, and top has none
  EXPECT_EQ(m.super_of(&Torture::s211), &Torture::s21);
  EXPECT_EQ(m.super_of(&Torture::s21), &Torture::s2);
  EXPECT_EQ(m.super_of(&Torture::s11), &Torture::s1);
  EXPECT_EQ(m.super_of(&Torture::s), &Hsm::top);
  EXPECT_EQ(m.super_of(&Torture::paused), &Hsm::top);
  EXPECT_EQ(m.super_of(&Hsm::top), nullptr);
  // AND the machine is where it was and still takes transitions (G: s21 → s11 in the trace test)
  EXPECT_EQ(m.state(), &Torture::s211);
  m.dispatch({G, 0});
  EXPECT_EQ(m.state(), &Torture::s11);
}

TEST(HsmRealTime, DispatchPerformsZeroHeapAllocations) {
  Torture m;
  m.start();
  pcnl::testing::AllocationScope scope;
  for (int k = 0; k < 1000; ++k) {
    for (Signal s : {G, I, A, B, D, D, C, E, H, F, I, I, P, R, Q, Z}) m.dispatch({s, 0});
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST(HsmDeathTest, QueueOverflowIsAFatalNumberedAssertion) {
  EXPECT_DEATH(
      {
        Torture m;
        m.start();
        m.dispatch({O, 0});
      },
      "assertion hsm:12 failed");
}

}  // namespace
}  // namespace pcnl::fsm
