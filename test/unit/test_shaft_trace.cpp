// Sphere tracing of a shaft on ψ (src/anatomy/shaft_trace.hpp; specs/imaging-anatomy.md §4.6,
// test §7.9). The truth is the exact distance from a point to the union of labelled voxel cells
// (brute force over every boundary cell, point-to-box in index space mapped by the grid's axes),
// less each class's margin — never the field itself:
//   - clear, violated, tight (the grid allowance, and a forced step whose Lipschitz bound fails),
//     undecided (K too small for the length), outside (the segment leaves the node hull);
//   - lookups counted through a wrapper: never more than K, always the result's count;
//   - on random segments over two classes: clear ⇒ the true clearance less margin ≥ r at every
//     0.05 mm of the segment; a dense c_lo scan ≥ r + δ_min ⇒ clear (or undecided); violated and
//     tight only where c_lo comes within δ_min/2 of r; every verdict occurs;
//   - a bent polyline around a box is clear where its chord is not;
//   - a rigid T_base←image leaves verdicts, lookups and stop positions unchanged;
//   - non-finite ends are outside without a lookup; no heap in a trace.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/shaft_trace.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/imaged_world.hpp"

namespace pcnl::anatomy {
namespace {

using pcnl::testing::ImagedWorld;
using World = ImagedWorld;

const World& iso() {
  static const World w(pcnl::testing::imaged_grid(Vec3(0.8, 0.8, 0.8), 0.0));
  return w;
}
const World& oblique() {
  static const World w(pcnl::testing::imaged_grid(Vec3(0.7, 0.9, 1.2), 0.4));
  return w;
}

ShaftTraceSettings settings(const World& w, double r, int k = kMaxShaftLookups) { return shaft_settings(w.sdf, r, 1.0, k); }

/// Counts the lookups a trace makes.
struct Counting {
  const SdfLookup& look;
  mutable int n = 0;
  Vec3 index_of(const Vec3& p) const noexcept { return look.index_of(p); }
  SdfClearance clearance_at_index(const Vec3& xi) const noexcept { return ++n, look.clearance_at_index(xi); }
};

TEST(ShaftTrace, GivenRandomPointsWhenTheClearanceAloneIsLookedUpThenItIsBitIdenticalToTheFullSample) {
  for (const World* w : {&iso(), &oblique()}) {
    for (int f = 0; f < 3; ++f) {
      const SdfLookup look(w->sdf, f);
      std::mt19937_64 rng(29);
      std::uniform_real_distribution<double> u(-1.0, 48.0);
      for (int n = 0; n < 20000; ++n) {
        const Vec3 x = w->at(u(rng), u(rng), u(rng));
        const SdfSample s = look.sample(x);
        const SdfClearance c = look.clearance(x);
        ASSERT_EQ(s.inside, c.inside);
        if (!s.inside) continue;
        ASSERT_EQ(s.c_lo, c.c_lo);
        ASSERT_EQ(s.d_nom, c.d_nom);
      }
    }
  }
}

TEST(ShaftTrace, GivenASegmentFarFromEveryObstacleWhenTracedThenClearAndTheTrueClearanceIsAtLeastR) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  const Vec3 a = w.at(40, 5, 3), b = w.at(44, 34, 32);
  const ShaftTrace t = trace_shaft(psi, a, b, settings(w, 1.0));
  ASSERT_EQ(t.verdict, ShaftVerdict::clear) << name(t.verdict) << " at " << t.s_mm << " mm";
  EXPECT_NEAR(t.s_mm, (b - a).norm(), 1e-9) << "clear only once the tip itself was sampled";
  EXPECT_TRUE(t.point.isApprox(b));
  for (double s = 0; s <= 1.0; s += 1e-3) EXPECT_GE(w.truth(a + s * (b - a)), 1.0) << "at " << s;
  EXPECT_LE(t.min_c_lo, w.truth(a)) << "the smallest L seen is a lower bound";
}

TEST(ShaftTrace, GivenASegmentIntoTheBoxWhenTracedThenNotClearWhereTheToolMeetsTheMarginAndNoFurther) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  const Vec3 a = w.at(42, 20, 18), b = w.at(24, 20, 18);  // from beside the box into it
  const ShaftTrace t = trace_shaft(psi, a, b, settings(w, 1.0));
  ASSERT_TRUE(t.verdict == ShaftVerdict::violated || t.verdict == ShaftVerdict::tight) << name(t.verdict);
  EXPECT_LT(t.c_lo, 1.0);
  EXPECT_LT(t.s_mm, (b - a).norm());
  // It stops at the first sample that fails, where the true clearance less margin is still
  // within a grid allowance (‖h‖) of r, not deep inside.
  EXPECT_LT(w.truth(t.point), 1.0 + 2 * w.sdf.half_diagonal());
  EXPECT_GT(w.truth(t.point), 1.0 - 2 * w.sdf.half_diagonal());
}

