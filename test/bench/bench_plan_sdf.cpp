// Planning on distance fields (specs/imaging-anatomy.md §4.5, DESIGN.md budget "path plan … on a
// 256³ labelmap ≤ 1 s"): a 256³ labelmap at 0.8 mm with 10 obstacle structures in 6 classes,
// built in the set-up (labels → EDT per class, clamp 40 mm → int16 class fields and ψ with the
// margins folded in), then NSGA-II at population 200, 250 generations, free entry on a 60 × 60 mm
// patch, 100 samples per path (plus E and G), ψ's certified minimum with bisection as the
// clearance constraint. The time is the NSGA-II run, as bench_plan.cpp measures the convex plans
// (from the call to the last generation); the convex phantom's plan is timed in the same run and
// printed beside it, with the full plan() time and the front's figures.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/sdf.hpp"
#include "src/plan/planner.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::bench {

namespace {

using anatomy::Grid3;
using anatomy::Vec3;

constexpr int kN = 256;
constexpr double kH = 0.8;  // [mm]

/// Distance from p to the segment ab [mm].
double to_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const double s = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
  return (p - (a + s * (b - a))).norm();
}

struct Shape {
  const char* name;
  plan::TissueClass tissue;
  double margin_mm;
  bool (*inside)(const Vec3& p);  // LPS mm
};

/// A right-kidney neighbourhood in LPS mm (anatomy origin at L1, patient prone: the back is +y).
const Shape kShapes[] = {
    {"rib 11", plan::TissueClass::bone, 5,
     [](const Vec3& p) { return to_segment(p, Vec3(-20, 25, 60), Vec3(-150, 40, 30)) <= 3.0; }},
    {"rib 12", plan::TissueClass::bone, 5,
     [](const Vec3& p) { return to_segment(p, Vec3(-20, 25, -5), Vec3(-115, 90, -45)) <= 3.0; }},
    {"vertebrae", plan::TissueClass::bone, 5,
     [](const Vec3& p) { return std::hypot(p.x(), p.y() - 10) <= 15.0 && std::abs(p.z()) <= 80; }},
    {"liver", plan::TissueClass::organ, 3,
     [](const Vec3& p) { return (p - Vec3(-80, -40, 75)).cwiseQuotient(Vec3(75, 70, 60)).squaredNorm() <= 1.0; }},
    {"colon", plan::TissueClass::bowel, 3,
     [](const Vec3& p) { return std::hypot(p.x() + 115, p.y() + 10) <= 22.0 && p.z() <= 0; }},
    {"duodenum", plan::TissueClass::bowel, 3,
     [](const Vec3& p) { return std::hypot(p.x() + 30, p.y() + 30) <= 12.0 && p.z() >= -60 && p.z() <= 10; }},
    {"aorta", plan::TissueClass::vessel, 3, [](const Vec3& p) { return std::hypot(p.x() - 18, p.y() + 28) <= 11.0; }},
    {"ivc", plan::TissueClass::vessel, 3, [](const Vec3& p) { return std::hypot(p.x() + 22, p.y() + 26) <= 12.0; }},
    {"lung", plan::TissueClass::tissue_surface, 1,
     [](const Vec3& p) { return p.x() <= -20 && p.x() >= -160 && p.y() >= 0 && p.y() <= 100 && p.z() >= 40; }},
    {"renal pelvis", plan::TissueClass::collecting_system, 2,
     [](const Vec3& p) { return (p - Vec3(-48, 8, -20)).cwiseQuotient(Vec3(14, 9, 6)).squaredNorm() <= 1.0; }},
};
constexpr int kShapeCount = static_cast<int>(sizeof(kShapes) / sizeof(kShapes[0]));

const char* kScenario = R"([scenario]
name = "imaged 256^3"
[tool]
name = "needle"
radius_mm = 0.5
min_bend_radius_mm = 150
[skin]
center_mm = [-75, 100, -30]
normal = [0, 1, 0]
u_axis = [0, 0, 1]
half_size_mm = [30, 30]
stiffness_n_per_mm = 0.5
max_stretch_mm = 6
[margins_mm]
bone = 5
organ = 3
vessel = 3
tissue_surface = 1
bowel = 3
collecting_system = 2
[[entry]]
name = "patch centre"
position_mm = [-75, 100, -30]
[[target]]
name = "lower posterior calyx stone"
kind = "stone"
position_mm = [-70, 25, -35]
)";

