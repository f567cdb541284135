// The certified minimum along a curve (specs/imaging-anatomy.md §4.6, tests §7.8), against
// independent truths:
//   - a segment (as a clamped cubic B-spline) grazing a cube of voxels at a known distance; the
//     cube's cells are one box, so dist(x, U) is a closed form. The field is built here: cube
//     voxels → EDT → ψ with a 1 mm margin (safety_field, int16, floor);
//   - without bisection: certified minimum ≤ the true minimum of dist − m, and within Δs/2 + the
//     grid allowance ‖h‖ of it; with 6 levels: within 0.05 mm of the minimum of c_lo itself along
//     the segment (dense sampling, 10⁵ points), still ≤ the truth; a target the plain bound misses
//     is certified by bisection;
//   - the hodograph's speed bound ≥ |C′| and ≥ every arc's Gauss–Legendre length on random
//     splines; curve_point equals BSpline::point.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/sdf_lookup.hpp"
#include "src/plan/bspline.hpp"
#include "src/plan/path_bound.hpp"

namespace pcnl::plan {
namespace {

constexpr double kH = 0.8;       // [mm] grid spacing
constexpr int kN = 60;           // nodes per axis
constexpr int kLo = 20, kHi = 34;  // cube voxels kLo … kHi per axis
constexpr double kMargin = 1.0;  // [mm] folded into ψ
constexpr double kGap = 2.5;     // [mm] segment to the cube's top face

/// The cube's cells as one box [mm]: voxel centres kLo·h … kHi·h, cells half a voxel beyond.
constexpr double kBoxLo = (kLo - 0.5) * kH, kBoxHi = (kHi + 0.5) * kH;

double box_distance(const Vec3& p) {
  double s = 0;
  for (int a = 0; a < 3; ++a) {
    const double d = std::max({kBoxLo - p[a], 0.0, p[a] - kBoxHi});
    s += d * d;
  }
  return std::sqrt(s);
}

struct CubeField {
  anatomy::Sdf sdf;
  CubeField() {
    anatomy::Grid3 g;
    g.dims = {kN, kN, kN};
    g.axes = kH * anatomy::Mat3::Identity();
    std::vector<std::uint8_t> mask(g.voxels(), 0);
    for (int k = kLo; k <= kHi; ++k)
      for (int j = kLo; j <= kHi; ++j)
        for (int i = kLo; i <= kHi; ++i) mask[g.linear(i, j, k)] = 1;
    anatomy::EdtOptions o;
    o.clamp_mm = 40.0;
    const anatomy::SignedDistance s = anatomy::signed_distance(g, mask, o);
    sdf.grid = s.grid;
    sdf.clamp_mm = s.clamp_mm;
    sdf.fields.push_back(anatomy::safety_field("psi", {&s.phi}, {kMargin}, anatomy::Encoding::int16));
  }
};

const anatomy::Sdf& cube() {
  static const CubeField f;
  return f.sdf;
}

/// A straight segment above the top face (y beyond the box by kGap), rising in z, as a clamped
/// cubic with 5 control points evenly along it (non-uniform speed: the hodograph bound is
/// reached only at the ends).
std::vector<Vec3> grazing_segment() {
  const Vec3 a(4.0, kBoxHi + kGap, 18.0), b(40.0, kBoxHi + kGap, 25.0);
  std::vector<Vec3> p;
  for (int i = 0; i < 5; ++i) p.push_back(a + (b - a) * (i / 4.0));
  return p;
}

struct Grazing {
  std::vector<Vec3> ctrl = grazing_segment();
  anatomy::SdfLookup look{cube(), 0};
  std::vector<CurveSample> samples;
  double speed = 0, max_step = 0;
  double truth = HUGE_VAL;  ///< [mm] min over the segment of dist − m (10⁵ samples)
  double c_lo = HUGE_VAL;   ///< [mm] min over the segment of c_lo (10⁵ samples)
  double lower(double u) const {
    const anatomy::SdfSample s = look.sample(curve_point(ctrl.data(), 5, u));
    return s.inside ? s.c_lo : -1e9;
  }
  explicit Grazing(int n = 40) {
    speed = hodograph_bound(ctrl.data(), 5);
    for (int k = 0; k < n; ++k) {
      const double u = k / (n - 1.0);
      samples.push_back({u, lower(u)});
    }
    max_step = speed / (n - 1.0);
    const BSpline c(ctrl);
    for (int i = 0; i <= 100000; ++i) {
      const double u = i / 100000.0;
      truth = std::min(truth, box_distance(c.point(u)) - kMargin);
      c_lo = std::min(c_lo, lower(u));
    }
  }
  CertifiedMinimum run(const BoundOptions& o) const {
    return certified_minimum(samples.data(), static_cast<int>(samples.size()), speed, [&](double u) { return lower(u); }, o);
  }
};

TEST(PathBound, GivenASegmentGrazingACubeWhenBoundedWithoutBisectionThenItIsBelowTheTruthWithinHalfAStepAndTheGrid) {
  const Grazing st;
  const double truth = st.truth, c_lo = st.c_lo;
  EXPECT_NEAR(truth, kGap - kMargin, 1e-9) << "the segment runs kGap above the face over the cube";
  BoundOptions o;
  o.levels = 0;
  const CertifiedMinimum m = st.run(o);
  const double allowance = 2.0 * cube().half_diagonal();  // ‖h‖ ≥ e + ½‖h‖
  std::printf("  [bound] truth %.4f mm, min c_lo %.4f, certified %.4f (gap %.4f; allowed Δs/2 %.4f + grid %.4f)\n", truth,
              c_lo, m.value, truth - m.value, 0.5 * st.max_step, allowance);
  EXPECT_EQ(m.evaluations, 0);
  EXPECT_LE(m.value, truth);
  EXPECT_GE(m.value, truth - 0.5 * st.max_step - allowance);
  EXPECT_LE(m.value, c_lo) << "a Lipschitz bound from samples of c_lo cannot exceed its minimum here";
}

TEST(PathBound, GivenSixLevelsOfBisectionWhenBoundedThenItReachesTheMinimumOfCloTo50Micrometres) {
  const Grazing st;
  const double truth = st.truth, c_lo = st.c_lo;
  BoundOptions o;
  o.target = HUGE_VAL;  // bisect every arc to the full depth
  o.skip_missed = false;
  const CertifiedMinimum m = st.run(o);
  std::printf("  [bisection] min c_lo %.4f mm, certified %.4f after %d evaluations, %d levels\n", c_lo, m.value,
              m.evaluations, m.levels_used);
  EXPECT_EQ(m.levels_used, kMaxBisectionLevels);
  EXPECT_EQ(m.evaluations, 39 * ((1 << kMaxBisectionLevels) - 1));
  EXPECT_NEAR(m.value, c_lo, 0.05);
  EXPECT_LE(m.value, truth) << "still a certified lower bound";
}

TEST(PathBound, GivenATargetThePlainBoundMissesWhenBisectedThenItIsCertifiedWithFewEvaluations) {
  const Grazing st;
  const double truth = st.truth, c_lo = st.c_lo;
  BoundOptions plain;
  plain.levels = 0;
  plain.target = c_lo - 0.1;
  BoundOptions bisect = plain;
  bisect.levels = kMaxBisectionLevels;
  const CertifiedMinimum m0 = st.run(plain), m6 = st.run(bisect);
  std::printf("  [target %.3f mm] plain %.4f, bisected %.4f: %d evaluations, deepest level %d\n", plain.target, m0.value,
              m6.value, m6.evaluations, m6.levels_used);
  ASSERT_LT(m0.value, plain.target) << "the case must need bisection";
  EXPECT_GE(m6.value, plain.target);
  EXPECT_LE(m6.value, truth);
  EXPECT_GT(m6.levels_used, 0);
  EXPECT_LE(m6.levels_used, kMaxBisectionLevels);
  EXPECT_LT(m6.evaluations, 39 * ((1 << kMaxBisectionLevels) - 1) / 4) << "only the arcs near the cube are halved";
}

TEST(PathBound, GivenAnArcThroughTheObstacleWhenBoundedThenItIsNotBisectedAndStaysBelowItsSamples) {
  // Samples below the target already: bisection could not certify it, so none is spent.
  const CurveSample s[3] = {{0.0, 2.0}, {0.5, -1.0}, {1.0, 2.0}};
  int calls = 0;
  const CertifiedMinimum m = certified_minimum(s, 3, 4.0, [&](double) { return ++calls, 5.0; });
  EXPECT_EQ(calls, 0);
  EXPECT_DOUBLE_EQ(m.value, 0.5 * (2.0 - 1.0 - 2.0));
  EXPECT_DOUBLE_EQ(m.u, 0.25);
}

TEST(PathBound, GivenRandomSplinesWhenTheHodographBoundsTheSpeedThenEveryArcIsShorterThanItsBound) {
  std::mt19937 rng(20);
  std::uniform_real_distribution<double> coord(-50.0, 50.0), unit(0.0, 1.0);
  static const double gx[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831, 0.9061798459386640};
  static const double gw[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665,
                               0.2369268850561891};
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 4 + trial % 4;
    std::vector<Vec3> p;
    for (int i = 0; i < n; ++i) p.push_back(Vec3(coord(rng), coord(rng), coord(rng)));
    const BSpline c(p);
    const double v = hodograph_bound(p.data(), n);
    EXPECT_GE(v, c.length() - 1e-9) << "trial " << trial;
    double a = unit(rng), b = unit(rng);
    if (a > b) std::swap(a, b);
    double arc = 0;  // Gauss–Legendre, 64 pieces
    for (int piece = 0; piece < 64; ++piece) {
      const double l = a + (b - a) * piece / 64.0, r = a + (b - a) * (piece + 1) / 64.0;
      for (int i = 0; i < 5; ++i) arc += 0.5 * (r - l) * gw[i] * c.d1(0.5 * (l + r) + 0.5 * (r - l) * gx[i]).norm();
    }
    EXPECT_GE(v * (b - a), arc - 1e-9) << "trial " << trial;
    for (int i = 0; i <= 200; ++i) {
      const double u = i / 200.0;
      EXPECT_LE(c.d1(u).norm(), v * (1 + 1e-12)) << "trial " << trial << " u " << u;
      EXPECT_LE((curve_point(p.data(), n, u) - c.point(u)).norm(), 1e-11) << "trial " << trial << " u " << u;
    }
  }
}

}  // namespace
}  // namespace pcnl::plan
