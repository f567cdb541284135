#include "src/safety/forbidden_region.hpp"

#include <ccd/ccd.h>

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace pcnl::safety {

namespace {

thread_local int g_support_calls = 0;

// libccd's tolerances are absolute (CCD_EPS on squared lengths): in metres a thin simplex near
// the surface of a centimetre-sized shape looks degenerate and GJK gives up with "no
// intersection". The query therefore runs in millimetres.
constexpr double kScale = 1e3;

struct TipObject {
  kin::Vec3 center;
  double radius;
};

kin::Vec3 to_eigen(const ccd_vec3_t* v) { return {v->v[0], v->v[1], v->v[2]}; }
void to_ccd(const kin::Vec3& p, ccd_vec3_t* out) {  // metres in, millimetres out
  out->v[0] = p.x() * kScale;
  out->v[1] = p.y() * kScale;
  out->v[2] = p.z() * kScale;
}

kin::Vec3 unit_or_zero(const kin::Vec3& v) {
  const double n = v.norm();
  return n > 1e-300 ? kin::Vec3(v / n) : kin::Vec3::Zero();
}

void support_tip(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  ++g_support_calls;
  const auto* t = static_cast<const TipObject*>(obj);
  to_ccd(t->center + t->radius * unit_or_zero(to_eigen(dir)), out);
}

void support_region(const void* obj, const ccd_vec3_t* dir_c, ccd_vec3_t* out) {
  to_ccd(support(*static_cast<const ConvexRegion*>(obj), to_eigen(dir_c)), out);
}

/// The point of the affine hull of y[0..k) nearest the origin, if it lies strictly inside
/// their convex hull (barycentric weights > 0); false otherwise.
bool project_affine(const kin::Vec3* y, int k, kin::Vec3& v, double* lambda) {
  // Fixed-size algebra only (k ≤ 3): no allocation.
  if (k == 1) return v = y[0], lambda[0] = 1, true;
  if (k == 2) {
    const kin::Vec3 e = y[1] - y[0];
    const double ee = e.squaredNorm();
    if (ee < 1e-30) return false;
    const double t = -y[0].dot(e) / ee;
    lambda[0] = 1 - t, lambda[1] = t;
    if (!(t > 1e-12 && t < 1 - 1e-12)) return false;
    v = y[0] + t * e;
    return true;
  }
  const kin::Vec3 e1 = y[1] - y[0], e2 = y[2] - y[0];
  Eigen::Matrix2d A;
  A << e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2);
  const double det = A.determinant();
  if (std::abs(det) < 1e-30) return false;
  const Eigen::Vector2d mu = A.inverse() * Eigen::Vector2d(-y[0].dot(e1), -y[0].dot(e2));
  lambda[0] = 1 - mu.sum(), lambda[1] = mu[0], lambda[2] = mu[1];
  for (int i = 0; i < 3; ++i) {
    if (!(lambda[i] > 1e-12)) return false;
  }
  v = y[0] + mu[0] * e1 + mu[1] * e2;
  return true;
}

}  // namespace

kin::Vec3 support(const ConvexRegion& r, const kin::Vec3& dir) noexcept {
  switch (r.shape) {
    case Shape::sphere: return r.center + r.radius * unit_or_zero(dir);
    case Shape::box: {
      const kin::Vec3 local = r.rotation.transpose() * dir;
      const kin::Vec3 corner(local.x() >= 0 ? r.half_extents.x() : -r.half_extents.x(),
                             local.y() >= 0 ? r.half_extents.y() : -r.half_extents.y(),
                             local.z() >= 0 ? r.half_extents.z() : -r.half_extents.z());
      return r.center + r.rotation * corner;
    }
    case Shape::capsule: {
      const kin::Vec3& end = dir.dot(r.p1 - r.p0) >= 0 ? r.p1 : r.p0;
      return end + r.radius * unit_or_zero(dir);
    }
    case Shape::cylinder: {
      const kin::Vec3 axis = unit_or_zero(r.p1 - r.p0);
      const kin::Vec3& end = dir.dot(axis) >= 0 ? r.p1 : r.p0;
      // Along the axis the radial part is rounding noise, not a direction: any cap point is
      // a support point then, and the centre is the safe one.
      kin::Vec3 radial = dir - dir.dot(axis) * axis;
      radial -= radial.dot(axis) * axis;
      if (radial.norm() <= 1e-9 * dir.norm()) return end;
      return end + r.radius * radial.normalized();
    }
    case Shape::ellipsoid: {  // x = c + R·diag(a)·u with u the unit vector along diag(a)·Rᵀ·d
      const kin::Vec3 local = r.half_extents.cwiseProduct(r.rotation.transpose() * dir);
      return r.center + r.rotation * r.half_extents.cwiseProduct(unit_or_zero(local));
    }
    case Shape::hull: {
      int best = 0;
      double bd = -1e300;
      for (int i = 0; i < r.hull_count; ++i) {
        const double d = r.hull[i][0] * dir.x() + r.hull[i][1] * dir.y() + r.hull[i][2] * dir.z();
        if (d > bd) bd = d, best = i;
      }
      return r.hull_count > 0 ? kin::Vec3(r.hull[best][0], r.hull[best][1], r.hull[best][2]) : r.center;
    }
  }
  return r.center;
}

