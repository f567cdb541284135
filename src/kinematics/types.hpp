// Kinematic types of the Meca500 with a straight tool: the modified Denavit–Hartenberg chain
// (Craig's convention, thesis Table 2.1), the tool as a frame of the flange (its design mount, or
// a calibrated frame), and joint limits. Everything is fixed-size and SI (m, rad); the config loader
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

/// The tool as a frame of the flange, T_flange←tool (specs/registration.md §1): its origin the
/// tool tip (TCP), its z the shaft axis u pointing toward the tip (the insertion direction), its
/// x a roll reference ⟂ u, y = z × x. A calibration measures it; without one the mount's design
/// values give it (design_frame).
struct ToolFrame {
  Vec3 tip_in_flange = Vec3::Zero();    ///< [m] t_tcp
  Vec3 axis_in_flange = Vec3::UnitZ();  ///< unit u
  Vec3 x_in_flange = Vec3::UnitX();     ///< unit, ⟂ u

  /// R_flange←tool, columns x, y, z.
  Mat3 rotation() const {
    Mat3 r;
    r.col(0) = x_in_flange, r.col(1) = axis_in_flange.cross(x_in_flange), r.col(2) = axis_in_flange;
    return r;
  }
};

/// The design frame of a mount (thesis eq. 2.4): t_tcp = [a, −sin α·L, cos α·L],
/// u = [0, −sin α, cos α]; x = the flange's x projected ⟂ u (its y when x lies within 20° of u).
inline ToolFrame design_frame(const ToolMount& m) {
  ToolFrame f;
  f.axis_in_flange = Vec3(0.0, -std::sin(m.alpha), std::cos(m.alpha));
  f.tip_in_flange = Vec3(m.a, 0.0, 0.0) + m.length * f.axis_in_flange;
  const Vec3 ref = std::abs(f.axis_in_flange.x()) > std::cos(20.0 * M_PI / 180.0) ? Vec3::UnitY() : Vec3::UnitX();
  f.x_in_flange = (ref - ref.dot(f.axis_in_flange) * f.axis_in_flange).normalized();
  return f;
}

struct ChainParams {
  std::array<DhRow, kJoints> joints{};
  /// The design mount; `length` is the usable shaft length that bounds the insertion depth.
  ToolMount tool{};
  /// The tool frame in use: a calibrated one, or none for the mount's design frame.
  bool has_frame = false;
  ToolFrame frame{};

  const ToolFrame tool_frame() const { return has_frame ? frame : design_frame(tool); }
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
