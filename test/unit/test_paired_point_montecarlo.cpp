// The Fitzpatrick check of specs/registration.md §6: 1000 simulated registrations per layout and
// FLE (seeded; a uniformly random true pose per trial, isotropic touch noise of 3-D RMS FLE),
// the observed RMS TRE at the target and at two off-centre points against eq. 46, the RMS FRE
// against √(1 − 2/N)·FLE (eq. 10), and the FRE–TRE correlation, which theory and simulation put
// near zero (Fitzpatrick 2009; Danilchenko & Fitzpatrick 2011). Statistical margin: TRE² over
// 1000 trials has a relative standard error of 2.6–4.5 % (the RMS half that), so 10 % is more
// than 4 standard errors. The table is printed for the lead to quote.
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "src/reg/paired_point.hpp"
#include "test/support/fiducial_fixtures.hpp"

namespace pcnl::reg {
namespace {

using testing::kMm;
using testing::mm3;

constexpr int kTrials = 1000;

struct Layout {
  const char* name;
  Points image;
  double tolerance;  ///< relative, on RMS TRE: 10 %, 20 % for the nearly coplanar N = 4
};

const auto& kPoints = testing::check_points();
constexpr int kPointCount = testing::kCheckPointCount;

struct Outcome {
  std::array<double, kPointCount> expected{}, observed{};
  double fre_expected = 0.0, fre_observed = 0.0;
  double rho = 0.0;  ///< Pearson ρ(FRE, TRE at the target)
};

Outcome simulate(const Points& image, double fle, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const FiducialGeometry g = fiducial_geometry(image);
  const int n = static_cast<int>(image.cols());
  Outcome o;
  std::array<double, kPointCount> sum2{};
  double fre2 = 0.0;
  std::vector<double> fre(kTrials), tre(kTrials);
  std::array<double, kMaxFiducials> rk{};
  for (int t = 0; t < kTrials; ++t) {
    const RigidTransform truth = testing::random_pose(rng);
    const FiducialSet f = testing::touched(image, truth, fle, rng);
    const RigidTransform est = fit_rigid(f.image, f.robot);
    fre[t] = fiducial_residuals(est, f.image, f.robot, rk.data());
    fre2 += fre[t] * fre[t];
    for (int p = 0; p < kPointCount; ++p) {
      const double e = testing::error_at(est, truth, kPoints[p].r);
      sum2[p] += e * e;
      if (p == 0) tre[t] = e;
    }
  }
  for (int p = 0; p < kPointCount; ++p) {
    o.expected[p] = predicted_tre(g, kPoints[p].r, fle);
    o.observed[p] = std::sqrt(sum2[p] / kTrials);
  }
  o.fre_expected = expected_fre(n, fle);
  o.fre_observed = std::sqrt(fre2 / kTrials);
  o.rho = testing::pearson(fre, tre);
  return o;
}

TEST(PairedPointMonteCarlo,
     GIVEN_1000_registrations_per_layout_and_FLE_WHEN_comparing_THEN_eq46_eq10_hold_and_FRE_says_nothing_of_TRE) {
  const Layout layouts[] = {{"N = 4 nearly coplanar", testing::coplanar_layout(), 0.20},
                            {"N = 6 check layout", testing::check_layout(), 0.10},
                            {"N = 8", testing::eight_layout(), 0.10}};
  std::printf("\nFitzpatrick check: %d registrations per row, a random true pose and isotropic touch noise per trial\n", kTrials);
  std::printf("%-7s %-3s %-24s %16s %17s %7s\n", "FLE mm", "N", "point", "expected TRE mm", "observed RMS mm", "ratio");
  std::uint64_t seed = 1;
  for (const double fle : {0.3 * kMm, 0.5 * kMm}) {
    for (const Layout& l : layouts) {
      const int n = static_cast<int>(l.image.cols());
      const Outcome o = simulate(l.image, fle, seed++);
      for (int p = 0; p < kPointCount; ++p) {
        const double ratio = o.observed[p] / o.expected[p];
        std::printf("%-7.2f %-3d %-24s %16.4f %17.4f %7.3f\n", fle / kMm, n, kPoints[p].name, o.expected[p] / kMm,
                    o.observed[p] / kMm, ratio);
        EXPECT_NEAR(ratio, 1.0, l.tolerance) << l.name << ", FLE " << fle / kMm << " mm, " << kPoints[p].name;
      }
      const double fre_ratio = o.fre_observed / o.fre_expected;
      std::printf("%-7.2f %-3d %-24s %16.4f %17.4f %7.3f\n", fle / kMm, n, "FRE, sqrt(1-2/N)*FLE", o.fre_expected / kMm,
                  o.fre_observed / kMm, fre_ratio);
      std::printf("%-7.2f %-3d %-24s %16s %17.3f\n", fle / kMm, n, "rho(FRE, TRE at target)", "", o.rho);
      EXPECT_NEAR(fre_ratio, 1.0, 0.10) << l.name << ", FLE " << fle / kMm << " mm";
      EXPECT_LT(std::abs(o.rho), 0.1) << l.name << ", FLE " << fle / kMm << " mm";
    }
  }
}

TEST(PairedPointMonteCarlo, GIVEN_the_check_layout_WHEN_simulating_THEN_the_centroid_TRE_is_FLE_over_root_N) {
  // At the centroid eq. 46 reduces to FLE/√N, exact for the linearised problem.
  const Points x = testing::check_layout();
  const FiducialGeometry g = fiducial_geometry(x);
  std::mt19937_64 rng(99);
  double sum2 = 0.0;
  for (int t = 0; t < kTrials; ++t) {
    const RigidTransform truth = testing::random_pose(rng);
    const FiducialSet f = testing::touched(x, truth, 0.3 * kMm, rng);
    sum2 += std::pow(testing::error_at(fit_rigid(f.image, f.robot), truth, g.centroid), 2);
  }
  EXPECT_NEAR(std::sqrt(sum2 / kTrials) / (0.3 * kMm / std::sqrt(6.0)), 1.0, 0.10);
}

}  // namespace
}  // namespace pcnl::reg
