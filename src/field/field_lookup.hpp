// The real-time half of the guidance field: trilinear interpolation of the stored −∇Φ and Ψ,
// the force F = −∇Φ − Ψ·v, and the device clamp. No allocation, no exceptions, O(1).
//
// Outside the grid (or for a non-finite position) the policy decides: `zero_force` renders
// nothing, `clamp_to_border` uses the nearest border value; either way the result says
// `inside == false`, which the controller puts into the tick's snapshot for the interlocks.
#pragma once

#include <cstdint>
#include <vector>

#include "src/field/field.hpp"

namespace pcnl::field {

enum class OutsidePolicy : std::uint8_t { zero_force, clamp_to_border };

struct GuidanceForce {
  kin::Vec3 force = kin::Vec3::Zero();  ///< [N] base frame, after the clamp
  double requested = 0.0;               ///< [N] norm before the clamp
  bool inside = false;                  ///< the position was inside the grid
  bool clamped = false;                 ///< the clamp reduced the force
};

class FieldLookup {
 public:
  /// Views `grid` (which must outlive the lookup); `max_force` [N] is the device clamp.
  FieldLookup(const FieldGrid& grid, OutsidePolicy policy, double max_force);

  /// F = −∇Φ(x) − Ψ(x)·v at tip x [m] moving at v [m/s], base frame.
  GuidanceForce force(const kin::Vec3& x, const kin::Vec3& v) const noexcept;
  /// The interpolated −∇Φ [N] and Ψ [N·s/m] at x; false outside (values per the policy).
  bool sample(const kin::Vec3& x, kin::Vec3& minus_grad, double& psi) const noexcept;

 private:
  const float* data_;
  kin::Vec3 origin_;
  double inv_spacing_;
  int nx_, ny_, nz_;
  std::int64_t sy_, sz_;  // strides in nodes
  OutsidePolicy policy_;
  double max_force_;
};

/// A field checked along the route it will be rendered on (pcnld at load, config/field.toml
/// [load]): every point at least `margin` inside the grid, and the unclamped |F| at rest at
/// most `max_force` (a field built from millimetres reads thousands of newtons).
struct RouteCheck {
  enum class Fault : std::uint8_t { none, outside, force };
  Fault fault = Fault::none;
  std::size_t index = 0;                ///< the first failing point
  kin::Vec3 point = kin::Vec3::Zero();  ///< [m] that point
  double depth = 0.0;                   ///< [m] outside: that point's distance inside the grid (< 0 beyond it); else the smallest
  double largest_force = 0.0;           ///< [N] the largest |F| along the route (up to the fault)
};
RouteCheck check_route(const FieldGrid& grid, const std::vector<kin::Vec3>& route, double margin, double max_force);

}  // namespace pcnl::field
