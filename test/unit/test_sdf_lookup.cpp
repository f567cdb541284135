// The SDF lookup and what its values mean (specs/imaging-anatomy.md §4.2, §4.5; tests §7.6,
// 7.7, part of 13). The truth model is the union U of the labelled voxels' cells; dist(x, U)
// comes from brute force over cells (point-to-box distances), never from the field itself.
//   - c_lo ≤ dist(x, U) at 10⁵ random points on random masks, f32 and floor-int16, and for ψ
//     against min_c (dist(x, U_c) − m_c);
//   - the node bracket φ − ½‖h‖ ≤ dist ≤ φ − ½h_min at every outside node;
//   - a box with faces on voxel faces: d_nom exact at the nodes facing a face;
//   - a sphere R = 20.3 mm off-grid at 0.8 mm: c_lo ≤ dist everywhere, |d_nom − analytic| ≤
//     0.65h (the maximum is printed: an expectation of the spec, not a guarantee);
//   - the gradient against central differences of the interpolant, in the image and base frames;
//   - a rigid T_base←image leaves values unchanged (1e-9), a scaled or mirrored one is refused;
//   - the node hull and non-finite input give inside = false; no heap in the lookup.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/sdf_lookup.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::anatomy {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Grid3 make_grid(const Index3& dims, const Vec3& h, double turn) {
  Grid3 g;
  g.dims = dims;
  const Mat3 r = (Eigen::AngleAxisd(turn, Vec3(0.3, -0.5, 0.81).normalized())).toRotationMatrix();
  g.axes = r * h.asDiagonal();
  g.origin = Vec3(-169.6, -79.6, -119.6);
  return g;
}

/// An Sdf of φ stored twice: field 0 f32, field 1 int16 (both floor-rounded).
Sdf sdf_of(const SignedDistance& s) {
  Sdf out;
  out.grid = s.grid;
  out.clamp_mm = s.clamp_mm;
  out.algorithm = s.algorithm;
  out.fields.push_back(make_field("f32", s.phi, Encoding::f32));
  out.fields.push_back(make_field("int16", s.phi, Encoding::int16));
  return out;
}

/// The labelled cells, and dist(ξ, U) [mm] by brute force over them (orthogonal axes: the
/// distance to a cell is the box distance in index space scaled per axis).
struct Cells {
  Vec3 h;
  std::vector<Index3> cells;
  Cells(const Grid3& g, const std::vector<std::uint8_t>& mask, bool boundary_only) : h(g.spacing()) {
    auto in = [&](int i, int j, int k) {
      return i >= 0 && j >= 0 && k >= 0 && i < g.dims[0] && j < g.dims[1] && k < g.dims[2] && mask[g.linear(i, j, k)] != 0;
    };
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i) {
          if (!in(i, j, k)) continue;
          // From outside, the nearest point of U is on a face shared with an unlabelled cell.
          const bool inner = in(i - 1, j, k) && in(i + 1, j, k) && in(i, j - 1, k) && in(i, j + 1, k) && in(i, j, k - 1) &&
                             in(i, j, k + 1);
          if (!boundary_only || !inner) cells.push_back({i, j, k});
        }
  }
  double dist(const Vec3& xi) const {
    double best = kInf;
    for (const Index3& c : cells) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double d = std::fmax(0.0, std::fabs(xi[a] - c[a]) - 0.5) * h[a];
        d2 += d * d;
      }
      best = std::fmin(best, d2);
    }
    return std::sqrt(best);
  }
};

bool in_mask(const Grid3& g, const std::vector<std::uint8_t>& mask, const Vec3& xi) {
  const long i = std::lround(xi[0]), j = std::lround(xi[1]), k = std::lround(xi[2]);
  return mask[g.linear(i, j, k)] != 0;
}

Vec3 random_index(const Grid3& g, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return Vec3(u(rng) * (g.dims[0] - 1), u(rng) * (g.dims[1] - 1), u(rng) * (g.dims[2] - 1));
}

std::vector<std::uint8_t> random_mask(const Grid3& g, double density, std::mt19937_64& rng) {
  std::bernoulli_distribution in(density);
  std::vector<std::uint8_t> m(g.voxels());
  for (auto& v : m) v = in(rng) ? 1 : 0;
  m[g.linear(g.dims[0] / 2, g.dims[1] / 2, g.dims[2] / 2)] = 1;
  return m;
}