TEST(ShaftTrace, GivenATipInsideTheMarginWhenTracedOutwardThenViolatedAtItsFirstLookup) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  const Vec3 a = w.at(28.6, 20, 18), b = w.at(42, 20, 18);  // 0.9 mm from the box's face, margin 3 mm
  ASSERT_LT(w.truth(a), 1.0);
  const ShaftTrace t = trace_shaft(psi, a, b, settings(w, 1.0));
  EXPECT_EQ(t.verdict, ShaftVerdict::violated) << name(t.verdict);
  EXPECT_EQ(t.lookups, 1);
  EXPECT_LT(t.d_nom, 1.0);
  EXPECT_EQ(t.s_mm, 0.0);
}

TEST(ShaftTrace, GivenATipWhoseGuaranteedAndNominalClearancesStraddleRWhenTracedThenTightInOneLookup) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  const Vec3 p = w.at(34.3, 19.6, 17.2);
  const SdfSample s = psi.sample(p);
  ASSERT_TRUE(s.inside);
  const double r = 0.5 * (s.c_lo + s.d_nom);
  const ShaftTrace t = trace_shaft(psi, p, p, settings(w, r));
  EXPECT_EQ(t.verdict, ShaftVerdict::tight) << name(t.verdict);
  EXPECT_EQ(t.lookups, 1);
  EXPECT_EQ(trace_shaft(psi, p, p, settings(w, s.c_lo)).verdict, ShaftVerdict::clear) << "L = r is clear";
  EXPECT_EQ(trace_shaft(psi, p, p, settings(w, s.d_nom + 1e-6)).verdict, ShaftVerdict::violated);
}

TEST(ShaftTrace, GivenAForcedStepWhoseLipschitzBoundFailsWhenTracedThenTightThoughBothSamplesClearR) {
  // ψ = 10 mm everywhere: at nodes L = 10 − ½‖h‖; a node-to-node step of δ_min = h forced.
  Sdf sdf;
  sdf.grid.dims = {20, 20, 20};
  sdf.grid.axes = 0.8 * Mat3::Identity();
  sdf.fields.push_back(make_field("psi", std::vector<double>(sdf.grid.voxels(), 10.0), Encoding::f32));
  const SdfLookup psi(sdf, 0);
  const double l0 = 10.0 - sdf.half_diagonal();
  ShaftTraceSettings st = shaft_settings(sdf, l0 - 0.08, 1.0);
  st.step_min_mm = 0.8;
  const ShaftTrace t = trace_shaft(psi, sdf.grid.to_lps(Vec3(2, 5, 5)), sdf.grid.to_lps(Vec3(12, 5, 5)), st);
  EXPECT_EQ(t.verdict, ShaftVerdict::tight) << name(t.verdict);
  EXPECT_EQ(t.lookups, 2);
  EXPECT_NEAR(t.s_mm, 0.8, 1e-12);
  EXPECT_NEAR(t.min_c_lo, l0, 1e-6) << "both samples cleared r: the gap between them did not";
  st.radius_mm = l0 - 0.5;  // ½(L + L′ − h) = L − 0.4 ≥ r: certified, on to the end
  EXPECT_EQ(trace_shaft(psi, sdf.grid.to_lps(Vec3(2, 5, 5)), sdf.grid.to_lps(Vec3(12, 5, 5)), st).verdict, ShaftVerdict::clear);
}

TEST(ShaftTrace, GivenALongSegmentAlongTheBoxAndKTooSmallWhenTracedThenUndecidedAfterExactlyKLookups) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  const Vec3 a = w.at(37, 20, 1), b = w.at(37, 20, 34);  // ~8.4 mm from the box's face, 26 mm long
  const ShaftTrace full = trace_shaft(psi, a, b, settings(w, 1.0));
  ASSERT_EQ(full.verdict, ShaftVerdict::clear) << name(full.verdict);
  ASSERT_GT(full.lookups, 4);
  const Counting count{psi};
  const ShaftTrace t = detail::trace_segment(count, a, b, settings(w, 1.0, 4));
  EXPECT_EQ(t.verdict, ShaftVerdict::undecided);
  EXPECT_EQ(t.lookups, 4);
  EXPECT_EQ(count.n, 4);
  EXPECT_LT(t.s_mm, (b - a).norm());
  std::printf("26 mm beside the box: clear in %d lookups (K = 64), undecided with K = 4\n", full.lookups);
}

