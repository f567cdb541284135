// The access route the autonomous phases follow, prepared once when a path is selected (before
// the procedure, never in the tick): the planned B-spline resampled every millimetre, preceded
// by the approach along the entry axis from the stand-off point, each point with the
// constrained IK's two-point target — bending-compensated inside the body when a beam model is
// given (the pivot may leave the puncture point by a bounded offset), rigid through the entry
// point otherwise — and the model's predicted tip deflection there. The route ends at the
// calyx (the path's end less a back-off); the rest of the path, to the stone, is the
// navigation reference. Every point is checked reachable by warm IK from the stand-off pose.
// Sequential by nature (each compensation and IK solve warm-starts from the previous point);
// a caller that wants the preparation time measures the call.
#pragma once

#include <string>
#include <vector>

#include "src/bend/beam.hpp"
#include "src/bend/compensation.hpp"
#include "src/kinematics/chain.hpp"
#include "src/kinematics/rcm_ik.hpp"

namespace pcnl::plan {

struct RoutePoint {
  kin::Vec3 tip = kin::Vec3::Zero();         ///< [m] where the tool tip must be (the plan)
  kin::TwoPointTarget target;                ///< what the IK is asked for
  kin::Vec3 deflection = kin::Vec3::Zero();  ///< [m] the model's bent tip − the rigid tip
  double s = 0.0;                            ///< [m] arc length from the stand-off point
  bool inside = false;                       ///< beyond the entry point
};

struct AccessOptions {
  double standoff = 0.020;        ///< [m]
  double spacing = 0.001;         ///< [m]
  double calyx_back_off = 0.012;  ///< [m]
  /// Bending compensation: a beam model of the tool and its parameters (null: a rigid tool).
  const bend::BeamModel* model = nullptr;
  bend::CompParams comp{};
  double blend_depth = 0.030;  ///< [m] the compensation fades in over this depth
};

struct AccessRoute {
  kin::Vec3 entry = kin::Vec3::Zero();     ///< [m] the puncture point
  kin::Vec3 axis = -kin::Vec3::UnitZ();    ///< unit, the path's first direction (into the body)
  kin::Vec3 standoff = kin::Vec3::Zero();  ///< [m] tip at the stand-off pose
  kin::Joints q_standoff = kin::Joints::Zero();
  std::vector<RoutePoint> route;  ///< stand-off → entry → calyx
  std::vector<kin::Vec3> nav;     ///< calyx → stone, every `spacing`
  kin::Vec3 stone = kin::Vec3::Zero();
  bool compensated = false;
  double max_offset = 0.0;       ///< [m] largest pivot offset of the compensation
  double max_deflection = 0.0;   ///< [m] largest predicted |bent − rigid| tip
  double max_model_error = 0.0;  ///< [m] largest compensated tip error of the model
};

/// Builds the route for a planned path (its sampled centre line, entry first, stone last).
/// Throws std::runtime_error naming the waypoint when the arm cannot follow it.
AccessRoute prepare_access(const std::vector<kin::Vec3>& path, const kin::Vec3& skin_normal, const kin::RcmIk& ik,
                           const AccessOptions& o);

/// Arc-length resampling of a polyline every `spacing` (first and last points kept).
std::vector<kin::Vec3> resample_polyline(const std::vector<kin::Vec3>& p, double spacing);

}  // namespace pcnl::plan
