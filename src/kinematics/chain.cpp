#include "src/kinematics/chain.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::kin {

Chain::Chain(const ChainParams& params) : params_(params) {
  for (int i = 0; i < kJoints; ++i) {
    cos_alpha_[i] = std::cos(params_.joints[i].alpha);
    sin_alpha_[i] = std::sin(params_.joints[i].alpha);
  }
  // The tool frame T_flange←tool: the tip and the shaft axis in frame 6 (specs/registration.md §1;
  // the design mount's is thesis eq. 2.4).
  const ToolFrame f = params_.tool_frame();
  shaft_in_flange_ = f.axis_in_flange;
  tip_in_flange_ = f.tip_in_flange;

  // Frame 1's origin: RotX(α0)·[a0, 0, d1], independent of q1.
  const DhRow& r1 = params_.joints[0];
  shoulder_ = Vec3(r1.a, -sin_alpha_[0] * r1.d, cos_alpha_[0] * r1.d);
  double reach = 0.0;
  for (int i = 1; i < kJoints; ++i) reach += std::hypot(params_.joints[i].a, params_.joints[i].d);
  // The tool's points lie on the segment from the tip back the usable length: |·| is convex, so
  // its largest distance from the flange is at an end.
  reach_bound_ = reach + std::max(tip_in_flange_.norm(), (tip_in_flange_ - params_.tool.length * shaft_in_flange_).norm());
}

void Chain::forward(const Joints& q, double depth, ChainState& out) const noexcept {
  Mat3 r = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  for (int i = 0; i < kJoints; ++i) {
    const DhRow& row = params_.joints[i];
    double st, ct;
    ::sincos(q[i] + row.theta_offset, &st, &ct);
    const double ca = cos_alpha_[i], sa = sin_alpha_[i];
    // Link transform of the spec: translation RotX(α)·[a, 0, d], rotation RotX(α)·RotZ(θ),
    // applied column by column (cheaper than a 3×3 product).
    const Vec3 x = r.col(0);
    const Vec3 y = ca * r.col(1) + sa * r.col(2);
    const Vec3 z = ca * r.col(2) - sa * r.col(1);
    p += row.a * x + row.d * z;
    r.col(0) = ct * x + st * y;
    r.col(1) = ct * y - st * x;
    r.col(2) = z;
    out.axis[i] = r.col(2);
    out.origin[i] = p;
  }
  out.flange_rotation = r;
  out.flange_position = p;
  out.shaft_direction.noalias() = r * shaft_in_flange_;
  out.tip.noalias() = r * tip_in_flange_;
  out.tip += p;
  out.shaft_point = out.tip - depth * out.shaft_direction;
}

void Chain::jacobian(const ChainState& s, Jacobian& out) noexcept {
  for (int i = 0; i < kJoints; ++i) {
    out.block<3, 1>(0, i) = s.axis[i].cross(s.tip - s.origin[i]);
    out.block<3, 1>(3, i) = s.axis[i].cross(s.shaft_point - s.origin[i]);
  }
}

}  // namespace pcnl::kin
