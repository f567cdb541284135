// Sphere tracing of a shaft on the safety field ψ (specs/imaging-anatomy.md §4.6 "Shaft at
// 1 kHz"; Hart, The Visual Computer 12 (1996)): whether every point of a segment (or of a
// polyline: a bent tool's sampled shape) keeps a guaranteed clearance ≥ r from every obstacle
// beyond its margin, decided in at most K lookups. Pure: no heap, no exceptions, no I/O.
//
// dist(·, U) is 1-Lipschitz, and so is ψ (margins folded in). At arc position s the lookup gives
// L = c_lo(ψ) ≤ min_c (dist(p, U_c) − m_c), guaranteed (§4.2):
//   L < r           not clear: violated if d_nom < r too, else tight (within the grid allowance);
//   L ≥ r           every point within L − r of p is clear: step Δ = max(L − r, δ_min);
//   Δ forced to δ_min  the next L′ must give ½(L + L′ − Δ) ≥ r (the Lipschitz bound between two
//                   samples Δ apart), else tight;
//   s = ℓ           the end (the tip) itself sampled and clear: clear.
// K lookups without reaching the end: undecided; a sample off ψ's node hull: outside. Only
// `clear` means clear. Steps are in arc length, so a polyline is traced across its vertices as
// one curve (a point within arc Δ is within Euclidean Δ); the caller adds the polyline's largest
// deviation from the modelled bent shape to r.
//
// Units: ψ's values and r are mm; the query frame is the lookup's (image: mm, base: m), so the
// settings carry the frame's length unit in mm (1 for the image frame, 1000 for the base frame).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "src/anatomy/grid.hpp"
#include "src/anatomy/sdf_lookup.hpp"

namespace pcnl::anatomy {

enum class ShaftVerdict : std::uint8_t { clear = 0, tight = 1, violated = 2, undecided = 3, outside = 4 };
inline constexpr int kShaftVerdicts = 5;
const char* name(ShaftVerdict v) noexcept;  ///< "clear", "tight", "violated", "undecided", "outside"

/// The most lookups one trace may make (the tick's budget: 64 × ~30 ns).
inline constexpr int kMaxShaftLookups = 64;

struct ShaftTraceSettings {
  double radius_mm = 0.0;       ///< [mm] r: the tool's radius (+ a polyline's deviation); may be < 0 (withdrawal)
  double step_min_mm = 0.4;     ///< [mm] δ_min = ½ h_min of ψ's grid
  double mm_per_unit = 1.0;     ///< [mm] per length unit of the lookup's query frame (image 1, base 1000)
  int max_lookups = kMaxShaftLookups;  ///< K, 1 … kMaxShaftLookups (clamped into it)
};

/// δ_min = ½ h_min of `sdf`'s grid and the rest as given.
ShaftTraceSettings shaft_settings(const Sdf& sdf, double radius_mm, double mm_per_unit, int max_lookups = kMaxShaftLookups);

struct ShaftTrace {
  ShaftVerdict verdict = ShaftVerdict::undecided;
  int lookups = 0;              ///< ψ lookups made (≤ K)
  double s_mm = 0.0;            ///< [mm] arc position of the last sample (from the first point)
  Vec3 point = Vec3::Zero();    ///< the last sample, query frame
  double min_c_lo = std::numeric_limits<double>::infinity();  ///< [mm] smallest L seen (inside samples)
  double c_lo = 0.0;            ///< [mm] L at the last sample (0 when it was outside)
  double d_nom = 0.0;           ///< [mm] d_nom at the last sample

