#include "src/plan/bspline.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pcnl::plan {

namespace {
constexpr int kDegree = 3;
}

BSpline::BSpline(std::vector<Vec3> control) : ctrl_(std::move(control)) {
  const int n = static_cast<int>(ctrl_.size());
  if (n < kDegree + 1) throw std::invalid_argument("B-spline: expected at least 4 control points, found " + std::to_string(n));
  // Clamped: degree+1 zeros and ones, uniform interior knots.
  const int inner = n - kDegree - 1;
  for (int i = 0; i <= kDegree; ++i) knots_.push_back(0.0);
  for (int i = 1; i <= inner; ++i) knots_.push_back(static_cast<double>(i) / (inner + 1));
  for (int i = 0; i <= kDegree; ++i) knots_.push_back(1.0);
}

Vec3 BSpline::eval(double u, int der) const {
  u = std::clamp(u, 0.0, 1.0);
  const int n = static_cast<int>(ctrl_.size());
  // The span k with knots[k] ≤ u < knots[k+1] (the last span for u = 1).
  int k = kDegree;
  while (k < n - 1 && knots_[k + 1] <= u) ++k;
  // Derivatives by differencing the control points (a B-spline's derivative is a B-spline).
  Vec3 d[kDegree + 1];
  for (int j = 0; j <= kDegree; ++j) d[j] = ctrl_[k - kDegree + j];
  int p = kDegree;
  for (int r = 0; r < der; ++r) {
    for (int j = 0; j < p; ++j) {
      const int i = k - p + 1 + j;
      const double den = knots_[i + p] - knots_[i];
      d[j] = den > 0 ? Vec3(p * (d[j + 1] - d[j]) / den) : Vec3::Zero();
    }
    --p;
  }
  if (p < 0) return Vec3::Zero();
  // de Boor on the remaining degree-p points (indices k-p .. k in the differenced knot frame).
  for (int r = 1; r <= p; ++r) {
    for (int j = p; j >= r; --j) {
      const int i = k - p + j;
      const double den = knots_[i + p - r + 1] - knots_[i];
      const double a = den > 0 ? (u - knots_[i]) / den : 0.0;
      d[j] = (1 - a) * d[j - 1] + a * d[j];
    }
  }
  return d[p];
}

double BSpline::curvature(double u) const {
  const Vec3 a = d1(u), b = d2(u);
  const double n = a.norm();
  return n > 1e-15 ? a.cross(b).norm() / (n * n * n) : 0.0;
}

double BSpline::length(double tol) const {
  // Five-point Gauss–Legendre per knot span, bisected until the halves agree.
  static const double x[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831, 0.9061798459386640};
  static const double w[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665, 0.2369268850561891};
  auto gauss = [&](double a, double b) {
    double s = 0;
    for (int i = 0; i < 5; ++i) s += w[i] * d1(0.5 * (a + b) + 0.5 * (b - a) * x[i]).norm();
    return 0.5 * (b - a) * s;
  };
  double total = 0;
  for (std::size_t k = kDegree; k + kDegree + 1 < knots_.size() + 0; ++k) {
    const double a = knots_[k], b = knots_[k + 1];
    if (b <= a) continue;
    // bounded bisection: up to 2^8 pieces per span
    double whole = gauss(a, b), acc = 0;
    std::vector<std::pair<double, double>> pending{{a, b}};
    std::vector<double> est{whole};
    for (int guard = 0; !pending.empty() && guard < 512; ++guard) {
      auto [l, r] = pending.back();
      const double e = est.back();
      pending.pop_back(), est.pop_back();
      const double m = 0.5 * (l + r), left = gauss(l, m), right = gauss(m, r);
      if (std::abs(left + right - e) <= tol || r - l < 1e-6) {
        acc += left + right;
      } else {
        pending.push_back({l, m}), est.push_back(left);
        pending.push_back({m, r}), est.push_back(right);
      }
    }
    for (std::size_t i = 0; i < pending.size(); ++i) acc += est[i];
    total += acc;
  }
  return total;
}

}  // namespace pcnl::plan
