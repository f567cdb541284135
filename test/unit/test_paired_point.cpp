// Paired-point registration (specs/registration.md §3, tests of §6): the closed-form fit against
// the truth and against an independent Horn (1987) quaternion solve written here, the reflection
// handling and the mirror diagnostic, the §3.4 check values of eq. 46, the configuration and
// distance refusals, leave-one-out, the acceptance limits, the verification touch and the
// zero-heap solve.
#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "src/reg/paired_point.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/fiducial_fixtures.hpp"

namespace pcnl::reg {
namespace {

using testing::check_layout;
using testing::kMm;
using testing::mm3;
using testing::points_mm;
using testing::random_pose;
using testing::touched;

/// Horn, "Closed-form solution of absolute orientation using unit quaternions", JOSA A 4(4),
/// 1987: the unit quaternion maximising Σ y'ᵀ R x' is the eigenvector of the largest eigenvalue
/// of the symmetric 4×4 N built from S = Σ x' y'ᵀ (primes: about the centroids). No SVD.
RigidTransform horn(const Points& x, const Points& y) {
  const Vec3 xm = x.rowwise().mean(), ym = y.rowwise().mean();
  const Mat3 S = (x.colwise() - xm) * (y.colwise() - ym).transpose();
  const double sxx = S(0, 0), sxy = S(0, 1), sxz = S(0, 2), syx = S(1, 0), syy = S(1, 1), syz = S(1, 2), szx = S(2, 0),
               szy = S(2, 1), szz = S(2, 2);
  Eigen::Matrix4d N;
  N << sxx + syy + szz, syz - szy, szx - sxz, sxy - syx,  //
      syz - szy, sxx - syy - szz, sxy + syx, szx + sxz,   //
      szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy,  //
      sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(N);
  const Eigen::Vector4d q = es.eigenvectors().col(3);  // largest eigenvalue last
  const Mat3 R = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).normalized().toRotationMatrix();
  return {R, ym - R * xm};
}

double rotation_angle(const Mat3& a, const Mat3& b) { return Eigen::AngleAxisd(a.transpose() * b).angle(); }

bool says(const Text& t, const char* what) { return std::strstr(t.data(), what) != nullptr; }

TEST(PairedPoint, GIVEN_noise_free_touches_WHEN_fitting_THEN_rotation_and_centroid_match_the_truth) {
  std::mt19937_64 rng(19);
  for (int trial = 0; trial < 50; ++trial) {
    const RigidTransform truth = random_pose(rng);
    const FiducialSet f = touched(check_layout(), truth, 0.0, rng);
    const PairedPointResult r = register_points(f, {}, {});
    ASSERT_EQ(r.status, RegStatus::accepted) << r.reason.data();
    EXPECT_LT(rotation_angle(r.base_from_image.rotation, truth.rotation), 1e-9);
    // The raw translation depends on the image origin; the error at the fiducials' centroid does not.
    EXPECT_LT(testing::error_at(r.base_from_image, truth, r.geometry.centroid), 1e-9);
    EXPECT_LT(r.fre_rms, 1e-9);
  }
}

TEST(PairedPoint, GIVEN_noisy_touches_WHEN_fitting_THEN_umeyama_agrees_with_a_horn_quaternion_solve) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const FiducialSet f = touched(testing::eight_layout(), random_pose(rng), 0.5 * kMm, rng);
    const RigidTransform u = fit_rigid(f.image, f.robot), h = horn(f.image, f.robot);
    EXPECT_LT((u.rotation - h.rotation).cwiseAbs().maxCoeff(), 1e-12) << trial;
    EXPECT_LT((u.translation - h.translation).cwiseAbs().maxCoeff(), 1e-12) << trial;  // [m]
  }
}

