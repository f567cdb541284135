// Targets and the entry patch from distance fields (specs/imaging-anatomy.md §3; tests of §7.11
// on synthetic shapes with known answers): components largest first under 26-connectivity,
// the centroid rule and its fallback to the deepest point for a branched stone, the deepest
// point of a sphere at its centre, an infundibulum-like principal axis, and the skin patch of
// a known cylinder (centre on the skin, outward normal within a degree, u cranial, extents) and
// its refusals (no skin in reach, the patch at the grid's edge).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/targets.hpp"

namespace pcnl::anatomy {
namespace {

Grid3 grid(const Index3& dims, double h, const Vec3& origin = Vec3::Zero()) {
  Grid3 g;
  g.dims = dims;
  g.axes = Mat3::Identity() * h;
  g.origin = origin;
  return g;
}

/// The Sdf of one mask (int16, floor) on g: inside(p) of each node's centre [mm].
Sdf sdf_of(const Grid3& g, const std::function<bool(const Vec3&)>& inside) {
  std::vector<std::uint8_t> mask(g.voxels(), 0);
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i)
        mask[g.linear(i, j, k)] = inside(g.to_lps(Vec3(double(i), double(j), double(k)))) ? 1 : 0;
  EdtOptions o;
  o.clamp_mm = 60;
  const SignedDistance s = signed_distance(g, mask, o);
  Sdf out;
  out.grid = g;
  out.clamp_mm = s.clamp_mm;
  out.algorithm = s.algorithm;
  out.fields.push_back(make_field("f", s.phi, Encoding::int16));
  return out;
}

TEST(Targets, GivenThreeBlobsWhenComponentsAreFoundThenLargestFirstWithTheirCentroids) {
  const Grid3 g = grid({40, 30, 30}, 1.0);
  const Sdf s = sdf_of(g, [](const Vec3& p) {
    return (p - Vec3(8, 8, 8)).norm() <= 3.2 || (p - Vec3(25, 15, 15)).norm() <= 6.1 || (p - Vec3(30, 5, 25)).norm() <= 1.0;
  });
  const std::vector<Component> c = components(s, 0);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_GT(c[0].voxels, c[1].voxels);
  EXPECT_GT(c[1].voxels, c[2].voxels);
  EXPECT_LT((c[0].centroid - Vec3(25, 15, 15)).norm(), 1e-9);  // symmetric about a node
  EXPECT_LT((c[1].centroid - Vec3(8, 8, 8)).norm(), 1e-9);
  EXPECT_EQ(c[2].voxels, 7u);  // the node and its 6 neighbours at distance 1
  EXPECT_LT((c[0].deepest - Vec3(25, 15, 15)).norm(), 1e-9);
  EXPECT_LT(c[0].deepest_phi, -5.0);
}

TEST(Targets, GivenTwoVoxelsTouchingAtACornerWhenComponentsAreFoundThenTheyAreOne) {
  const Grid3 g = grid({6, 6, 6}, 1.0);
  const Sdf s = sdf_of(g, [](const Vec3& p) {
    return (p - Vec3(2, 2, 2)).norm() < 0.1 || (p - Vec3(3, 3, 3)).norm() < 0.1;  // 26-neighbours only
  });
  ASSERT_EQ(components(s, 0).size(), 1u);
  EXPECT_EQ(components(s, 0)[0].voxels, 2u);
}

TEST(Targets, GivenASphereStoneWhenTheCentroidRuleIsUsedThenTheCentreWithinHalfAVoxel) {
  const Grid3 g = grid({50, 50, 50}, 0.8, Vec3(-20.3, -19.9, -20.1));
  const Vec3 c0(0.13, -0.27, 0.31);
  const Sdf s = sdf_of(g, [&](const Vec3& p) { return (p - c0).norm() <= 6.0; });
  const std::vector<Component> c = components(s, 0);
  ASSERT_EQ(c.size(), 1u);
  const TargetPoint t = target_point(s, 0, c[0], TargetRule::centroid);
  EXPECT_EQ(t.used, TargetRule::centroid);
  EXPECT_TRUE(t.warning.empty());
  EXPECT_LT((t.point - c0).norm(), 0.4);
  const TargetPoint d = target_point(s, 0, c[0], TargetRule::deepest);
  EXPECT_EQ(d.used, TargetRule::deepest);
  EXPECT_LT((d.point - c0).norm(), 0.8 * std::sqrt(3.0) / 2 + 1e-9);  // a node of the centre's cell
}

TEST(Targets, GivenABranchedStoneWhoseCentroidIsOutsideWhenTheCentroidRuleIsUsedThenTheDeepestPointWithAWarning) {
  const Grid3 g = grid({60, 40, 40}, 0.8);
  // A bent chain of three balls: the centroid lies in the bend's hollow, outside every ball.
  const Vec3 a(10, 10, 16), b(24, 22, 16), c(38, 10, 16);
  const auto capsule = [](const Vec3& p, const Vec3& p0, const Vec3& p1, double r) {
    const Vec3 d = p1 - p0;
    const double t = std::clamp((p - p0).dot(d) / d.squaredNorm(), 0.0, 1.0);
    return (p - (p0 + t * d)).norm() <= r;
  };
  const Sdf s = sdf_of(g, [&](const Vec3& p) {
    return (p - a).norm() <= 4.0 || (p - b).norm() <= 5.0 || (p - c).norm() <= 3.0 || capsule(p, a, b, 1.5) || capsule(p, b, c, 1.5);
  });
  const std::vector<Component> comps = components(s, 0);
  ASSERT_EQ(comps.size(), 1u);
  const TargetPoint t = target_point(s, 0, comps[0], TargetRule::centroid);
  EXPECT_EQ(t.used, TargetRule::deepest);
  EXPECT_NE(t.warning.find("deepest point is used"), std::string::npos) << t.warning;
  EXPECT_LT((t.point - b).norm(), 1.0) << "the largest ball's centre";
}

TEST(Targets, GivenAnElongatedCupWhenThePrincipalAxisIsTakenThenItFollowsTheLongAxis) {
  const Grid3 g = grid({50, 50, 50}, 1.0);
  const Vec3 axis = Vec3(1, 2, 0.5).normalized(), c0(25, 25, 25);
  const Sdf s = sdf_of(g, [&](const Vec3& p) {
    const Vec3 d = p - c0;
    const double along = d.dot(axis), across = (d - along * axis).norm();
    return std::fabs(along) <= 12 && across <= 3.5;
  });
  const std::vector<Component> c = components(s, 0);
  ASSERT_EQ(c.size(), 1u);
  const Vec3 ax = principal_axis(s, 0, c[0]);
  EXPECT_GT(std::fabs(ax.dot(axis)), std::cos(3.0 * M_PI / 180));
  EXPECT_LT((inside_centroid(s, 0) - c0).norm(), 0.5);
}

// The body: a cylinder along z (S), radius 60 mm about (0, 0); the back faces +y (posterior).
Sdf body() {
  const Grid3 g = grid({90, 90, 60}, 1.5, Vec3(-67, -67, -44));
  return sdf_of(g, [](const Vec3& p) { return std::hypot(p.x(), p.y()) <= 60.0; });
}

TEST(Targets, GivenACylinderBodyWhenTheEntryPatchIsFittedThenItLiesOnTheSkinFacingOutward) {
  const Sdf s = body();
  const EntryPatchFit f = fit_entry_patch(s, 0, Vec3(0, 62, 0), 25);
  // The skin (the zero set of φ, midway between the last inside and the first outside centre)
  // is within ½h of the true r = 60 mm; the normal is +y, u is +S.
  EXPECT_NEAR(std::hypot(f.center.x(), f.center.y()), 60.0, 0.75 + 1e-9);
  EXPECT_GT(f.normal.dot(Vec3::UnitY()), std::cos(2.0 * M_PI / 180)) << f.normal.transpose();
  EXPECT_GT(f.u_axis.dot(Vec3::UnitZ()), std::cos(1.0 * M_PI / 180));
  EXPECT_NEAR(f.v_axis.dot(f.normal.cross(f.u_axis)), 1.0, 1e-12);
  EXPECT_GT(f.half_u, 20.0);
  EXPECT_LE(f.half_u, 25.0 + 1e-9);
  EXPECT_GT(f.points, 100u);
  EXPECT_LT(f.planarity, 6.0);
  bool ok = false;
  const Vec3 p = project_to_surface(s, 0, Vec3(1, 65, 3), ok);
  EXPECT_TRUE(ok);
  EXPECT_NEAR(std::hypot(p.x(), p.y()), 60.0, 0.75 + 1e-9);
  project_to_surface(s, 0, Vec3(0, 70, 3), ok);  // outside the grid (y ≤ 66.5)
  EXPECT_FALSE(ok);
}

TEST(Targets, GivenAPatchFarFromTheSkinOrAtTheGridsEdgeWhenFittedThenRefusedWithWhy) {
  const Sdf s = body();
  try {
    fit_entry_patch(s, 0, Vec3(0, 0, 0), 20);
    FAIL() << "no skin within 20 mm of the axis";
  } catch (const SdfError& e) {
    EXPECT_NE(std::string(e.what()).find("no skin within 20.0 mm"), std::string::npos) << e.what();
  }
  try {
    fit_entry_patch(s, 0, Vec3(0, 60, 40), 15);  // the grid ends at z = 44.5
    FAIL() << "the patch reaches the edge of the grid";
  } catch (const SdfError& e) {
    EXPECT_NE(std::string(e.what()).find("reaches the edge of the grid"), std::string::npos) << e.what();
  }
  EXPECT_THROW(components(s, 3), SdfError);
}

}  // namespace
}  // namespace pcnl::anatomy