  bool clear() const { return verdict == ShaftVerdict::clear; }
};

/// The segment from `from` (the entry, RCM point) to `to` (the tip), query frame; from = to
/// checks the tip alone (one lookup). A non-finite point or unit: outside, no lookup.
ShaftTrace trace_shaft(const SdfLookup& psi, const Vec3& from, const Vec3& to, const ShaftTraceSettings& s) noexcept;

/// The polyline points[0] … points[count − 1] (count ≥ 1), traced as one curve by arc length.
/// count < 1 or a null pointer: undecided, no lookup; a non-finite vertex: outside, no lookup.
ShaftTrace trace_polyline(const SdfLookup& psi, const Vec3* points, int count, const ShaftTraceSettings& s) noexcept;

// The trace itself, on any lookup type with SdfLookup's index_of() and clearance_at_index()
// (the tests count lookups through a wrapper); trace_shaft and trace_polyline are it on SdfLookup.
namespace detail {

// [mm] taken off every free step: the sample positions and L carry rounding of ~1e-12 mm, and a
// step of exactly L − r would let it decide the far end of the ball.
inline constexpr double kStepSlack = 1e-9;
// [mm] the smallest δ_min honoured (a zero or NaN setting would stall the trace until K).
inline constexpr double kMinStep = 1e-6;

/// The straight segment from → to by arc length s [mm], stepped in index space: ξ is linear
/// along it, so a sample costs one multiply-add per axis before the lookup (no K·p).
struct Segment {
  Vec3 from, dir, to;      // query frame; dir = to − from
  Vec3 xi_from, dxi, xi_to;  // ξ of from, ξ(to) − ξ(from), ξ of to
  double length, per_mm;   // [mm], 1 / length
  template <class Lookup>
  Segment(const Lookup& psi, const Vec3& a, const Vec3& b, double mm_per_unit)
      : from(a), dir(b - a), to(b), xi_from(psi.index_of(a)), dxi(psi.index_of(b) - xi_from), xi_to(psi.index_of(b)),
        length(dir.norm() * mm_per_unit), per_mm(length > 0 ? 1.0 / length : 0.0) {}
  Vec3 xi(double s) const { return s >= length ? xi_to : Vec3(xi_from + (s * per_mm) * dxi); }
  Vec3 point(double s) const { return s >= length ? to : Vec3(from + (s * per_mm) * dir); }
};

/// A polyline by arc length [mm]; s never decreases between calls, so the piece only advances.
template <class Lookup>
struct Polyline {
  const Lookup& psi;
  const Vec3* p;
  int n;
  double mm_per_unit;
  double length = 0;  // [mm]
  int piece = 0;      // current piece p[piece] → p[piece + 1]
  double start = 0;   // [mm] arc position of p[piece]
  Polyline(const Lookup& look, const Vec3* points, int count, double unit) : psi(look), p(points), n(count), mm_per_unit(unit) {
    for (int k = 0; k + 1 < n; ++k) length += piece_length(k);
  }
  double piece_length(int k) const { return (p[k + 1] - p[k]).norm() * mm_per_unit; }
  Vec3 point(double s) {
    if (n == 1 || s >= length) return p[n - 1];
    while (piece + 2 < n && s > start + piece_length(piece)) start += piece_length(piece++);
    const double len = piece_length(piece);
    if (!(len > 0)) return p[piece];
    return p[piece] + (std::fmin(s - start, len) / len) * (p[piece + 1] - p[piece]);
  }
  Vec3 xi(double s) { return psi.index_of(point(s)); }
};

template <class Lookup, class Curve>
ShaftTrace trace(const Lookup& psi, Curve& curve, double length, const ShaftTraceSettings& st) noexcept {
  ShaftTrace t;
  const int k_max = std::clamp(st.max_lookups, 1, kMaxShaftLookups);
  const double r = st.radius_mm;
  const double step_min = st.step_min_mm > kMinStep ? st.step_min_mm : kMinStep;  // NaN → kMinStep
  double s = 0.0, prev = 0.0, gap = 0.0;
  bool forced = false;
  const auto stop = [&](ShaftVerdict v) {
    t.verdict = v, t.s_mm = s, t.point = curve.point(s);
    return t;
  };
  for (int k = 0; k < k_max; ++k) {
    const SdfClearance smp = psi.clearance_at_index(curve.xi(s));
    ++t.lookups;
    if (!smp.inside) {
      t.c_lo = 0.0, t.d_nom = 0.0;
      return stop(ShaftVerdict::outside);
    }
    const double l = smp.c_lo;
    t.c_lo = l, t.d_nom = smp.d_nom, t.min_c_lo = std::fmin(t.min_c_lo, l);
    if (!(l >= r)) return stop(smp.d_nom < r ? ShaftVerdict::violated : ShaftVerdict::tight);  // NaN: not clear either
    if (forced && !(0.5 * (prev + l - gap) >= r)) return stop(ShaftVerdict::tight);  // the arc between is not certified
    if (s >= length) return stop(ShaftVerdict::clear);
    double step = l - r - kStepSlack;
    forced = step < step_min;
    if (forced) step = step_min;
    const double next = std::fmin(s + step, length);
    gap = next - s, prev = l, s = next;
  }
  return stop(ShaftVerdict::undecided);
}

template <class Lookup>
ShaftTrace trace_segment(const Lookup& psi, const Vec3& from, const Vec3& to, const ShaftTraceSettings& s) noexcept {
  Segment seg(psi, from, to, s.mm_per_unit);
  if (!std::isfinite(seg.length)) {  // a non-finite end (or unit): nothing on it can be decided
    ShaftTrace t;
    t.verdict = ShaftVerdict::outside;
    return t;
  }
  return trace(psi, seg, seg.length, s);
}

template <class Lookup>
ShaftTrace trace_polyline(const Lookup& psi, const Vec3* points, int count, const ShaftTraceSettings& s) noexcept {
  if (points == nullptr || count < 1) return {};
  Polyline<Lookup> line(psi, points, count, s.mm_per_unit);
  if (!std::isfinite(line.length)) {  // a non-finite vertex (or unit): nothing on it can be decided
    ShaftTrace t;
    t.verdict = ShaftVerdict::outside;
    return t;
  }
  return trace(psi, line, line.length, s);
}

}  // namespace detail

}  // namespace pcnl::anatomy
