// The guidance potential field of thesis §2.3 (specs/haptic-field.md, eqs 2.20–2.25): the
// kernel points built from demonstrations, the exact field at any point (log-sum-exp
// normalised, analytic gradient), and the sampled grid the runtime looks up.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "src/field/demonstration.hpp"
#include "src/kinematics/types.hpp"

namespace pcnl::field {

/// Per-point stiffness Sⁿ = s(ξⁿ)·I: a constant, or stiffer near and inside the tissue. The
/// tissue is a sphere (inside = within the radius) or a half-space (inside = behind the plane,
/// against its normal); s blends from `outside` to `inside` across `transition` around the surface.
struct Stiffness {
  enum class Kind : std::uint8_t { constant, tissue_sphere, tissue_plane };
  Kind kind = Kind::constant;
  double outside = 400.0;                 ///< [N/m] the constant, or far outside the tissue
  double inside = 800.0;                  ///< [N/m] inside the tissue
  double transition = 0.01;               ///< [m] blend width, centred on the surface
  kin::Vec3 center = kin::Vec3::Zero();   ///< [m] sphere centre, or a point of the plane
  double radius = 0.0;                    ///< [m] sphere
  kin::Vec3 normal = kin::Vec3::UnitZ();  ///< plane, pointing out of the tissue

  double at(const kin::Vec3& p) const;
  double max() const { return kind == Kind::constant ? outside : std::max(outside, inside); }
};

struct FieldParams {
  double resample_spacing = 1e-3;  ///< [m] Δ, arc-length spacing of the kernel points
  double sigma_factor = 1.2;       ///< σn = factor × local spacing (1–1.5 recommended)
  double push = 1.0;               ///< [N] F_t, constant push along the path toward the goal
  Stiffness stiffness{};
  double damping = 5.0;  ///< [N·s/m] Dⁿ = d·I
  /// Cut-off: points whose kernel weighs less than this fraction of the largest one at a node
  /// are left out. 0 = the dense build.
  double cutoff_weight = 1e-13;
};

/// One kernel point: ξⁿ with its σn, φn⁰, stiffness and damping.
struct KernelPoint {
  kin::Vec3 p = kin::Vec3::Zero();
  double sigma = 0.0;
  double phi0 = 0.0;
  double stiffness = 0.0;
  double damping = 0.0;
};

/// Resamples the demonstrations and turns every point into a kernel point. Throws
/// config::ConfigError (naming the demonstration) for a path shorter than two spacings.
std::vector<KernelPoint> kernel_points(const std::vector<Demonstration>& demos, const FieldParams& p);

/// Φ, ∇Φ and Ψ at one point.
struct FieldValue {
  double phi = 0.0;
  kin::Vec3 grad = kin::Vec3::Zero();  ///< ∇Φ [N]
  double psi = 0.0;                    ///< [N·s/m]
  kin::Vec3 force(const kin::Vec3& v = kin::Vec3::Zero()) const { return -grad - psi * v; }
};

/// The exact (dense) field at x: every kernel point, weights relative to the largest.
FieldValue evaluate(const std::vector<KernelPoint>& pts, const kin::Vec3& x);

/// A regular grid in the base frame: node (i, j, k) at origin + spacing·(i, j, k), x fastest.
struct GridSpec {
  kin::Vec3 origin = kin::Vec3::Zero();  ///< [m]
  double spacing = 1e-3;                 ///< [m]
  std::array<std::int32_t, 3> dims{2, 2, 2};
  std::int64_t nodes() const { return std::int64_t{dims[0]} * dims[1] * dims[2]; }
  kin::Vec3 node(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return origin + spacing * kin::Vec3(double(i), double(j), double(k));
  }
};

/// The sampled field: per node −∇Φ (3 floats, [N]) and Ψ (1 float, [N·s/m]), interleaved.
struct FieldGrid {
  GridSpec grid;
  FieldParams params;
  std::uint64_t demo_hash = 0;
  std::uint32_t demo_points = 0;
  std::vector<float> data;  ///< 4 × nodes
};

}  // namespace pcnl::field
