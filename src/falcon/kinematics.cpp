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

namespace {

constexpr double kFkTol = 1e-9;  // [rad] on every thigh angle (spec §7.6)
constexpr int kMaxSeeds = 24;    // fallback solves tried at most

// det J < 0 at the workspace centre; the surface det J = 0 (a singularity) separates the
// device's assembly branch from a mirror one the model also reaches in a few far corners,
// where the same three angles have a second position.
bool on_branch(const Vec3& p) noexcept {
  Mat3 J;
  return jacobian(p, J) && J.determinant() < 0.0;
}

// Damped Newton on IK from `start`: halve the step while the trial point is out of reach, the
// error does not decrease or (stay_on_branch) the trial point crosses the singular surface.
FkResult newton(const Vec3& target, const Vec3& start, int max_iterations, bool stay_on_branch) noexcept {
  FkResult res;
  Vec3 p = start, th;
  if (!inverse(p, th)) return res;
  Vec3 err = target - th;
  double det = 0.0;  // of J at the last iterate: the final step is far smaller than the way to the mirror branch
  for (int it = 0; it < max_iterations && err.cwiseAbs().maxCoeff() >= kFkTol; ++it) {
    res.iterations = it + 1;
    Mat3 J;
    if (!jacobian(p, J)) return res;
    det = J.determinant();
    const Vec3 step = J.partialPivLu().solve(err);  // Δp = Jc·e
    bool improved = false;
    double taken = 0.0;
    for (int h = 0; h < 12 && !improved; ++h) {
      const Vec3 q = p + std::ldexp(1.0, -h) * step;
      Vec3 tq;
      if (inverse(q, tq) && (target - tq).norm() < err.norm() && (!stay_on_branch || on_branch(q))) {
        taken = (q - p).norm(), p = q, err = target - tq, improved = true;
      }
    }
    if (!improved || taken < 1e-12) break;
  }
  res.p = p;
  res.ok = err.cwiseAbs().maxCoeff() < kFkTol && (res.iterations > 0 ? det < 0.0 : on_branch(p));
  return res;
}

// Fallback seeds: a 7 × 7 × 7 grid over the whole box, x, y ∈ [−60, 60] mm, z ∈ [75, 175] mm,
// the points in reach on the branch, with their angles. Built once (no heap); tried nearest in
// angle first.
struct Seeds {
  std::array<Vec3, 343> p, th;
  int n = 0;
  Seeds() {
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j)
        for (int k = 0; k < 7; ++k) {
          const Vec3 q(-0.06 + 0.02 * i, -0.06 + 0.02 * j, 0.075 + 0.1 * k / 6);
          if (on_branch(q) && inverse(q, th[static_cast<std::size_t>(n)])) p[static_cast<std::size_t>(n++)] = q;
        }
  }
};

}  // namespace

bool in_workspace(const Vec3& p) noexcept {
  Mat3 J;
  if (!jacobian(p, J) || !(J.determinant() < 0.0)) return false;
  // Near the singular surface the angles barely move with the grip: one count must move it
  // ≤ 1 mm (‖J⁻¹‖ bounded by its Frobenius norm, so slightly stricter than the 2-norm).
  return kCountDeg * kPi / 180.0 * J.inverse().norm() <= 1e-3;
}

FkResult forward(const Vec3& target, const Vec3& start) noexcept {
  Vec3 th;
  FkResult res = newton(target, inverse(start, th) ? start : Vec3(0, 0, 0.125), 20, false);
  if (res.ok) return res;
  // Far corners: the plain solve from the start leaves the reach or lands on the mirror branch.
  static const Seeds seeds;
  std::array<int, 343> order;
  std::array<double, 343> dist;
  for (int k = 0; k < seeds.n; ++k) {
    const auto u = static_cast<std::size_t>(k);
    order[u] = k, dist[u] = (seeds.th[u] - target).squaredNorm();
  }
  // The nearest few only: 2 million random points of the workspace needed at most 19 (nearly
  // all one), and angles out of reach (a garbled reply) must not stall the I/O thread: ≤ 24
  // solves, ≈ 0.5 ms.
  const int tries = std::min(seeds.n, kMaxSeeds);
  std::partial_sort(order.begin(), order.begin() + tries, order.begin() + seeds.n,
                    [&](int x, int y) { return dist[static_cast<std::size_t>(x)] < dist[static_cast<std::size_t>(y)]; });
  const int first_iterations = res.iterations;
  for (int k = 0; k < tries; ++k) {
    res = newton(target, seeds.p[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])], 40, true);
    res.iterations += first_iterations;
    res.seeds_tried = k + 1;
    if (res.ok) break;
  }
  res.fallback = true;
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
