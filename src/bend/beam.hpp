// The tool/tissue model of specs/tool-bending.md: the tool as an Euler–Bernoulli beam clamped at
// the robot flange, on a layered Winkler foundation where it is inside tissue (springs of
// stiffness K per length toward the tract the tip has cut), with the skin entry as a lateral
// spring (or a hard pivot), an optional tip force and moment, and a uniform load; solved in both
// transverse planes with cubic Hermite elements.
//
// Frames: the undeflected tool is the line x(s) = base + s·axis, s from 0 (the clamp) to L (the
// tip); deflections w₁, w₂ are along the unit vectors e1, e2 ⟂ axis (small deflections, axial
// shortening neglected). The element count is fixed at construction (≤ kMaxElements); every
// matrix is a fixed-size array and the banded stiffness is factored once per solve (Cholesky,
// half-bandwidth 3) for both planes: no heap, no exceptions.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "src/kinematics/types.hpp"

namespace pcnl::bend {

using Vec3 = kin::Vec3;
using Vec2 = Eigen::Vector2d;

inline constexpr int kMaxElements = 160;
inline constexpr int kMaxLayers = 8;
inline constexpr int kMaxTract = 256;

struct ToolParams {
  std::string name;
  double length = 0.15;                                       ///< [m] clamp to tip
  double outer_diameter = 1.27e-3, inner_diameter = 0.84e-3;  ///< [m]
  double youngs_modulus = 200e9;                              ///< [Pa]
  double yield_stress = 1e9;                                  ///< [Pa] the peak bending stress must stay below it
  double bevel_force = 0.0;                                   ///< [N] lateral tip force of a bevelled tip in tissue (along e1)
  double ei() const;                                          ///< E·π(D_o⁴ − D_i⁴)/64 [N·m²]
};

struct Layer {
  std::string name;
  double thickness = 0.0;  ///< [m] along the tool; the last layer extends without end
  double stiffness = 0.0;  ///< K [N/m²]
};

struct TissueParams {
  std::array<Layer, kMaxLayers> layers{};
  int layer_count = 0;
  double entry_stiffness = 500.0;  ///< k_s [N/m], the skin as a lateral spring
  bool pivot = false;              ///< the skin as a hard pivot (k_s → very large) instead
  double stiffness_scale = 1.0;    ///< multiplies every K (the plant-mismatch study)
  /// K at `depth` [m] under the skin.
  double stiffness_at(double depth) const;
};

/// Where the tool is and what acts on it.
struct BeamCase {
  Vec3 base = Vec3::Zero();          ///< [m] the clamp, base frame
  Vec3 axis = -Vec3::UnitZ();        ///< unit, clamp → tip
  Vec3 e1 = Vec3::UnitX();           ///< unit ⟂ axis (e2 = axis × e1)
  Vec3 skin_point = Vec3::Zero();    ///< [m] a point of the skin plane
  Vec3 skin_normal = Vec3::UnitZ();  ///< unit, outward
  Vec3 puncture = Vec3::Zero();      ///< [m] where the tool first pierced the skin
  /// The tract the tip has cut, from the puncture point inward (base frame); beyond its end
  /// (or without one) the tissue rests on the straight line from the puncture along the axis.
  const Vec3* tract = nullptr;
  int tract_count = 0;
  Vec2 tip_force = Vec2::Zero();     ///< [N] along e1, e2 (added to the tool's bevel force)
  Vec2 tip_moment = Vec2::Zero();    ///< [N·m] bending e1 / e2 deflection
  Vec2 uniform_load = Vec2::Zero();  ///< [N/m] along the whole tool
};

struct BeamResult {
  int elements = 0;
  std::array<double, 2 * (kMaxElements + 1)> w1{}, w2{};  ///< per node: deflection, slope
  Vec3 tip = Vec3::Zero();                                ///< [m] deflected tip, base frame
  Vec3 nominal_tip = Vec3::Zero();                        ///< [m] base + L·axis
  Vec2 tip_deflection = Vec2::Zero();                     ///< [m] along e1, e2
  double skin_s = 0.0;                                    ///< [m] arc where the axis crosses the skin (L: not inserted)
  double depth = 0.0;                                     ///< [m] inserted length L − skin_s
  double entry_stretch = 0.0;                             ///< δ_e [m]: shaft at the skin now vs the puncture point
  double entry_energy = 0.0;                              ///< ½·k_s·δ_e² [J]
  double peak_curvature = 0.0;                            ///< [1/m]
  double peak_stress = 0.0;                               ///< E·(D_o/2)·κ_max [Pa]
  bool ok = false;                                        ///< false: non-finite input or not positive definite
};

class BeamModel {
 public:
  /// elements in 1..kMaxElements (clamped).
  BeamModel(const ToolParams& tool, const TissueParams& tissue, int elements);

  BeamResult solve(const BeamCase& c) const noexcept;
  /// The deflected centre line at arc s [m], base frame.
  Vec3 point(const BeamCase& c, const BeamResult& r, double s) const noexcept;

  const ToolParams& tool() const { return tool_; }
  const TissueParams& tissue() const { return tissue_; }
  TissueParams& tissue() { return tissue_; }
  int elements() const { return n_; }

 private:
  ToolParams tool_;
  TissueParams tissue_;
  int n_;
  double ei_;
};

}  // namespace pcnl::bend
