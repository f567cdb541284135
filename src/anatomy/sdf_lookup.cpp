#include "src/anatomy/sdf_lookup.hpp"

#include <cmath>
#include <string>

namespace pcnl::anatomy {

namespace {

/// The 8 corner values of the cell at linear index at (strides 1, sy, sz), as double.
template <class T>
void corners(const T* d, std::int64_t at, std::int64_t sy, std::int64_t sz, double (&c)[8]) {
  const T* p = d + at;
  c[0] = double(p[0]), c[1] = double(p[1]);
  c[2] = double(p[sy]), c[3] = double(p[sy + 1]);
  c[4] = double(p[sz]), c[5] = double(p[sz + 1]);
  c[6] = double(p[sz + sy]), c[7] = double(p[sz + sy + 1]);
}

}  // namespace

SdfLookup::SdfLookup(const Sdf& sdf, int field) {
  bind(sdf, field);
  const Mat3 a_inv = sdf.grid.axes.inverse();
  k_ = a_inv;
  b_ = -a_inv * sdf.grid.origin;
  grad_ = k_.transpose();
}

SdfLookup::SdfLookup(const Sdf& sdf, int field, const Mat3& rotation, const Vec3& translation_m) {
  bind(sdf, field);
  if (!rotation.allFinite() || !translation_m.allFinite()) throw SdfError("T_base<-image: non-finite rotation or translation");
  const double ortho = (rotation.transpose() * rotation - Mat3::Identity()).cwiseAbs().maxCoeff();
  const double det = rotation.determinant();
  if (ortho > kRigidTolerance || std::fabs(det - 1.0) > kRigidTolerance) {
    throw SdfError("T_base<-image: not a rotation (|R^T R - I| = " + std::to_string(ortho) + ", det R = " +
                   std::to_string(det) + "): a scaled, sheared or mirrored map would change distances");
  }
  const Mat3 a_inv = sdf.grid.axes.inverse();
  k_ = 1e3 * a_inv * rotation.transpose();
  b_ = -a_inv * (1e3 * rotation.transpose() * translation_m + sdf.grid.origin);
  grad_ = 1e-3 * k_.transpose();  // per metre → per mm
}

void SdfLookup::bind(const Sdf& sdf, int field) {
  if (field < 0 || field >= static_cast<int>(sdf.fields.size())) {
    throw SdfError("SDF lookup: field " + std::to_string(field) + " of " + std::to_string(sdf.fields.size()));
  }
  const SdfField& f = sdf.fields[static_cast<std::size_t>(field)];
  if (f.nodes() != sdf.grid.voxels()) throw SdfError("SDF lookup: field " + f.name + " does not fill its grid");
  if (f.encoding == Encoding::f32) {
    f32_ = f.f32.data(), lsb_ = 1.0;
  } else {
    i16_ = f.i16.data(), lsb_ = f.lsb;
  }
  const Vec3 h = sdf.grid.spacing();
  h2_ = h.cwiseProduct(h);
  half_diagonal_ = sdf.half_diagonal();
  half_min_ = 0.5 * h.minCoeff();
  last_ = Vec3(sdf.grid.dims[0] - 1, sdf.grid.dims[1] - 1, sdf.grid.dims[2] - 1);
  sy_ = sdf.grid.dims[0];
  sz_ = sy_ * sdf.grid.dims[1];
}

bool SdfLookup::cell(const Vec3& xi, double (&t)[3], double (&c)[8]) const noexcept {
  // NaN fails every comparison: a non-finite point is outside too.
  if (!(xi[0] >= 0 && xi[0] <= last_[0] && xi[1] >= 0 && xi[1] <= last_[1] && xi[2] >= 0 && xi[2] <= last_[2])) return false;
  std::int64_t n[3];
  for (int a = 0; a < 3; ++a) {
    // ξ ≥ 0 here, so truncation is the floor; ξ = N − 1 uses the last cell with t = 1.
    const std::int64_t top = static_cast<std::int64_t>(last_[a]) - 1;
    const std::int64_t fl = static_cast<std::int64_t>(xi[a]);
    n[a] = fl < top ? fl : top;
    t[a] = xi[a] - double(n[a]);
  }
  const std::int64_t at = n[0] + sy_ * n[1] + sz_ * n[2];
  if (f32_ != nullptr) {
    corners(f32_, at, sy_, sz_, c);
  } else {
    corners(i16_, at, sy_, sz_, c);
  }
  return true;
}

SdfClearance SdfLookup::clearance_at_index(const Vec3& xi) const noexcept {
  SdfClearance s;
  double t[3], c[8];
  if (!cell(xi, t, c)) return s;
  const double u = t[0], v = t[1], w = t[2];
  const double c00 = c[0] + u * (c[1] - c[0]), c10 = c[2] + u * (c[3] - c[2]);
  const double c01 = c[4] + u * (c[5] - c[4]), c11 = c[6] + u * (c[7] - c[6]);
  const double c0 = c00 + v * (c10 - c00), c1 = c01 + v * (c11 - c01);
  const double value = lsb_ * (c0 + w * (c1 - c0));
  s.c_lo = value - std::sqrt(u * (1 - u) * h2_[0] + v * (1 - v) * h2_[1] + w * (1 - w) * h2_[2]) - half_diagonal_;
  s.d_nom = value - half_min_;
  s.inside = true;
  return s;
}

SdfSample SdfLookup::sample(const Vec3& p) const noexcept {
  SdfSample s;
  double t[3], c[8];
  if (!cell(k_ * p + b_, t, c)) return s;
  const double u = t[0], v = t[1], w = t[2];
  const double c00 = c[0] + u * (c[1] - c[0]), c10 = c[2] + u * (c[3] - c[2]);
  const double c01 = c[4] + u * (c[5] - c[4]), c11 = c[6] + u * (c[7] - c[6]);
  const double c0 = c00 + v * (c10 - c00), c1 = c01 + v * (c11 - c01);
  s.value = lsb_ * (c0 + w * (c1 - c0));
  const double dx0 = (c[1] - c[0]) + v * ((c[3] - c[2]) - (c[1] - c[0]));
  const double dx1 = (c[5] - c[4]) + v * ((c[7] - c[6]) - (c[5] - c[4]));
  const Vec3 g_xi(lsb_ * (dx0 + w * (dx1 - dx0)), lsb_ * ((c10 - c00) + w * ((c11 - c01) - (c10 - c00))), lsb_ * (c1 - c0));
  const Vec3 g = grad_ * g_xi;
  s.gradient_norm = g.norm();
  s.gradient = g / std::fmax(s.gradient_norm, kGradientFloor);
  s.error = std::sqrt(u * (1 - u) * h2_[0] + v * (1 - v) * h2_[1] + w * (1 - w) * h2_[2]);
  s.c_lo = s.value - s.error - half_diagonal_;
  s.d_nom = s.value - half_min_;
  s.inside = true;
  return s;
}

}  // namespace pcnl::anatomy
