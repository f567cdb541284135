// Simulated pivot calibrations for the pivot tests: a tool tip seated in a divot while the flange
// takes a cone of orientations, each pose's flange position set so that the true tip lands on the
// divot plus seating noise ε ~ N(0, σ²I) (the oracle of specs/registration.md §6).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "src/reg/pivot.hpp"

namespace pcnl::reg::test {

/// The flange pointing down (tool toward the table), as in a real pivot.
inline Mat3 flange_down() { return Eigen::AngleAxisd(M_PI, Vec3::UnitX()).toRotationMatrix(); }

/// `n` orientations tilted by `tilt_deg` about horizontal axes spaced evenly in azimuth (a cone).
inline std::vector<Mat3> cone(int n, double tilt_deg) {
  std::vector<Mat3> out;
  for (int i = 0; i < n; ++i) {
    const double phi = 2.0 * M_PI * i / n;
    out.push_back(Eigen::AngleAxisd(kin::deg_to_rad(tilt_deg), Vec3(std::cos(phi), std::sin(phi), 0)).toRotationMatrix() *
                  flange_down());
  }
  return out;
}

/// Tilts of ±tilt about two perpendicular axes (x, y): the §2.1 check layout.
inline std::vector<Mat3> cross_tilts(double tilt_deg) {
  const double a = kin::deg_to_rad(tilt_deg);
  std::vector<Mat3> out;
  const Vec3 axes[2] = {Vec3::UnitX(), Vec3::UnitY()};
  for (const Vec3& axis : axes) {
    for (const double s : {1.0, -1.0}) out.push_back(Eigen::AngleAxisd(s * a, axis).toRotationMatrix() * flange_down());
  }
  return out;
}

struct PivotTruth {
  Vec3 tip = Vec3(0.002, -0.001, 0.150);   ///< [m] flange: a 150 mm tool, a few mm off the design
  Vec3 divot = Vec3(0.250, 0.030, 0.020);  ///< [m] base: on the table in reach
};

/// p_i = p_div − R_i·t − ε_i: the true tip sits at the divot plus ε (per-axis σ [m]).
inline PivotPoses seated(const std::vector<Mat3>& rotations, const PivotTruth& truth, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  PivotPoses poses;
  for (const Mat3& r : rotations) {
    const Vec3 e(n(rng), n(rng), n(rng));
    poses.add({r, truth.divot - r * truth.tip - sigma * e});
  }
  return poses;
}

inline PivotPoses seated(const std::vector<Mat3>& rotations, const PivotTruth& truth) {
  std::mt19937_64 rng(1);
  return seated(rotations, truth, 0.0, rng);
}

/// The design of a straight 150 mm tool along flange z, close to PivotTruth.
inline DesignTool straight_design() { return design_tool(kin::ToolMount{0.0, 0.0, 0.150}); }

}  // namespace pcnl::reg::test
