// Forward kinematics of the two-point task (thesis §2.2.1): the flange pose, the tool tip and
// the constrained (shaft) point in the base frame, and the analytic 6×6 Jacobian of
// x = [p_tip; p_c] with respect to the joints. Pure, allocation-free and exception-free: safe
// to call from the control tick.
//
// With the modified DH convention the origin o_i of frame i lies on joint i's axis z_i, so for a
// revolute joint ∂p/∂q_i = z_i × (p − o_i) for any point p carried by the distal links.
#pragma once

#include "src/kinematics/types.hpp"

namespace pcnl::kin {

/// Everything one forward pass produces, in the base frame.
struct ChainState {
  Mat3 flange_rotation = Mat3::Identity();  ///< R_0←6
  Vec3 flange_position = Vec3::Zero();      ///< [m] origin of frame 6
  Vec3 tip = Vec3::Zero();                  ///< [m] tool tip
  Vec3 shaft_point = Vec3::Zero();          ///< [m] constrained point, `depth` before the tip
  Vec3 shaft_direction = Vec3::UnitZ();     ///< unit, along the shaft toward the tip
  std::array<Vec3, kJoints> axis{};         ///< z_i, unit
  std::array<Vec3, kJoints> origin{};       ///< [m] o_i
};

class Chain {
 public:
  explicit Chain(const ChainParams& params);

  const ChainParams& params() const { return params_; }
  double tool_length() const { return params_.tool.length; }
  /// The tool frame in use (calibrated, or the mount's design frame).
  const Vec3& tip_in_flange() const { return tip_in_flange_; }
  const Vec3& shaft_in_flange() const { return shaft_in_flange_; }

  /// Forward kinematics for joints q [rad] and insertion depth [m] (tip beyond the constrained
  /// point). Any finite input gives a finite output.
  void forward(const Joints& q, double depth, ChainState& out) const noexcept;

  /// The analytic Jacobian of [p_tip; p_c] at the configuration `state` was computed for.
  static void jacobian(const ChainState& state, Jacobian& out) noexcept;

  /// Upper bound on |p − o_1| for any point p of the tool between the flange and the tip:
  /// o_1 (on joint 1's axis) does not move with q, so a target farther away is out of reach.
  double reach_bound() const { return reach_bound_; }
  const Vec3& shoulder() const { return shoulder_; }

 private:
  ChainParams params_;
  std::array<double, kJoints> cos_alpha_{}, sin_alpha_{};
  Vec3 tip_in_flange_ = Vec3::Zero();     ///< p_tip(6)
  Vec3 shaft_in_flange_ = Vec3::UnitZ();  ///< unit shaft direction in frame 6
  Vec3 shoulder_ = Vec3::Zero();
  double reach_bound_ = 0.0;
};

}  // namespace pcnl::kin
