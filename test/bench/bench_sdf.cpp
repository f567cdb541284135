// Signed-distance-field benchmarks (specs/imaging-anatomy.md §4.5 budgets, 2-core host):
//   - the EDT of one structure on a 256³ grid on 2 threads, both transforms (outside and
//     inside) and φ: budget ≤ 1 s; isotropic 0.8 mm (integer path) and 0.78 × 0.78 × 2.5 mm
//     (double path);
//   - one lookup (value, gradient, e, c_lo, d_nom), f32 and int16: budget ≤ 20 ns; the tick's
//     case (the tip moves 20 µm per tick, base frame through a rigid T_base←image) and random
//     points (cold cache).
// The structure: a kidney-sized ellipsoid with a rib-like tube beside it, in a 256³ volume. Each
// case's label carries its budget, printed beside the time in Google Benchmark's table.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <benchmark/benchmark.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/sdf_lookup.hpp"

namespace pcnl::bench {

namespace {

using anatomy::Grid3;
using anatomy::Vec3;

constexpr int kN = 256;

Grid3 grid256(const Vec3& h) {
  Grid3 g;
  g.dims = {kN, kN, kN};
  g.axes = h.asDiagonal();
  g.origin = Vec3(-169.6, -79.6, -119.6);
  return g;
}

/// An ellipsoid 55 × 29 × 17 mm (the phantom's kidney) and a 6 mm tube along a line (a rib).
std::vector<std::uint8_t> structure(const Grid3& g) {
  std::vector<std::uint8_t> m(g.voxels(), 0);
  const Vec3 centre = g.to_lps(Vec3(kN / 2.0, kN / 2.0, kN / 2.0));
  const Vec3 a = centre + Vec3(-40, 60, 30), b = centre + Vec3(60, 40, 50);
  for (int k = 0; k < kN; ++k)
    for (int j = 0; j < kN; ++j)
      for (int i = 0; i < kN; ++i) {
        const Vec3 p = g.to_lps(Vec3(i, j, k));
        const Vec3 q = (p - centre).cwiseQuotient(Vec3(55, 29, 17));
        const double s = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
        if (q.squaredNorm() <= 1.0 || (p - (a + s * (b - a))).norm() <= 3.0) m[g.linear(i, j, k)] = 1;
      }
  return m;
}

void edt_case(benchmark::State& state, const Vec3& h) {
  const Grid3 g = grid256(h);
  const std::vector<std::uint8_t> mask = structure(g);
  anatomy::EdtOptions o;
  o.threads = 2;
  o.clamp_mm = 60.0;
  for (auto _ : state) benchmark::DoNotOptimize(anatomy::signed_distance(g, mask, o).phi.data());
  state.SetLabel("256^3, 2 threads, budget <= 1 s");
}

void BM_Edt256Isotropic(benchmark::State& state) { edt_case(state, Vec3(0.8, 0.8, 0.8)); }
BENCHMARK(BM_Edt256Isotropic)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

void BM_Edt256Anisotropic(benchmark::State& state) { edt_case(state, Vec3(0.78, 0.78, 2.5)); }
BENCHMARK(BM_Edt256Anisotropic)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

/// The 256³ field at 0.8 mm, stored f32 and int16, built once.
const anatomy::Sdf& lookup_sdf() {
  static const anatomy::Sdf sdf = [] {
    const Grid3 g = grid256(Vec3(0.8, 0.8, 0.8));
    anatomy::EdtOptions o;
    o.clamp_mm = 60.0;
    const anatomy::SignedDistance s = anatomy::signed_distance(g, structure(g), o);
    anatomy::Sdf out;
    out.grid = g;
    out.clamp_mm = o.clamp_mm;
    out.fields.push_back(anatomy::make_field("f32", s.phi, anatomy::Encoding::f32));
    out.fields.push_back(anatomy::make_field("int16", s.phi, anatomy::Encoding::int16));
    return out;
  }();
  return sdf;
}

const Eigen::Matrix3d& rotation() {
  static const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Vec3(0.2, -1, 0.3).normalized()).toRotationMatrix();
  return r;
}
const Vec3 kT(0.25, -0.1, 0.12);  // [m]

/// The tick's case, in the base frame [m]: 20 µm steps along a wandering path near the kidney.
void lookup_tracking(benchmark::State& state, int field) {
  const anatomy::Sdf& sdf = lookup_sdf();
  const anatomy::SdfLookup look(sdf, field, rotation(), kT);
  const Vec3 c = sdf.grid.to_lps(Vec3(kN / 2.0, kN / 2.0, kN / 2.0)) + Vec3(0, 0, 25);
  std::vector<Vec3> xs;
  for (int k = 0; k < 4096; ++k) {
    const double s = k * 0.02;  // [mm]
    const Vec3 p = c + Vec3(20 * std::sin(s * 0.07), 20 * std::cos(s * 0.05), 15 * std::sin(s * 0.03));
    xs.push_back(rotation() * (1e-3 * p) + kT);
  }
  std::size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(look.sample(xs[k++ & 4095]));
  state.SetLabel("budget <= 20 ns");
}

void lookup_random(benchmark::State& state, int field) {
  const anatomy::Sdf& sdf = lookup_sdf();
  const anatomy::SdfLookup look(sdf, field);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, kN - 1.0);
  std::vector<Vec3> xs;
  for (int k = 0; k < 4096; ++k) xs.push_back(sdf.grid.to_lps(Vec3(u(rng), u(rng), u(rng))));
  std::size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(look.sample(xs[k++ & 4095]));
  state.SetLabel("cold cache, image frame");
}

void BM_SdfLookupF32(benchmark::State& state) { lookup_tracking(state, 0); }
BENCHMARK(BM_SdfLookupF32);
void BM_SdfLookupInt16(benchmark::State& state) { lookup_tracking(state, 1); }
BENCHMARK(BM_SdfLookupInt16);
void BM_SdfLookupF32Random(benchmark::State& state) { lookup_random(state, 0); }
BENCHMARK(BM_SdfLookupF32Random);
void BM_SdfLookupInt16Random(benchmark::State& state) { lookup_random(state, 1); }
BENCHMARK(BM_SdfLookupInt16Random);

}  // namespace

}  // namespace pcnl::bench