double gjk_distance(const ConvexRegion& region, const kin::Vec3& p, int max_iterations) noexcept {
  // GJK on the Minkowski difference C − {p}: the simplex's nearest point to the origin by
  // trying every sub-simplex (at most 15), a new support point opposite it, until it stops
  // improving. Positions are shifted to p, so the origin is the query point.
  kin::Vec3 W[4];
  int n = 1;
  W[0] = support(region, kin::Vec3(1, 0, 0)) - p;
  kin::Vec3 v = W[0];
  for (int it = 0; it < max_iterations; ++it) {
    const double vv = v.squaredNorm();
    if (vv < 1e-24) return 0.0;  // the point is on or in the region
    const kin::Vec3 w = support(region, -v) - p;
    if (vv - v.dot(w) <= 1e-12 * vv + 1e-20) return std::sqrt(vv);  // no progress: v is it
    W[n++] = w;
    // Nearest point over all non-empty subsets containing the new point (Johnson's idea).
    double best = 1e300;
    kin::Vec3 bv = v;
    int bmask = 0;
    for (int mask = 1; mask < (1 << n); ++mask) {
      if (!(mask & (1 << (n - 1)))) continue;
      kin::Vec3 y[4];
      int k = 0;
      for (int i = 0; i < n; ++i) {
        if (mask & (1 << i)) y[k++] = W[i];
      }
      double lam[4];
      kin::Vec3 c;
      if (k == 4) {  // the tetrahedron itself: does it contain the origin?
        Eigen::Matrix3d M;
        M << y[1] - y[0], y[2] - y[0], y[3] - y[0];
        if (std::abs(M.determinant()) > 1e-30) {
          const kin::Vec3 mu = M.inverse() * (-y[0]);
          if ((mu.array() >= 0).all() && mu.sum() <= 1) return 0.0;
        }
        continue;
      }
      if (!project_affine(y, k, c, lam)) continue;
      if (c.squaredNorm() < best) best = c.squaredNorm(), bv = c, bmask = mask;
    }
    if (bmask == 0) return std::sqrt(vv);  // degenerate: keep the last answer
    int k = 0;
    for (int i = 0; i < n; ++i) {
      if (bmask & (1 << i)) W[k++] = W[i];
    }
    n = k;
    v = bv;
  }
  return v.norm();
}

double distance(const ConvexRegion& r, const kin::Vec3& p, int max_iterations) noexcept {
  switch (r.shape) {
    case Shape::sphere: return std::max(0.0, (p - r.center).norm() - r.radius);
    case Shape::box: {
      const kin::Vec3 q = (r.rotation.transpose() * (p - r.center)).cwiseAbs() - r.half_extents;
      return q.cwiseMax(0.0).norm();
    }
    case Shape::capsule: {
      const kin::Vec3 ab = r.p1 - r.p0;
      const double t = std::clamp((p - r.p0).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      return std::max(0.0, (p - (r.p0 + t * ab)).norm() - r.radius);
    }
    case Shape::cylinder: {
      const kin::Vec3 ab = r.p1 - r.p0;
      const double len = ab.norm();
      const double h = (p - r.p0).dot(ab) / len;
      const double radial = (p - r.p0 - (h / len) * ab).norm() - r.radius;
      const double axial = std::max(-h, h - len);
      return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0));
    }
    case Shape::ellipsoid:
    case Shape::hull: break;
  }
  return gjk_distance(r, p, max_iterations);
}

