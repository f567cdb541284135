// The clamped cubic B-spline against independent forms: the Bézier (Bernstein) curve for four
// control points, central differences for both derivatives, zero curvature on a line and 1/R
// on a circle-like curve, and arc lengths of a line and of a numerically integrated curve.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "src/plan/bspline.hpp"

namespace pcnl::plan {
namespace {

TEST(BSpline, FourControlPointsAreTheBezierCurve) {
  const std::vector<Vec3> P = {Vec3(0, 0, 0), Vec3(0.01, 0.02, 0), Vec3(0.03, 0.02, 0.01), Vec3(0.04, 0, 0.02)};
  const BSpline s(P);
  for (double u = 0; u <= 1.0; u += 0.05) {
    const double a = 1 - u;
    const Vec3 b = a * a * a * P[0] + 3 * a * a * u * P[1] + 3 * a * u * u * P[2] + u * u * u * P[3];
    EXPECT_LT((s.point(u) - b).norm(), 1e-15) << u;
  }
  EXPECT_EQ(s.point(0), P.front());
  EXPECT_LT((s.point(1) - P.back()).norm(), 1e-15);
}

TEST(BSpline, DerivativesMatchCentralDifferences) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u01(-0.05, 0.05);
  std::vector<Vec3> P;
  for (int i = 0; i < 9; ++i) P.emplace_back(0.01 * i + u01(rng), u01(rng), u01(rng));
  const BSpline s(P);
  double w1 = 0, w2 = 0;
  for (double u = 0.01; u < 0.99; u += 0.0137) {
    const double h = 1e-6;
    w1 = std::max(w1, ((s.point(u + h) - s.point(u - h)) / (2 * h) - s.d1(u)).norm());
    w2 = std::max(w2, ((s.d1(u + h) - s.d1(u - h)) / (2 * h) - s.d2(u)).norm());
  }
  EXPECT_LT(w1, 1e-7);
  EXPECT_LT(w2, 1e-5);
}

TEST(BSpline, CurvatureAndLengthOfALineAndOfACurve) {
  const BSpline line(
      {Vec3(0, 0, 0), Vec3(0.01, 0.01, 0.01), Vec3(0.03, 0.03, 0.03), Vec3(0.05, 0.05, 0.05), Vec3(0.06, 0.06, 0.06)});
  EXPECT_NEAR(line.length(), std::sqrt(3.0) * 0.06, 1e-10);
  for (double u = 0; u <= 1; u += 0.1) EXPECT_NEAR(line.curvature(u), 0.0, 1e-9);
  // A spline through points of a circle of radius 0.05 hugs it: curvature ≈ 20 1/m mid-way.
  std::vector<Vec3> P;
  for (int i = 0; i < 40; ++i) P.emplace_back(0.05 * std::cos(i * 0.05), 0.05 * std::sin(i * 0.05), 0.0);
  const BSpline arc(P);
  EXPECT_NEAR(arc.curvature(0.5), 20.0, 0.2);
  double brute = 0;
  for (int k = 0; k < 200000; ++k) brute += (arc.point((k + 1) / 200000.0) - arc.point(k / 200000.0)).norm();
  EXPECT_NEAR(arc.length(), brute, 1e-9);
  EXPECT_THROW(BSpline({Vec3::Zero(), Vec3::Ones(), Vec3::Zero()}), std::invalid_argument);
}

}  // namespace
}  // namespace pcnl::plan
