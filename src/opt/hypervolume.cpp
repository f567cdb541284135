#include "src/opt/hypervolume.hpp"

#include <algorithm>

namespace pcnl::opt {

namespace {

using Pts = std::vector<std::vector<double>>;

double hv2(Pts pts, const std::vector<double>& ref) {
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a[0] < b[0] || (a[0] == b[0] && a[1] < b[1]); });
  double v = 0, best = ref[1];
  for (const auto& p : pts) {
    if (p[1] < best) {
      v += (ref[0] - p[0]) * (best - p[1]);
      best = p[1];
    }
  }
  return v;
}

double hv(Pts pts, const std::vector<double>& ref, std::size_t d) {
  if (pts.empty()) return 0.0;
  if (d == 1) {
    double m = ref[0];
    for (const auto& p : pts) m = std::min(m, p[0]);
    return ref[0] - m;
  }
  if (d == 2) return hv2(std::move(pts), ref);
  // Slice along the last objective: between consecutive values, the (d−1)-volume of the
  // points at or below the slice.
  std::sort(pts.begin(), pts.end(), [d](const auto& a, const auto& b) { return a[d - 1] < b[d - 1]; });
  double v = 0;
  Pts below;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    below.push_back(pts[i]);
    const double top = i + 1 < pts.size() ? pts[i + 1][d - 1] : ref[d - 1];
    const double depth = top - pts[i][d - 1];
    if (depth > 0) v += depth * hv(below, ref, d - 1);
  }
  return v;
}

}  // namespace

double hypervolume(std::vector<std::vector<double>> points, const std::vector<double>& reference) {
  const std::size_t d = reference.size();
  Pts inside;
  for (auto& p : points) {
    if (p.size() != d) continue;
    bool ok = true;
    for (std::size_t k = 0; k < d; ++k) ok = ok && p[k] < reference[k];
    if (ok) inside.push_back(std::move(p));
  }
  return hv(std::move(inside), reference, d);
}

}  // namespace pcnl::opt
