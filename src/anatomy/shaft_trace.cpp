#include "src/anatomy/shaft_trace.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::anatomy {

namespace {

// [mm] taken off every free step: the sample positions and L carry rounding of ~1e-12 mm, and a
// step of exactly L − r would let it decide the far end of the ball.
constexpr double kStepSlack = 1e-9;
// [mm] the smallest δ_min honoured (a zero or NaN setting would stall the trace until K).
constexpr double kMinStep = 1e-6;

/// The straight segment from → to by arc length s [mm].
struct Segment {
  Vec3 from, dir;  // dir: to − from
  Vec3 to;
  double length;   // [mm]
  Vec3 at(double s) const { return s >= length ? to : Vec3(from + (s / length) * dir); }
};

/// A polyline by arc length [mm]; s never decreases between calls, so the piece only advances.
struct Polyline {
  const Vec3* p;
  int n;
  double mm_per_unit;
  double length = 0;  // [mm]
  int piece = 0;      // current piece p[piece] → p[piece + 1]
  double start = 0;   // [mm] arc position of p[piece]
  Polyline(const Vec3* points, int count, double unit) : p(points), n(count), mm_per_unit(unit) {
    for (int k = 0; k + 1 < n; ++k) length += piece_length(k);
  }
  double piece_length(int k) const { return (p[k + 1] - p[k]).norm() * mm_per_unit; }
  Vec3 at(double s) {
    if (n == 1 || s >= length) return p[n - 1];
    while (piece + 2 < n && s > start + piece_length(piece)) start += piece_length(piece++);
    const double len = piece_length(piece);
    if (!(len > 0)) return p[piece];
    return p[piece] + (std::fmin(s - start, len) / len) * (p[piece + 1] - p[piece]);
  }
};

template <class Curve>
ShaftTrace trace(const SdfLookup& psi, Curve& curve, double length, const ShaftTraceSettings& st) noexcept {
  ShaftTrace t;
  const int k_max = std::clamp(st.max_lookups, 1, kMaxShaftLookups);
  const double r = st.radius_mm;
  const double step_min = st.step_min_mm > kMinStep ? st.step_min_mm : kMinStep;  // NaN → kMinStep
  double s = 0.0, prev = 0.0, gap = 0.0;
  bool forced = false;
  for (int k = 0; k < k_max; ++k) {
    const Vec3 p = curve.at(s);
    const SdfSample smp = psi.sample(p);
    ++t.lookups;
    t.s_mm = s, t.point = p;
    if (!smp.inside) {
      t.verdict = ShaftVerdict::outside, t.c_lo = 0.0, t.d_nom = 0.0;
      return t;
    }
    const double l = smp.c_lo;
    t.c_lo = l, t.d_nom = smp.d_nom, t.min_c_lo = std::fmin(t.min_c_lo, l);
    if (!(l >= r)) {  // NaN r or L: not clear either
      t.verdict = smp.d_nom < r ? ShaftVerdict::violated : ShaftVerdict::tight;
      return t;
    }
    if (forced && !(0.5 * (prev + l - gap) >= r)) {  // the arc between the two samples is not certified
      t.verdict = ShaftVerdict::tight;
      return t;
    }
    if (s >= length) {
      t.verdict = ShaftVerdict::clear;
      return t;
    }
    double step = l - r - kStepSlack;
    forced = step < step_min;
    if (forced) step = step_min;
    const double next = std::fmin(s + step, length);
    gap = next - s, prev = l, s = next;
  }
  t.verdict = ShaftVerdict::undecided;
  return t;
}

}  // namespace

const char* name(ShaftVerdict v) noexcept {
  constexpr const char* k[kShaftVerdicts] = {"clear", "tight", "violated", "undecided", "outside"};
  const int i = static_cast<int>(v);
  return i >= 0 && i < kShaftVerdicts ? k[i] : "?";
}

ShaftTraceSettings shaft_settings(const Sdf& sdf, double radius_mm, double mm_per_unit, int max_lookups) {
  ShaftTraceSettings s;
  s.radius_mm = radius_mm;
  s.step_min_mm = 0.5 * sdf.grid.spacing().minCoeff();
  s.mm_per_unit = mm_per_unit;
  s.max_lookups = std::clamp(max_lookups, 1, kMaxShaftLookups);
  return s;
}

ShaftTrace trace_shaft(const SdfLookup& psi, const Vec3& from, const Vec3& to, const ShaftTraceSettings& s) noexcept {
  Segment seg{from, to - from, to, (to - from).norm() * s.mm_per_unit};
  if (!std::isfinite(seg.length)) {  // a non-finite end (or unit): nothing on it can be decided
    ShaftTrace t;
    t.verdict = ShaftVerdict::outside;
    return t;
  }
  return trace(psi, seg, seg.length, s);
}

ShaftTrace trace_polyline(const SdfLookup& psi, const Vec3* points, int count, const ShaftTraceSettings& s) noexcept {
  if (points == nullptr || count < 1) return {};
  Polyline line(points, count, s.mm_per_unit);
  if (!std::isfinite(line.length)) {  // a non-finite vertex (or unit): nothing on it can be decided
    ShaftTrace t;
    t.verdict = ShaftVerdict::outside;
    return t;
  }
  return trace(psi, line, line.length, s);
}

}  // namespace pcnl::anatomy