RegionHit intersect(const ConvexRegion& a, const ConvexRegion& b, double inflate, int max_iterations,
                    int* support_calls) noexcept {
  // Everything happens in the Minkowski difference D = (a ⊕ sphere(inflate)) − b: the regions
  // meet exactly when D contains the origin.
  using V = kin::Vec3;
  int calls = 0;
  auto s = [&](const V& d) {
    ++calls;
    return V(support(a, d) + inflate * unit_or_zero(d) - support(b, -d));
  };
  auto done = [&](RegionHit h) {
    if (support_calls) *support_calls = calls;
    return h;
  };
  const int bound = max_iterations > 0 ? max_iterations : 1;
  // A point deep inside D: the difference of interior points.
  auto interior = [](const ConvexRegion& r) {
    if (r.shape == Shape::capsule || r.shape == Shape::cylinder) return V(0.5 * (r.p0 + r.p1));
    return r.center;
  };
  V v0 = interior(a) - interior(b);
  const double scale = std::max({v0.norm(), a.radius + b.radius + inflate, a.half_extents.norm() + b.half_extents.norm(), 1e-3});
  const double eps = 1e-12 * scale;
  if (v0.norm() < eps) v0 = V(eps, 0, 0);  // the origin is (almost) the interior point: the test below decides
  // Phase 1: find a portal (v1, v2, v3) that the ray from v0 through the origin passes through.
  V v1 = s(-v0);
  if (v1.dot(-v0) < 0) return done(RegionHit::outside);  // D lies entirely beyond the origin
  V n = v1.cross(v0);
  if (n.squaredNorm() < eps * eps * scale * scale) return done(RegionHit::inside);  // origin on segment v0 v1
  V v2 = s(n);
  if (v2.dot(n) < 0) return done(RegionHit::outside);
  n = (v1 - v0).cross(v2 - v0);
  if (n.dot(v0) > 0) std::swap(v1, v2), n = -n;
  V v3;
  bool portal = false;
  for (int it = 0; it < bound; ++it) {
    v3 = s(n);
    if (v3.dot(n) < 0) return done(RegionHit::outside);
    if (v1.cross(v3).dot(v0) < 0) {
      v2 = v3, n = (v1 - v0).cross(v3 - v0);
      continue;
    }
    if (v3.cross(v2).dot(v0) < 0) {
      v1 = v3, n = (v3 - v0).cross(v2 - v0);
      continue;
    }
    portal = true;
    break;
  }
  if (!portal) return done(RegionHit::undecided);
  // Phase 2: refine the portal toward the surface of D along the ray.
  for (int it = 0; it < bound; ++it) {
    n = (v2 - v1).cross(v3 - v1);
    const double nn = n.norm();
    if (nn < eps * eps) return done(RegionHit::inside);  // degenerate portal through the origin
    n /= nn;
    if (n.dot(v1) >= 0) return done(RegionHit::inside);  // the origin is inside the portal
    const V v4 = s(n);
    if (v4.dot(n) < 0) return done(RegionHit::outside);            // beyond D's support plane
    if ((v4 - v3).dot(n) <= eps) return done(RegionHit::outside);  // surface reached, origin outside
    const V t = v4.cross(v0);
    if (v1.dot(t) > 0) {
      if (v2.dot(t) > 0) v1 = v4;
      else v3 = v4;
    } else {
      if (v3.dot(t) > 0) v2 = v4;
      else v1 = v4;
    }
  }
  return done(RegionHit::undecided);
}

RegionHit query(const ConvexRegion& region, const kin::Vec3& tip, const RegionQuery& q) noexcept {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = support_region;
  ccd.support2 = support_tip;
  ccd.max_iterations = static_cast<unsigned long>(q.max_iterations > 0 ? q.max_iterations : 1);
  const TipObject t{tip, q.tip_radius};
  g_support_calls = 0;
  if (ccdGJKIntersect(&region, &t, &ccd)) return RegionHit::inside;
  // One support call before the loop and one per iteration: all used means "no answer".
  return g_support_calls > q.max_iterations ? RegionHit::undecided : RegionHit::outside;
}

int last_query_support_calls() noexcept { return g_support_calls; }

}  // namespace pcnl::safety
