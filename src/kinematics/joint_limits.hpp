// The joint-limit change of variable of thesis eqs 2.10–2.14: each joint's open interval
// (lower, upper) maps onto the whole real line, so an iteration in ψ can never leave the
// limits. Near a limit dq/dψ → 0 and that joint's Jacobian column fades.
#pragma once

#include <algorithm>
#include <cmath>

#include "src/kinematics/types.hpp"

namespace pcnl::kin {

/// Fraction of each joint's range kept clear of the limits when mapping q → ψ, so a seed lying
/// exactly on a limit maps to a large but finite ψ.
constexpr double kLimitInteriorFraction = 1e-9;

/// q → ψ (eq. 2.10); q is first clamped into the open interval.
inline Joints psi_from_q(const Joints& q, const JointLimits& lim) {
  Joints psi;
  for (int i = 0; i < kJoints; ++i) {
    const double range = lim.upper[i] - lim.lower[i];
    const double margin = kLimitInteriorFraction * range;
    const double qi = std::clamp(q[i], lim.lower[i] + margin, lim.upper[i] - margin);
    psi[i] = std::tan(M_PI * (qi - lim.lower[i]) / range - 0.5 * M_PI);
  }
  return psi;
}

/// dq/dψ (eq. 2.14) at ψ.
inline Joints dq_dpsi_at(const Joints& psi, const JointLimits& lim) {
  Joints d;
  for (int i = 0; i < kJoints; ++i) {
    d[i] = (lim.upper[i] - lim.lower[i]) / (M_PI * (1.0 + psi[i] * psi[i]));
  }
  return d;
}

/// ψ → q (eq. 2.11), and dq/dψ (eq. 2.14) at the same ψ.
inline void q_from_psi(const Joints& psi, const JointLimits& lim, Joints& q, Joints& dq_dpsi) {
  for (int i = 0; i < kJoints; ++i) {
    const double range = lim.upper[i] - lim.lower[i];
    q[i] = range / M_PI * (std::atan(psi[i]) + 0.5 * M_PI) + lim.lower[i];
    dq_dpsi[i] = range / (M_PI * (1.0 + psi[i] * psi[i]));
  }
}

}  // namespace pcnl::kin
