// The geometry module (src/safety/forbidden_region): support functions, the tip query on libccd,
// GJK point distances and the bounded MPR intersection, against closed forms and against
// libccd's own (unbounded) MPR.
#include <ccd/ccd.h>

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "src/safety/forbidden_region.hpp"
#include "src/safety/region_config.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/shapes.hpp"

namespace pcnl::safety {
namespace {

using kin::Vec3;
using pcnl::testing::closed_form_distance;
using pcnl::testing::middle;
using pcnl::testing::sample_curved_shapes;
using pcnl::testing::sample_shapes;

TEST(ForbiddenRegion, AgreesWithClosedFormDistancesForEveryShape) {
  const auto [sphere, box, capsule, cylinder] = sample_shapes();

  const RegionQuery q{64, 0.001};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  int inside = 0, outside = 0;
  for (const ConvexRegion* r : {&sphere, &box, &capsule, &cylinder}) {
    const Vec3 mid = r->shape == Shape::sphere || r->shape == Shape::box ? r->center : 0.5 * (r->p0 + r->p1);
    for (int k = 0; k < 4000; ++k) {
      const Vec3 p = mid + Vec3(u(rng), u(rng), u(rng));
      const double d = closed_form_distance(*r, p) - q.tip_radius;  // distance between surfaces
      if (std::abs(d) < 1e-4) continue;                             // within libccd's tolerance of touching
      const RegionHit h = query(*r, p, q);
      ASSERT_NE(h, RegionHit::undecided) << "shape " << int(r->shape) << " point " << p.transpose();
      EXPECT_EQ(h == RegionHit::inside, d < 0) << "shape " << int(r->shape) << " d=" << d;
      EXPECT_LE(last_query_support_calls(), q.max_iterations + 1);
      (d < 0 ? inside : outside)++;
    }
  }
  EXPECT_GT(inside, 1000);
  EXPECT_GT(outside, 4000);
}

TEST(ForbiddenRegion, ACylinderSupportAlongItsAxisStaysOnTheCap) {
  // Regression: a direction parallel to the axis left rounding noise as the "radial" part,
  // normalised into a point off the cylinder (and GJK then under-estimated distances).
  ConvexRegion c;
  c.shape = Shape::cylinder;
  c.p0 = Vec3(0.15, -0.05, 0.05);
  c.p1 = Vec3(0.25, 0.05, 0.12);
  c.radius = 0.015;
  const Vec3 axis = (c.p1 - c.p0).normalized();
  const Vec3 s = support(c, Vec3(0.00966646, 0.00966646, 0.00676652));
  EXPECT_NEAR((s - c.p0).dot(axis), (c.p1 - c.p0).norm(), 1e-12);
  EXPECT_NEAR(gjk_distance(c, Vec3(0.26268102309801433, 0.050208194976873483, 0.13597181180421805)), 0.0152534, 1e-6);
}

TEST(ForbiddenRegion, DistanceMatchesClosedFormsToWellUnderATenthOfAMillimetre) {
  const auto [sphere, box, capsule, cylinder] = sample_shapes();
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-0.12, 0.12);
  double worst = 0;
  int outside = 0, worst_shape = -1;
  Vec3 worst_p = Vec3::Zero();
  pcnl::testing::AllocationScope scope;
  for (const ConvexRegion* r : {&sphere, &box, &capsule, &cylinder}) {
    const Vec3 mid = r->shape == Shape::sphere || r->shape == Shape::box ? r->center : 0.5 * (r->p0 + r->p1);
    for (int k = 0; k < 3000; ++k) {
      const Vec3 p = mid + Vec3(u(rng), u(rng), u(rng));
      const double exact = std::max(0.0, closed_form_distance(*r, p));
      const double err = std::max(std::abs(gjk_distance(*r, p) - exact), std::abs(distance(*r, p) - exact));
      if (err > worst) worst = err, worst_shape = static_cast<int>(r->shape), worst_p = p;
      outside += exact > 0;
    }
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_LT(worst, 1e-6) << "spec: 0.1 mm; worst on shape " << worst_shape << " at " << worst_p.transpose();
  EXPECT_GT(outside, 8000);
}

TEST(ForbiddenRegion, EllipsoidAndHullSupportsAgreeWithTheirShapes) {
  ConvexRegion e;
  e.shape = Shape::ellipsoid;
  e.center = Vec3(0.1, 0, 0);
  e.half_extents = Vec3(0.03, 0.02, 0.01);
  EXPECT_NEAR(distance(e, Vec3(0.2, 0, 0)), 0.07, 1e-9);  // along a semi-axis
  EXPECT_NEAR(distance(e, Vec3(0.1, 0, 0.05)), 0.04, 1e-9);
  EXPECT_EQ(distance(e, Vec3(0.11, 0.005, 0)), 0.0) << "inside";
  ConvexRegion h;  // the unit-ish tetrahedron
  h.shape = Shape::hull;
  h.hull_count = 4;
  h.hull[0] = {0, 0, 0}, h.hull[1] = {0.1, 0, 0}, h.hull[2] = {0, 0.1, 0}, h.hull[3] = {0, 0, 0.1};
  EXPECT_NEAR(distance(h, Vec3(-0.05, 0.02, 0.02)), 0.05, 1e-9);
  // from (0.1, 0.1, 0.1) to the slanted face x + y + z = 0.1
  EXPECT_NEAR(distance(h, Vec3(0.1, 0.1, 0.1)), (0.3 - 0.1) / std::sqrt(3.0), 1e-9);
  EXPECT_EQ(distance(h, Vec3(0.01, 0.01, 0.01)), 0.0);
}

// ------------------------------------------------------------------ MPR intersection

std::vector<ConvexRegion> every_shape() {
  std::vector<ConvexRegion> v;
  for (const ConvexRegion& r : sample_shapes()) v.push_back(r);
  for (const ConvexRegion& r : sample_curved_shapes()) v.push_back(r);
  return v;
}

const char* shape_of(const ConvexRegion& r) { return shape_name(r.shape); }

ConvexRegion moved(ConvexRegion r, const Vec3& by) {
  r.center += by, r.p0 += by, r.p1 += by;
  for (int i = 0; i < r.hull_count; ++i) {
    for (int k = 0; k < 3; ++k) r.hull[i][k] += by[k];
  }
  return r;
}

ConvexRegion point_region(const Vec3& p) {  // a sphere of radius 0: its support is the point
  ConvexRegion r;
  r.shape = Shape::sphere;
  r.center = p;
  return r;
}

// libccd's MPR as the reference (in mm, like the tip query).
struct CcdObject {
  const ConvexRegion* r;
  double inflate;
};
void ccd_support(const void* o, const ccd_vec3_t* d, ccd_vec3_t* out) {
  const auto* c = static_cast<const CcdObject*>(o);
  const Vec3 dir(d->v[0], d->v[1], d->v[2]);
  const Vec3 s = support(*c->r, dir) + c->inflate * (dir.norm() > 0 ? Vec3(dir.normalized()) : Vec3::Zero());
  for (int k = 0; k < 3; ++k) out->v[k] = s[k] * 1e3;
}
void ccd_center(const void* o, ccd_vec3_t* out) {
  const ConvexRegion& r = *static_cast<const CcdObject*>(o)->r;
  const Vec3 c = middle(r);
  for (int k = 0; k < 3; ++k) out->v[k] = c[k] * 1e3;
}
bool ccd_mpr(const ConvexRegion& a, const ConvexRegion& b, double inflate) {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = ccd_support, ccd.support2 = ccd_support;
  ccd.center1 = ccd_center, ccd.center2 = ccd_center;
  ccd.mpr_tolerance = 1e-9;
  const CcdObject oa{&a, inflate}, ob{&b, 0.0};
  return ccdMPRIntersect(&oa, &ob, &ccd) != 0;
}

TEST(MprIntersect, GrownPointMeetsARegionExactlyWithinItsGjkDistance) {
  // dist(p, R) ≤ r  ⇔  {p} grown by r meets R: the MPR test against the GJK distance, which
  // itself matches the closed forms to 1 µm (above), for all six shapes.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.09, 0.09), rad(0.0005, 0.03);
  int hits = 0, misses = 0;
  for (const ConvexRegion& r : every_shape()) {
    for (int k = 0; k < 3000; ++k) {
      const Vec3 p = middle(r) + Vec3(u(rng), u(rng), u(rng));
      const double d = distance(r, p), grow = rad(rng);
      if (std::abs(d - grow) < 1e-7) continue;  // touching, within rounding
      int calls = 0;
      const RegionHit h = intersect(point_region(p), r, grow, 64, &calls);
      ASSERT_NE(h, RegionHit::undecided) << shape_of(r) << " at " << p.transpose();
      EXPECT_EQ(h == RegionHit::inside, d < grow) << shape_of(r) << " d = " << d << " r = " << grow;
      EXPECT_LE(calls, 3 + 2 * 64);
      (h == RegionHit::inside ? hits : misses)++;
    }
  }
  EXPECT_GT(hits, 1000);
  EXPECT_GT(misses, 8000);
}

TEST(MprIntersect, AgreesWithLibccdsMprAndWithClosedFormsOnShapePairs) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  const std::vector<ConvexRegion> shapes = every_shape();
  int agree = 0, near_touch = 0, hits = 0;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    for (std::size_t j = 0; j < shapes.size(); ++j) {
      for (int k = 0; k < 300; ++k) {
        const ConvexRegion b = moved(shapes[j], middle(shapes[i]) - middle(shapes[j]) + Vec3(u(rng), u(rng), u(rng)));
        const RegionHit h = intersect(shapes[i], b, 0.0);
        ASSERT_NE(h, RegionHit::undecided);
        // Near-touching pairs (deciding flips within ±10 µm of growth) are left to rounding.
        if (intersect(shapes[i], b, 1e-5) != h) {
          ++near_touch;
          continue;
        }
        const bool ours = h == RegionHit::inside;
        EXPECT_EQ(ours, ccd_mpr(shapes[i], b, 0.0)) << shape_of(shapes[i]) << " vs " << shape_of(b) << " case " << k;
        agree += ours == ccd_mpr(shapes[i], b, 0.0);
        hits += ours;
        // Two spheres: the closed form.
        if (shapes[i].shape == Shape::sphere && b.shape == Shape::sphere) {
          EXPECT_EQ(ours, (shapes[i].center - b.center).norm() < shapes[i].radius + b.radius);
        }
      }
    }
  }
  EXPECT_GT(agree, 9000);
  EXPECT_GT(hits, 2000);
  EXPECT_LT(near_touch, 400);
}

