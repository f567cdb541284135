// Targets and the entry patch from distance fields (specs/imaging-anatomy.md §3, "Targets" and
// "Entry patch"), computed where the scenario is loaded — on the box too, which holds only the
// SDF file: a field's nodes are the voxel centres of its grid, and a node is in the structure
// exactly when its stored φ is negative (φ = d_O − d_B ≥ h_min outside, ≤ −h_min inside, and
// floor rounding and clamping keep those signs).
//
// Targets. The components of a target field's inside nodes under 26-connectivity, largest first
// (ties: the smaller first node index); a target names one by `NAME` (the largest) or `NAME#k`.
// `centroid` = the mean of the component's voxel centres, used only where the interpolated φ
// there says it lies inside at a depth of at least one voxel (−I_φ ≥ h_max); otherwise — a
// staghorn or other branched stone whose centroid falls outside it — the deepest node, with a
// warning. `deepest` = the node of minimum φ (the centre of the largest inscribed ball), ties
// broken by the distance to the centroid. A calyx's `infundibulum` approach runs from its
// deepest point toward the centroid of the collecting system's obstacle voxels (the pelvis):
// the direction of travel along the infundibulum.
//
// Entry patch. Skin = the zero set of the entry field. Its sample points are the outside nodes
// next (6-neighbours) to an inside node, each moved onto the zero set by ≤ 5 Newton steps
// p ← p − φ∇φ/|∇φ|², within radius_mm of center_mm; the outward normal there is ∇φ/|∇φ|. Points
// whose normal is more than 60° from the mean normal are dropped (the far side of a fold); a
// PCA plane through the rest gives the patch: centre = their mean put on the skin, normal = the
// plane's, turned outward; u = cranial (+S, LPS +z) projected into the plane, v = n × u; half
// sizes = the points' extents along u and v. A patch whose points depart more than 5 mm from the
// plane is kept with a warning; one that reaches the grid's outer layer of nodes is refused (the
// skin runs out of the field of view or the region of interest).
//
// Millimetres and the image frame (LPS) throughout; SdfError for what cannot be computed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/anatomy/sdf.hpp"

namespace pcnl::anatomy {

struct Component {
  std::size_t voxels = 0;
  std::size_t first = 0;          ///< smallest linear node index in it
  Vec3 centroid = Vec3::Zero();   ///< [mm] mean of its voxel centres
  Vec3 deepest = Vec3::Zero();    ///< [mm] centre of its node of minimum φ
  double deepest_phi = 0.0;       ///< [mm] that φ (negative)
  Index3 lo{0, 0, 0}, hi{0, 0, 0};  ///< index bounding box, inclusive
};

/// The 26-connected components of field `field`'s inside nodes, largest first. Throws SdfError
/// for a field index out of range.
std::vector<Component> components(const Sdf& sdf, int field);

enum class TargetRule : std::uint8_t { centroid, deepest };

struct TargetPoint {
  Vec3 point = Vec3::Zero();  ///< [mm]
  TargetRule used = TargetRule::centroid;
  std::string warning;        ///< non-empty when the centroid was not deep enough inside
};

/// The point of component `c` of field `field` by `rule` (see above).
TargetPoint target_point(const Sdf& sdf, int field, const Component& c, TargetRule rule);

/// The mean voxel centre of every inside node of `field` [mm]; throws SdfError when it has none.
Vec3 inside_centroid(const Sdf& sdf, int field);

/// The principal axis (largest variance) of component c's voxel centres, unit.
Vec3 principal_axis(const Sdf& sdf, int field, const Component& c);

struct EntryPatchFit {
  Vec3 center = Vec3::Zero();  ///< [mm] on the skin
  Vec3 normal = Vec3::UnitZ(); ///< unit, outward
  Vec3 u_axis = Vec3::UnitX(), v_axis = Vec3::UnitY();
  double half_u = 0.0, half_v = 0.0;  ///< [mm]
  double planarity = 0.0;             ///< [mm] largest distance of a skin point from the plane
  std::size_t points = 0;             ///< skin samples used
  std::size_t dropped = 0;            ///< dropped for their normal (> 60° from the mean)
  std::string warning;                ///< non-empty when planarity > 5 mm
};

/// The skin patch of entry field `field` around center_mm within radius_mm. Throws SdfError
/// (message without the file name: the caller prefixes it) when no skin lies within the
/// radius, or the patch reaches the grid's outer layer.
EntryPatchFit fit_entry_patch(const Sdf& sdf, int field, const Vec3& center_mm, double radius_mm);

/// p moved onto the zero set of `field` by ≤ 5 Newton steps (p ← p − φ∇φ/|∇φ|²); `ok` false
/// when it leaves the node hull or does not come within 0.05 mm.
Vec3 project_to_surface(const Sdf& sdf, int field, const Vec3& p_mm, bool& ok);

}  // namespace pcnl::anatomy
