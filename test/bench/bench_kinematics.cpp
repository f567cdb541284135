// Kinematics benchmarks: our FK, Jacobian and constrained IK (warm and cold) beside Orocos KDL's
// ChainFkSolverPos_recursive, ChainJntToJacSolver and ChainIkSolverPos_NR_JL on the same chain
// and the same targets (full-pose targets for NR_JL, with explicit joint limits).
//
// Two passes: Google Benchmark for per-call times (its JSON goes where --benchmark_out says),
// then a solve-by-solve pass over the same 10 000 targets for solve rates, mean and median
// times, and the our/KDL ratios, printed as a table with the budgets of DESIGN.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>
#include <kdl/chainjnttojacsolver.hpp>

#include "src/kinematics/rcm_ik.hpp"
#include "test/bench/bench_controller.hpp"
#include "test/bench/bench_field.hpp"
#include "test/bench/bench_fsm.hpp"
#include "test/bench/bench_meca500.hpp"
#include "test/bench/bench_plan.hpp"
#include "test/support/kin_fixtures.hpp"

namespace {

using namespace pcnl;
using kin::Joints;

constexpr int kTargets = 10000;

struct World {
  config::RobotConfig cfg;
  std::vector<testing::Sample> samples_default, samples_modified, warm_steps;
  KDL::Chain kdl_tip;
};

World& world() {
  static World w;
  return w;
}

KDL::JntArray to_kdl(const Joints& q) {
  KDL::JntArray a(kin::kJoints);
  for (int i = 0; i < kin::kJoints; ++i) a(i) = q[i];
  return a;
}

/// KDL's full-pose equivalent of a two-point target: the tool frame at the sample's joints.
KDL::Frame pose_target(KDL::ChainFkSolverPos_recursive& fk, const Joints& q) {
  KDL::Frame f;
  fk.JntToCart(to_kdl(q), f);
  return f;
}

// ------------------------------------------------------------------------- Google Benchmark

void BM_Fk(benchmark::State& state) {
  const kin::Chain chain(world().cfg.chain);
  const auto& s = world().samples_default;
  kin::ChainState out;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& smp = s[k++ % s.size()];
    chain.forward(smp.q, smp.target.depth, out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_Fk);

void BM_FkJacobian(benchmark::State& state) {
  const kin::Chain chain(world().cfg.chain);
  const auto& s = world().samples_default;
  kin::ChainState out;
  kin::Jacobian j;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& smp = s[k++ % s.size()];
    chain.forward(smp.q, smp.target.depth, out);
    kin::Chain::jacobian(out, j);
    benchmark::DoNotOptimize(j);
  }
}
BENCHMARK(BM_FkJacobian);

void BM_KdlFk(benchmark::State& state) {
  KDL::ChainFkSolverPos_recursive fk(world().kdl_tip);
  std::vector<KDL::JntArray> qs;
  for (const auto& smp : world().samples_default) qs.push_back(to_kdl(smp.q));
  KDL::Frame f;
  std::size_t k = 0;
  for (auto _ : state) {
    fk.JntToCart(qs[k++ % qs.size()], f);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_KdlFk);

void BM_KdlFkJacobian(benchmark::State& state) {
  KDL::ChainFkSolverPos_recursive fk(world().kdl_tip);
  KDL::ChainJntToJacSolver jac(world().kdl_tip);
  std::vector<KDL::JntArray> qs;
  for (const auto& smp : world().samples_default) qs.push_back(to_kdl(smp.q));
  KDL::Frame f;
  KDL::Jacobian j(kin::kJoints);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& q = qs[k++ % qs.size()];
    fk.JntToCart(q, f);
    jac.JntToJac(q, j);
    benchmark::DoNotOptimize(f);
    benchmark::DoNotOptimize(j.data);
  }
}
BENCHMARK(BM_KdlFkJacobian);

void BM_IkWarm(benchmark::State& state) {
  const kin::RcmIk ik(world().cfg.chain, *world().cfg.find_limits("default"), world().cfg.ik);
  const auto& steps = world().warm_steps;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& smp = steps[k++ % steps.size()];
    benchmark::DoNotOptimize(ik.solve(smp.target, smp.q));
  }
}
BENCHMARK(BM_IkWarm);

