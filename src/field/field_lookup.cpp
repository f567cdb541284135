#include "src/field/field_lookup.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::field {

FieldLookup::FieldLookup(const FieldGrid& g, OutsidePolicy policy, double max_force)
    : data_(g.data.data()),
      origin_(g.grid.origin),
      inv_spacing_(1.0 / g.grid.spacing),
      nx_(g.grid.dims[0]),
      ny_(g.grid.dims[1]),
      nz_(g.grid.dims[2]),
      sy_(g.grid.dims[0]),
      sz_(std::int64_t{g.grid.dims[0]} * g.grid.dims[1]),
      policy_(policy),
      max_force_(max_force) {}

namespace {
inline void lerp4(const float* a, const float* b, float t, float* out) {
  for (int c = 0; c < 4; ++c) out[c] = a[c] + t * (b[c] - a[c]);
}
}  // namespace

bool FieldLookup::sample(const kin::Vec3& x, kin::Vec3& g, double& psi) const noexcept {
  double u[3] = {(x.x() - origin_.x()) * inv_spacing_, (x.y() - origin_.y()) * inv_spacing_,
                 (x.z() - origin_.z()) * inv_spacing_};
  const int n[3] = {nx_, ny_, nz_};
  // One comparison chain decides inside; NaN compares false and lands outside.
  bool inside = u[0] >= 0.0 && u[0] <= n[0] - 1 && u[1] >= 0.0 && u[1] <= n[1] - 1 && u[2] >= 0.0 && u[2] <= n[2] - 1;
  if (!inside) {
    g.setZero();
    psi = 0.0;
    if (policy_ == OutsidePolicy::zero_force || !x.allFinite()) return false;
    for (int a = 0; a < 3; ++a) u[a] = std::clamp(u[a], 0.0, double(n[a] - 1));
  }
  int i[3];
  float t[3];
  for (int a = 0; a < 3; ++a) {
    i[a] = std::min(static_cast<int>(u[a]), n[a] - 2);
    t[a] = static_cast<float>(u[a] - i[a]);
  }
  const float* c = data_ + 4 * (i[0] + sy_ * i[1] + sz_ * i[2]);
  const std::int64_t dy = 4 * sy_, dz = 4 * sz_;
  float x00[4], x10[4], x01[4], x11[4], y0[4], y1[4], r[4];
  lerp4(c, c + 4, t[0], x00);
  lerp4(c + dy, c + dy + 4, t[0], x10);
  lerp4(c + dz, c + dz + 4, t[0], x01);
  lerp4(c + dy + dz, c + dy + dz + 4, t[0], x11);
  lerp4(x00, x10, t[1], y0);
  lerp4(x01, x11, t[1], y1);
  lerp4(y0, y1, t[2], r);
  g = kin::Vec3(double(r[0]), double(r[1]), double(r[2]));
  psi = double(r[3]);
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

RouteCheck check_route(const FieldGrid& grid, const std::vector<kin::Vec3>& route, double margin, double max_force) {
  RouteCheck c;
  c.depth = route.empty() ? 0.0 : HUGE_VAL;
  const FieldLookup look(grid, OutsidePolicy::zero_force, max_force);
  const kin::Vec3 lo = grid.grid.origin;
  const kin::Vec3 hi = grid.grid.node(grid.grid.dims[0] - 1, grid.grid.dims[1] - 1, grid.grid.dims[2] - 1);
  for (std::size_t i = 0; i < route.size(); ++i) {
    const kin::Vec3& p = route[i];
    const double depth = std::min((p - lo).minCoeff(), (hi - p).minCoeff());
    if (!(depth >= margin)) {
      c.fault = RouteCheck::Fault::outside, c.index = i, c.point = p, c.depth = depth;
      return c;
    }
    const double f = look.force(p, kin::Vec3::Zero()).requested;
    c.largest_force = std::max(c.largest_force, f);
    c.depth = std::min(c.depth, depth);
    if (!(f <= max_force)) {
      c.fault = RouteCheck::Fault::force, c.index = i, c.point = p;
      return c;
    }
  }
  return c;
}

}  // namespace pcnl::field
