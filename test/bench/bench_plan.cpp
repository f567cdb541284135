#include "test/bench/bench_plan.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include "src/opt/hypervolume.hpp"
#include "src/opt/test_problems.hpp"
#include "src/plan/planner.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/shapes.hpp"

namespace pcnl::bench {

namespace {

struct ProblemFigure {
  std::string name;
  double hv = 0, seconds = 0;
  int front = 0;
};
struct PlanFigure {
  std::string what;
  double median_s = 0, max_s = 0, hv = 0;
  int candidates = 0;
  double closest_mm = 0;
};
std::vector<ProblemFigure> g_problems;
std::vector<PlanFigure> g_plans;
int g_threads = 0;

/// The run time of f(), measured here: the planner reads no clock.
template <class F>
double seconds_of(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

PlanFigure time_plan(const std::string& file, const std::string& target, const std::string& entry) {
  const plan::Scenario s = plan::load_scenario(testing::repo_path(file));
  plan::PlannerSettings set = s.planner;
  set.population = 200, set.generations = 250;
  PlanFigure f;
  f.what = s.name + ": " + entry + " -> " + target;
  std::vector<double> t;
  for (int run = 0; run < 3; ++run) {
    // The NSGA-II run, as this figure has always been: from the call to the last generation
    // (plan() then gathers the front's metrics and hypervolume, about 0.5 s more on the phantom).
    const auto t0 = std::chrono::steady_clock::now();
    auto last = t0;
    const plan::PlanResult r = plan::plan(s, s.entry_index(entry), s.target_index(target), set, 0, [&](int g, int of) {
      if (g == of) last = std::chrono::steady_clock::now();
    });
    t.push_back(std::chrono::duration<double>(last - t0).count());
    f.hv = r.hypervolume, f.candidates = static_cast<int>(r.front.size());
    if (!r.front.empty())
      f.closest_mm = r.front[static_cast<std::size_t>(plan::pick(r.front, plan::PickMode::knee))].m.closest_approach * 1e3;
  }
  std::sort(t.begin(), t.end());
  f.median_s = t[1], f.max_s = t[2];
  return f;
}

void BM_PathEvaluate(benchmark::State& st, const char* file) {
  const plan::Scenario s = plan::load_scenario(testing::repo_path(file));
  const plan::PathProblem pp(s, 0, 0, s.planner);
  std::vector<double> x = pp.straight();
  x[1] = 0.004, x[4] = -0.003, x[7] = 0.002;
  double f[plan::kPathObjectives], g[plan::kPathConstraints];
  for (auto _ : st) {
    pp.evaluate(x.data(), f, g);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK_CAPTURE(BM_PathEvaluate, phantom, "config/scenarios/phantom.toml");
BENCHMARK_CAPTURE(BM_PathEvaluate, patient, "config/scenarios/patient.toml");

void BM_MprIntersect(benchmark::State& st) {
  const auto sh = testing::sample_shapes();
  const auto cu = testing::sample_curved_shapes();
  safety::ConvexRegion b = cu[1];  // hull vs capsule, touching region
  for (auto _ : st) {
    benchmark::DoNotOptimize(safety::intersect(sh[2], b, 0.001));
  }
}
BENCHMARK(BM_MprIntersect);

void BM_DistanceHull(benchmark::State& st) {
  const auto cu = testing::sample_curved_shapes();
  const kin::Vec3 p = cu[1].center + kin::Vec3(0.03, 0.02, 0.01);
  for (auto _ : st) benchmark::DoNotOptimize(safety::distance(cu[1], p));
}
BENCHMARK(BM_DistanceHull);

void BM_DistanceBox(benchmark::State& st) {
  const auto sh = testing::sample_shapes();
  const kin::Vec3 p = sh[1].center + kin::Vec3(0.03, 0.02, 0.01);
  for (auto _ : st) benchmark::DoNotOptimize(safety::distance(sh[1], p));
}
BENCHMARK(BM_DistanceBox);

}  // namespace

void run_plans() {
  g_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (const char* name : {"zdt1", "zdt2", "zdt3", "zdt4", "zdt6", "dtlz2"}) {
    opt::Nsga2Params prm;
    prm.population = 100, prm.generations = 250, prm.seed = 1;
    const opt::Problem problem = opt::test_problem(name);
    opt::Nsga2Result r;
    const double seconds = seconds_of([&] { r = opt::nsga2(problem, prm); });
    std::vector<std::vector<double>> front;
    for (const auto& i : r.front) front.push_back(i.f);
    g_problems.push_back({name, opt::hypervolume(front, opt::reference_point(name)), seconds, static_cast<int>(front.size())});
  }
  g_plans.push_back(time_plan("config/scenarios/phantom.toml", "lower pole stone", "opening centre"));
  g_plans.push_back(time_plan("config/scenarios/patient.toml", "upper pole stone", "intercostal"));
  g_plans.push_back(time_plan("config/scenarios/patient.toml", "upper pole stone", "subcostal"));
}

void print_plan_summary(const std::map<std::string, double>& all) {
  auto ns = [&](const char* k) { return all.count(k) ? all.at(k) : std::nan(""); };
  std::printf("\nNSGA-II on the test problems (population 100, 250 generations, seed 1, %d threads):\n", g_threads);
  for (const ProblemFigure& p : g_problems) {
    std::printf("  %-6s hypervolume %.4f  (%3d points)  %6.3f s%s\n", p.name.c_str(), p.hv, p.front, p.seconds,
                p.name == "zdt1" ? "   budget: within 1 % of 0.6614 (>= 0.6548)" : "");
  }
  std::printf("\nAccess-path plans (population 200, 250 generations, 50 200 evaluations; 3 runs):\n");
  for (const PlanFigure& f : g_plans) {
    std::printf("  %-44s median %.3f s  max %.3f s  %3d Pareto paths  knee closest %.2f mm  HV %.3f   budget <= 1 s\n",
                f.what.c_str(), f.median_s, f.max_s, f.candidates, f.closest_mm, f.hv);
  }
  std::printf("  one path evaluation: phantom %.1f us, patient %.1f us; MPR pair %.0f ns; distance hull %.0f ns, box %.0f ns\n",
              ns("BM_PathEvaluate/phantom") / 1e3, ns("BM_PathEvaluate/patient") / 1e3, ns("BM_MprIntersect"),
              ns("BM_DistanceHull"), ns("BM_DistanceBox"));
}

}  // namespace pcnl::bench
