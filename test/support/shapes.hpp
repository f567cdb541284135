// Shared by the geometry tests and benchmarks: closed-form distances and one region of each
// shape, placed and turned arbitrarily.
#pragma once

#include <array>

#include "src/safety/forbidden_region.hpp"

namespace pcnl::testing {

/// Signed distance [m] from p to the region's surface (negative inside); NaN for the shapes
/// without a closed form used here (ellipsoid, hull).
double closed_form_distance(const safety::ConvexRegion& r, const kin::Vec3& p);

/// Sphere, box, capsule, cylinder.
std::array<safety::ConvexRegion, 4> sample_shapes();

/// An ellipsoid and a convex hull (an irregular 8-point polytope).
std::array<safety::ConvexRegion, 2> sample_curved_shapes();

/// The middle of a region (centre, or middle of the axis).
kin::Vec3 middle(const safety::ConvexRegion& r);

}  // namespace pcnl::testing
