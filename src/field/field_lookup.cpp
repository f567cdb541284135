#include "src/field/field_lookup.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::field {

FieldLookup::FieldLookup(const FieldGrid& g, OutsidePolicy policy, double max_force)
    : data_(g.data.data()), origin_(g.grid.origin), inv_spacing_(1.0 / g.grid.spacing),
      nx_(g.grid.dims[0]), ny_(g.grid.dims[1]), nz_(g.grid.dims[2]),
      sy_(g.grid.dims[0]), sz_(std::int64_t{g.grid.dims[0]} * g.grid.dims[1]), policy_(policy),
      max_force_(max_force) {}

bool FieldLookup::sample(const kin::Vec3& x, kin::Vec3& g, double& psi) const noexcept {
  g.setZero();
  psi = 0.0;
  if (!x.allFinite()) return false;
  double u[3] = {(x.x() - origin_.x()) * inv_spacing_, (x.y() - origin_.y()) * inv_spacing_,
                 (x.z() - origin_.z()) * inv_spacing_};
  const int n[3] = {nx_, ny_, nz_};
  bool inside = true;
  for (int a = 0; a < 3; ++a) {
    const double hi = n[a] - 1;
    if (u[a] < 0.0 || u[a] > hi) {
      inside = false;
      u[a] = std::clamp(u[a], 0.0, hi);
    }
  }
  if (!inside && policy_ == OutsidePolicy::zero_force) return false;
  int i[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    i[a] = std::min(static_cast<int>(u[a]), n[a] - 2);
    t[a] = u[a] - i[a];
  }
  const float* c = data_ + 4 * (i[0] + sy_ * i[1] + sz_ * i[2]);
  const std::int64_t dx = 4, dy = 4 * sy_, dz = 4 * sz_;
  double acc[4] = {0, 0, 0, 0};
  for (int corner = 0; corner < 8; ++corner) {
    const int bx = corner & 1, by = (corner >> 1) & 1, bz = (corner >> 2) & 1;
    const double w = (bx ? t[0] : 1 - t[0]) * (by ? t[1] : 1 - t[1]) * (bz ? t[2] : 1 - t[2]);
    const float* p = c + bx * dx + by * dy + bz * dz;
    for (int k = 0; k < 4; ++k) acc[k] += w * static_cast<double>(p[k]);
  }
  g = kin::Vec3(acc[0], acc[1], acc[2]);
  psi = acc[3];
  return inside;
}

GuidanceForce FieldLookup::force(const kin::Vec3& x, const kin::Vec3& v) const noexcept {
  GuidanceForce out;
  kin::Vec3 g;
  double psi;
  out.inside = sample(x, g, psi);
  if (!out.inside && policy_ == OutsidePolicy::zero_force) return out;
  kin::Vec3 f = g - psi * (v.allFinite() ? v : kin::Vec3::Zero());
  out.requested = f.norm();
  if (out.requested > max_force_) {
    f *= max_force_ / out.requested;
    out.clamped = true;
  }
  out.force = f;
  return out;
}

}  // namespace pcnl::field