TEST(ShaftTrace, GivenASegmentLeavingTheNodeHullWhenTracedThenOutsideAtASampleBeyondIt) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  const ShaftTrace t = trace_shaft(psi, w.at(40, 6, 6), w.at(60, 6, 6), settings(w, 1.0));
  EXPECT_EQ(t.verdict, ShaftVerdict::outside) << name(t.verdict);
  EXPECT_GT(w.g.to_index(t.point)[0], 47.0);
  EXPECT_LE(t.lookups, kMaxShaftLookups);
  const ShaftTrace before = trace_shaft(psi, w.at(40, 6, 6), w.at(47, 6, 6), settings(w, 1.0));
  EXPECT_EQ(before.verdict, ShaftVerdict::clear) << "the same segment up to the last node is clear";
}

TEST(ShaftTrace, GivenNonFiniteEndsWhenTracedThenOutsideWithoutALookup) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  const Vec3 nan = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  for (const auto& [a, b] : {std::pair{nan, w.at(40, 6, 6)}, std::pair{w.at(40, 6, 6), nan}}) {
    const ShaftTrace t = trace_shaft(psi, a, b, settings(w, 1.0));
    EXPECT_EQ(t.verdict, ShaftVerdict::outside);
    EXPECT_EQ(t.lookups, 0);
  }
  const Vec3 line[3] = {w.at(40, 6, 6), nan, w.at(41, 6, 6)};
  EXPECT_EQ(trace_polyline(psi, line, 3, settings(w, 1.0)).verdict, ShaftVerdict::outside);
  EXPECT_EQ(trace_polyline(psi, line, 0, settings(w, 1.0)).verdict, ShaftVerdict::undecided);
}

struct Seg {
  Vec3 a, b;
  double r;
};

std::vector<Seg> random_segments(const World& w, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Seg> out;
  for (int k = 0; k < n; ++k) {
    const Vec3 a = w.at(1 + u(rng) * 45, 1 + u(rng) * 37, 1 + u(rng) * 33);
    const Vec3 dir = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized();
    const Vec3 b = a + (2 + 28 * u(rng)) * dir;  // may leave the grid: outside
    out.push_back({a, b, 0.3 + 2.0 * u(rng)});
  }
  return out;
}

TEST(ShaftTrace, GivenRandomSegmentsAndKsWhenCountedThenNeverMoreThanKLookupsAndTheCountIsTheResults) {
  const World& w = oblique();
  const SdfLookup psi(w.sdf, 0);
  int at_k = 0;
  for (const Seg& s : random_segments(w, 400, 7)) {
    for (int k : {1, 3, 8, 64}) {
      const Counting count{psi};
      const ShaftTrace t = detail::trace_segment(count, s.a, s.b, settings(w, s.r, k));
      EXPECT_LE(count.n, k);
      EXPECT_EQ(t.lookups, count.n);
      at_k += t.verdict == ShaftVerdict::undecided && count.n == k;
    }
  }
  EXPECT_GT(at_k, 0) << "no trace ran out of lookups: the bound was never exercised";
  const Counting count{psi};
  ShaftTraceSettings many = settings(w, 1.0);
  many.max_lookups = 1000;  // clamped to kMaxShaftLookups
  detail::trace_segment(count, w.at(1, 1, 1), w.at(46, 38, 34), many);
  EXPECT_LE(count.n, kMaxShaftLookups);
}

TEST(ShaftTrace, GivenRandomSegmentsWhenTracedThenVerdictsAgreeWithABruteForceScan) {
  for (const World* w : {&iso(), &oblique()}) {
    const SdfLookup psi(w->sdf, 0);
    const double step_min = 0.5 * w->g.spacing().minCoeff();
    std::array<int, kShaftVerdicts> seen{};
    for (const Seg& s : random_segments(*w, 250, 11)) {
      const ShaftTrace t = trace_shaft(psi, s.a, s.b, settings(*w, s.r));
      ++seen[static_cast<std::size_t>(t.verdict)];
      const double len = (s.b - s.a).norm();
      const int n = static_cast<int>(std::ceil(len / 0.05));
      double scan_c_lo = std::numeric_limits<double>::infinity();
      bool scan_inside = true;
      for (int k = 0; k <= n; ++k) {
        const Vec3 x = s.a + (static_cast<double>(k) / n) * (s.b - s.a);
        const SdfSample smp = psi.sample(x);
        scan_inside = scan_inside && smp.inside;
        if (smp.inside) scan_c_lo = std::fmin(scan_c_lo, smp.c_lo);
        if (t.verdict == ShaftVerdict::clear) {
          ASSERT_GE(w->truth(x), s.r - 1e-9) << "clear, but not at " << k << " of " << n;
        }
      }
      switch (t.verdict) {
        case ShaftVerdict::clear: {
          EXPECT_TRUE(scan_inside);
          break;
        }
        case ShaftVerdict::violated:
          EXPECT_LT(t.c_lo, s.r);
          EXPECT_LT(t.d_nom, s.r);
          EXPECT_LT(scan_c_lo, s.r);
          break;
        case ShaftVerdict::tight: EXPECT_LT(t.min_c_lo, s.r + 0.5 * step_min + 1e-9); break;
        case ShaftVerdict::outside: EXPECT_FALSE(scan_inside); break;
        case ShaftVerdict::undecided: EXPECT_EQ(t.lookups, kMaxShaftLookups); break;
      }
      if (scan_inside && scan_c_lo >= s.r + step_min) {
        EXPECT_TRUE(t.verdict == ShaftVerdict::clear || t.verdict == ShaftVerdict::undecided)
            << name(t.verdict) << ": the scan's c_lo stays " << scan_c_lo - s.r << " mm above r";
      }
    }
    std::printf("verdicts of 250 random segments: clear %d, tight %d, violated %d, undecided %d, outside %d\n", seen[0],
                seen[1], seen[2], seen[3], seen[4]);
    EXPECT_GT(seen[static_cast<int>(ShaftVerdict::clear)], 0);
    EXPECT_GT(seen[static_cast<int>(ShaftVerdict::violated)], 0);
    EXPECT_GT(seen[static_cast<int>(ShaftVerdict::outside)], 0);
  }
}

