// The refusals of specs/registration.md §2.3 (each with the text a person acts on), the design
// checks, and the two-point axis of §2.2 B.
#include <cmath>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "src/kinematics/chain.hpp"
#include "src/reg/pivot.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/pivot_fixture.hpp"

namespace pcnl::reg {
namespace {

using test::cone;
using test::cross_tilts;
using test::PivotTruth;
using test::seated;
using ::testing::HasSubstr;

constexpr double kMm = 1e-3;
const double kTouchSigma = 0.3 * kMm / std::sqrt(3.0);  // 0.3 mm 3-D RMS

PivotResult calibrate(const PivotPoses& poses, AxisMethod axis = AxisMethod::two_point, const CalibrationLimits& lim = {}) {
  return calibrate_pivot(poses, lim, test::straight_design(), axis);
}

/// The second point of the two-point method, checked against the design tip advanced by Δ.
PivotResult calibrate_far(const PivotPoses& poses, double advance) {
  return calibrate_pivot(poses, CalibrationLimits{}, advanced(test::straight_design(), advance), AxisMethod::two_point);
}

TEST(PivotRefusal, ThreePosesAreTooFew) {
  // GIVEN 3 poses  WHEN calibrated  THEN refused, saying how many are needed
  std::vector<Mat3> r = cone(3, 30);
  const PivotResult res = calibrate(seated(r, PivotTruth{}));
  EXPECT_FALSE(res.accepted());
  EXPECT_EQ(res.failed, PivotCheck::poses);
  EXPECT_EQ(res.reason, "need ≥ 4 poses (have 3)");
}

TEST(PivotRefusal, PosesAllEqualAreTooSimilar) {
  // GIVEN 6 copies of one pose  WHEN calibrated  THEN refused: no rotation between them
  const std::vector<Mat3> r(6, test::flange_down());
  const PivotResult res = calibrate(seated(r, PivotTruth{}));
  EXPECT_EQ(res.failed, PivotCheck::spread);
  EXPECT_THAT(res.reason, HasSubstr("poses too similar: largest rotation between poses 0° (need ≥ 30°)"));
}

TEST(PivotRefusal, SpinAboutTheShaftOnlyLeavesTheAxialTipUnobservable) {
  // GIVEN 6 poses spun about the tool's shaft only (up to ±75°: spread passes)
  std::vector<Mat3> r;
  for (int k = 0; k < 6; ++k) {
    r.push_back(test::flange_down() * Eigen::AngleAxisd(kin::deg_to_rad(-75.0 + 30.0 * k), Vec3::UnitZ()).toRotationMatrix());
  }
  const PivotResult res = calibrate(seated(r, PivotTruth{}));
  // THEN refused by the conditioning (ς = 0 < 0.2) with the advice to tilt
  EXPECT_LT(res.geometry.conditioning, 0.2);
  EXPECT_EQ(res.failed, PivotCheck::conditioning);
  EXPECT_THAT(res.reason, HasSubstr("rotations share one axis (ς = 0.00 < 0.2): tilt the tool in a second direction"));
}

TEST(PivotRefusal, ASpreadOfTwentyDegreesIsRefused) {
  // GIVEN 4 poses tilted ±10° about two axes (largest relative rotation 20°)
  const PivotResult res = calibrate(seated(cross_tilts(10), PivotTruth{}));
  // THEN refused, quoting the spread and the need
  EXPECT_EQ(res.failed, PivotCheck::spread);
  EXPECT_EQ(res.reason, "poses too similar: largest rotation between poses 20° (need ≥ 30°)");
}

TEST(PivotRefusal, ATwoMillimetreSlipInOnePoseIsNamed) {
  // GIVEN 8 poses with seating noise, the tip of pose 5 slipped by 2 mm
  std::mt19937_64 rng(11);
  PivotPoses poses = seated(cone(8, 30), PivotTruth{}, kTouchSigma, rng);
  poses.pose[4].translation += Vec3(0.0, 2.0 * kMm, 0.0);
  const PivotResult res = calibrate(poses);
  // THEN refused, naming pose 5 (1-based) and what to do
  EXPECT_FALSE(res.accepted());
  EXPECT_EQ(res.outlier, 4);
  EXPECT_THAT(res.reason, HasSubstr("pose 5 is off by"));
  EXPECT_THAT(res.reason, HasSubstr("drop it or re-seat the tip"));
  EXPECT_GT(res.loo[4], 1.5 * kMm);
}

TEST(PivotRefusal, ASlipTheFitAbsorbsIsJudgedAgainstTheOtherPoses) {
  // GIVEN 8 poses, pose 3 slipped by 0.9 mm: its own residual stays under the 1 mm limit
  std::mt19937_64 rng(12);
  PivotPoses poses = seated(cone(8, 30), PivotTruth{}, kTouchSigma, rng);
  poses.pose[2].translation += Vec3(0.0, 0.9 * kMm, 0.0);
  const PivotResult res = calibrate(poses);
  // THEN its deviation from the fit of the others (> 1 mm) refuses it, by name
  EXPECT_LT(res.residual_max, 1.0 * kMm);
  EXPECT_EQ(res.failed, PivotCheck::outlier);
  EXPECT_THAT(res.reason, HasSubstr("pose 3 is off by "));
  EXPECT_GT(res.loo[2], 1.0 * kMm);
}

TEST(PivotRefusal, ASmallSlipIsAcceptedWithAWarningNamingThePose) {
  // GIVEN 8 poses seated to 0.1 mm 3-D RMS, pose 6 slipped by 0.7 mm (within every limit, yet
  // apart from the others)
  std::mt19937_64 rng(12);
  PivotPoses poses = seated(cone(8, 30), PivotTruth{}, 0.1 * kMm / std::sqrt(3.0), rng);
  poses.pose[5].translation += Vec3(0.0, 0.7 * kMm, 0.0);
  const PivotResult res = calibrate(poses);
  // THEN accepted, and the warning names it (nothing is dropped)
  EXPECT_TRUE(res.accepted()) << res.reason;
  EXPECT_EQ(res.outlier, 5);
  EXPECT_THAT(res.warning, HasSubstr("pose 6 deviates by"));
}

TEST(PivotRefusal, ANaNJointMakesItsPoseRefused) {
  // GIVEN 6 poses from forward kinematics, joint 2 of pose 3 NaN
  const kin::Chain chain(pcnl::testing::robot_config().chain);
  PivotPoses poses;
  for (int k = 0; k < 6; ++k) {
    kin::Joints q;
    q << 0.1 * k, 0.2, 0.3, 0.2 * k, 0.5 + 0.1 * k, 0.3 * k;
    if (k == 2) q[1] = std::numeric_limits<double>::quiet_NaN();
    kin::ChainState s;
    chain.forward(q, 0.0, s);
    poses.add({s.flange_rotation, s.flange_position});
  }
  const PivotResult res = calibrate(poses);
  // THEN refused before solving, naming the pose
  EXPECT_EQ(res.failed, PivotCheck::finite);
  EXPECT_THAT(res.reason, HasSubstr("pose 3 is not a number"));
}

TEST(PivotRefusal, AResidualAboveTheLimitIsRefused) {
  // GIVEN seating noise of 1.5 mm 3-D RMS on every pose (no single slip)
  std::mt19937_64 rng(2);
  const PivotResult res = calibrate(seated(cone(10, 40), PivotTruth{}, 1.5 * kMm / std::sqrt(3.0), rng));
  // THEN refused by the residual, quoting it against the limit
  EXPECT_EQ(res.failed, PivotCheck::residual);
  EXPECT_THAT(res.reason, HasSubstr("residual "));
  EXPECT_THAT(res.reason, HasSubstr(" > "));
}

TEST(PivotRefusal, AnUncertainTipIsRefusedNamingItsAxis) {
  // GIVEN the 4-pose check layout with noise and a tight tip σ limit (0.05 mm)
  CalibrationLimits lim;
  lim.max_tip_sigma = 0.05 * kMm;
  std::mt19937_64 rng(4);
  const PivotResult res = calibrate(seated(cross_tilts(30), PivotTruth{}, kTouchSigma, rng), AxisMethod::two_point, lim);
  // THEN refused along a flange direction ⟂ the tilt axes' plane's complement, with the advice
  EXPECT_EQ(res.failed, PivotCheck::tip_sigma);
  EXPECT_THAT(res.reason, HasSubstr("tip uncertain along flange "));
  EXPECT_THAT(res.reason, HasSubstr("tilt about axes ⟂ to it"));
}

TEST(PivotDesign, ATipFarFromTheDesignIsRefused) {
  // GIVEN a true tip 21 mm beyond the design tip (a wrong cap)
  PivotTruth truth;
  truth.tip = Vec3(0.0, 0.0, 0.171);
  const PivotResult res = calibrate(seated(cone(8, 30), truth));
  // THEN refused with the spec's text
  EXPECT_EQ(res.failed, PivotCheck::design);
  EXPECT_EQ(res.reason, "tip 21 mm from the design tip (tolerance 10): wrong tool, cap or divot?");
}

TEST(PivotDesign, TheDesignAxisMethodRefusesATipOffTheDesignLine) {
  // GIVEN a true tip 2 mm off the design shaft line (within the 10 mm design tolerance)
  PivotTruth truth;
  truth.tip = Vec3(0.002, 0.0, 0.150);
  const PivotPoses poses = seated(cone(8, 30), truth);
  // WHEN the axis method is "design"  THEN refused; with two-point the tip alone is accepted
  const PivotResult design = calibrate(poses, AxisMethod::design);
  EXPECT_EQ(design.failed, PivotCheck::design);
  EXPECT_THAT(design.reason, HasSubstr("off the design shaft line"));
  EXPECT_TRUE(calibrate(poses, AxisMethod::two_point).accepted());
}

/// Two pivot calibrations 40 mm apart along a true axis 1° off the design.
struct TwoPoint {
  PivotResult near, far;
  Vec3 axis;
};

TwoPoint two_point(std::mt19937_64& rng, double advance, int poses = 8) {
  TwoPoint tp;
  tp.axis = Eigen::AngleAxisd(kin::deg_to_rad(1.0), Vec3::UnitX()) * Vec3::UnitZ();
  PivotTruth near, far;
  near.tip = Vec3(0.001, 0.0, 0.150);
  far.tip = near.tip + advance * tp.axis;
  tp.near = calibrate(seated(cone(poses, 45), near, kTouchSigma, rng));
  tp.far = calibrate_far(seated(cone(poses, 45), far, kTouchSigma, rng), advance);
  return tp;
}

TEST(PivotAxis, TwoPointsFortyMillimetresApartGiveTheAxisWithinPointThreeDegrees) {
  // GIVEN 400 two-point calibrations (12 poses ±45° for each point, 0.3 mm 3-D RMS), advance 40 mm
  std::mt19937_64 rng(40);
  const DesignTool design = test::straight_design();
  double err2 = 0.0, worst = 0.0, sigma2 = 0.0;
  int accepted = 0;
  constexpr int kTrials = 400;
  for (int k = 0; k < kTrials; ++k) {
    const TwoPoint tp = two_point(rng, 0.040, 12);
    const AxisResult a = calibrate_axis(tp.near, tp.far, 0.040, design, CalibrationLimits{});
    const double err = std::acos(std::clamp(a.axis.dot(tp.axis), -1.0, 1.0));
    err2 += err * err, worst = std::max(worst, err), sigma2 += a.sigma * a.sigma;
    accepted += a.accepted();
  }
  const double rms = std::sqrt(err2 / kTrials), sigma_u = std::sqrt(sigma2 / kTrials);
  std::printf(
      "[two-point axis] %d trials, 40 mm, 12 poses ±45°, σ_touch 0.3 mm: RMS angle error %.3f°, worst %.3f°, "
      "RMS σ_u %.3f° (per direction; the angle's RMS is √2 times), accepted %d\n",
      kTrials, kin::rad_to_deg(rms), kin::rad_to_deg(worst), kin::rad_to_deg(sigma_u), accepted);
  // THEN the RMS angle error is within 0.3°, σ_u (per direction ⟂ u) predicts it as √2·σ_u within
  // 15 %, and nearly every calibration passes the checks
  EXPECT_LT(kin::rad_to_deg(rms), 0.3);
  EXPECT_NEAR(rms / (std::sqrt(2.0) * sigma_u), 1.0, 0.15);
  EXPECT_GT(accepted, kTrials * 95 / 100);
}

TEST(PivotAxis, AnAdvanceOffByOneMillimetreIsRefused) {
  // GIVEN the tip moved 40 mm, the advance declared as 41 mm
  std::mt19937_64 rng(41);
  const TwoPoint tp = two_point(rng, 0.040);
  const AxisResult a = calibrate_axis(tp.near, tp.far, 0.041, test::straight_design(), CalibrationLimits{});
  // THEN refused: the point did not move along the axis
  EXPECT_FALSE(a.accepted());
  EXPECT_THAT(a.reason, HasSubstr("did not move along the axis"));
}

TEST(PivotAxis, AnAxisFarFromTheDesignIsRefused) {
  // GIVEN noise-free calibrations along an axis 4.2° off the design
  PivotTruth near, far;
  near.tip = Vec3(0.0, 0.0, 0.150);
  far.tip = near.tip + 0.040 * (Eigen::AngleAxisd(kin::deg_to_rad(4.2), Vec3::UnitY()) * Vec3::UnitZ());
  const AxisResult a = calibrate_axis(calibrate(seated(cone(8, 30), near)), calibrate_far(seated(cone(8, 30), far), 0.040), 0.040,
                                      test::straight_design(), CalibrationLimits{});
  // THEN refused with the spec's text
  EXPECT_EQ(a.reason, "axis 4.2° from the design axis: bent shaft or wrong mount");
}

TEST(PivotAxis, TheRollReferenceIsFlangeXUnlessXLiesAlongTheAxis) {
  // GIVEN an axis along flange z, and one along flange x  THEN x, resp. y, projected ⟂ u
  EXPECT_LT((roll_reference(Vec3::UnitZ()) - Vec3::UnitX()).norm(), 1e-15);
  EXPECT_LT((roll_reference(Vec3::UnitX()) - Vec3::UnitY()).norm(), 1e-15);
  const Vec3 u = Vec3(1, 0, 1).normalized();
  EXPECT_NEAR(roll_reference(u).dot(u), 0.0, 1e-15);
}

}  // namespace
}  // namespace pcnl::reg