TEST(PairedPoint, GIVEN_coplanar_fiducials_with_noise_WHEN_fitting_THEN_the_rotation_is_proper) {
  // Exactly coplanar image points: the cross-covariance's third singular value is noise, and
  // the unconstrained optimum is a reflection in about half the trials — D must flip it.
  std::mt19937_64 rng(3);
  const Points plane = points_mm({{60, 50, 0}, {-60, 50, 0}, {-60, -50, 0}, {60, -50, 0}, {0, 80, 0}, {-90, 0, 0}});
  int corrected = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const FiducialSet f = touched(plane, random_pose(rng), 0.5 * kMm, rng);
    const PairedPointResult r = register_points(f, {}, {});
    ASSERT_TRUE(r.fitted) << r.reason.data();
    const Mat3& R = r.base_from_image.rotation;
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_LT((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NE(r.status, RegStatus::refused) << r.reason.data();  // coplanar: no mirror verdict
    if (r.fre_mirrored >= 0) ++corrected;
  }
  EXPECT_GT(corrected, 20);  // the correction was exercised
}

TEST(PairedPoint, GIVEN_touches_of_a_mirrored_image_WHEN_registering_THEN_the_mirror_diagnostic_refuses) {
  std::mt19937_64 rng(11);
  const RigidTransform truth = random_pose(rng);
  const Mat3 flip = Eigen::Vector3d(-1, 1, 1).asDiagonal();  // image x read with the wrong sign
  const RigidTransform mirrored{truth.rotation * flip, truth.translation};
  FiducialSet f = touched(check_layout(), mirrored, 0.3 * kMm, rng);
  const PairedPointResult r = register_points(f, {}, {});
  EXPECT_EQ(r.status, RegStatus::refused);
  EXPECT_EQ(r.check, RegCheck::mirrored) << r.reason.data();
  EXPECT_TRUE(says(r.reason, "touched points look mirrored relative to the image (left–right flip or handedness?)"))
      << r.reason.data();
  EXPECT_LT(r.fre_mirrored, r.fre_rms / 3);
}

TEST(PairedPoint, GIVEN_touches_of_an_image_read_as_RAS_WHEN_registering_THEN_accepted_as_a_rotation) {
  // An LPS/RAS mix-up, F = diag(−1, −1, 1), is a 180° turn, not a mirror: no residual shows it
  // (hence the verification touch of §3.7), and the mirror diagnostic must not cry wolf.
  std::mt19937_64 rng(12);
  const RigidTransform truth = random_pose(rng);
  const Mat3 F = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  const PairedPointResult r =
      register_points(touched(check_layout(), {truth.rotation * F, truth.translation}, 0.3 * kMm, rng), {}, {});
  EXPECT_EQ(r.status, RegStatus::accepted) << r.reason.data();
  EXPECT_LT(rotation_angle(r.base_from_image.rotation, truth.rotation * F), 0.01);
}

TEST(PairedPoint, GIVEN_the_check_value_layout_WHEN_predicting_TRE_THEN_eq46_gives_the_spec_values) {
  const FiducialGeometry g = fiducial_geometry(check_layout());
  EXPECT_NEAR(predicted_tre(g, mm3(0, 0, -80), 0.3 * kMm) / kMm, 0.1707, 5e-5);
  EXPECT_NEAR(predicted_tre(g, g.centroid, 0.3 * kMm) / kMm, 0.1225, 5e-5);
  EXPECT_NEAR(expected_fre(6, 0.3 * kMm) / kMm, 0.2449, 5e-5);
  EXPECT_NEAR(estimated_fle(6, expected_fre(6, 0.3 * kMm)) / kMm, 0.3, 1e-12);
}

TEST(PairedPoint, GIVEN_any_rotation_of_the_image_WHEN_predicting_TRE_THEN_it_is_unchanged) {
  // Eq. 46 depends only on the target's place relative to the principal axes.
  const Points x = check_layout();
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  Points xr(3, x.cols());
  for (int k = 0; k < x.cols(); ++k) xr.col(k) = R * x.col(k) + mm3(5, -7, 9);
  const double a = predicted_tre(fiducial_geometry(x), mm3(30, -20, -80), 0.3 * kMm);
  const double b = predicted_tre(fiducial_geometry(xr), R * mm3(30, -20, -80) + mm3(5, -7, 9), 0.3 * kMm);
  EXPECT_NEAR(a, b, 1e-15);
}

// ------------------------------------------------------------------ configuration refusals

PairedPointResult register_layout(const Points& image, double fle = 0.3 * kMm, std::uint64_t seed = 5) {
  std::mt19937_64 rng(seed);
  return register_points(touched(image, random_pose(rng), fle, rng), {}, {});
}

TEST(PairedPoint, GIVEN_three_fiducials_WHEN_registering_THEN_refused_for_too_few) {
  const PairedPointResult r = register_layout(points_mm({{60, 50, 0}, {-60, 50, 0}, {0, -70, -40}}));
  EXPECT_EQ(r.check, RegCheck::too_few);
  EXPECT_STREQ(r.reason.data(), "need ≥ 4 fit fiducials (have 3)");
  EXPECT_FALSE(r.fitted);
}

TEST(PairedPoint, GIVEN_collinear_fiducials_WHEN_registering_THEN_refused_as_collinear) {
  const PairedPointResult r = register_layout(points_mm({{-90, 0, 0}, {-30, 1, 0}, {30, -1, 1}, {90, 0, -1}, {150, 1, 0}}));
  EXPECT_EQ(r.status, RegStatus::refused);
  EXPECT_EQ(r.check, RegCheck::collinear) << r.reason.data();
  EXPECT_TRUE(says(r.reason, "nearly on one line")) << r.reason.data();
  EXPECT_TRUE(says(r.reason, "add fiducials off the line")) << r.reason.data();
}

TEST(PairedPoint, GIVEN_a_fiducial_listed_twice_WHEN_registering_THEN_refused_as_a_duplicate) {
  Points x = check_layout();
  x.conservativeResize(3, 7);
  x.col(6) = x.col(2) + mm3(4, 3, 0);  // 5 mm from F3
  const PairedPointResult r = register_layout(x);
  EXPECT_EQ(r.check, RegCheck::duplicate) << r.reason.data();
  EXPECT_STREQ(r.reason.data(), "F3 and F7 are 5.0 mm apart in the image (need ≥ 10 mm): the same fiducial twice?");
}

TEST(PairedPoint, GIVEN_a_tight_cluster_WHEN_registering_THEN_refused_for_too_little_spread) {
  const PairedPointResult r = register_layout(points_mm({{12, 10, 0}, {-12, 10, 0}, {-12, -10, 0}, {12, -10, 0}, {0, 0, 12}}));
  EXPECT_EQ(r.check, RegCheck::too_small) << r.reason.data();
}

TEST(PairedPoint, GIVEN_nearly_coplanar_fiducials_WHEN_registering_THEN_a_warning_and_the_TRE_guard_decides) {
  const PairedPointResult r = register_layout(testing::coplanar_layout());
  EXPECT_EQ(r.status, RegStatus::warning) << r.reason.data();
  EXPECT_EQ(r.check, RegCheck::coplanar);
  EXPECT_TRUE(r.coplanar);
  EXPECT_TRUE(says(r.reason, "nearly in one plane")) << r.reason.data();
  // A target far out of the plane: the predicted-TRE guard refuses.
  std::mt19937_64 rng(5);
  TargetSet far;
  far.points = points_mm({{0, 0, -20}, {0, 0, -150}});
  far.names[1] = "deep stone";
  RegistrationLimits lim;
  lim.max_predicted_tre = 0.5 * kMm;
  const PairedPointResult g = register_points(touched(testing::coplanar_layout(), random_pose(rng), 0.3 * kMm, rng), far, lim);
  EXPECT_EQ(g.check, RegCheck::predicted_tre) << g.reason.data();
  EXPECT_TRUE(says(g.reason, "at deep stone > 0.5")) << g.reason.data();
  far.names[1] = {};
  const PairedPointResult unnamed =
      register_points(touched(testing::coplanar_layout(), random_pose(rng), 0.3 * kMm, rng), far, lim);
  EXPECT_TRUE(says(unnamed.reason, "at target 2 > 0.5")) << unnamed.reason.data();
  EXPECT_LT(g.target_tre[0], lim.max_predicted_tre);
  EXPECT_EQ(g.target_tre_max, g.target_tre[1]);
}

TEST(PairedPoint, GIVEN_two_swapped_labels_WHEN_registering_THEN_the_distance_check_names_both) {
  std::mt19937_64 rng(13);
  FiducialSet f = touched(check_layout(), random_pose(rng), 0.3 * kMm, rng);
  f.robot.col(1).swap(f.robot.col(3));  // F2 and F4 touched in each other's place
  const PairedPointResult r = register_points(f, {}, {});
  EXPECT_EQ(r.check, RegCheck::distances) << r.reason.data();
  EXPECT_FALSE(r.fitted);
  EXPECT_EQ(std::min(r.outlier, r.outlier_other), 1);
  EXPECT_EQ(std::max(r.outlier, r.outlier_other), 3);
  EXPECT_TRUE(says(r.reason, "swapped labels? F2 and F4 each disagree in 4 pairs")) << r.reason.data();
  EXPECT_TRUE(says(r.reason, "mm in the image but")) << r.reason.data();
}

TEST(PairedPoint, GIVEN_one_touch_off_by_5mm_WHEN_checking_distances_THEN_that_fiducial_is_named) {
  std::mt19937_64 rng(17);
  FiducialSet f = touched(testing::eight_layout(), random_pose(rng), 0.3 * kMm, rng);
  f.robot.col(6) += mm3(3, -4, 0);
  f.names = {"A", "B", "C", "D", "E", "F", "lateral", "H"};
  const PairedPointResult r = register_points(f, {}, {});
  EXPECT_EQ(r.check, RegCheck::distances) << r.reason.data();
  EXPECT_EQ(r.outlier, 6);
  EXPECT_EQ(r.outlier_other, -1);
  EXPECT_STREQ(r.outlier_name.data(), "lateral");
  EXPECT_TRUE(says(r.reason, "lateral disagrees in")) << r.reason.data();
}

TEST(PairedPoint, GIVEN_a_single_inconsistent_pair_WHEN_registering_THEN_leave_one_out_settles_which_end_is_off) {
  // One flagged pair alone says only that one of its two ends is off; no swap is claimed.
  std::mt19937_64 rng(19);
  const RigidTransform truth = random_pose(rng);
  FiducialSet f = touched(check_layout(), truth, 0.0, rng);
  // F5 moved 2.5 mm along F1–F5: only that pair's distance changes beyond 2 mm.
  const Vec3 along = (f.robot.col(4) - f.robot.col(0)).normalized();
  f.robot.col(4) += 2.5 * kMm * along;
  const DistanceCheck d = check_distances(f.image, f.robot, 0.5 * kMm);
  ASSERT_EQ(d.inconsistent, 1);
  EXPECT_TRUE(d.ambiguous);
  EXPECT_EQ(d.named_other, -1);
  const PairedPointResult r = register_points(f, {}, {});
  EXPECT_EQ(r.check, RegCheck::distances);
  EXPECT_EQ(r.outlier, 4) << r.reason.data();
  EXPECT_FALSE(says(r.reason, "swapped")) << r.reason.data();
  EXPECT_TRUE(says(r.reason, "F5 disagrees in 1 of 5 pairs and lies")) << r.reason.data();
}

// ------------------------------------------------------------------ leave-one-out

TEST(PairedPoint, GIVEN_one_touch_displaced_3mm_WHEN_leaving_each_out_THEN_that_fiducial_is_named) {
  std::mt19937_64 rng(23);
  std::uniform_int_distribution<int> pick(0, 5);
  std::normal_distribution<double> g(0.0, 1.0);
  const int trials = 200;
  int named = 0, pipeline_named = 0;
  for (int trial = 0; trial < trials; ++trial) {
    FiducialSet f = touched(check_layout(), random_pose(rng), 0.3 * kMm, rng);
    const int k = pick(rng);
    f.robot.col(k) += Vec3(g(rng), g(rng), g(rng)).normalized() * 3.0 * kMm;
    const LeaveOneOut o = leave_one_out(f.image, f.robot, {});
    ASSERT_TRUE(o.ran);
    named += o.named == k;
    const PairedPointResult r = register_points(f, {}, {});  // distances or leave-one-out name it
    pipeline_named += r.status == RegStatus::refused && r.outlier == k;
  }
  EXPECT_GE(named, trials * 95 / 100);
  EXPECT_GE(pipeline_named, trials * 95 / 100);
}

TEST(PairedPoint, GIVEN_clean_touches_WHEN_leaving_each_out_THEN_none_is_flagged_in_95_percent) {
  std::mt19937_64 rng(29);
  const RegistrationLimits lim;  // fle_assumed 0.5 mm, as the touches' FLE
  const int trials = 1000;
  int clean = 0;
  double ratio2 = 0.0;
  int samples = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const FiducialSet f = touched(testing::eight_layout(), random_pose(rng), lim.fle_assumed, rng);
    const LeaveOneOut o = leave_one_out(f.image, f.robot, lim);
    clean += o.flagged == 0;
    for (int k = 0; k < f.size(); ++k, ++samples) ratio2 += std::pow(o.error[k] / o.expected[k], 2);
  }
  EXPECT_GE(clean, trials * 95 / 100);
  // ⟨e_k²⟩ ≈ TRE²₋ₖ(x_k) + FLE²: the expectation is right, not merely generous.
  EXPECT_NEAR(std::sqrt(ratio2 / samples), 1.0, 0.15);
}