EdtOptions clamped(double mm) {
  EdtOptions o;
  o.clamp_mm = mm;
  return o;
}

TEST(SdfBounds, GivenRandomMasksWhenSampledAt1e5PointsThenCLoNeverExceedsTheDistanceToTheCells) {
  std::mt19937_64 rng(31);
  std::uniform_int_distribution<int> n(6, 13);
  std::uniform_real_distribution<double> density(0.02, 0.5);
  const Vec3 spacings[] = {Vec3(1, 1, 1), Vec3(0.7, 1.3, 2.9), Vec3(0.8, 0.8, 0.8), Vec3(0.78, 0.78, 2.5)};
  double slack[2] = {kInf, kInf};
  int points = 0;
  for (int m = 0; m < 10; ++m) {
    const Grid3 g = make_grid({n(rng), n(rng), n(rng)}, spacings[m % 4], 0.4 * m);
    const auto mask = random_mask(g, density(rng), rng);
    const Sdf sdf = sdf_of(signed_distance(g, mask, clamped(60.0)));
    const Cells cells(g, mask, false);
    const SdfLookup f32(sdf, 0), i16(sdf, 1);
    for (int p = 0; p < 10000; ++p, ++points) {
      const Vec3 xi = random_index(g, rng);
      const Vec3 x = g.to_lps(xi);
      const double d = cells.dist(xi);
      int f = 0;
      for (const SdfLookup* look : {&f32, &i16}) {
        const SdfSample s = look->sample(x);
        ASSERT_TRUE(s.inside);
        ASSERT_LE(s.c_lo, d) << "mask " << m << " point " << p << " field " << f << " at xi " << xi.transpose();
        slack[f] = std::fmin(slack[f], d - s.c_lo);
        ++f;
      }
    }
  }
  std::printf("  [bounds] %d points: smallest dist - c_lo: f32 %.3g mm, int16 %.3g mm\n", points, slack[0], slack[1]);
}

TEST(SdfBounds, GivenRandomMasksWhenEveryOutsideNodeIsCheckedThenTheNodeBracketHolds) {
  std::mt19937_64 rng(32);
  for (const Vec3& h : {Vec3(1, 1, 1), Vec3(0.7, 1.3, 2.9)}) {
    const Grid3 g = make_grid({11, 9, 10}, h, 0.7);
    const auto mask = random_mask(g, 0.08, rng);
    const SignedDistance s = signed_distance(g, mask);
    const Cells cells(g, mask, false);
    const double half_diag = 0.5 * h.norm(), half_min = 0.5 * h.minCoeff();
    int checked = 0;
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i) {
          if (mask[g.linear(i, j, k)] != 0) continue;
          const double phi = s.phi[g.linear(i, j, k)], d = cells.dist(Vec3(i, j, k));
          ASSERT_LE(phi - half_diag, d + 1e-12) << i << " " << j << " " << k;
          ASSERT_LE(d, phi - half_min + 1e-12) << i << " " << j << " " << k;
          ++checked;
        }
    EXPECT_GT(checked, 500);
  }
}

TEST(SdfBounds, GivenTwoClassesAndMarginsWhenTheSafetyFieldIsSampledThenCLoBoundsTheClearanceLessTheMargin) {
  std::mt19937_64 rng(33);
  const Grid3 g = make_grid({12, 10, 9}, Vec3(0.8, 0.8, 1.6), 0.2);
  const auto rib = random_mask(g, 0.03, rng), colon = random_mask(g, 0.05, rng);
  const SignedDistance a = signed_distance(g, rib, clamped(40)), b = signed_distance(g, colon, clamped(40));
  Sdf sdf;
  sdf.grid = g;
  sdf.fields.push_back(safety_field("psi", {&a.phi, &b.phi}, {5.0, 2.0}, Encoding::int16));
  const SdfLookup psi(sdf, 0);
  const Cells ca(g, rib, false), cb(g, colon, false);
  for (int p = 0; p < 10000; ++p) {
    const Vec3 xi = random_index(g, rng);
    const double want = std::fmin(ca.dist(xi) - 5.0, cb.dist(xi) - 2.0);
    ASSERT_LE(psi.sample(g.to_lps(xi)).c_lo, want) << "point " << p;
  }
}

