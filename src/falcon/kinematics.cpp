#include "src/falcon/kinematics.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace pcnl::falcon {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double a = 0.060, b = 0.1025, c = 0.01443, d = 0.01125, e = 0.01125, f = -0.025, r = 0.0400, s = -0.02309;
constexpr double kOffset = kPi / 12.0;
const double kPhi[3] = {kPi / 2 + kOffset, -kPi / 6 + kOffset, -5 * kPi / 6 + kOffset};

struct Leg {
  double t1, t2, t3;
};

bool leg(const Vec3& p, int i, Leg& out) {
  const double cp = std::cos(kPhi[i]), sp = std::sin(kPhi[i]);
  const double u = cp * p.x() + sp * p.y() - r;
  const double v = -sp * p.x() + cp * p.y() - s;
  const double w = p.z();
  const double c3 = (v + f) / b;
  if (!(std::abs(c3) <= 1.0)) return false;
  const double t3 = std::acos(c3);
  const double D = d + e + b * std::sin(t3);
  const double K = w * w + (u + c) * (u + c) + a * a - D * D;
  const double L0 = K - 2 * a * (u + c), L1 = -4 * a * w, L2 = K + 2 * a * (u + c);
  const double disc = L1 * L1 - 4 * L0 * L2;
  if (!(disc >= 0.0) || L2 == 0.0) return false;
  const double t = (-L1 - std::sqrt(disc)) / (2 * L2);
  const double t1 = 2 * std::atan(t);
  const double c2 = (u + c - a * std::cos(t1)) / D;
  if (!(std::abs(c2) <= 1.0)) return false;
  out = {t1, std::acos(c2), t3};
  return true;
}

}  // namespace

double thigh_deg_from_counts(int counts) noexcept { return counts * kCountDeg + kThetaOffsetDeg; }
int counts_from_thigh_deg(double deg) noexcept { return static_cast<int>(std::lround((deg - kThetaOffsetDeg) / kCountDeg)); }

bool inverse(const Vec3& p, Vec3& theta1) noexcept {
  for (int i = 0; i < 3; ++i) {
    Leg l;
    if (!leg(p, i, l)) return false;
    theta1[i] = l.t1;
  }
  return true;
}

bool jacobian(const Vec3& p, Mat3& J) noexcept {
  for (int i = 0; i < 3; ++i) {
    Leg l;
    if (!leg(p, i, l)) return false;
    const double den = -a * std::sin(l.t3) * std::sin(l.t1 - l.t2);
    if (std::abs(den) < 1e-12) return false;
    const double cp = std::cos(kPhi[i]), sp = std::sin(kPhi[i]);
    J(i, 0) = (cp * std::cos(l.t2) * std::sin(l.t3) - sp * std::cos(l.t3)) / den;
    J(i, 1) = (sp * std::cos(l.t2) * std::sin(l.t3) + cp * std::cos(l.t3)) / den;
    J(i, 2) = (std::sin(l.t2) * std::sin(l.t3)) / den;
  }
  return true;
}

FkResult forward(const Vec3& target, const Vec3& start) noexcept {
  FkResult res;
  Vec3 p = start;
  Vec3 th;
  if (!inverse(p, th)) {
    p = Vec3(0, 0, 0.125);
    if (!inverse(p, th)) return res;
  }
  Vec3 err = target - th;
  for (int it = 0; it < 20; ++it) {
    res.iterations = it + 1;
    if (err.cwiseAbs().maxCoeff() < 1e-9) {
      res.p = p, res.ok = true;
      return res;
    }
    Mat3 J;
    if (!jacobian(p, J)) return res;
    const Vec3 step = J.partialPivLu().solve(err);  // Δp = Jc·e
    double scale = 1.0;
    bool improved = false;
    for (int h = 0; h < 12; ++h, scale *= 0.5) {  // halve while out of reach or not better
      const Vec3 q = p + scale * step;
      Vec3 tq;
      if (inverse(q, tq) && (target - tq).norm() < err.norm()) {
        p = q, err = target - tq, improved = true;
        break;
      }
    }
    if (!improved) break;
    if ((scale * step).norm() < 1e-12) break;
  }
  res.p = p;
  res.ok = err.cwiseAbs().maxCoeff() < 1e-9;
  return res;
}

bool motor_commands(const Vec3& p, const Vec3& force, const ForceToCommand& cfg, std::array<int, 3>& out) noexcept {
  out = {0, 0, 0};
  Vec3 F = force.allFinite() ? force : Vec3::Zero();
  const double n = F.norm();
  if (n > cfg.max_force) F *= cfg.max_force / n;
  Mat3 J;
  if (!jacobian(p, J)) return false;
  // τ solves Jᵀ·τ = F (τ = Jcᵀ·F with Jc = J⁻¹).
  const Vec3 tau = J.transpose().partialPivLu().solve(F);
  double cmd[3], m = 0;
  for (int i = 0; i < 3; ++i) cmd[i] = -cfg.gain * tau[i], m = std::max(m, std::abs(cmd[i]));
  const double k = m > 4095.0 ? 4095.0 / m : 1.0;  // scale all three: keep the direction
  for (int i = 0; i < 3; ++i) out[i] = std::clamp(static_cast<int>(std::lround(cmd[i] * k)), -4095, 4095);
  return true;
}

Vec3 force_from_commands(const Vec3& p, const std::array<int, 3>& cmd, double gain) noexcept {
  Mat3 J;
  if (!jacobian(p, J)) return Vec3::Zero();
  Vec3 tau;
  for (int i = 0; i < 3; ++i) tau[i] = -std::clamp(cmd[i], -4095, 4095) / gain;
  return J.transpose() * tau;
}

}  // namespace pcnl::falcon
