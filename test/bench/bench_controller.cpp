#include "test/bench/bench_controller.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "hal/rt/realtime.hpp"
#include "src/plan/anatomy_regions.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::bench {

namespace {

struct Dist {
  double median = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
  std::size_t n = 0;
};

Dist dist(std::vector<double> v) {
  Dist d;
  if (v.empty()) return d;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]; };
  d.n = v.size();
  d.median = at(0.5), d.p99 = at(0.99), d.p999 = at(0.999), d.max = v.back();
  for (double x : v) d.mean += x / static_cast<double>(v.size());
  return d;
}

void row(const char* what, const Dist& d, const char* budget) {
  std::printf("  %-34s %7zu  %7.2f %7.2f %7.2f %8.2f %8.1f   %s\n", what, d.n, d.mean * 1e6, d.median * 1e6, d.p99 * 1e6,
              d.p999 * 1e6, d.max * 1e6, budget);
}

/// The run-time anatomy guard's cost per tick (the forbidden_region check with and without the
/// scenario's zones, measured and target tip; with `shaft` the chord from the entry guarded too:
/// the worst case), for tips along the straight line from each entry to each target and a little beyond.
void anatomy_cost(const char* scenario, bool shaft) {
  const plan::Scenario s = plan::load_scenario(testing::repo_path(std::string("config/scenarios/") + scenario + ".toml"));
  safety::Anatomy a = plan::anatomy_regions(s, 32);
  a.guard_shaft = shaft;  // false: the tip alone, as along a planned route
  const safety::SafetyLimits lim = safety::load_safety_limits(testing::repo_path("config/safety.toml"));
  const kin::JointLimits joints;
  std::vector<double> with, without;
  int trips = 0;
  for (const plan::Entry& e : s.entries) {
    for (const plan::Target& t : s.targets) {
      for (int k = 0; k <= 2000; ++k) {
        safety::Snapshot snap;
        snap.has_target = snap.has_entry = true;
        snap.entry_point = e.position;
        snap.tip_measured = e.position + (1.1 * k / 2000.0) * (t.position - e.position);
        snap.tip_target = snap.tip_measured;
        auto time = [&](const safety::Anatomy* an) {
          const auto t0 = std::chrono::steady_clock::now();
          const safety::Evaluation ev = safety::evaluate(snap, lim, joints, safety::bit(safety::Interlock::forbidden_region), an);
          const auto t1 = std::chrono::steady_clock::now();
          if (an) trips += ev.trips(safety::Interlock::forbidden_region) ? 1 : 0;
          return std::chrono::duration<double>(t1 - t0).count();
        };
        without.push_back(time(nullptr));
        with.push_back(time(&a));
      }
    }
  }
  std::vector<double> extra(with.size());
  for (std::size_t i = 0; i < with.size(); ++i) extra[i] = std::max(0.0, with[i] - without[i]);
  char what[64];
  std::snprintf(what, sizeof what, "anatomy, %s, %s (%d zones)", scenario, shaft ? "shaft" : "tip", a.count);
  row(what, dist(extra), "budget <= 2 us per tick");
  std::printf("  %-34s (%d of %zu ticks tripped: tips beyond the targets%s)\n", "", trips, with.size(),
              shaft ? " and chords across structures" : "");
}

}  // namespace

void run_controller() {
  // As on the box: the loop thread under SCHED_FIFO when this host grants it (memory is not
  // locked in a benchmark process).
  hal::RealtimeRequest rq;
  rq.lock_memory = false;
  const hal::RealtimeReport rr = hal::apply_realtime(rq);
  std::printf("\nThe controller tick, every backend simulated (virtual time, a full procedure; %s):\n",
              rr.fifo ? "SCHED_FIFO" : "normal scheduling: no rights for SCHED_FIFO");
  std::printf("  %-34s %7s  %7s %7s %7s %8s %8s\n", "", "ticks", "mean", "median", "p99", "p99.9", "max");
  std::printf("  %-34s %7s  %7s %7s %7s %8s %8s\n", "", "", "us", "us", "us", "us", "us");
  std::vector<double> all, phase[5];
  {
    testing::SimRig rig("bench");
    rig.tick_times = &all;
    auto cut = [&](int p, std::size_t from) {
      phase[p].insert(phase[p].end(), all.begin() + static_cast<long>(from), all.end());
    };
    std::size_t mark = 0;
    rig.run_until("Standby", 3000);
    rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate);
    mark = all.size();
    rig.command(control::CommandKind::step);
    rig.run_until("AwaitIncision", 30000);
    cut(1, mark), mark = all.size();
    rig.command(control::CommandKind::step);
    rig.run_until("AtCalyx", 30000);
    cut(2, mark), mark = all.size();
    rig.command(control::CommandKind::step);
    rig.run_until("Navigation/Teleop", 20000);
    for (int k = 0; k < 6000; ++k) rig.tick();
    cut(3, mark), mark = all.size();
    rig.command(control::CommandKind::step);
    rig.run_until("Complete", 40000);
    cut(4, mark);
    std::printf("  (ended in %s)\n", rig.state().c_str());
  }
  row("whole run", dist(all), "budget median <= 10 us, p99.9 <= 50 us");
  const char* names[] = {"", "incision (approach)", "puncture (compensated route)", "navigation (teleop + field)", "retraction"};
  for (int p = 1; p <= 4; ++p) row(names[p], dist(phase[p]), "");
  // The whole run above already guards the phantom's anatomy (tip only along the route); the
  // check's own cost per scenario, worst case (the shaft chord from the entry guarded too, as
  // without a route) and the tip alone (along a route):
  for (const bool shaft : {true, false}) {
    anatomy_cost("phantom", shaft);
    anatomy_cost("patient", shaft);
  }

  // The loop on real time: absolute deadlines at 1 kHz with the simulated tick inside.
  std::printf("\nThe loop's jitter on this host (1 kHz, absolute deadlines, simulated tick inside):\n");
  std::printf("  scheduler %s, cpu %s%s\n", rr.fifo ? "SCHED_FIFO" : "normal (no rights)", rr.pinned ? "pinned" : "not pinned",
              rr.notes.empty() ? "" : "; refused steps:");
  for (const std::string& n : rr.notes) std::printf("    %s\n", n.c_str());
  constexpr int kTicks = 5000;
  hal::Pacer pacer(0.001, kTicks);
  {
    testing::SimRig rig("jitter");
    rig.run_until("Standby", 3000);
    for (int k = 0; k < kTicks; ++k) {
      pacer.wait();
      rig.tick();
    }
  }
  const hal::PacerStats& st = pacer.stats();
  const Dist late = dist(st.lateness);
  std::printf("  %-34s %7s  %7s %7s %7s %8s %8s\n", "", "ticks", "mean", "median", "p99", "p99.9", "max");
  row("wake-up after the deadline", late, "");
  std::printf("  overruns (woke after the next deadline): %llu of %llu\n", static_cast<unsigned long long>(st.overruns),
              static_cast<unsigned long long>(st.ticks));
}

}  // namespace pcnl::bench
