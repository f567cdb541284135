// QP's standard conformance machine QHsmTst on this engine: the topology, handlers, guards and
// the one extended-state bool of QP's test, each handler printing what it does (`s21-A;`,
// `s211-EXIT;`, `s2-INIT;` …), driven by the standard event sequence. The output must equal the
// reference trace line by line: the copy committed in test/fsm/data/qhsmtst.trace, which is
// checked against the shared conformance directory whenever a checkout has one beside it.
//
//   top ── s ─┬─ s1 ── s11             initial: top→s2, s→s11, s1→s11, s2→s211, s21→s211
//             └─ s2 ── s21 ── s211
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fsm/hsm.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::fsm {
namespace {

enum Sig : Signal { A = kFirstUserSignal, B, C, D, E, F, G, H, I };

struct QHsmTst : Hsm {
  bool foo = false;
  std::string out;
  QHsmTst() : Hsm(&initial) {}
  static QHsmTst& me(Hsm& h) { return static_cast<QHsmTst&>(h); }
  Ret print(const char* token, Ret r) {
    out += token;
    out += ';';
    return r;
  }

  static Ret initial(Hsm& h, const Event&) {
    QHsmTst& m = me(h);
    m.foo = false;
    return m.print("top-INIT", m.tran(&s2));
  }

  static Ret s(Hsm& h, const Event& e) {
    QHsmTst& m = me(h);
    switch (e.sig) {
      case kEntrySignal: return m.print("s-ENTRY", m.handled());
      case kExitSignal: return m.print("s-EXIT", m.handled());
      case kInitSignal: return m.print("s-INIT", m.tran(&s11));
      case I:
        if (m.foo) {
          m.foo = false;
          return m.print("s-I", m.handled());
        }
        break;
      case E: return m.print("s-E", m.tran(&s11));
    }
    return m.super(&Hsm::top);
  }
  static Ret s1(Hsm& h, const Event& e) {
    QHsmTst& m = me(h);
    switch (e.sig) {
      case kEntrySignal: return m.print("s1-ENTRY", m.handled());
      case kExitSignal: return m.print("s1-EXIT", m.handled());
      case kInitSignal: return m.print("s1-INIT", m.tran(&s11));
      case I: return m.print("s1-I", m.handled());
      case D:
        if (!m.foo) {
          m.foo = true;
          return m.print("s1-D", m.tran(&s));
        }
        break;
      case A: return m.print("s1-A", m.tran(&s1));
      case B: return m.print("s1-B", m.tran(&s11));
      case C: return m.print("s1-C", m.tran(&s2));
      case F: return m.print("s1-F", m.tran(&s211));
    }
    return m.super(&s);
  }
  static Ret s11(Hsm& h, const Event& e) {
    QHsmTst& m = me(h);
    switch (e.sig) {
      case kEntrySignal: return m.print("s11-ENTRY", m.handled());
      case kExitSignal: return m.print("s11-EXIT", m.handled());
      case D:
        if (m.foo) {
          m.foo = false;
          return m.print("s11-D", m.tran(&s1));
        }
        break;
      case G: return m.print("s11-G", m.tran(&s211));
      case H: return m.print("s11-H", m.tran(&s));
    }
    return m.super(&s1);
  }
  static Ret s2(Hsm& h, const Event& e) {
    QHsmTst& m = me(h);
    switch (e.sig) {
      case kEntrySignal: return m.print("s2-ENTRY", m.handled());
      case kExitSignal: return m.print("s2-EXIT", m.handled());
      case kInitSignal: return m.print("s2-INIT", m.tran(&s211));
      case I:
        if (!m.foo) {
          m.foo = true;
          return m.print("s2-I", m.handled());
        }
        break;
      case C: return m.print("s2-C", m.tran(&s1));
      case F: return m.print("s2-F", m.tran(&s11));
    }
    return m.super(&s);
  }
  static Ret s21(Hsm& h, const Event& e) {
    QHsmTst& m = me(h);
    switch (e.sig) {
      case kEntrySignal: return m.print("s21-ENTRY", m.handled());
      case kExitSignal: return m.print("s21-EXIT", m.handled());
      case kInitSignal: return m.print("s21-INIT", m.tran(&s211));
      case A: return m.print("s21-A", m.tran(&s21));
      case B: return m.print("s21-B", m.tran(&s211));
      case G: return m.print("s21-G", m.tran(&s1));
    }
    return m.super(&s2);
  }
  static Ret s211(Hsm& h, const Event& e) {
    QHsmTst& m = me(h);
    switch (e.sig) {
      case kEntrySignal: return m.print("s211-ENTRY", m.handled());
      case kExitSignal: return m.print("s211-EXIT", m.handled());
      case D: return m.print("s211-D", m.tran(&s21));
      case H: return m.print("s211-H", m.tran(&s));
    }
    return m.super(&s21);
  }
};

constexpr char kEvents[] = "ABDEIFIIFABDDEGHHCGCC";
const std::string kCommitted = "test/fsm/data/qhsmtst.trace";
// The shared conformance directory beside a checkout (../shared from the repository root), and
// where the project's build host keeps it.
const char* const kShared[] = {"../shared/conformance/qhsmtst.trace", "/work/shared/conformance/qhsmtst.trace"};

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

Signal signal_of(char c) { return static_cast<Signal>(A + (c - 'A')); }

/// The machine's output: the start line, then `X:` and the tokens per event of kEvents.
std::vector<std::string> run_qhsmtst() {
  QHsmTst m;
  std::vector<std::string> lines;
  m.start();
  lines.push_back(m.out);
  for (const char* c = kEvents; *c; ++c) {
    m.out = std::string(1, *c) + ":";
    m.dispatch({signal_of(*c), 0});
    lines.push_back(m.out);
  }
  return lines;
}

TEST(QHsmTst, ReproducesTheReferenceTraceLineByLine) {
  // GIVEN the reference trace (the top-level initial transition, then one line per event)
  const std::vector<std::string> expected = lines_of(pcnl::testing::repo_path(kCommitted));
  ASSERT_EQ(expected.size(), 1 + std::string(kEvents).size()) << kCommitted;
  // WHEN QHsmTst runs on the engine through the standard sequence
  const std::vector<std::string> got = run_qhsmtst();
  // THEN every line is the reference's
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k], expected[k]) << "line " << k + 1 << (k == 0 ? " (start)" : "");
  }
}

