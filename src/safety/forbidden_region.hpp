// Forbidden regions: convex shapes (sphere, box, capsule, cylinder) in the base frame that the
// tool tip must never enter, and the real-time query "is the tip inside?" on libccd.
//
// Why GJK and not MPR: libccd's ccdMPRIntersect refines its portal in an unbounded loop (it
// stops on a tolerance, never on max_iterations), while ccdGJKIntersect counts its iterations
// against ccd_t::max_iterations and, unlike GJK+EPA penetration, never allocates. We set
// max_iterations from config/safety.toml and count support calls: a query that used up its
// iterations without an answer is reported `undecided`, which the interlock treats as inside.
// The tip is a small sphere (the tool's radius), so touching a region's surface counts. The
// query runs in millimetres: libccd's tolerances are absolute and too coarse in metres.
#pragma once

#include <array>
#include <cstdint>

#include "src/kinematics/types.hpp"

namespace pcnl::safety {

enum class Shape : std::uint8_t { sphere, box, capsule, cylinder, ellipsoid, hull };
inline constexpr int kMaxHullPoints = 32;

struct ConvexRegion {
  std::array<char, 32> name{};  ///< from config, for messages
  Shape shape = Shape::sphere;
  kin::Vec3 center = kin::Vec3::Zero();                      ///< [m] base frame (sphere, box)
  kin::Mat3 rotation = kin::Mat3::Identity();                ///< box axes in the base frame
  kin::Vec3 half_extents = kin::Vec3::Zero();                ///< [m] box half sizes, ellipsoid semi-axes
  kin::Vec3 p0 = kin::Vec3::Zero();                          ///< [m] base frame, capsule / cylinder axis start
  kin::Vec3 p1 = kin::Vec3::Zero();                          ///< [m] axis end
  double radius = 0.0;                                       ///< [m] sphere, capsule, cylinder
  std::array<std::array<double, 3>, kMaxHullPoints> hull{};  ///< [m] base frame, convex hull of these
  int hull_count = 0;
};

/// The region's point farthest along `dir` (its support function), base frame [m].
kin::Vec3 support(const ConvexRegion& region, const kin::Vec3& dir) noexcept;

/// Distance [m] from point p to the region (0 when p is on or inside it): closed forms for the
/// sphere, box, capsule and cylinder, GJK for the ellipsoid and the hull; no allocation. For
/// planning and clearance figures.
double distance(const ConvexRegion& region, const kin::Vec3& p, int max_iterations = 64) noexcept;

/// The same by GJK alone for every shape, with at most `max_iterations` support evaluations
/// (validated against the closed forms; the reference for the shapes without one).
double gjk_distance(const ConvexRegion& region, const kin::Vec3& p, int max_iterations = 64) noexcept;

/// Whether `a`, grown by a sphere of radius `inflate` [m], and `b` intersect (touching counts),
/// by Minkowski portal refinement (MPR, Snethen's XenoCollide) on the support functions above.
/// Unlike libccd's ccdMPRIntersect, whose portal loops run until a tolerance is met, both the
/// discovery and the refinement loop stop after `max_iterations` steps each: a pair not decided
/// by then is `undecided`. Never allocates. `support_calls`, if given, receives the count.
/// Since dist(a, b) ≤ r exactly when a grown by r meets b, it also brackets distances.
enum class RegionHit : std::uint8_t { outside, inside, undecided };
RegionHit intersect(const ConvexRegion& a, const ConvexRegion& b, double inflate = 0.0, int max_iterations = 64,
                    int* support_calls = nullptr) noexcept;

struct RegionQuery {
  int max_iterations = 32;  ///< GJK iteration bound (libccd's default is unbounded)
  double tip_radius = 0.0;  ///< [m] the tip as a sphere of this radius
};

/// Whether a tip at `tip` [m, base frame] intersects `region`. Bounded by q.max_iterations
/// support evaluations plus one; no allocation.
RegionHit query(const ConvexRegion& region, const kin::Vec3& tip, const RegionQuery& q) noexcept;

/// Support evaluations the last query() on this thread made (for the bound's test).
int last_query_support_calls() noexcept;

}  // namespace pcnl::safety