TEST(SdfAnalytic, GivenABoxWithFacesOnVoxelFacesWhenSampledAtNodesFacingAFaceThenDnomIsExact) {
  for (const Vec3& h : {Vec3(0.8, 0.8, 0.8), Vec3(0.8, 0.8, 2.0)}) {
    const Grid3 g = make_grid({24, 22, 26}, h, 0.0);
    const Index3 lo{6, 5, 7}, hi{15, 13, 17};  // labelled voxels lo … hi per axis
    std::vector<std::uint8_t> mask(g.voxels(), 0);
    auto inside = [&](int a, int v) { return v >= lo[a] && v <= hi[a]; };
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i) mask[g.linear(i, j, k)] = inside(0, i) && inside(1, j) && inside(2, k);
    const SignedDistance s = signed_distance(g, mask, clamped(40));
    const Sdf sdf = sdf_of(s);
    const SdfLookup look(sdf, 0);
    int checked = 0;
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i) {
          const int n[3] = {i, j, k};
          int out_axis = -1, outs = 0;
          for (int a = 0; a < 3; ++a)
            if (!inside(a, n[a])) out_axis = a, ++outs;
          if (outs != 1 || h[out_axis] != h.minCoeff()) continue;  // facing a face ⊥ an axis of spacing h_min
          const int v = n[out_axis];
          const double face = v < lo[out_axis] ? lo[out_axis] - 0.5 : hi[out_axis] + 0.5;  // the face's index plane
          const double truth = std::fabs(v - face) * h[out_axis];
          EXPECT_NEAR(s.phi[g.linear(i, j, k)] - 0.5 * h.minCoeff(), truth, 1e-12);
          const SdfSample smp = look.sample(g.to_lps(Vec3(i, j, k)));
          ASSERT_TRUE(smp.inside);
          EXPECT_LT(smp.error, 1e-6);  // e = √(t(1 − t)h²) at t ≈ 1e-16 from ξ = K p + b
          EXPECT_LE(smp.d_nom, truth + 1e-12);  // f32 floor: never above (but for ξ = K p + b rounding)
          EXPECT_NEAR(smp.d_nom, truth, 4e-6);
          ++checked;
        }
    EXPECT_GT(checked, 1000);
  }
}

TEST(SdfAnalytic, GivenAnOffGridSphereWhenSampledEverywhereThenCLoIsSafeAndDnomWithin065h) {
  const double h = 0.8, radius = 20.3;
  const Grid3 g = make_grid({64, 64, 64}, Vec3(h, h, h), 0.0);
  const Vec3 centre = g.to_lps(Vec3(31.5, 31.5, 31.5)) + Vec3(0.31, -0.17, 0.23);
  std::vector<std::uint8_t> mask(g.voxels(), 0);
  for (int k = 0; k < 64; ++k)
    for (int j = 0; j < 64; ++j)
      for (int i = 0; i < 64; ++i) mask[g.linear(i, j, k)] = (g.to_lps(Vec3(i, j, k)) - centre).norm() <= radius;
  const Sdf sdf = sdf_of(signed_distance(g, mask, clamped(30)));
  const Cells boundary(g, mask, true);
  const SdfLookup f32(sdf, 0), i16(sdf, 1);
  std::mt19937_64 rng(34);
  // d_nom against the sphere's analytic distance, outside it: over cells whose 8 nodes are
  // outside (interpolating d_O only) the spec expects ≤ 0.65h; across the surface φ jumps by
  // ±h (d_O − d_B), so there d_nom only under-estimates: the largest over-estimate is reported.
  double worst_nom = 0, over = -kInf, under = kInf, slack = kInf;
  for (int p = 0; p < 20000; ++p) {
    const Vec3 xi = random_index(g, rng);
    const Vec3 x = g.to_lps(xi);
    const double d = in_mask(g, mask, xi) ? 0.0 : boundary.dist(xi);
    for (const SdfLookup* look : {&f32, &i16}) {
      const SdfSample s = look->sample(x);
      ASSERT_LE(s.c_lo, d) << "point " << p;
      slack = std::fmin(slack, d - s.c_lo);
    }
    const double analytic = (x - centre).norm() - radius;
    if (analytic <= 0) continue;
    const double err = f32.sample(x).d_nom - analytic;
    over = std::fmax(over, err), under = std::fmin(under, err);
    bool cell_outside = true;
    for (int c = 0; c < 8; ++c) {
      const Vec3 corner(std::floor(xi[0]) + (c & 1), std::floor(xi[1]) + ((c >> 1) & 1), std::floor(xi[2]) + ((c >> 2) & 1));
      cell_outside = cell_outside && (corner.cwiseMin(Vec3::Constant(63)) != corner || !in_mask(g, mask, corner));
    }
    if (cell_outside) worst_nom = std::fmax(worst_nom, std::fabs(err));
  }
  std::printf("  [sphere] R = %.1f mm at h = %.1f mm: max |d_nom - analytic| = %.3f mm = %.3f h on cells outside "
              "(expected <= 0.65 h); anywhere outside d_nom - analytic in [%.3f, %.3f] h; smallest dist - c_lo %.3g mm\n",
              radius, h, worst_nom, worst_nom / h, under / h, over / h, slack);
  EXPECT_LE(worst_nom, 0.65 * h);
  EXPECT_LE(over, 0.65 * h);
}

