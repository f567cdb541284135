// Guidance-field benchmarks, in one run: the dense and the cut-off build of the same 64³ grid
// with 2 000 kernel points (their ratio and the cut-off's bound and measured difference), the
// cut-off build of a 128³ grid with 10 000 points (budget ≤ 1 s on 2 cores), and one lookup
// (budget ≤ 20 ns).
//
// The demonstrations: N expert passes along one curved 200 mm access-and-navigation path
// (entry → calyx → stone), each offset by a few mm and wobbling, resampled at 1 mm — what
// repeated demonstrations of one procedure look like.
#include "test/bench/bench_field.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <benchmark/benchmark.h>

#include "src/field/field_builder.hpp"
#include "src/field/field_lookup.hpp"

namespace pcnl::bench {

namespace {

using kin::Vec3;

/// One pass of the expert's route, `length` [m] long at frequency scale f: straight down
/// the access tract (first 20 %), then a wandering tour of a 60 mm kidney to the stone.
std::vector<Vec3> route(double f, double ph, const Vec3& off, int samples) {
  std::vector<Vec3> r;
  for (int i = 0; i <= samples; ++i) {
    const double s = double(i) / samples;
    const double a = std::min(s / 0.2, 1.0), b = std::max(0.0, (s - 0.2) / 0.8);
    r.push_back(Vec3(0.20 + 0.025 * std::sin(0.9 * f * b) * b + 0.001 * std::sin(9 * s + ph),
                     0.025 * std::sin(0.6 * f * b + 0.3) * b + 0.001 * std::cos(7 * s + ph),
                     0.16 - 0.05 * a - 0.02 * std::sin(0.45 * f * b) * b) +
                off);
  }
  return r;
}

/// `passes` demonstrations of `length` [m] each (about length/1 mm kernel points per pass),
/// each offset by up to 3 mm and wobbling by 1 mm.
std::vector<field::Demonstration> demonstrations(int passes, double length) {
  std::vector<field::Demonstration> demos;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < passes; ++k) {
    const Vec3 off(0.003 * u(rng), 0.003 * u(rng), 0.0);
    const double ph = 3.0 * u(rng);
    const int samples = static_cast<int>(length / 2.5e-4);  // raw samples, denser than 1 mm
    double f = 10.0;
    for (int it = 0; it < 4; ++it) f *= length / field::arc_length(route(f, ph, off, samples));
    field::Demonstration d;
    d.source = "pass " + std::to_string(k);
    d.points = route(f, ph, off, samples);
    for (int i = 0; i <= samples; ++i) d.t.push_back(0.01 * i);
    demos.push_back(d);
  }
  return demos;
}

field::FieldParams params(double cutoff, double spacing) {
  field::FieldParams p;
  p.resample_spacing = spacing;
  p.cutoff_weight = cutoff;
  return p;
}

/// A cubic grid of n³ nodes around the points with a 20 mm margin.
field::GridSpec grid_around(const std::vector<field::KernelPoint>& pts, int n) {
  Vec3 lo = pts[0].p, hi = pts[0].p;
  for (const auto& k : pts) lo = lo.cwiseMin(k.p), hi = hi.cwiseMax(k.p);
  const double side = (hi - lo).maxCoeff() + 0.04;
  field::GridSpec g;
  g.origin = 0.5 * (lo + hi) - Vec3::Constant(0.5 * side);
  g.spacing = side / (n - 1);
  g.dims = {n, n, n};
  return g;
}

struct FieldFigures {
  double dense64 = 0, cut64 = 0, bound64 = 0, diff64 = 0, cut128 = 0, bound128 = 0, contributions128 = 0;
  int pts64 = 0, pts128 = 0, threads = 0;
  std::array<int, 3> dims64{}, dims128{};
};
FieldFigures g_fig;
field::FieldGrid g_lookup_grid;

/// One build, timed here: the builder reads no clock.
field::FieldGrid timed_build(const std::vector<field::KernelPoint>& pts, const field::GridSpec& g, double cutoff,
                             field::BuildReport& report, double& seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  field::FieldGrid f = field::build_field(pts, g, params(cutoff, 1e-3), 0, {}, &report);
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

/// The tick's case: the tip moves 20 µm per tick (20 mm/s at 1 kHz) along a path, so
/// consecutive lookups fall in the same or a neighbouring cell.
void BM_FieldLookup(benchmark::State& state) {
  const field::FieldLookup look(g_lookup_grid, field::OutsidePolicy::zero_force, 8.0);
  const Vec3 c = g_lookup_grid.grid.origin +
                 0.5 * g_lookup_grid.grid.spacing *
                     Vec3(g_lookup_grid.grid.dims[0] - 1, g_lookup_grid.grid.dims[1] - 1, g_lookup_grid.grid.dims[2] - 1);
  std::vector<Vec3> xs;
  for (int k = 0; k < 4096; ++k) {
    const double s = k * 2e-5;
    xs.push_back(c + Vec3(0.02 * std::sin(s * 7), 0.02 * std::cos(s * 5), 0.03 * std::sin(s * 3)));
  }
  std::size_t k = 0;
  const Vec3 v(0.01, 0, -0.02);
  for (auto _ : state) benchmark::DoNotOptimize(look.force(xs[k++ & 4095], v));
}
BENCHMARK(BM_FieldLookup);

/// Worst case for the cache: every lookup somewhere else in the grid.
void BM_FieldLookupRandom(benchmark::State& state) {
  const field::FieldLookup look(g_lookup_grid, field::OutsidePolicy::zero_force, 8.0);
  const Vec3 o = g_lookup_grid.grid.origin;
  const Vec3 span = g_lookup_grid.grid.spacing *
                    Vec3(g_lookup_grid.grid.dims[0] - 1, g_lookup_grid.grid.dims[1] - 1, g_lookup_grid.grid.dims[2] - 1);
  std::vector<Vec3> xs;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 4096; ++k) xs.push_back(o + span.cwiseProduct(Vec3(u(rng), u(rng), u(rng))));
  std::size_t k = 0;
  const Vec3 v(0.01, 0, -0.02);
  for (auto _ : state) benchmark::DoNotOptimize(look.force(xs[k++ & 4095], v));
}
BENCHMARK(BM_FieldLookupRandom);
BENCHMARK(BM_FieldLookup);

}  // namespace

