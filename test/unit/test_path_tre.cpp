// The predicted TRE along a path (src/reg/path_tre.hpp): eq. 46 at each sample equals
// reg::predicted_tre there (itself checked against the §3.4 check values in
// test_paired_point.cpp), the worst sample and its arc length, the FLE chosen (the estimated
// one only when larger), the invariance under the registration's rigid motion, and the refusal text.
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/reg/path_tre.hpp"

namespace pcnl::reg {
namespace {

constexpr double kMm = 1e-3;
Vec3 mm3(double x, double y, double z) { return Vec3(x, y, z) * kMm; }

FiducialGeometry check_layout() {  // §3.4: (±60, ±50, 0) and (0, ±70, −40) mm
  Points x(3, 6);
  x << 60, -60, 60, -60, 0, 0, 50, 50, -50, -50, 70, -70, 0, 0, 0, 0, -40, -40;
  x *= kMm;
  return fiducial_geometry(x);
}

std::vector<Vec3> line(const Vec3& a, const Vec3& b, int n) {
  std::vector<Vec3> p;
  for (int k = 0; k <= n; ++k) p.push_back(a + (b - a) * (static_cast<double>(k) / n));
  return p;
}

TEST(PathTre, GivenTheCheckLayoutWhenEvaluatedAlongAPathThroughTheCentroidThenEachSampleIsEq46AndTheWorstIsTheFarEnd) {
  const FiducialGeometry g = check_layout();
  const std::vector<Vec3> path = line(mm3(0, 0, 40), mm3(0, 0, -80), 120);  // entry above, target at the §3.4 check point
  const PathTre p = predicted_tre_along(g, 0.3 * kMm, 0.1 * kMm, 2.0 * kMm, path.data(), static_cast<int>(path.size()));
  ASSERT_TRUE(p.evaluated);
  EXPECT_EQ(p.samples, 121);
  EXPECT_EQ(p.fiducials, 6);
  EXPECT_FALSE(p.fle_estimated);
  EXPECT_DOUBLE_EQ(p.fle, 0.3 * kMm);
  EXPECT_NEAR(p.target / kMm, 0.1707, 5e-5) << "the §3.4 check value at (0, 0, −80) mm";
  EXPECT_DOUBLE_EQ(p.entry, predicted_tre(g, path.front(), p.fle));
  EXPECT_EQ(p.at_sample, 120);
  EXPECT_NEAR(p.at_s / kMm, 120.0, 1e-9);
  EXPECT_NEAR(p.length / kMm, 120.0, 1e-9);
  double worst = 0;
  for (const Vec3& q : path) worst = std::max(worst, predicted_tre(g, q, p.fle));
  EXPECT_DOUBLE_EQ(p.max, worst);
  EXPECT_FALSE(p.exceeds());
}

TEST(PathTre, GivenAnEstimatedFleLargerThanTheAssumedWhenEvaluatedThenTheEstimateIsUsedAndSaid) {
  const FiducialGeometry g = check_layout();
  const Vec3 r = mm3(10, 20, -30);
  const PathTre p = predicted_tre_along(g, 0.3 * kMm, 0.9 * kMm, 2.0 * kMm, &r, 1);
  EXPECT_TRUE(p.fle_estimated);
  EXPECT_DOUBLE_EQ(p.max, predicted_tre(g, r, 0.9 * kMm));
}

TEST(PathTre, GivenARigidMotionWhenGeometryAndPathAreMovedTogetherThenTheFiguresAreTheSame) {
  const FiducialGeometry g = check_layout();
  const std::vector<Vec3> path = line(mm3(30, -20, 60), mm3(-40, 90, -120), 50);
  Rigid t;
  t.rotation = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  t.translation = mm3(200, -50, 140);
  std::vector<Vec3> moved;
  for (const Vec3& q : path) moved.push_back(t(q));
  const PathTre a = predicted_tre_along(g, 0.5 * kMm, 0.0, 2.0 * kMm, path.data(), static_cast<int>(path.size()));
  const PathTre b =
      predicted_tre_along(moved_geometry(g, t), 0.5 * kMm, 0.0, 2.0 * kMm, moved.data(), static_cast<int>(moved.size()));
  EXPECT_NEAR(a.max, b.max, 1e-15);
  EXPECT_EQ(a.at_sample, b.at_sample);
  EXPECT_NEAR(a.at_s, b.at_s, 1e-12);
}

TEST(PathTre, GivenNoSamplesOrNoFiducialsWhenEvaluatedThenItIsNotEvaluatedAndNeverExceeds) {
  const FiducialGeometry g = check_layout();
  EXPECT_FALSE(predicted_tre_along(g, 0.5 * kMm, 0, 2 * kMm, nullptr, 0).evaluated);
  const Vec3 r = Vec3::Zero();
  const PathTre none = predicted_tre_along(FiducialGeometry{}, 0.5 * kMm, 0, 2 * kMm, &r, 1);
  EXPECT_FALSE(none.evaluated);
  EXPECT_FALSE(none.exceeds());
  char text[256];
  path_tre_refusal(none, text, sizeof text);
  EXPECT_STREQ(text, "");
}

TEST(PathTre, GivenCollinearFiducialsWhenEvaluatedThenTheTreIsInfiniteAndRefused) {
  Points x(3, 4);
  x << 0, 10, 20, 30, 0, 0, 0, 0, 0, 0, 0, 0;
  x *= kMm;
  const std::vector<Vec3> path = line(mm3(0, 0, 50), mm3(0, 0, -50), 10);
  const PathTre p = predicted_tre_along(fiducial_geometry(x), 0.5 * kMm, 0, 2 * kMm, path.data(), static_cast<int>(path.size()));
  EXPECT_TRUE(std::isinf(p.max));
  EXPECT_TRUE(p.exceeds());
}

TEST(PathTre, GivenAPathAboveTheLimitWhenTheRefusalIsWrittenThenItNamesTheValueTheDistanceAlongThePathAndTheLimit) {
  const FiducialGeometry g = check_layout();
  const std::vector<Vec3> path = line(mm3(0, 0, 300), mm3(0, 0, 0), 300);  // the entry far out: the worst
  const PathTre p = predicted_tre_along(g, 0.5 * kMm, 0, 0.5 * kMm, path.data(), static_cast<int>(path.size()));
  ASSERT_TRUE(p.exceeds());
  EXPECT_EQ(p.at_sample, 0);
  char text[256];
  path_tre_refusal(p, text, sizeof text);
  char want[128];
  std::snprintf(want, sizeof want, "predicted TRE %.2f mm at 0.0 mm along the selected path (the entry) > max_predicted_tre_mm 0.50",
                p.max / kMm);
  EXPECT_NE(std::string(text).find(want), std::string::npos) << text;
  EXPECT_NE(std::string(text).find("FLE 0.50 mm assumed, 6 fit fiducials"), std::string::npos) << text;
}

}  // namespace
}  // namespace pcnl::reg
