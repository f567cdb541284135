// The run-time imaged anatomy check (specs/imaging-anatomy.md §4.5 "shaft check ≤ 2 µs", §4.6;
// DESIGN.md "run-time anatomy check, tip + shaft ≤ 2 µs per tick"), beside the convex
// check_anatomy of the same run:
//   - ψ on a ROI of §4.3's size (120 × 120 × 160 mm at 0.8 mm: 150 × 150 × 200 int16 nodes),
//     three obstacle classes near a straight access route (a rib, the colon, the pelvis), queried
//     in the base frame through a rigid T_base←image: the shaft from the entry to tips along the
//     route (2000 positions, as the insertion's ticks), the tip alone, and one tick's whole
//     forbidden_region evaluation (measured and target tip: one fused trace) beside the same
//     without an anatomy;
//   - the worst case: K = 64 lookups used up (a 100 mm shaft at a steady 0.25–0.65 mm above r
//     on a 256³ int16 field), every lookup a step of at most δ_min;
//   - the convex check_anatomy (shaft and tip) on the phantom scenario's zones, the same kind of
//     route (entry to target), for comparison.
// Labels carry the budget and the mean lookups per check.
#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <benchmark/benchmark.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/shaft_trace.hpp"
#include "src/plan/anatomy_regions.hpp"
#include "src/safety/interlocks.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::bench {

namespace {

using anatomy::Grid3;
using anatomy::Vec3;

const Eigen::Matrix3d& rotation() {
  static const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Vec3(0.2, -1, 0.3).normalized()).toRotationMatrix();
  return r;
}
const Vec3 kT(0.25, -0.1, 0.12);  // [m]
Vec3 base(const Vec3& lps_mm) { return rotation() * (1e-3 * lps_mm) + kT; }

/// The ROI's three classes (LPS mm, first node at 0.4 mm): skin at y = 2, the route along
/// +y from (60, 2, 80) to the target (60, 90, 80); a rib (tube r 4 along x, 12 mm from the
/// route), the colon (tube r 11 along z, 20 mm lateral), the pelvis (ball r 5, 12 mm beside the
/// target). ψ = min(φ_bone − 5, φ_bowel − 4, φ_collecting − 2), int16 floor.
struct Roi {
  std::shared_ptr<anatomy::Sdf> sdf = std::make_shared<anatomy::Sdf>();
  Vec3 entry{60, 2, 80}, target{60, 90, 80};
  Roi() {
    Grid3 g;
    g.dims = {150, 150, 200};
    g.axes = 0.8 * anatomy::Mat3::Identity();
    g.origin = Vec3(0.4, 0.4, 0.4);
    std::vector<std::uint8_t> rib(g.voxels(), 0), colon(g.voxels(), 0), pelvis(g.voxels(), 0);
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i) {
          const Vec3 p = g.to_lps(Vec3(i, j, k));
          const std::size_t at = g.linear(i, j, k);
          rib[at] = std::hypot(p.y() - 20, p.z() - 92) <= 4 ? 1 : 0;
          colon[at] = std::hypot(p.x() - 91, p.y() - 70) <= 11 ? 1 : 0;
          pelvis[at] = (p - Vec3(77, 95, 80)).norm() <= 5 ? 1 : 0;
        }
    anatomy::EdtOptions o;
    o.clamp_mm = 40;
    const anatomy::SignedDistance a = anatomy::signed_distance(g, rib, o), b = anatomy::signed_distance(g, colon, o),
                                   c = anatomy::signed_distance(g, pelvis, o);
    sdf->grid = g;
    sdf->clamp_mm = o.clamp_mm;
    sdf->fields.push_back(anatomy::safety_field("psi", {&a.phi, &b.phi, &c.phi}, {5, 4, 2}, anatomy::Encoding::int16));
  }
};

const Roi& roi() {
  static const Roi r;
  return r;
}

/// The tips of the insertion's ticks: 2000 positions from the entry to the target.
std::vector<Vec3> route_tips(const Vec3& entry, const Vec3& target) {
  std::vector<Vec3> tips;
  for (int k = 0; k < 2000; ++k) tips.push_back(entry + (k / 1999.0) * (target - entry));
  return tips;
}

void shaft_on_roi(benchmark::State& state, bool shaft) {
  const Roi& r = roi();
  const anatomy::SdfLookup psi(*r.sdf, 0, rotation(), kT);
  const anatomy::ShaftTraceSettings st = anatomy::shaft_settings(*r.sdf, 1.0, 1e3, 64);
  std::vector<Vec3> tips = route_tips(r.entry, r.target);
  for (Vec3& t : tips) t = base(t);
  const Vec3 entry = base(r.entry);
  std::size_t k = 0;
  double lookups = 0, clear = 0;
  for (auto _ : state) {
    const Vec3& tip = tips[k++ % tips.size()];
    const anatomy::ShaftTrace t = anatomy::trace_shaft(psi, tip, shaft ? entry : tip, st);
    lookups += t.lookups, clear += t.clear() ? 1 : 0;
    benchmark::DoNotOptimize(t);
  }
  state.counters["lookups"] = benchmark::Counter(lookups / static_cast<double>(state.iterations()));
  state.counters["clear"] = benchmark::Counter(clear / static_cast<double>(state.iterations()));
  state.SetLabel(shaft ? "ROI 150x150x200 int16, K = 64, budget <= 2 us" : "tip alone");
}

