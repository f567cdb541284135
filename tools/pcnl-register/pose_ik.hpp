// The joints of one flange pose: a 6-DoF pose IK of the robot config's DH chain, for
// `pivot --poses … --out` (the calibration file keeps each pose's joints, specs/registration.md
// §5.4). Damped least squares (Levenberg–Marquardt) on the geometric Jacobian built from the
// chain's joint axes and origins, [z_i × (p − o_i); z_i]: kin::Chain::jacobian holds the
// positional Jacobian of the tip and shaft point only. Seeds: the zero (home) joints, the
// limits' mid range, then a fixed set spread over the limits. Tool-side: allocates nothing but
// is not meant for the tick (up to kPoseIkSeeds × kPoseIkIterations forward passes).
#pragma once

#include "src/kinematics/chain.hpp"
#include "src/reg/rigid.hpp"

namespace pcnl::register_tool {

inline constexpr int kPoseIkSeeds = 18;
inline constexpr int kPoseIkIterations = 200;
inline constexpr double kPoseIkPositionTolerance = 1e-9;  ///< [m]
inline constexpr double kPoseIkRotationTolerance = 1e-9;  ///< [rad]

struct PoseIk {
  bool converged = false;         ///< within both tolerances and `limits`
  bool outside_limits = false;    ///< not converged, but some seed reached the pose outside `limits`
  kin::Joints q = kin::Joints::Zero();  ///< [rad] the solution, or the best attempt
  double position_error = 0.0;    ///< [m] |p_target − p(q)| of q
  double rotation_error = 0.0;    ///< [rad] angle of R_target·R(q)ᵀ
};

/// Joints within `limits` whose FK flange pose (R_base←flange, p) is `target` (DH flange frame 6).
PoseIk pose_ik(const kin::Chain& chain, const kin::JointLimits& limits, const reg::Rigid& target);

}  // namespace pcnl::register_tool
