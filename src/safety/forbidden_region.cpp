#include "src/safety/forbidden_region.hpp"

#include <ccd/ccd.h>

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
  const auto* r = static_cast<const ConvexRegion*>(obj);
  const kin::Vec3 dir = to_eigen(dir_c);
  kin::Vec3 p = r->center;
  switch (r->shape) {
    case Shape::sphere:
      p = r->center + r->radius * unit_or_zero(dir);
      break;
    case Shape::box: {
      const kin::Vec3 local = r->rotation.transpose() * dir;
      const kin::Vec3 corner(local.x() >= 0 ? r->half_extents.x() : -r->half_extents.x(),
                             local.y() >= 0 ? r->half_extents.y() : -r->half_extents.y(),
                             local.z() >= 0 ? r->half_extents.z() : -r->half_extents.z());
      p = r->center + r->rotation * corner;
      break;
    }
    case Shape::capsule: {
      const kin::Vec3& end = dir.dot(r->p1 - r->p0) >= 0 ? r->p1 : r->p0;
      p = end + r->radius * unit_or_zero(dir);
      break;
    }
    case Shape::cylinder: {
      const kin::Vec3 axis = unit_or_zero(r->p1 - r->p0);
      const kin::Vec3& end = dir.dot(axis) >= 0 ? r->p1 : r->p0;
      p = end + r->radius * unit_or_zero(dir - dir.dot(axis) * axis);
      break;
    }
  }
  to_ccd(p, out);
}

}  // namespace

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