TEST(PairedPoint, GIVEN_four_fiducials_WHEN_registering_THEN_leave_one_out_does_not_run) {
  const PairedPointResult r = register_layout(points_mm({{60, 50, 0}, {-60, 50, 10}, {-60, -50, 0}, {0, -70, -40}}));
  EXPECT_EQ(r.status, RegStatus::accepted) << r.reason.data();
  EXPECT_FALSE(r.loo.ran);
}

// ------------------------------------------------------------------ acceptance limits

TEST(PairedPoint, GIVEN_noisy_touches_WHEN_FRE_exceeds_its_limit_THEN_refused_naming_the_worst) {
  RegistrationLimits lim;
  lim.max_fre_rms = 0.2 * kMm;
  std::mt19937_64 rng(31);
  const PairedPointResult r = register_points(touched(check_layout(), random_pose(rng), 0.5 * kMm, rng), {}, lim);
  EXPECT_EQ(r.check, RegCheck::fre_rms) << r.reason.data();
  EXPECT_TRUE(says(r.reason, "mm RMS > 0.2")) << r.reason.data();
  EXPECT_GT(r.fle_estimated, r.fre_rms);
  EXPECT_EQ(r.fle, std::max(lim.fle_assumed, r.fle_estimated));
}

TEST(PairedPoint, GIVEN_one_large_residual_WHEN_checking_the_point_limit_THEN_refused_naming_it) {
  RegistrationLimits lim;
  lim.max_fre_point = 0.3 * kMm;
  lim.max_fre_rms = 0.3 * kMm;
  std::mt19937_64 rng(37);
  const PairedPointResult r = register_points(touched(check_layout(), random_pose(rng), 0.4 * kMm, rng), {}, lim);
  ASSERT_EQ(r.check, RegCheck::fre_point) << r.reason.data();
  EXPECT_GT(r.fre_max, lim.max_fre_point);
  EXPECT_TRUE(says(r.reason, "re-touch it or drop it (register drop F")) << r.reason.data();
}