/// The unnormalised gradient a sample reports.
Vec3 raw_gradient(const SdfSample& s) { return s.gradient * std::fmax(s.gradient_norm, kGradientFloor); }

TEST(SdfLookup, GivenPointsInsideCellsWhenTheGradientIsComparedWithCentralDifferencesThenTheyAgree) {
  std::mt19937_64 rng(35);
  const Grid3 g = make_grid({12, 11, 10}, Vec3(0.7, 0.9, 1.6), 0.6);
  const Sdf sdf = sdf_of(signed_distance(g, random_mask(g, 0.05, rng), clamped(40)));
  const Mat3 r = Eigen::AngleAxisd(1.1, Vec3(1, 2, -0.5).normalized()).toRotationMatrix();
  const Vec3 t(0.12, -0.31, 0.05);
  for (int field : {0, 1}) {
    const SdfLookup image(sdf, field), base(sdf, field, r, t);
    std::uniform_real_distribution<double> frac(0.1, 0.9);
    std::uniform_int_distribution<int> cell(0, 8);
    int normalised = 0;
    for (int p = 0; p < 2000; ++p) {
      const Vec3 xi(cell(rng) + frac(rng), cell(rng) + frac(rng), cell(rng) + frac(rng));
      const Vec3 x = g.to_lps(xi);
      const double step = 1e-5;  // [mm]: stays inside the cell, where the interpolant is smooth
      Vec3 fd;
      for (int a = 0; a < 3; ++a) {
        const Vec3 e = step * Vec3::Unit(a);
        fd[a] = (image.sample(x + e).value - image.sample(x - e).value) / (2 * step);
      }
      const SdfSample s = image.sample(x);
      ASSERT_LE((raw_gradient(s) - fd).norm(), 1e-6) << "point " << p;
      if (s.gradient_norm >= kGradientFloor) {
        EXPECT_NEAR(s.gradient.norm(), 1.0, 1e-12);
        ++normalised;
      }
      // In the base frame the same gradient, turned by R (per mm either way).
      const Vec3 xb = r * (1e-3 * x) + t;
      ASSERT_LE((raw_gradient(base.sample(xb)) - r * raw_gradient(s)).norm(), 1e-9);
    }
    EXPECT_GT(normalised, 1000);
  }
}

TEST(SdfLookup, GivenARigidRegistrationWhenQueriedInTheBaseFrameThenValuesAreUnchanged) {
  std::mt19937_64 rng(36);
  const Grid3 g = make_grid({14, 12, 9}, Vec3(0.78, 0.78, 2.5), 1.3);
  const Sdf sdf = sdf_of(signed_distance(g, random_mask(g, 0.04, rng), clamped(40)));
  const Mat3 r = (Eigen::AngleAxisd(2.4, Vec3(-0.2, 1, 0.4).normalized())).toRotationMatrix();
  const Vec3 t(0.35, 0.12, -0.08);  // [m]
  for (int field : {0, 1}) {
    const SdfLookup image(sdf, field), base(sdf, field, r, t);
    for (int p = 0; p < 5000; ++p) {
      const Vec3 x = g.to_lps(random_index(g, rng));
      const SdfSample a = image.sample(x), b = base.sample(r * (1e-3 * x) + t);
      ASSERT_TRUE(a.inside && b.inside);
      ASSERT_NEAR(a.value, b.value, 1e-9);
      ASSERT_NEAR(a.c_lo, b.c_lo, 1e-9);
      ASSERT_NEAR(a.d_nom, b.d_nom, 1e-9);
      ASSERT_NEAR(a.error, b.error, 1e-9);
    }
  }
}