struct Imaged {
  plan::Scenario scenario;
  double build_s = 0;
};

/// The scenario with its 256³ fields, built once: per class the union of its structures → φ_c
/// (EDT, 2 threads, clamp 40 mm) → an int16 class field, folded into ψ as it goes (one φ in
/// memory at a time).
const Imaged& imaged() {
  static const Imaged out = [] {
    const auto t0 = std::chrono::steady_clock::now();
    Imaged im;
    im.scenario = plan::parse_scenario(kScenario, "bench_plan_sdf.toml");
    Grid3 g;
    g.dims = {kN, kN, kN};
    g.axes = kH * anatomy::Mat3::Identity();
    g.origin = Vec3(-169.6, -79.6, -119.6);
    std::vector<std::uint8_t> label(g.voxels(), 0);  // 1 + shape index
    for (int k = 0; k < kN; ++k)
      for (int j = 0; j < kN; ++j)
        for (int i = 0; i < kN; ++i) {
          const Vec3 p = g.to_lps(Vec3(i, j, k));
          for (int s = 0; s < kShapeCount && label[g.linear(i, j, k)] == 0; ++s)
            if (kShapes[s].inside(p)) label[g.linear(i, j, k)] = static_cast<std::uint8_t>(1 + s);
        }
    auto sdf = std::make_shared<anatomy::Sdf>();
    sdf->grid = g;
    anatomy::EdtOptions o;
    o.threads = 2, o.clamp_mm = 40.0;
    sdf->clamp_mm = o.clamp_mm;
    std::vector<double> psi(g.voxels(), HUGE_VAL);
    double largest_margin = 0;
    for (int c = 0; c < plan::kTissueClasses; ++c) {
      std::vector<std::uint8_t> mask(g.voxels(), 0);
      bool any = false;
      for (std::size_t v = 0; v < mask.size(); ++v) {
        const int s = label[v] - 1;
        if (s >= 0 && static_cast<int>(kShapes[s].tissue) == c) mask[v] = 1, any = true;
      }
      if (!any) continue;
      const int field = static_cast<int>(sdf->fields.size());
      double margin = 0;
      for (int s = 0; s < kShapeCount; ++s) {
        if (static_cast<int>(kShapes[s].tissue) != c) continue;
        plan::Structure st;
        st.name = kShapes[s].name, st.tissue = kShapes[s].tissue, st.margin = kShapes[s].margin_mm * 1e-3;
        st.imaged = true, st.role = anatomy::Role::obstacle, st.field = field;
        im.scenario.structures.push_back(st);
        margin = kShapes[s].margin_mm;
      }
      const anatomy::SignedDistance phi = anatomy::signed_distance(g, mask, o);
      for (std::size_t v = 0; v < psi.size(); ++v) psi[v] = std::fmin(psi[v], phi.phi[v] - margin);
      largest_margin = std::max(largest_margin, margin);
      sdf->fields.push_back(anatomy::make_field(plan::name(static_cast<plan::TissueClass>(c)), phi.phi, anatomy::Encoding::int16));
      sdf->fields.back().tissue_class = static_cast<std::uint8_t>(c);
    }
    sdf->fields.push_back(anatomy::make_field("psi", psi, anatomy::Encoding::int16, anatomy::Rounding::floor));
    sdf->fields.back().role = anatomy::FieldRole::safety;
    sdf->fields.back().margin_mm = largest_margin;
    im.scenario.safety_field = static_cast<int>(sdf->fields.size()) - 1;
    im.scenario.sdf = sdf;
    im.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return im;
  }();
  return out;
}

struct Timed {
  double nsga_s = 0, total_s = 0;
  double cpu_s = 0;  ///< process CPU over every thread during the NSGA-II run (a loaded host's wall time is not ours)
  plan::PlanResult r;
};

/// One plan at 200 × 250, the NSGA-II part timed as bench_plan.cpp does (to the last generation).
Timed timed_plan(const plan::Scenario& s, int entry, int target) {
  plan::PlannerSettings set = s.planner;
  set.population = 200, set.generations = 250;
  Timed t;
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  auto last = t0;
  std::clock_t c_last = c0;
  t.r = plan::plan(s, entry, target, set, 0, [&](int g, int of) {
    if (g == of) last = std::chrono::steady_clock::now(), c_last = std::clock();
  });
  t.cpu_s = static_cast<double>(c_last - c0) / CLOCKS_PER_SEC;
  const auto t1 = std::chrono::steady_clock::now();
  t.nsga_s = std::chrono::duration<double>(last - t0).count();
  t.total_s = std::chrono::duration<double>(t1 - t0).count();
  return t;
}

