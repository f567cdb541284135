// A clamped cubic B-spline in 3-D (the planner's path, specs/path-planning.md): evaluation and
// first and second derivatives by de Boor, curvature, and arc length by adaptive Gauss–Legendre
// quadrature. The curve starts at the first control point and ends at the last (clamped knot
// vector, uniform inside), u ∈ [0, 1].
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pcnl::plan {

using Vec3 = Eigen::Vector3d;

class BSpline {
 public:
  /// At least 4 control points (throws std::invalid_argument otherwise).
  explicit BSpline(std::vector<Vec3> control);

  Vec3 point(double u) const { return eval(u, 0); }
  Vec3 d1(double u) const { return eval(u, 1); }  ///< dC/du
  Vec3 d2(double u) const { return eval(u, 2); }  ///< d²C/du²
  double curvature(double u) const;               ///< |C' × C''| / |C'|³ [1/m]
  double length(double tolerance = 1e-9) const;   ///< [m]
  const std::vector<Vec3>& control() const { return ctrl_; }
  const std::vector<double>& knots() const { return knots_; }

 private:
  Vec3 eval(double u, int derivative) const;
  std::vector<Vec3> ctrl_;
  std::vector<double> knots_;
};

}  // namespace pcnl::plan
