// Procedure-machine benchmarks: one dispatch (an internal transition, and a hold/resume pair
// with exits, history and entries), one full interlock evaluation (every check armed, GJK on
// the configured regions for the measured and the target tip), and one whole tick of the
// runner on the scripted fake HAL in teleoperation (reads, FK, the scripted motion's warm IK,
// interlocks, outputs).
#include "test/bench/bench_fsm.hpp"

#include <cstdio>

#include <benchmark/benchmark.h>

#include "test/support/procedure_env.hpp"

namespace pcnl::bench {

namespace {

using pcnl::testing::Place;
using pcnl::testing::ProcedureEnv;

void BM_DispatchInternal(benchmark::State& state) {
  ProcedureEnv env;
  if (!env.walk_to(Place::paused_inside)) return state.SkipWithError("walk failed");
  for (auto _ : state) benchmark::DoNotOptimize(env.runner.hold().accepted);  // handled in Paused
}
BENCHMARK(BM_DispatchInternal);

void BM_DispatchHoldResume(benchmark::State& state) {
  ProcedureEnv env;
  if (!env.walk_to(Place::inserting)) return state.SkipWithError("walk failed");
  for (auto _ : state) {
    benchmark::DoNotOptimize(env.runner.hold().accepted);    // Procedure/Puncture/Inserting → Paused
    benchmark::DoNotOptimize(env.runner.resume().accepted);  // → back through two histories
  }
}
BENCHMARK(BM_DispatchHoldResume);

void BM_InterlockEvaluate(benchmark::State& state) {
  ProcedureEnv env;
  if (!env.walk_to(Place::teleop)) return state.SkipWithError("walk failed");
  const safety::Snapshot s = env.runner.snapshot();
  for (auto _ : state) {
    benchmark::DoNotOptimize(safety::evaluate(s, env.limits, env.joint_limits, safety::kAllInterlocks));
  }
}
BENCHMARK(BM_InterlockEvaluate);

void BM_TickTeleopOnFakes(benchmark::State& state) {
  ProcedureEnv env;
  if (!env.walk_to(Place::teleop)) return state.SkipWithError("walk failed");
  for (auto _ : state) benchmark::DoNotOptimize(env.tick());
}
BENCHMARK(BM_TickTeleopOnFakes);

}  // namespace

void print_fsm_summary(const std::map<std::string, double>& ns) {
  auto at = [&](const char* k) {
    const auto it = ns.find(k);
    return it == ns.end() ? 0.0 : it->second;
  };
  std::printf("\nProcedure machine (Google Benchmark, real time):\n");
  std::printf("  dispatch, internal transition           %8.1f ns\n", at("BM_DispatchInternal"));
  std::printf("  dispatch, hold or resume (per dispatch)  %8.1f ns   (exit 3 levels / history + entry)\n",
              at("BM_DispatchHoldResume") / 2.0);
  std::printf("  interlock evaluation, all 16 armed       %8.1f ns\n", at("BM_InterlockEvaluate"));
  std::printf("  whole tick on the fake HAL, teleop       %8.1f ns   (incl. the scripted motion's warm IK)\n",
              at("BM_TickTeleopOnFakes"));
}

}  // namespace pcnl::bench
