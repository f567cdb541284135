// The pivot ("4-point TCP") calibration of specs/registration.md §2.1 against its own closed form,
// the spec's check value (4 poses ±30° about two perpendicular axes) and simulated seating.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "src/reg/pivot.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/pivot_fixture.hpp"

namespace pcnl::reg {
namespace {

using test::cone;
using test::cross_tilts;
using test::PivotTruth;
using test::seated;

constexpr double kMm = 1e-3;

PivotResult calibrate(const PivotPoses& poses, const CalibrationLimits& lim = {}) {
  return calibrate_pivot(poses, lim, test::straight_design(), AxisMethod::two_point);
}

TEST(PivotSolve, NoiseFreePosesGiveTheTipAndDivotWithin1e9) {
  // GIVEN 8 noise-free poses in a ±30° cone about a tip seated in a divot
  const PivotTruth truth;
  const PivotResult r = calibrate(seated(cone(8, 30), truth));
  // THEN the solve recovers both, the residuals vanish, and the calibration is accepted
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_LT((r.tip - truth.tip).norm(), 1e-9);
  EXPECT_LT((r.divot - truth.divot).norm(), 1e-9);
  EXPECT_LT(r.residual_rms, 1e-9);
  EXPECT_EQ(r.outlier, -1);
}

TEST(PivotSolve, QrAndTheClosedFormAgreeWithin1e12) {
  // GIVEN noisy poses (0.3 mm 3-D RMS seating error)
  std::mt19937_64 rng(7);
  const PivotPoses poses = seated(cone(8, 30), PivotTruth{}, 0.3 * kMm / std::sqrt(3.0), rng);
  // WHEN solved by column-pivoting QR and by the closed form
  Vec3 t_qr, p_qr, t_cf, p_cf;
  ASSERT_TRUE(solve_pivot(poses, -1, t_qr, p_qr));
  ASSERT_TRUE(solve_pivot_closed_form(poses, t_cf, p_cf));
  // THEN the two least-squares optima coincide
  EXPECT_LT((t_qr - t_cf).norm(), 1e-12);
  EXPECT_LT((p_qr - p_cf).norm(), 1e-12);
}

TEST(PivotGeometry, TheSpecCheckValueOfFourPosesTiltedThirtyDegreesAboutTwoAxes) {
  // GIVEN 4 poses tilted ±30° about two perpendicular axes (spec §2.1 check value)
  std::mt19937_64 rng(3);
  const PivotPoses poses = seated(cross_tilts(30), PivotTruth{}, 0.1 * kMm, rng);
  // WHEN the geometry and the fit's covariance are computed
  const PivotGeometry g = pivot_geometry(poses);
  const PivotResult r = calibrate(poses);
  // THEN s = (0.933, 0.933, 0.866), ς = 0.259, λ = (0.129, 0.129, 0.25), tip σ = 1.39·σ_e
  EXPECT_NEAR(g.s[0], 0.933, 5e-4);
  EXPECT_NEAR(g.s[1], 0.933, 5e-4);
  EXPECT_NEAR(g.s[2], 0.866, 5e-4);
  EXPECT_NEAR(g.conditioning, 0.259, 5e-4);
  EXPECT_NEAR(g.lambda[0], 0.129, 1e-3);
  EXPECT_NEAR(g.lambda[1], 0.129, 1e-3);
  EXPECT_NEAR(g.lambda[2], 0.250, 1e-3);
  EXPECT_NEAR(r.tip_sigma[0] / r.sigma, 1.39, 5e-3);
  EXPECT_NEAR(kin::rad_to_deg(g.spread), 60.0, 1e-9);
}

TEST(PivotMonteCarlo, TipErrorAndResidualsMatchTheirPredictions) {
  // GIVEN 1000 calibrations of 8 poses in a ±30° cone, σ_touch 0.3 mm 3-D RMS
  constexpr int kTrials = 1000, kPoses = 8;
  const double sigma = 0.3 * kMm / std::sqrt(3.0);
  const PivotTruth truth;
  const auto rotations = cone(kPoses, 30);
  std::mt19937_64 rng(20261218);
  double err2 = 0.0, res2 = 0.0, sigma_hat = 0.0;
  int accepted = 0, named = 0;
  for (int k = 0; k < kTrials; ++k) {
    const PivotResult r = calibrate(seated(rotations, truth, sigma, rng));
    err2 += (r.tip - truth.tip).squaredNorm();
    res2 += r.residual_rms * r.residual_rms;
    sigma_hat += r.sigma;
    accepted += r.accepted();
    named += r.outlier >= 0;
  }
  // THEN the RMS tip error is √trace Cov(t̂) = σ·√trace (N·(I − R̄ᵀR̄))⁻¹ within 15 %, and the residual
  // RMS √((3N − 6)/N)·σ within 10 %
  const PivotGeometry g = pivot_geometry(seated(rotations, truth));
  double trace = 0.0;
  for (int i = 0; i < 3; ++i) trace += sigma * sigma / (kPoses * g.lambda[i]);
  const double tip_rms = std::sqrt(err2 / kTrials), tip_pred = std::sqrt(trace);
  const double res_rms = std::sqrt(res2 / kTrials), res_pred = std::sqrt((3.0 * kPoses - 6.0) / kPoses) * sigma;
  std::printf("[pivot Monte Carlo] %d trials, %d poses, ±30° cone, σ_touch 0.3 mm 3-D RMS (σ %.4f mm per axis)\n", kTrials,
              kPoses, sigma / kMm);
  std::printf("  tip error RMS %.4f mm, predicted √trace Cov %.4f mm (ratio %.3f)\n", tip_rms / kMm, tip_pred / kMm,
              tip_rms / tip_pred);
  std::printf("  residual RMS %.4f mm, predicted √((3N−6)/N)·σ %.4f mm (ratio %.3f); mean σ̂ %.4f mm\n", res_rms / kMm,
              res_pred / kMm, res_rms / res_pred, sigma_hat / kTrials / kMm);
  std::printf("  ς %.3f, spread %.1f°, accepted %d/%d, a pose named (warning) in %d\n", g.conditioning, kin::rad_to_deg(g.spread),
              accepted, kTrials, named);
  EXPECT_NEAR(tip_rms / tip_pred, 1.0, 0.15);
  EXPECT_NEAR(res_rms / res_pred, 1.0, 0.10);
}

TEST(PivotSolve, ThirtyTwoPosesSolveWithoutTouchingTheHeap) {
  // GIVEN 32 noisy poses (the fixed capacity)
  std::mt19937_64 rng(5);
  const PivotPoses poses = seated(cone(kMaxPivotPoses, 30), PivotTruth{}, 0.1 * kMm, rng);
  const CalibrationLimits lim;
  const DesignTool design = test::straight_design();
  // WHEN the whole calibration runs (solve, leave-one-out over 32 re-solves, covariance, checks)
  Eigen::internal::set_is_malloc_allowed(false);  // Eigen's own allocations assert (builds with asserts)
  pcnl::testing::AllocationScope scope;
  const PivotResult r = calibrate_pivot(poses, lim, design, AxisMethod::two_point);
  const auto allocations = scope.count();
  Eigen::internal::set_is_malloc_allowed(true);
  // THEN it accepts and allocated nothing
  EXPECT_TRUE(r.accepted()) << r.reason;
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace pcnl::reg