TEST(SdfLookup, GivenANonRigidTransformWhenALookupIsMadeThenRefused) {
  std::mt19937_64 rng(37);
  const Grid3 g = make_grid({6, 6, 6}, Vec3(1, 1, 1), 0.0);
  const Sdf sdf = sdf_of(signed_distance(g, random_mask(g, 0.1, rng), clamped(10)));
  const Mat3 r = Eigen::AngleAxisd(0.5, Vec3::UnitY()).toRotationMatrix();
  auto message = [&](const Mat3& m, const Vec3& t) {
    try {
      SdfLookup(sdf, 0, m, t);
    } catch (const SdfError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message(1.01 * r, Vec3::Zero()).find("not a rotation"), std::string::npos);
  EXPECT_NE(message(r * Vec3(1, 1, -1).asDiagonal(), Vec3::Zero()).find("det R = -1"), std::string::npos);
  EXPECT_NE(message(r, Vec3(0, std::nan(""), 0)).find("non-finite"), std::string::npos);
  EXPECT_EQ(message(r, Vec3(0.1, 0, 0)), "(accepted)");
  EXPECT_THROW(SdfLookup(sdf, 2), SdfError);
}

TEST(SdfLookup, GivenPointsOnAndOffTheNodeHullWhenSampledThenOnlyTheHullIsInside) {
  std::mt19937_64 rng(38);
  const Grid3 g = make_grid({7, 8, 9}, Vec3(0.7, 1.3, 2.9), 0.9);
  const Sdf sdf = sdf_of(signed_distance(g, random_mask(g, 0.2, rng), clamped(20)));
  const SdfLookup look(sdf, 1);
  const Vec3 last(6, 7, 8);
  EXPECT_TRUE(look.sample(g.to_lps(Vec3::Zero())).inside);
  EXPECT_TRUE(look.sample(g.to_lps(last)).inside);
  // At the last node the last cell with t = 1 gives the node's value exactly.
  EXPECT_NEAR(look.sample(g.to_lps(last)).value, sdf.fields[1].value(g.voxels() - 1), 1e-12);
  for (int a = 0; a < 3; ++a) {
    EXPECT_FALSE(look.sample(g.to_lps(-1e-6 * Vec3::Unit(a))).inside) << a;
    EXPECT_FALSE(look.sample(g.to_lps(last + 1e-6 * Vec3::Unit(a))).inside) << a;
    EXPECT_FALSE(look.sample(g.to_lps(last + 0.4 * Vec3::Unit(a))).inside) << "the outer half cell is outside";
  }
  const double nan = std::nan(""), inf = kInf;
  EXPECT_FALSE(look.sample(Vec3(nan, 0, 0)).inside);
  EXPECT_FALSE(look.sample(Vec3(0, inf, 0)).inside);
  EXPECT_FALSE(look.sample(Vec3(0, 0, -inf)).inside);
  EXPECT_TRUE(look.index_of(g.to_lps(Vec3(1.5, 2.25, 3))).isApprox(Vec3(1.5, 2.25, 3), 1e-12));
}

TEST(SdfLookup, GivenALookupWhenSampledManyTimesThenNoHeapAllocation) {
  std::mt19937_64 rng(39);
  const Grid3 g = make_grid({16, 16, 16}, Vec3(0.8, 0.8, 0.8), 0.3);
  const Sdf sdf = sdf_of(signed_distance(g, random_mask(g, 0.1, rng), clamped(20)));
  const SdfLookup f32(sdf, 0), i16(sdf, 1, Mat3::Identity(), Vec3(0.1, 0.2, 0.3));
  std::vector<Vec3> xs;
  for (int p = 0; p < 10000; ++p) xs.push_back(g.to_lps(random_index(g, rng)));
  double sum = 0;
  const testing::AllocationScope scope;
  for (const Vec3& x : xs) sum += f32.sample(x).c_lo + i16.sample(1e-3 * x + Vec3(0.1, 0.2, 0.3)).c_lo;
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace pcnl::anatomy
