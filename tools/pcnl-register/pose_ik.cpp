#include "tools/pcnl-register/pose_ik.hpp"

#include <cmath>

#include <Eigen/Cholesky>

namespace pcnl::register_tool {

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

/// The rotation vector ω with exp([ω]×) = r (base frame), |ω| ≤ π.
kin::Vec3 rotation_vector(const kin::Mat3& r) {
  Eigen::Quaterniond q(r);
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-300) return kin::Vec3::Zero();
  return (2.0 * std::atan2(s, q.w()) / s) * q.vec();
}

/// [p_target − p; ω(R_target·Rᵀ)] of the state.
Vec6 pose_error(const kin::ChainState& s, const reg::Rigid& target) {
  Vec6 e;
  e.head<3>() = target.translation - s.flange_position;
  e.tail<3>() = rotation_vector(target.rotation * s.flange_rotation.transpose());
  return e;
}

/// The geometric Jacobian of the flange: d[p; θ]/dq, column i = [z_i × (p − o_i); z_i].
Mat6 flange_jacobian(const kin::ChainState& s) {
  Mat6 j;
  for (int i = 0; i < kin::kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    j.block<3, 1>(0, i) = s.axis[k].cross(s.flange_position - s.origin[k]);
    j.block<3, 1>(3, i) = s.axis[k];
  }
  return j;
}

double wrap(double a) { return std::remainder(a, 2.0 * M_PI); }  // (−π, π]

/// Each joint shifted by whole turns into [lower, upper] where one fits; false when one does not.
bool into_limits(kin::Joints& q, const kin::JointLimits& lim) {
  for (int i = 0; i < kin::kJoints; ++i) {
    for (const double turn : {0.0, 2.0 * M_PI, -2.0 * M_PI}) {
      if (q[i] + turn >= lim.lower[i] && q[i] + turn <= lim.upper[i]) {
        q[i] += turn;
        break;
      }
    }
  }
  return lim.contains(q);
}

/// Position [m] weighted as a rotation [rad] over a 0.1 m lever: the step balances both.
constexpr double kLever = 0.1;

double cost(const Vec6& e) { return (e.head<3>() / kLever).squaredNorm() + e.tail<3>().squaredNorm(); }

/// The seed of attempt k: zero, mid range, then points of a fixed low-discrepancy set in the limits.
kin::Joints seed(int k, const kin::JointLimits& lim) {
  if (k == 0) return kin::Joints::Zero();
  if (k == 1) return lim.mid_range();
  kin::Joints q;
  static constexpr double kPrimes[kin::kJoints] = {2, 3, 5, 7, 11, 13};
  for (int i = 0; i < kin::kJoints; ++i) {
    // The radical inverse of k in base prime i: a Halton point in [0, 1).
    double f = 1.0, r = 0.0;
    for (int n = k; n > 0; n /= static_cast<int>(kPrimes[i])) {
      f /= kPrimes[i];
      r += f * (n % static_cast<int>(kPrimes[i]));
    }
    const double lo = std::max(lim.lower[i], -M_PI), hi = std::min(lim.upper[i], M_PI);
    q[i] = lo + r * (hi - lo);
  }
  return q;
}

/// One damped least-squares descent from q; true when it reached both tolerances.
bool descend(const kin::Chain& chain, const reg::Rigid& target, kin::Joints& q, Vec6& e) {
  kin::ChainState s;
  chain.forward(q, 0.0, s);
  e = pose_error(s, target);
  double lambda = 1e-2;
  for (int it = 0; it < kPoseIkIterations; ++it) {
    if (e.head<3>().norm() <= kPoseIkPositionTolerance && e.tail<3>().norm() <= kPoseIkRotationTolerance) return true;
    Mat6 j = flange_jacobian(s);
    Vec6 w = e;
    j.topRows<3>() /= kLever;
    w.head<3>() /= kLever;
    const Mat6 jtj = j.transpose() * j;
    const Vec6 jtw = j.transpose() * w;
    bool stepped = false;
    for (int tries = 0; tries < 30 && !stepped; ++tries) {
      Mat6 a = jtj;
      a.diagonal().array() += lambda * lambda;
      kin::Joints dq = a.ldlt().solve(jtw);
      const double big = dq.cwiseAbs().maxCoeff();
      if (!std::isfinite(big)) return false;
      if (big > 0.5) dq *= 0.5 / big;  // a step of at most 0.5 rad per joint
      kin::Joints next = q + dq;
      for (int i = 0; i < kin::kJoints; ++i) next[i] = wrap(next[i]);
      kin::ChainState ns;
      chain.forward(next, 0.0, ns);
      const Vec6 ne = pose_error(ns, target);
      if (cost(ne) < cost(e)) {
        q = next, s = ns, e = ne;
        lambda = std::max(lambda * 0.3, 1e-12);
        stepped = true;
      } else {
        lambda *= 4.0;
      }
    }
    if (!stepped) break;  // no step lowers the error: a local minimum or the edge of the workspace
  }
  return e.head<3>().norm() <= kPoseIkPositionTolerance && e.tail<3>().norm() <= kPoseIkRotationTolerance;
}

}  // namespace

PoseIk pose_ik(const kin::Chain& chain, const kin::JointLimits& limits, const reg::Rigid& target) {
  PoseIk best;
  double best_cost = INFINITY;
  bool reached_outside = false;
  for (int k = 0; k < kPoseIkSeeds; ++k) {
    kin::Joints q = seed(k, limits);
    Vec6 e;
    const bool reached = descend(chain, target, q, e);
    if (reached && into_limits(q, limits)) return {true, false, q, e.head<3>().norm(), e.tail<3>().norm()};
    if (cost(e) < best_cost) {
      best_cost = cost(e);
      best = {false, false, q, e.head<3>().norm(), e.tail<3>().norm()};
    }
    reached_outside = reached_outside || reached;
  }
  best.outside_limits = reached_outside;
  return best;
}

}  // namespace pcnl::register_tool