void BM_IkCold(benchmark::State& state) {
  const kin::RcmIk ik(world().cfg.chain, *world().cfg.find_limits("default"), world().cfg.ik);
  const auto& s = world().samples_default;
  std::size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(ik.solve_cold(s[k++ % s.size()].target));
}
BENCHMARK(BM_IkCold);

// ------------------------------------------------------------------------- solve by solve

struct Stats {
  double mean_us = 0, median_us = 0, p99_us = 0, rate = 0;
};

Stats summarise(std::vector<double>& us, int solved) {
  Stats s;
  if (us.empty()) return s;
  std::sort(us.begin(), us.end());
  double sum = 0;
  for (double v : us) sum += v;
  s.mean_us = sum / static_cast<double>(us.size());
  s.median_us = us[us.size() / 2];
  s.p99_us = us[std::min(us.size() - 1, us.size() * 99 / 100)];
  s.rate = static_cast<double>(solved) / static_cast<double>(us.size());
  return s;
}

template <typename F>
Stats time_each(int n, F&& solve_one) {
  std::vector<double> us;
  us.reserve(n);
  int solved = 0;
  for (int k = 0; k < n; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const bool ok = solve_one(k);
    const auto t1 = std::chrono::steady_clock::now();
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    solved += ok;
  }
  return summarise(us, solved);
}

Stats ours_cold(const std::string& limits, const std::vector<testing::Sample>& s) {
  const kin::RcmIk ik(world().cfg.chain, *world().cfg.find_limits(limits), world().cfg.ik);
  return time_each(static_cast<int>(s.size()),
                   [&](int k) { return ik.solve_cold(s[k].target).status == kin::IkStatus::converged; });
}

Stats ours_warm() {
  const kin::RcmIk ik(world().cfg.chain, *world().cfg.find_limits("default"), world().cfg.ik);
  const auto& s = world().warm_steps;
  return time_each(static_cast<int>(s.size()),
                   [&](int k) { return ik.solve(s[k].target, s[k].q).status == kin::IkStatus::converged; });
}

/// KDL NR_JL on the full tool pose, with the same limits, iteration bound and tolerance as ours.
Stats kdl_nrjl(const std::string& limits, const std::vector<testing::Sample>& s, bool warm) {
  const kin::JointLimits& lim = *world().cfg.find_limits(limits);
  const KDL::Chain& chain = world().kdl_tip;
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainIkSolverVel_pinv vel(chain);
  const kin::IkParams& p = world().cfg.ik;
  const int max_iter = p.max_iterations + p.polish_iterations;
  KDL::ChainIkSolverPos_NR_JL ik(chain, to_kdl(lim.lower), to_kdl(lim.upper), fk, vel, static_cast<unsigned>(max_iter),
                                 p.tolerance);
  std::vector<KDL::Frame> targets;
  for (const auto& smp : s) targets.push_back(pose_target(fk, smp.q));
  if (warm) {  // the same 20 µm tip step, as a pose: translate the tool frame
    for (std::size_t k = 0; k < s.size(); ++k) {
      const kin::Vec3& t = s[k].target.tip;
      targets[k].p = KDL::Vector(t.x(), t.y(), t.z());
    }
  }
  const KDL::JntArray mid = to_kdl(lim.mid_range());
  KDL::JntArray out(kin::kJoints);
  return time_each(static_cast<int>(s.size()), [&](int k) {
    const KDL::JntArray seed = warm ? to_kdl(s[k].q) : mid;
    return ik.CartToJnt(seed, targets[k], out) >= 0;
  });
}

class Recorder : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> ns;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) ns[r.benchmark_name()] = r.GetAdjustedRealTime();
    ConsoleReporter::ReportRuns(runs);
  }
};

