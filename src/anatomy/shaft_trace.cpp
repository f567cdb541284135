#include "src/anatomy/shaft_trace.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::anatomy {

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
  return detail::trace_segment(psi, from, to, s);
}

ShaftTrace trace_polyline(const SdfLookup& psi, const Vec3* points, int count, const ShaftTraceSettings& s) noexcept {
  return detail::trace_polyline(psi, points, count, s);
}

}  // namespace pcnl::anatomy
