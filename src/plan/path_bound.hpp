// The certified minimum of a clearance along a curve (specs/imaging-anatomy.md §4.6): the
// Lipschitz bound between samples of the planner's B-spline, tightened by bisection.
//
// dist(·, U) − m is 1-Lipschitz. If L_k ≤ it at consecutive samples u_k < u_{k+1} of a curve and
// Δs_k ≥ the arc length between them, every point of that arc has a value ≥ ½(L_k + L_{k+1} −
// Δs_k). Δs_k comes from the hodograph: C′ of a clamped cubic B-spline is a quadratic B-spline
// with control points Q_i = 3(P_{i+1} − P_i)/(t_{i+4} − t_{i+1}), so |C′| ≤ max_i |Q_i| (convex
// hull) and Δs_k ≤ max_i |Q_i|·(u_{k+1} − u_k). Where an arc's bound is below the target the arc
// is halved (C and L evaluated at its midpoint), at most `levels` times: each level halves the
// Δs/2 the bound gives away. No allocation, no exceptions: the planner calls it per evaluation.
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace pcnl::plan {

using Vec3 = Eigen::Vector3d;

/// Bisection levels per arc (spec: ≤ 6; each level halves what the bound gives away).
inline constexpr int kMaxBisectionLevels = 6;

/// An upper bound on |C′(u)|, u ∈ [0, 1], of the clamped uniform cubic B-spline with control
/// points ctrl[0 … n−1] (BSpline's knot vector): max_i |Q_i| of its hodograph, in ctrl's units per
/// unit u. n ≥ 4.
double hodograph_bound(const Vec3* ctrl, int n);

/// C(u) of that B-spline (de Boor; u clamped to [0, 1]), without allocation: the bisection's
/// evaluations. n ≥ 4. Equal to BSpline(ctrl).point(u) to rounding.
Vec3 curve_point(const Vec3* ctrl, int n, double u);

struct CurveSample {
  double u = 0.0;      ///< curve parameter, samples sorted by it
  double lower = 0.0;  ///< L: a lower bound of the 1-Lipschitz quantity at C(u) (units of `speed`)
};

struct BoundOptions {
  double target = 0.0;  ///< arcs whose bound is below this are bisected (the required value)
  int levels = kMaxBisectionLevels;
  /// An arc with an end sample already below target is not bisected: the miss is certain and
  /// its bound is within Δs/2 of that sample's L (saves the lookups on paths through an obstacle).
  bool skip_missed = true;
};

struct CertifiedMinimum {
  double value = HUGE_VAL;  ///< m: every point of the curve between the first and last sample is ≥ m
  double u = 0.0;           ///< the middle of the (sub-)arc that gave m
  int evaluations = 0;      ///< bisection evaluations of lower()
  int levels_used = 0;      ///< deepest bisection level reached
};

namespace detail {

template <class Lower>
void refine_arc(double ua, double la, double ub, double lb, int level, double speed, Lower& lower, const BoundOptions& o,
                CertifiedMinimum& out) {
  const double bound = 0.5 * (la + lb - speed * (ub - ua));
  const bool missed = o.skip_missed && (la < o.target || lb < o.target);
  if (!(bound < o.target) || level >= o.levels || missed) {
    if (bound < out.value) out.value = bound, out.u = 0.5 * (ua + ub);
    return;
  }
  const double um = 0.5 * (ua + ub);
  const double lm = lower(um);
  ++out.evaluations;
  if (level + 1 > out.levels_used) out.levels_used = level + 1;
  refine_arc(ua, la, um, lm, level + 1, speed, lower, o, out);
  refine_arc(um, lm, ub, lb, level + 1, speed, lower, o, out);
}

}  // namespace detail

/// m = min over arcs of ½(L_k + L_{k+1} − speed·(u_{k+1} − u_k)), each arc below o.target bisected
/// (lower(u) gives L at C(u)). `speed` bounds |C′| in L's units per unit u (hodograph_bound, in
/// the same unit as L). With fewer than 2 samples: the single sample's L (or +∞ for none).
template <class Lower>
CertifiedMinimum certified_minimum(const CurveSample* s, int n, double speed, Lower&& lower, const BoundOptions& o = {}) {
  CertifiedMinimum out;
  if (n == 1) out.value = s[0].lower, out.u = s[0].u;
  for (int k = 0; k + 1 < n; ++k) detail::refine_arc(s[k].u, s[k].lower, s[k + 1].u, s[k + 1].lower, 0, speed, lower, o, out);
  return out;
}

}  // namespace pcnl::plan
