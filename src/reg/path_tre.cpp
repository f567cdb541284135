#include "src/reg/path_tre.hpp"

#include <cmath>
#include <cstdio>

namespace pcnl::reg {

FiducialGeometry moved_geometry(const FiducialGeometry& g, const Rigid& t) noexcept {
  FiducialGeometry m = g;
  m.centroid = t(g.centroid);
  m.axes = t.rotation * g.axes;
  return m;
}

PathTre begin_path_tre(const FiducialGeometry& g, double fle_assumed, double fle_estimated, double limit) noexcept {
  PathTre p;
  p.limit = limit;
  p.fiducials = g.n;
  p.fle_estimated = fle_estimated > fle_assumed;
  p.fle = p.fle_estimated ? fle_estimated : fle_assumed;
  return p;
}

void add_path_sample(PathTre& p, const FiducialGeometry& g, const Vec3& point) noexcept {
  if (g.n <= 0) return;
  if (p.samples > 0) p.length += (point - p.last).norm();
  const double tre = predicted_tre(g, point, p.fle);
  if (p.at_sample < 0 || !(tre <= p.max)) p.max = tre, p.at_sample = p.samples, p.at_s = p.length;  // NaN counts as the worst
  if (p.samples == 0) p.entry = tre;
  p.target = tre;
  p.last = point;
  ++p.samples;
  p.evaluated = true;
}

PathTre predicted_tre_along(const FiducialGeometry& g, double fle_assumed, double fle_estimated, double limit,
                            const Vec3* points, int n) noexcept {
  PathTre p = begin_path_tre(g, fle_assumed, fle_estimated, limit);
  for (int k = 0; points != nullptr && k < n; ++k) add_path_sample(p, g, points[k]);
  return p;
}

void path_tre_refusal(const PathTre& p, char* out, std::size_t size) noexcept {
  if (size == 0) return;
  out[0] = 0;
  if (!p.exceeds()) return;
  const char* where = p.at_sample == 0 ? " (the entry)" : p.at_sample == p.samples - 1 ? " (the target end)" : "";
  char fle[96];
  if (p.fle_estimated) std::snprintf(fle, sizeof fle, "FLE %.2f mm estimated from the FRE, above the assumed", p.fle * 1e3);
  else std::snprintf(fle, sizeof fle, "FLE %.2f mm assumed", p.fle * 1e3);
  std::snprintf(out, size,
                "predicted TRE %.2f mm at %.1f mm along the selected path%s > max_predicted_tre_mm %.2f (%s, %d fit "
                "fiducials): register with fiducials around the path",
                p.max * 1e3, p.at_s * 1e3, where, p.limit * 1e3, fle, p.fiducials);
}

}  // namespace pcnl::reg
