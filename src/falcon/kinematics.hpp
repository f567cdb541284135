// The Falcon's delta-type kinematics (specs/falcon-protocol.md §7, after Stamper 1997 as in
// libnifalcon): inverse kinematics per leg, the corrected Jacobian (libnifalcon's z column is
// wrong: sin θ₂·sin θ₃/den, not sin²θ₂/den), forward kinematics by damped Newton with a warm
// start and a tight tolerance, encoder ↔ thigh angle, and force → motor commands with a
// configurable gain and a clamp that scales all three together. Device frame, metres:
// x right, y up, z toward the user.
#pragma once

#include <array>

#include <Eigen/Core>

namespace pcnl::falcon {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

inline constexpr double kCountDeg = 0.036434659;  ///< thigh degrees per encoder count
inline constexpr double kThetaOffsetDeg = 35.0;   ///< thigh angle at count 0 after homing

double thigh_deg_from_counts(int counts) noexcept;
int counts_from_thigh_deg(double deg) noexcept;  ///< rounded

/// Thigh angles θ₁ [rad] of the three legs at p; false when p is out of the model's reach.
bool inverse(const Vec3& p, Vec3& theta1) noexcept;
/// J = ∂θ₁/∂p [rad/m], corrected; false out of reach.
bool jacobian(const Vec3& p, Mat3& J) noexcept;

struct FkResult {
  Vec3 p = Vec3::Zero();
  int iterations = 0;
  bool ok = false;  ///< converged; otherwise keep the last good position and flag the sample
};
/// Position from thigh angles by Newton on IK, warm-started at `start` (cold: (0, 0, 0.125)).
FkResult forward(const Vec3& theta1, const Vec3& start) noexcept;

struct ForceToCommand {
  double gain = 10000.0;   ///< counts per N·m
  double max_force = 8.0;  ///< [N] software limit on |F| before the conversion
};
/// Motor commands for force F [N] at p; false (and zero commands) out of reach.
bool motor_commands(const Vec3& p, const Vec3& force, const ForceToCommand& cfg, std::array<int, 3>& out) noexcept;
/// The force those commands render at p (the simulated device's side): F = Jᵀ·τ, τ = −cmd/G.
Vec3 force_from_commands(const Vec3& p, const std::array<int, 3>& cmd, double gain) noexcept;

}  // namespace pcnl::falcon
