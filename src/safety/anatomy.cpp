#include "src/safety/anatomy.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::safety {

namespace {

double segment_point_distance(const kin::Vec3& a, const kin::Vec3& b, const kin::Vec3& p) {
  const kin::Vec3 ab = b - a;
  const double ll = ab.squaredNorm();
  const double t = ll > 0 ? std::clamp((p - a).dot(ab) / ll, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Whether the segment a-b lies outside the box grown by `grow` along one of the box's own face
// axes: then it cannot meet the box grown by a sphere of that radius (which that slab holds).
// Exact as a cull, and it prunes the big walls and floors whose bounding spheres hold the
// whole workspace.
bool outside_box_slabs(const ConvexRegion& r, const kin::Vec3& a, const kin::Vec3& b, double grow) {
  const kin::Vec3 la = r.rotation.transpose() * (a - r.center), lb = r.rotation.transpose() * (b - r.center);
  for (int k = 0; k < 3; ++k) {
    const double lim = r.half_extents[k] + grow;
    if (std::min(la[k], lb[k]) > lim || std::max(la[k], lb[k]) < -lim) return true;
  }
  return false;
}

// The shapes whose point distance has a closed form (forbidden_region.cpp): the tip alone is
// decided by it exactly, without the MPR loop.
bool closed_form(Shape s) { return s == Shape::sphere || s == Shape::box || s == Shape::capsule || s == Shape::cylinder; }

// The obstacle class nearest where a trace stopped: argmin_c (φ_c − m_c), the class that set ψ
// there (up to interpolation). One lookup per kept class, on a trip only.
void name_class(const ImagedAnatomy& im, AnatomyHit& h) {
  if (h.trace.verdict == anatomy::ShaftVerdict::outside) return;
  double best = 1e300;
  for (int c = 0; c < im.class_count; ++c) {
    const ImagedClass& k = im.classes[static_cast<std::size_t>(c)];
    if (!k.field) continue;
    const anatomy::SdfSample smp = k.field->sample(h.trace.point);
    if (!smp.inside || !(smp.value - k.margin_mm < best)) continue;
    best = smp.value - k.margin_mm;
    h.tissue_class = k.tissue_class, h.field = k.field_index;
  }
}

}  // namespace

void bounding_sphere(const ConvexRegion& r, kin::Vec3& center, double& radius) noexcept {
  switch (r.shape) {
    case Shape::sphere: center = r.center, radius = r.radius; return;
    case Shape::box: center = r.center, radius = r.half_extents.norm(); return;
    case Shape::ellipsoid: center = r.center, radius = r.half_extents.maxCoeff(); return;
    case Shape::capsule: center = 0.5 * (r.p0 + r.p1), radius = 0.5 * (r.p1 - r.p0).norm() + r.radius; return;
    case Shape::cylinder: center = 0.5 * (r.p0 + r.p1), radius = std::hypot(0.5 * (r.p1 - r.p0).norm(), r.radius); return;
    case Shape::hull: {
      kin::Vec3 c = kin::Vec3::Zero();
      for (int i = 0; i < r.hull_count; ++i) c += kin::Vec3(r.hull[i][0], r.hull[i][1], r.hull[i][2]);
      if (r.hull_count > 0) c /= r.hull_count;
      double rad = 0;
      for (int i = 0; i < r.hull_count; ++i)
        rad = std::max(rad, (kin::Vec3(r.hull[i][0], r.hull[i][1], r.hull[i][2]) - c).norm());
      center = c, radius = rad;
      return;
    }
  }
  center = r.center, radius = 0.0;
}

bool under_skin(const Anatomy& a, const kin::Vec3& tip) noexcept { return (tip - a.skin_point).dot(a.skin_normal) < 0.0; }

AnatomyHit check_anatomy(const Anatomy& a, const kin::Vec3& entry, const kin::Vec3& tip, bool withdrawing) noexcept {
  const AnatomyHit h = check_convex(a, entry, tip, withdrawing);
  return h.zone >= 0 ? h : check_imaged(a, entry, tip, withdrawing);
}

AnatomyHit check_convex(const Anatomy& a, const kin::Vec3& entry, const kin::Vec3& tip, bool withdrawing) noexcept {
  ConvexRegion shaft;
  shaft.shape = Shape::capsule;
  shaft.p0 = entry, shaft.p1 = tip, shaft.radius = a.tool_radius;
  for (int k = 0; k < a.count; ++k) {
    const AnatomyZone& z = a.zones[k];
    // Cull: the shaft's axis farther from the bounding sphere than radius + margin (with 1 µm
    // to spare for rounding) cannot reach the grown structure.
    const double margin = withdrawing ? z.withdraw_margin : z.margin;
    const double reach = z.bound_radius + a.tool_radius + margin + 1e-6;
    if (segment_point_distance(entry, tip, z.bound_center) > reach) continue;
    if (z.region.shape == Shape::box && outside_box_slabs(z.region, entry, tip, a.tool_radius + margin + 1e-6)) continue;
    if (entry == tip && closed_form(z.region.shape)) {  // the tip alone: exact, no MPR
      const double clearance = distance(z.region, tip, a.max_iterations) - a.tool_radius;
      if (clearance > margin) continue;
      return {k, RegionHit::inside, clearance, margin};
    }
    const RegionHit h = intersect(z.region, shaft, margin, a.max_iterations);
    if (h == RegionHit::outside) continue;
    AnatomyHit hit;
    hit.zone = k, hit.hit = h, hit.tip_clearance = distance(z.region, tip, a.max_iterations) - a.tool_radius;
    hit.margin = margin;
    return hit;
  }
  return {};
}

AnatomyHit check_imaged(const Anatomy& a, const kin::Vec3& entry, const kin::Vec3& tip, bool withdrawing,
                        double widen) noexcept {
  const ImagedAnatomy& im = a.imaged;
  if (!im.set()) return {};
  anatomy::ShaftTraceSettings st;
  st.radius_mm = 1e3 * (a.tool_radius + widen) - (withdrawing ? im.withdraw_relief_mm : 0.0);
  st.step_min_mm = im.step_min_mm;
  st.mm_per_unit = 1e3;  // the base frame is in metres
  st.max_lookups = im.max_lookups;
  // From the tip: its own sample comes first (a tip in trouble is told in one lookup), and
  // entry = tip is the single-point check.
  AnatomyHit h;
  h.trace = anatomy::trace_shaft(*im.psi, tip, entry, st);
  if (h.trace.clear()) return {};
  h.zone = kImagedZone;
  const bool met = h.trace.verdict == anatomy::ShaftVerdict::violated || h.trace.verdict == anatomy::ShaftVerdict::tight;
  h.hit = met ? RegionHit::inside : RegionHit::undecided;
  h.tip_clearance = 1e-3 * h.trace.c_lo;
  h.margin = 1e-3 * st.radius_mm;
  name_class(im, h);
  return h;
}

}  // namespace pcnl::safety
