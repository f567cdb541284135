// The Falcon's delta-type kinematics (specs/falcon-protocol.md §7, after Stamper 1997 as in
// libnifalcon): inverse kinematics per leg, the corrected Jacobian (libnifalcon's z column is
// wrong: sin θ₂·sin θ₃/den, not sin²θ₂/den), forward kinematics by damped Newton with a warm
// start, fallback seeds for a cold start anywhere in the workspace and a tight tolerance,
// encoder ↔ thigh angle, and force → motor commands with a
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

/// The workspace: p is in the model's reach, on the device's assembly branch (det J < 0, as at
/// the centre) and off the singular surface (one encoder count moves the grip ≤ 1 mm). Beyond
/// det J = 0, in a few far corners of the ±60 mm box, the model reaches a mirror branch whose
/// points share their three angles with points of this one: there the angles do not say where
/// the grip is, and FK answers on this branch. Allocation-free; not for the 1 kHz path (SVD).
bool in_workspace(const Vec3& p) noexcept;

struct FkResult {
  Vec3 p = Vec3::Zero();
  int iterations = 0;     ///< Newton steps, over all the solves tried
  bool ok = false;        ///< converged on the branch; otherwise keep the last good position and flag the sample
  bool fallback = false;  ///< the solve from `start` failed and the fallback seeds were tried
  int seeds_tried = 0;
};
/// Position from thigh angles by Newton on IK, warm-started at `start` (cold: (0, 0, 0.125);
/// a start out of reach is replaced by it). When that solve does not converge on the branch
/// (far corners: the step leaves the reach, or lands on the mirror branch), fallback seeds over
/// the workspace are tried nearest in angle first (the 24 nearest at most: bounded time), each
/// with steps that never cross the singular surface. Allocation-free.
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