TEST(MprIntersect, BoundsItsLoopsAndNeverAllocates) {
  // A point 1 µm clear of a curved surface: the portal creeps toward the surface, one
  // refinement step at a time.
  const ConvexRegion e = sample_curved_shapes()[0];
  const Vec3 dir = e.rotation * Vec3(1, 1, 1).normalized();
  const Vec3 on = support(e, dir);
  const Vec3 n = (on - e.center).normalized();
  const double d = distance(e, on + 0.002 * n);
  const ConvexRegion p = point_region(on + 0.002 * n);
  int undecided = 0, decided_at = -1;
  pcnl::testing::AllocationScope scope;
  for (int bound = 1; bound <= 40; ++bound) {
    int calls = 0;
    const RegionHit h = intersect(p, e, d - 1e-6, bound, &calls);
    EXPECT_LE(calls, 3 + 2 * bound) << "bound " << bound;
    if (h == RegionHit::undecided) {
      ++undecided;
    } else {
      EXPECT_EQ(h, RegionHit::outside) << "bound " << bound;
      if (decided_at < 0) decided_at = bound;
    }
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(undecided, 0) << "a 1-step bound should leave this pair undecided";
  EXPECT_GT(decided_at, 1);
  EXPECT_EQ(intersect(p, e, d - 1e-6, 64), RegionHit::outside);
  EXPECT_EQ(intersect(p, e, d + 1e-6, 64), RegionHit::inside);
}

}  // namespace
}  // namespace pcnl::safety
