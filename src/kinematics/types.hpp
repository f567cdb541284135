// Kinematic types of the Meca500 with a straight tool: the modified Denavit–Hartenberg chain
// (Craig's convention, thesis Table 2.1), the tool mount that places the shaft line in the
// flange frame, and joint limits. Everything is fixed-size and SI (m, rad); the config loader
// converts the table's mm and degrees once, at load time.
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pcnl::kin {

constexpr int kJoints = 6;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Joints = Eigen::Matrix<double, kJoints, 1>;    ///< [rad] q1..q6
using TaskVec = Eigen::Matrix<double, 6, 1>;         ///< [m] base frame: tip (0..2), shaft point (3..5)
using Jacobian = Eigen::Matrix<double, 6, kJoints>;  ///< [m/rad] d(task)/dq

/// One row of the modified-DH table: T(i) = RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d),
/// theta = q_i + theta_offset. alpha and a belong to the previous axis (Craig's α(i−1), a(i−1)).
struct DhRow {
  double alpha = 0.0;         ///< [rad] α(i−1)
  double a = 0.0;             ///< [m] a(i−1)
  double d = 0.0;             ///< [m] d(i)
  double theta_offset = 0.0;  ///< [rad] added to the joint angle
};

/// The tool's shaft in the flange (frame 6), as the table's `t` and `c` columns: a DH step with
/// twist alpha and offset a, then the tool tip at distance `length` along the new z axis. The
/// constrained point lies on the same line, `depth` before the tip (thesis eqs 2.4–2.5).
struct ToolMount {
  double alpha = 0.0;   ///< [rad] α_t (= α_c)
  double a = 0.0;       ///< [m] a_t (= a_c)
  double length = 0.0;  ///< [m] L, flange-side DH origin to tool tip
};

struct ChainParams {
  std::array<DhRow, kJoints> joints{};
  ToolMount tool{};
};

/// Open joint intervals (lower < upper); the tan change of variable keeps q strictly inside.
struct JointLimits {
  Joints lower = Joints::Zero();  ///< [rad]
  Joints upper = Joints::Zero();  ///< [rad]

  Joints mid_range() const { return 0.5 * (lower + upper); }
  bool contains(const Joints& q) const { return (q.array() >= lower.array()).all() && (q.array() <= upper.array()).all(); }
};

inline constexpr double deg_to_rad(double deg) { return deg * (M_PI / 180.0); }
inline constexpr double rad_to_deg(double rad) { return rad * (180.0 / M_PI); }

}  // namespace pcnl::kin