void BM_ShaftPsiRoute(benchmark::State& state) { shaft_on_roi(state, true); }
BENCHMARK(BM_ShaftPsiRoute);
void BM_ShaftPsiTip(benchmark::State& state) { shaft_on_roi(state, false); }
BENCHMARK(BM_ShaftPsiTip);

/// One tick's forbidden_region evaluation (safety.toml's regions, and with `psi` the ψ guard:
/// measured and target tip 45 µm apart, shaft on — one fused trace).
void tick_evaluate(benchmark::State& state, bool psi) {
  const Roi& r = roi();
  plan::Scenario s;
  s.tool.radius = 1e-3;
  s.skin.center = base(r.entry);
  s.skin.normal = rotation() * Vec3(0, -1, 0);
  s.sdf = r.sdf;
  s.safety_field = 0;
  const safety::Anatomy a = plan::anatomy_regions(s, 32, rotation(), kT);
  const safety::SafetyLimits lim = safety::load_safety_limits(testing::repo_path("config/safety.toml"));
  const kin::JointLimits joints;
  const std::vector<Vec3> tips = route_tips(r.entry, r.target);
  std::vector<safety::Snapshot> snaps;
  for (std::size_t k = 1; k < tips.size(); ++k) {
    safety::Snapshot sn;
    sn.has_target = sn.has_entry = true;
    sn.entry_point = base(r.entry);
    sn.tip_measured = base(tips[k - 1]), sn.tip_target = base(tips[k]);
    snaps.push_back(sn);
  }
  std::size_t k = 0;
  int trips = 0;
  for (auto _ : state) {
    const safety::Evaluation e = safety::evaluate(snaps[k++ % snaps.size()], lim, joints,
                                                  safety::bit(safety::Interlock::forbidden_region), psi ? &a : nullptr);
    trips += e.trips(safety::Interlock::forbidden_region) ? 1 : 0;
    benchmark::DoNotOptimize(e);
  }
  state.counters["tripped"] = benchmark::Counter(trips / static_cast<double>(state.iterations()));
  state.SetLabel(psi ? "with psi (the difference to the next row is the imaged check), budget <= 2 us per tick"
                     : "without an anatomy");
}
void BM_ShaftPsiTickEvaluate(benchmark::State& state) { tick_evaluate(state, true); }
BENCHMARK(BM_ShaftPsiTickEvaluate);
void BM_ShaftNoAnatomyTickEvaluate(benchmark::State& state) { tick_evaluate(state, false); }
BENCHMARK(BM_ShaftNoAnatomyTickEvaluate);

/// The worst case: a 100 mm shaft whose every step is at most δ_min, K = 64 used up.
void BM_ShaftPsiWorstCaseK64(benchmark::State& state) {
  static const anatomy::Sdf sdf = [] {
    anatomy::Sdf s;
    s.grid.dims = {256, 256, 256};
    s.grid.axes = 0.8 * anatomy::Mat3::Identity();
    s.fields.push_back(anatomy::make_field("psi", std::vector<double>(s.grid.voxels(), 20.0), anatomy::Encoding::int16));
    return s;
  }();
  const anatomy::SdfLookup psi(sdf, 0, rotation(), kT);
  // Along a node line L = 20 − ½‖h‖ − e, e ∈ [0, 0.4]: r 0.65 below its top keeps L − r in
  // [0.25, 0.65] — steps of 0.25–0.4 mm, every Lipschitz bound met, never tight.
  const double r = 20.0 - sdf.half_diagonal() - 0.65;
  const anatomy::ShaftTraceSettings st = anatomy::shaft_settings(sdf, r, 1e3, 64);
  const Vec3 a = base(sdf.grid.to_lps(Vec3(20, 128, 128))), b = base(sdf.grid.to_lps(Vec3(145, 128, 128)));
  int lookups = 0, undecided = 0;
  for (auto _ : state) {
    const anatomy::ShaftTrace t = anatomy::trace_shaft(psi, a, b, st);
    lookups = t.lookups, undecided += t.verdict == anatomy::ShaftVerdict::undecided ? 1 : 0;
    benchmark::DoNotOptimize(t);
  }
  state.counters["lookups"] = lookups;
  state.counters["undecided"] = benchmark::Counter(undecided / static_cast<double>(state.iterations()));
  state.SetLabel("256^3 int16, all 64 lookups, budget <= 2 us");
}
BENCHMARK(BM_ShaftPsiWorstCaseK64);

/// The convex check_anatomy of the phantom scenario, the shaft (or tip) from its entry toward
/// its first target: the figure the ψ rows stand beside.
void convex(benchmark::State& state, bool shaft) {
  static const plan::Scenario s = plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml"));
  static const safety::Anatomy a = plan::anatomy_regions(s, 32);
  const Vec3 entry = s.entries.front().position, target = s.targets.front().position;
  const std::vector<Vec3> tips = route_tips(entry, target);
  std::size_t k = 0;
  for (auto _ : state) {
    const Vec3& tip = tips[k++ % tips.size()];
    benchmark::DoNotOptimize(safety::check_anatomy(a, shaft ? entry : tip, tip));
  }
  state.SetLabel(shaft ? "phantom's convex zones, shaft" : "phantom's convex zones, tip");
}
void BM_ShaftConvexRoute(benchmark::State& state) { convex(state, true); }
BENCHMARK(BM_ShaftConvexRoute);
void BM_ShaftConvexTip(benchmark::State& state) { convex(state, false); }
BENCHMARK(BM_ShaftConvexTip);

}  // namespace

}  // namespace pcnl::bench
