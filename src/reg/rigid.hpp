// The rigid transform of specs/registration.md §1: T_A←B = (R, t) maps coordinates in B to A,
// p_A = R·p_B + t, composed as T_A←C = T_A←B · T_B←C. The rotation is proper (RᵀR = I,
// det R = +1); identifiers spell the direction (`base_from_image`, `flange_from_tool`).
#pragma once

#include "src/kinematics/types.hpp"

namespace pcnl::reg {

using kin::Mat3;
using kin::Vec3;

struct Rigid {
  Mat3 rotation = Mat3::Identity();
  Vec3 translation = Vec3::Zero();  ///< [m]

  Vec3 operator()(const Vec3& p) const { return rotation * p + translation; }
  /// T_A←C = T_A←B · T_B←C.
  Rigid operator*(const Rigid& b) const { return {rotation * b.rotation, rotation * b.translation + translation}; }
  Rigid inverse() const { return {rotation.transpose(), -(rotation.transpose() * translation)}; }
};

}  // namespace pcnl::reg
