#include "test/support/shapes.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace pcnl::testing {

using kin::Vec3;
using safety::ConvexRegion;
using safety::Shape;

double closed_form_distance(const ConvexRegion& r, const Vec3& p) {
  switch (r.shape) {
    case Shape::sphere: return (p - r.center).norm() - r.radius;
    case Shape::box: {
      const Vec3 local = r.rotation.transpose() * (p - r.center);
      const Vec3 q = local.cwiseAbs() - r.half_extents;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case Shape::capsule: {
      const Vec3 ab = r.p1 - r.p0;
      const double t = std::clamp((p - r.p0).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      return (p - (r.p0 + t * ab)).norm() - r.radius;
    }
    case Shape::ellipsoid:
    case Shape::hull: return NAN;  // no closed form used here
    case Shape::cylinder: {
      const Vec3 ab = r.p1 - r.p0;
      const double len = ab.norm();
      const Vec3 a = ab / len;
      const double h = (p - r.p0).dot(a);
      const double radial = (p - r.p0 - h * a).norm() - r.radius;
      const double axial = std::max(-h, h - len);
      return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0)) + std::min(std::max(radial, axial), 0.0);
    }
  }
  return 0;
}

std::array<ConvexRegion, 4> sample_shapes() {
  std::array<ConvexRegion, 4> r;
  r[0].shape = Shape::sphere;
  r[0].center = Vec3(0.1, 0.0, 0.1);
  r[0].radius = 0.03;
  r[1].shape = Shape::box;
  r[1].center = Vec3(0.2, 0.05, 0.1);
  r[1].half_extents = Vec3(0.04, 0.02, 0.01);
  r[1].rotation = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  r[2].shape = Shape::capsule;
  r[2].p0 = Vec3(0.15, -0.05, 0.05);
  r[2].p1 = Vec3(0.25, 0.05, 0.12);
  r[2].radius = 0.015;
  r[3] = r[2];
  r[3].shape = Shape::cylinder;
  return r;
}

std::array<ConvexRegion, 2> sample_curved_shapes() {
  std::array<ConvexRegion, 2> r;
  r[0].shape = Shape::ellipsoid;
  r[0].center = Vec3(0.12, -0.02, 0.08);
  r[0].half_extents = Vec3(0.04, 0.025, 0.015);
  r[0].rotation = Eigen::AngleAxisd(0.9, Vec3(-1, 1, 2).normalized()).toRotationMatrix();
  r[1].shape = Shape::hull;
  const double pts[8][3] = {{0.20, 0.00, 0.05}, {0.26, 0.01, 0.06}, {0.21, 0.06, 0.04},  {0.25, 0.05, 0.09},
                            {0.22, 0.02, 0.11}, {0.19, 0.04, 0.08}, {0.24, -0.01, 0.10}, {0.23, 0.03, 0.07}};
  r[1].hull_count = 8;
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < 8; ++i) {
    r[1].hull[i] = {pts[i][0], pts[i][1], pts[i][2]};
    mean += Vec3(pts[i][0], pts[i][1], pts[i][2]);
  }
  r[1].center = mean / 8;
  return r;
}

Vec3 middle(const ConvexRegion& r) {
  return r.shape == Shape::capsule || r.shape == Shape::cylinder ? Vec3(0.5 * (r.p0 + r.p1)) : r.center;
}

}  // namespace pcnl::testing
