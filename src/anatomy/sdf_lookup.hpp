// The run-time half of a signed distance field (specs/imaging-anatomy.md §4.5, bounds §4.2):
// trilinear interpolation of one stored field at a point, its gradient, the interpolation
// error bound and the two clearances built from them. No heap, no exceptions, O(1).
//
// The query frame is fixed at construction: the image frame (p in LPS mm), or the robot's base
// frame through a rigid T_base←image = (R, t) in SI (p_base = R·(10⁻³ p_LPS) + t, p in metres);
// either way ξ = K p + b is precomputed (base: K = 10³ A⁻¹ Rᵀ, b = −A⁻¹(10³ Rᵀ t + o)), so a
// query costs 9 multiply-adds and 3 adds before the 8 loads and 7 lerps. Values stay in mm
// (a rigid map leaves distances unchanged); a scaled or sheared transform is refused.
//
// For a point with cell fractions t_a and spacings h_a:
//   I_φ   trilinear value [mm]            e(x) = √(Σ t_a(1 − t_a) h_a²)  (|I_f − f| ≤ e for d_O)
//   c_lo  = I_φ − e − ½‖h‖ ≤ dist(x, U)  guaranteed: constraints and interlocks use only this
//   d_nom = I_φ − ½h_min                 nominal: objectives and display
// For ψ (the safety field) both read "clearance minus margin". Outside the node hull
// ξ ∈ [0, N − 1]³ (the outer half cell included) or for a non-finite point: inside = false, and
// the caller must treat the point as not clear.
#pragma once

#include <cstdint>

#include "src/anatomy/grid.hpp"
#include "src/anatomy/sdf.hpp"

namespace pcnl::anatomy {

struct SdfSample {
  double value = 0.0;              ///< [mm] I_φ
  Vec3 gradient = Vec3::Zero();    ///< ∇I_φ in the query frame (per mm), divided by max(‖∇I_φ‖, 0.2)
  double gradient_norm = 0.0;      ///< ‖∇I_φ‖ before that (≤ √3: components are finite differences)
  double error = 0.0;              ///< [mm] e(x)
  double c_lo = 0.0;               ///< [mm] guaranteed lower bound on dist(x, U)
  double d_nom = 0.0;              ///< [mm] nominal distance
  bool inside = false;             ///< on the node hull; otherwise nothing else is set
};

/// The clearances alone (SdfLookup::clearance): what a sphere trace reads, without the gradient.
struct SdfClearance {
  double c_lo = 0.0;   ///< [mm] guaranteed lower bound on dist(x, U)
  double d_nom = 0.0;  ///< [mm] nominal distance
  bool inside = false;  ///< on the node hull; otherwise c_lo and d_nom are not set
};

/// The floor applied to ‖∇I_φ‖ when normalising the gradient (§4.2).
inline constexpr double kGradientFloor = 0.2;
/// How far RᵀR may be from I (and det R from 1) for T_base←image to count as rigid.
inline constexpr double kRigidTolerance = 1e-9;

class SdfLookup {
 public:
  /// Field `field` of `sdf` (which must outlive the lookup), queried in image mm (LPS).
  /// Throws SdfError for a field index out of range.
  SdfLookup(const Sdf& sdf, int field);
  /// The same queried in metres of the base frame through T_base←image = (R, t) [SI].
  /// Throws SdfError for a field out of range, a non-finite transform or an R that is not a
  /// rotation (‖RᵀR − I‖∞ or |det R − 1| above kRigidTolerance: scale, shear or reflection).
  SdfLookup(const Sdf& sdf, int field, const Mat3& rotation, const Vec3& translation_m);

  SdfSample sample(const Vec3& p) const noexcept;
  /// c_lo and d_nom of sample(p), bit-identical, without the gradient (the shaft trace's query).
  SdfClearance clearance(const Vec3& p) const noexcept { return clearance_at_index(index_of(p)); }
  /// The same at a continuous index ξ (a trace steps along a line in index space).
  SdfClearance clearance_at_index(const Vec3& xi) const noexcept;
  /// The continuous index of p (ξ = K p + b).
  Vec3 index_of(const Vec3& p) const noexcept { return k_ * p + b_; }
  const Mat3& k() const { return k_; }
  const Vec3& b() const { return b_; }

 private:
  void bind(const Sdf& sdf, int field);
  /// The cell of ξ (false off the node hull) with its fractions t and corner values c.
  bool cell(const Vec3& xi, double (&t)[3], double (&c)[8]) const noexcept;
  Mat3 k_ = Mat3::Identity();
  Vec3 b_ = Vec3::Zero();
  Mat3 grad_ = Mat3::Identity();  // ∇ in the query frame per mm = grad_ · ∇ξ
  const float* f32_ = nullptr;
  const std::int16_t* i16_ = nullptr;
  double lsb_ = 1.0;
  Vec3 h2_ = Vec3::Ones();  // h_a² [mm²]
  double half_diagonal_ = 0.0, half_min_ = 0.0;
  Vec3 last_ = Vec3::Zero();  // N_a − 1
  std::int64_t sy_ = 0, sz_ = 0;
};

}  // namespace pcnl::anatomy