void BM_PlanSdf256(benchmark::State& state) {
  const Imaged& im = imaged();
  const plan::Scenario& s = im.scenario;
  std::vector<double> nsga, total, cpu;
  Timed last;
  for (auto _ : state) {
    last = timed_plan(s, -1, 0);
    nsga.push_back(last.nsga_s), total.push_back(last.total_s), cpu.push_back(last.cpu_s);
    state.SetIterationTime(last.nsga_s);
  }
  const plan::Scenario phantom = plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml"));
  const Timed convex = timed_plan(phantom, phantom.entry_index("opening centre"), phantom.target_index("lower pole stone"));
  std::sort(nsga.begin(), nsga.end()), std::sort(total.begin(), total.end()), std::sort(cpu.begin(), cpu.end());
  const double median = nsga[nsga.size() / 2];
  // The front's certificates as the optimiser computed them: how much bisection it needed.
  const plan::PathProblem pp(s, -1, 0, s.planner);
  int bisected = 0, deepest = 0;
  long evaluations = 0;
  double knee_slack = 0, knee_closest = 0;
  for (const plan::Candidate& c : last.r.front) {
    const plan::CertifiedMinimum cm = pp.imaged_certificate(c.x.data());
    bisected += cm.evaluations > 0 ? 1 : 0, evaluations += cm.evaluations, deepest = std::max(deepest, cm.levels_used);
  }
  if (!last.r.front.empty()) {
    const plan::Candidate& k = last.r.front[static_cast<std::size_t>(plan::pick(last.r.front, plan::PickMode::knee))];
    knee_slack = k.m.min_margin_slack * 1e3, knee_closest = k.m.closest_approach * 1e3;
  }
  state.counters["convex_phantom_s"] = convex.nsga_s;
  state.counters["pareto"] = static_cast<double>(last.r.front.size());
  state.SetLabel("budget <= 1 s");
  std::printf("\nAccess-path plan on a 256^3 imaged anatomy (0.8 mm, %d structures, %zu int16 fields, built in %.1f s):\n",
              kShapeCount, s.sdf->fields.size(), im.build_s);
  std::printf("  NSGA-II 200 x 250: median %.3f s (max %.3f s; CPU of both threads %.3f s; plan() with the front's dense "
              "metrics %.3f s)   budget <= 1 s\n",
              median, nsga.back(), cpu[cpu.size() / 2], total[total.size() / 2]);
  std::printf("  convex phantom, same run: %.3f s (CPU %.3f s; plan() %.3f s)\n", convex.nsga_s, convex.cpu_s, convex.total_s);
  std::printf("  %zu Pareto paths; knee certified slack %.2f mm, closest approach %.2f mm; bisection on %d of them "
              "(%ld evaluations, deepest level %d)\n",
              last.r.front.size(), knee_slack, knee_closest, bisected, evaluations, deepest);
}
BENCHMARK(BM_PlanSdf256)->Iterations(3)->UseManualTime()->Unit(benchmark::kMillisecond);

/// One evaluation (100 samples + E and G, certified minimum), over 256 random decision vectors
/// in the problem's bounds (as the optimiser's population: the field's cache lines are cold).
void BM_PathEvaluateSdf256(benchmark::State& state) {
  const plan::Scenario& s = imaged().scenario;
  const plan::PathProblem pp(s, -1, 0, s.planner);
  const opt::Problem prob = pp.problem();
  std::vector<std::vector<double>> xs(256, std::vector<double>(static_cast<std::size_t>(pp.variables())));
  unsigned seed = 1;
  for (auto& x : xs)
    for (std::size_t i = 0; i < x.size(); ++i) {
      seed = seed * 1664525u + 1013904223u;
      x[i] = prob.lower[i] + (prob.upper[i] - prob.lower[i]) * (seed >> 8) / double(1u << 24);
    }
  double f[plan::kPathObjectives], g[plan::kPathConstraints];
  std::size_t k = 0;
  for (auto _ : state) {
    pp.evaluate(xs[k++ & 255].data(), f, g);
    benchmark::DoNotOptimize(f);
  }
  state.SetLabel("convex phantom: BM_PathEvaluate/phantom");
}
BENCHMARK(BM_PathEvaluateSdf256);

}  // namespace

}  // namespace pcnl::bench