// ------------------------------------------------------------------ verification

TEST(PairedPoint, GIVEN_a_check_fiducial_WHEN_verifying_THEN_its_RMS_error_matches_the_expectation) {
  std::mt19937_64 rng(41);
  std::normal_distribution<double> g(0.0, 0.5 * kMm / std::sqrt(3.0));
  const Vec3 x_c = mm3(20, -10, -70);
  double sum2 = 0.0, expected2 = 0.0;
  const int trials = 1000;
  for (int trial = 0; trial < trials; ++trial) {
    const RigidTransform truth = random_pose(rng);
    const PairedPointResult r = register_points(touched(check_layout(), truth, 0.5 * kMm, rng), {}, {});
    ASSERT_NE(r.status, RegStatus::refused) << r.reason.data();
    const CheckResult c = verify_check(r, x_c, truth(x_c) + Vec3(g(rng), g(rng), g(rng)), "C1", {});
    ASSERT_EQ(c.error <= 2 * kMm, c.status != RegStatus::refused);
    sum2 += c.error * c.error;
    expected2 += c.expected * c.expected;
  }
  EXPECT_NEAR(std::sqrt(sum2 / expected2), 1.0, 0.1);
}

TEST(PairedPoint, GIVEN_a_check_touch_off_by_3mm_WHEN_verifying_THEN_refused_and_by_1_9mm_a_warning) {
  std::mt19937_64 rng(43);
  const RigidTransform truth = random_pose(rng);
  const PairedPointResult r = register_points(touched(check_layout(), truth, 0.3 * kMm, rng), {}, {});
  ASSERT_EQ(r.status, RegStatus::accepted) << r.reason.data();
  const Vec3 x_c = mm3(20, -10, -70);
  const CheckResult bad = verify_check(r, x_c, truth(x_c) + mm3(0, 3, 0), "C1", {});
  EXPECT_EQ(bad.status, RegStatus::refused);
  EXPECT_TRUE(says(bad.reason, "check fiducial C1 is 3.")) << bad.reason.data();
  EXPECT_TRUE(says(bad.reason, "the registration does not hold here")) << bad.reason.data();
  const CheckResult odd = verify_check(r, x_c, truth(x_c) + mm3(0, 0, 1.9), "C1", {});
  EXPECT_EQ(odd.status, RegStatus::warning) << odd.reason.data();
  EXPECT_GT(odd.ratio, 3.0);
  const CheckResult good = verify_check(r, x_c, truth(x_c) + mm3(0.2, 0, 0), "C1", {});
  EXPECT_EQ(good.status, RegStatus::accepted) << good.reason.data();
  EXPECT_NEAR(good.expected, std::hypot(predicted_tre(r.geometry, x_c, r.fle), r.fle), 1e-15);
}