TEST(ShaftTrace, GivenABentPolylineAroundTheBoxWhenTracedThenClearWhileItsChordIsNot) {
  const World& w = iso();
  const SdfLookup psi(w.sdf, 0);
  // From below the box (k < 10) to above it (k > 25), round its +j face (j = 24.5) at 9 mm;
  // the chord runs through it.
  const Vec3 line[4] = {w.at(23.5, 20, 2), w.at(23.5, 36, 4), w.at(23.5, 36, 31), w.at(23.5, 20, 33)};
  const ShaftTrace bent = trace_polyline(psi, line, 4, settings(w, 1.0));
  EXPECT_EQ(bent.verdict, ShaftVerdict::clear) << name(bent.verdict) << " at " << bent.s_mm << " mm";
  const double length = (line[1] - line[0]).norm() + (line[2] - line[1]).norm() + (line[3] - line[2]).norm();
  EXPECT_NEAR(bent.s_mm, length, 1e-9);
  for (int p = 0; p < 3; ++p)
    for (double s = 0; s <= 1.0; s += 2e-3) EXPECT_GE(w.truth(line[p] + s * (line[p + 1] - line[p])), 1.0);
  EXPECT_FALSE(trace_shaft(psi, line[0], line[3], settings(w, 1.0)).clear()) << "the chord crosses the box";
  const ShaftTrace two = trace_polyline(psi, line, 2, settings(w, 1.0));
  const ShaftTrace seg = trace_shaft(psi, line[0], line[1], settings(w, 1.0));
  EXPECT_EQ(two.verdict, seg.verdict);
  EXPECT_EQ(two.lookups, seg.lookups) << "a two-point polyline is the segment";
}

TEST(ShaftTrace, GivenARigidRegistrationWhenTracedInTheBaseFrameThenVerdictsAndLookupsAreUnchanged) {
  const World& w = oblique();
  const SdfLookup image(w.sdf, 0);
  const Mat3 r = Eigen::AngleAxisd(2.1, Vec3(-0.3, 0.4, 0.86).normalized()).toRotationMatrix();
  const Vec3 t(0.21, -0.37, 0.08);  // [m]
  const SdfLookup base(w.sdf, 0, r, t);
  int n = 0;
  for (const Seg& s : random_segments(w, 300, 5)) {
    const ShaftTrace a = trace_shaft(image, s.a, s.b, settings(w, s.r));
    const ShaftTrace b = trace_shaft(base, r * (1e-3 * s.a) + t, r * (1e-3 * s.b) + t, shaft_settings(w.sdf, s.r, 1e3));
    EXPECT_EQ(a.verdict, b.verdict) << ++n;
    EXPECT_EQ(a.lookups, b.lookups);
    EXPECT_NEAR(a.s_mm, b.s_mm, 1e-6);
    EXPECT_NEAR(a.min_c_lo, b.min_c_lo, 1e-6);
  }
}

TEST(ShaftTrace, GivenManyTracesWhenCountedThenNoHeapAllocation) {
  const World& w = oblique();
  const SdfLookup psi(w.sdf, 0);
  const std::vector<Seg> segs = random_segments(w, 200, 3);
  const Vec3 line[3] = {w.at(40, 5, 3), w.at(44, 20, 20), w.at(44, 34, 32)};
  int clear = 0;
  pcnl::testing::AllocationScope scope;
  for (const Seg& s : segs) clear += trace_shaft(psi, s.a, s.b, settings(w, s.r)).clear() ? 1 : 0;
  clear += trace_polyline(psi, line, 3, settings(w, 1.0)).clear() ? 1 : 0;
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(clear, 0);
}

}  // namespace
}  // namespace pcnl::anatomy
