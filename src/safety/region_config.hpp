// Reading one convex region from a TOML table: the one shape reader for the forbidden regions of
// config/safety.toml and the anatomy of scenario files. Positions in mm, angles in degrees (the
// keys say so); converted to SI.
//
//   shape = "sphere"     center_mm, radius_mm
//   shape = "box"        center_mm, half_extents_mm, rpy_deg (optional, default [0, 0, 0])
//   shape = "capsule"    from_mm, to_mm, radius_mm             (also "cylinder")
//   shape = "ellipsoid"  center_mm, semi_axes_mm, rpy_deg (optional)
//   shape = "hull"       points_mm = [[x, y, z], ...]          (4 to 32 points, not coplanar)
//
// rpy_deg: roll, pitch, yaw about the fixed x, y, z axes, applied in that order.
// Ranges (docs/config-ranges.md): every position inside kReachMm on each axis (a region placed
// beyond the arm's reach guards nothing), every size in kRegionSizeMm, angles in [-360, 360] deg.
#pragma once

#include "src/config/toml_table.hpp"
#include "src/safety/forbidden_region.hpp"

namespace pcnl::safety {

/// Base-frame coordinates the tool tip can reach: the Meca500's reach from the J2 axis with the
/// longest tool (135 + 126 + 70 + 400 mm ≈ 730 mm), rounded up. Workspace and regions lie inside.
inline constexpr config::Range kReachMm{-800, 800, "mm"};
/// A region's radius, half extent or semi-axis: below 0.5 mm it guards a point, not a volume.
inline constexpr config::Range kRegionSizeMm{0.5, 800, "mm"};

/// Reads `name`, `shape` and that shape's keys; leaves other keys to the caller (who calls
/// finish()). Throws config::ConfigError at the offending key.
ConvexRegion read_region(config::TomlTable& t);

/// A short description for messages and plots: "capsule r = 6 mm", ...
const char* shape_name(Shape s);

}  // namespace pcnl::safety