void run_field_builds() {
  // 64³-class grid, 2 000 points: dense vs cut-off.
  const auto d64 = demonstrations(10, 0.2);
  const auto p64 = field::kernel_points(d64, params(1e-13, 1e-3));
  const field::GridSpec g64 = grid_around(p64, 64);
  field::BuildReport rd, rc;
  const field::FieldGrid dense = timed_build(p64, g64, 0.0, rd, g_fig.dense64);
  const field::FieldGrid cut = timed_build(p64, g64, 1e-13, rc, g_fig.cut64);
  double diff = 0;
  for (std::size_t i = 0; i < dense.data.size(); i += 4) {
    const Vec3 a(double(dense.data[i]), double(dense.data[i + 1]), double(dense.data[i + 2]));
    const Vec3 b(double(cut.data[i]), double(cut.data[i + 1]), double(cut.data[i + 2]));
    diff = std::max(diff, (a - b).norm());
  }
  g_fig.bound64 = rc.force_error_bound, g_fig.diff64 = diff;
  g_fig.pts64 = static_cast<int>(p64.size()), g_fig.dims64 = g64.dims, g_fig.threads = rc.threads;

  // 128³-class grid, 10 000 points: the budget case.
  const auto d128 = demonstrations(10, 1.0);
  const auto p128 = field::kernel_points(d128, params(1e-13, 1e-3));
  const field::GridSpec g128 = grid_around(p128, 128);
  field::BuildReport r128;
  g_lookup_grid = timed_build(p128, g128, 1e-13, r128, g_fig.cut128);
  g_fig.bound128 = r128.force_error_bound, g_fig.contributions128 = r128.mean_contributions;
  g_fig.pts128 = static_cast<int>(p128.size()), g_fig.dims128 = g128.dims;
}

void print_field_summary(const std::map<std::string, double>& ns) {
  const FieldFigures& f = g_fig;
  std::printf("\nGuidance field (%d threads):\n", f.threads);
  std::printf("  dense build    %dx%dx%d, %d points   %8.3f s\n", f.dims64[0], f.dims64[1], f.dims64[2], f.pts64, f.dense64);
  std::printf(
      "  cut-off build  %dx%dx%d, %d points   %8.3f s   speed-up %.1fx; stated bound %.2g N, measured max difference %.2g N\n",
      f.dims64[0], f.dims64[1], f.dims64[2], f.pts64, f.cut64, f.dense64 / f.cut64, f.bound64, f.diff64);
  std::printf("  cut-off build  %dx%dx%d, %d points %8.3f s   budget <= 1 s; %.0f kernels per node, bound %.2g N\n", f.dims128[0],
              f.dims128[1], f.dims128[2], f.pts128, f.cut128, f.contributions128, f.bound128);
  auto at = [&](const char* k) {
    const auto it = ns.find(k);
    return it == ns.end() ? 0.0 : it->second;
  };
  std::printf("  lookup, tip tracking (the tick)   %6.1f ns   budget <= 20 ns\n", at("BM_FieldLookup"));
  std::printf("  lookup, random points (cold cache) %6.1f ns\n", at("BM_FieldLookupRandom"));
}

}  // namespace pcnl::bench
