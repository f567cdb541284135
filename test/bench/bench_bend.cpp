// Bending benchmarks: one forward solve of the beam model (budget ≤ 20 µs) and the fast
// compensation of one waypoint, warm-started along a curved path (budget ≤ 1 ms).
#include <benchmark/benchmark.h>

#include "src/bend/bend_config.hpp"
#include "src/bend/study.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::bench {
namespace {

const bend::BendConfig& cfg() {
  static const bend::BendConfig c = bend::load_bend_config(testing::repo_path("config/bending.toml"));
  return c;
}

bend::EntryFrame entry() {
  bend::EntryFrame e;
  e.puncture = kin::Vec3(0.2, 0, 0.14);
  return e;
}

void BM_BeamForwardSolve(benchmark::State& st) {
  const bend::BeamModel m(*cfg().find_tool("needle"), cfg().tissue, cfg().elements);
  const bend::Compensator c(m, entry(), cfg().compensation);
  const std::vector<kin::Vec3> path = bend::study_path(entry(), 0.002, 0.08, 0.002, 0.25);
  bend::BasePose p = c.rigid(path.back());
  p.o1 = 0.001;
  const bend::BeamCase bc = c.make_case(p, path.data(), static_cast<int>(path.size()));
  for (auto _ : st) benchmark::DoNotOptimize(m.solve(bc));
}
BENCHMARK(BM_BeamForwardSolve);

void BM_CompensateWaypoint(benchmark::State& st) {
  const bend::BeamModel m(*cfg().find_tool("needle"), cfg().tissue, cfg().elements);
  const bend::Compensator c(m, entry(), cfg().compensation);
  const std::vector<kin::Vec3> path = bend::study_path(entry(), 0.01, 0.09, 0.002, 0.25);
  // As in the loop: the tract is the puncture and the waypoints so far, and each waypoint is
  // warm-started from the previous one's pose.
  std::vector<kin::Vec3> tract{entry().puncture};
  tract.insert(tract.end(), path.begin(), path.end());
  std::vector<bend::BasePose> warm{bend::BasePose{}};
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    warm.push_back(c.solve(path[i], warm.back(), tract.data(), static_cast<int>(i + 2)).pose);
  }
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(c.solve(path[k], warm[k], tract.data(), static_cast<int>(k + 2)));
    k = (k + 1) % path.size();
  }
}
BENCHMARK(BM_CompensateWaypoint);

}  // namespace
}  // namespace pcnl::bench