TEST(PairedPoint, GIVEN_a_refused_registration_WHEN_verifying_THEN_refused) {
  const PairedPointResult r = register_layout(points_mm({{60, 50, 0}, {-60, 50, 0}, {0, -70, -40}}));
  const CheckResult c = verify_check(r, mm3(0, 0, 0), mm3(0, 0, 0), "C1", {});
  EXPECT_EQ(c.status, RegStatus::refused);
  EXPECT_TRUE(says(c.reason, "register solve first")) << c.reason.data();
}

// ------------------------------------------------------------------ no heap

TEST(PairedPoint, GIVEN_16_fiducials_and_targets_WHEN_registering_and_verifying_THEN_nothing_is_allocated) {
  std::mt19937_64 rng(47);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  Points x(3, kMaxFiducials);
  for (int k = 0; k < kMaxFiducials; ++k) x.col(k) = Vec3(u(rng), u(rng), u(rng));
  const RigidTransform truth = random_pose(rng);
  const FiducialSet f = touched(x, truth, 0.3 * kMm, rng);
  TargetSet t;
  t.points = x * 0.5;
  PairedPointResult r;
  CheckResult c;
  {
    testing::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    r = register_points(f, t, {});
    c = verify_check(r, mm3(1, 2, 3), truth(mm3(1, 2, 3)), "C1", {});
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(scope.count(), 0u);
  }
  EXPECT_EQ(r.status, RegStatus::accepted) << r.reason.data();
  EXPECT_TRUE(r.loo.ran);
  EXPECT_NE(c.status, RegStatus::refused) << c.reason.data();
}

TEST(PairedPoint, GIVEN_a_NaN_touch_or_mismatched_counts_WHEN_registering_THEN_refused_without_fitting) {
  std::mt19937_64 rng(53);
  FiducialSet f = touched(check_layout(), random_pose(rng), 0.3 * kMm, rng);
  f.robot(1, 2) = std::nan("");
  PairedPointResult r = register_points(f, {}, {});
  EXPECT_EQ(r.check, RegCheck::not_finite);
  EXPECT_STREQ(r.reason.data(), "F3: the touched position is not a finite number");
  f.robot.conservativeResize(3, 5);
  r = register_points(f, {}, {});
  EXPECT_EQ(r.check, RegCheck::too_many);
  EXPECT_FALSE(r.fitted);
}

}  // namespace
}  // namespace pcnl::reg
