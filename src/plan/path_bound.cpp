#include "src/plan/path_bound.hpp"

#include <algorithm>

namespace pcnl::plan {

namespace {

/// Knot t_j of the clamped uniform cubic knot vector of n control points (BSpline's): four
/// zeros, n − 4 uniform interior knots, four ones.
double knot(int j, int n) { return std::clamp(static_cast<double>(j - 3) / (n - 3), 0.0, 1.0); }

}  // namespace

double hodograph_bound(const Vec3* ctrl, int n) {
  double v = 0.0;
  for (int i = 0; i + 1 < n; ++i) {
    const double span = knot(i + 4, n) - knot(i + 1, n);  // > 0 for every i of a clamped vector
    v = std::max(v, 3.0 * (ctrl[i + 1] - ctrl[i]).norm() / span);
  }
  return v;
}

Vec3 curve_point(const Vec3* ctrl, int n, double u) {
  u = std::clamp(u, 0.0, 1.0);
  // The span k with t_k ≤ u < t_{k+1}: uniform inside, so direct; the last span holds u = 1.
  const int k = std::min(3 + static_cast<int>(u * (n - 3)), n - 1);
  Vec3 d[4] = {ctrl[k - 3], ctrl[k - 2], ctrl[k - 1], ctrl[k]};
  for (int r = 1; r <= 3; ++r) {
    for (int j = 3; j >= r; --j) {
      const double lo = knot(j + k - 3, n), hi = knot(j + 1 + k - r, n);
      const double a = hi > lo ? (u - lo) / (hi - lo) : 0.0;
      d[j] = (1.0 - a) * d[j - 1] + a * d[j];
    }
  }
  return d[3];
}

}  // namespace pcnl::plan