void print_row(const char* what, const Stats& s, const char* budget) {
  std::printf("  %-34s %8.2f %%  mean %8.2f us  median %8.2f us  p99 %8.2f us   %s\n", what, 100.0 * s.rate, s.mean_us,
              s.median_us, s.p99_us, budget);
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = "config/meca500.toml";
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--config") == 0 && i + 1 < argc) {
      config_path = argv[++i];
    } else if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::printf(
          "pcnl-bench [--config FILE] [Google Benchmark options]\n"
          "  kinematics benchmarks (ours beside Orocos KDL) and procedure-machine\n"
          "  benchmarks (dispatch, interlocks, tick), the guidance field, and the Meca500\n"
          "  link against meca500-sim (PCNL_BIN_DIR); see make bench\n");
      benchmark::PrintDefaultHelp();
      return 0;
    } else {
      args.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());

  World& w = world();
  try {
    w.cfg = config::load_robot_config(config_path);
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "pcnl-bench: %s\n", e.what());
    return 2;
  }
  const kin::Chain chain(w.cfg.chain);
  const kin::RcmIk ik(w.cfg.chain, *w.cfg.find_limits("default"), w.cfg.ik);
  w.samples_default = testing::random_samples(chain, *w.cfg.find_limits("default"), kTargets, 42);
  w.samples_modified = testing::random_samples(chain, *w.cfg.find_limits("modified"), kTargets, 42);
  w.warm_steps = testing::tracking_steps(ik, w.samples_default, 0.020, 0.001, 44);
  w.kdl_tip = testing::kdl_chain(w.cfg.chain, w.cfg.chain.tool.length);

  std::fprintf(stderr, "pcnl-bench: building the guidance fields (a few seconds)...\n");
  pcnl::bench::run_field_builds();
  std::fprintf(stderr, "pcnl-bench: planning (test problems, phantom and patient plans)...\n");
  pcnl::bench::run_plans();
  Recorder rec;
  benchmark::RunSpecifiedBenchmarks(&rec);

  std::printf("\nPer call (Google Benchmark, real time):\n");
  auto ratio = [&](const char* ours, const char* kdl, const char* budget) {
    const double a = rec.ns[ours], b = rec.ns[kdl];
    std::printf("  %-16s %8.1f ns   KDL %-18s %8.1f ns   ours/KDL %.2f   %s\n", ours, a, kdl, b, b > 0 ? a / b : 0.0, budget);
  };
  ratio("BM_Fk", "BM_KdlFk", "");
  ratio("BM_FkJacobian", "BM_KdlFkJacobian", "budget FK + Jacobian <= 300 ns");

  std::printf("\nSolve by solve, %d random reachable targets (solve rate = converged):\n", kTargets);
  const Stats warm = ours_warm(), kwarm = kdl_nrjl("default", w.warm_steps, true);
  const Stats cold = ours_cold("default", w.samples_default);
  const Stats coldm = ours_cold("modified", w.samples_modified);
  const Stats kcold = kdl_nrjl("default", w.samples_default, false);
  const Stats kcoldm = kdl_nrjl("modified", w.samples_modified, false);
  print_row("ours warm (20 mm/s, 1 kHz tick)", warm, "budget median <= 5 us");
  print_row("KDL NR_JL warm (pose)", kwarm, "");
  print_row("ours cold, default limits", cold, "budget >= 99.9 %, mean <= 50 us");
  print_row("KDL NR_JL cold, default limits", kcold, "");
  print_row("ours cold, modified limits", coldm, "");
  print_row("KDL NR_JL cold, modified limits", kcoldm, "");
  std::printf("\n  ours/KDL median: warm %.2f, cold default %.2f, cold modified %.2f\n", warm.median_us / kwarm.median_us,
              cold.median_us / kcold.median_us, coldm.median_us / kcoldm.median_us);
  std::printf("  ours/KDL mean:   warm %.2f, cold default %.2f, cold modified %.2f\n", warm.mean_us / kwarm.mean_us,
              cold.mean_us / kcold.mean_us, coldm.mean_us / kcoldm.mean_us);
  pcnl::bench::print_fsm_summary(rec.ns);
  pcnl::bench::print_field_summary(rec.ns);
  pcnl::bench::print_plan_summary(rec.ns);
  std::printf("\nTool bending (Google Benchmark, real time):\n");
  std::printf("  one forward solve, 40 elements, layered tissue, tract   %8.2f us   budget <= 20 us\n",
              rec.ns["BM_BeamForwardSolve"] / 1e3);
  std::printf("  compensation of one waypoint (warm, fast solve)        %8.1f us   budget <= 1000 us\n",
              rec.ns["BM_CompensateWaypoint"] / 1e3);
  pcnl::bench::run_meca500();
  std::printf("\nDevices (Google Benchmark, real time):\n");
  std::printf("  Falcon sample: decode + warm-started FK   %8.1f ns\n", rec.ns["BM_FalconDecodeFk"]);
  std::printf("  CAN TPDO1 decode (DLC, CRC, bits, checks) %8.1f ns\n", rec.ns["BM_CanTpdo1Decode"]);
  pcnl::bench::run_controller();
  benchmark::Shutdown();
  return 0;
}