TEST(QHsmTst, CommittedTraceIsTheSharedReference) {
  // GIVEN a checkout with the shared conformance directory (a clean clone has none)
  const char* shared = nullptr;
  for (const char* p : kShared) {
    if (std::ifstream(p).good()) {
      shared = p;
      break;
    }
  }
  if (!shared) GTEST_SKIP() << "no shared conformance directory here; the committed copy stands";
  // THEN the committed copy is byte for byte the reference
  std::ostringstream a, b;
  a << std::ifstream(pcnl::testing::repo_path(kCommitted)).rdbuf();
  b << std::ifstream(shared).rdbuf();
  EXPECT_FALSE(a.str().empty());
  EXPECT_EQ(a.str(), b.str()) << kCommitted << " against " << shared;
}

TEST(QHsmTst, TransitionToAnAncestorIsLocal) {
  // GIVEN QHsmTst in s11 (after its initial transition and E)
  QHsmTst m;
  m.start();
  m.dispatch({E, 0});
  ASSERT_EQ(m.state(), &QHsmTst::s11);
  // WHEN s11 takes H to its grandparent s
  m.out.clear();
  m.dispatch({H, 0});
  // THEN s is neither exited nor entered: the engine exits down to it and runs its initial
  EXPECT_EQ(m.out, "s11-H;s11-EXIT;s1-EXIT;s-INIT;s1-ENTRY;s11-ENTRY;");
  EXPECT_EQ(m.out.find("s-EXIT"), std::string::npos);
  EXPECT_EQ(m.out.find("s-ENTRY"), std::string::npos);
}

}  // namespace
}  // namespace pcnl::fsm
