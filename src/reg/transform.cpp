#include "src/reg/transform.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/SVD>

namespace pcnl::reg {

namespace {

/// A derived figure in a message: 6 significant digits (the raw values follow in full).
std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string matrix_text(const Mat3& m) {
  std::string s = "[";
  for (int r = 0; r < 3; ++r) {
    const double row[3] = {m(r, 0), m(r, 1), m(r, 2)};
    s += (r ? ", " : "") + exact_vector(row, 3);
  }
  return s + "]";
}

Mat3 read_rotation_matrix(config::TomlTable& t) {
  const auto rows = t.rows<3>("rotation", 3, 3);
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = rows[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
  const double err = orthonormality_error(m);
  if (!(err <= kRotationTolerance)) {
    t.fail("rotation", "expected a rotation matrix (max|RᵀR − I| ≤ 1e-6), found max|RᵀR − I| = " + short_number(err) +
                           " (scaled or skewed?): " + matrix_text(m));
  }
  const double det = m.determinant();
  if (det < 0) {
    t.fail("rotation", "expected a proper rotation (det R = +1), found det R = " + short_number(det) +
                           ", a mirror (left-right flip or handedness?): " + matrix_text(m));
  }
  // A matrix orthonormal to rounding is kept bit for bit (a written rotation reads back exactly);
  // anything further off is replaced by its nearest rotation.
  return err <= 4 * std::numeric_limits<double>::epsilon() ? m : nearest_rotation(m);
}

Mat3 read_quaternion(config::TomlTable& t) {
  const auto q = t.numbers<4>("quaternion_wxyz");
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(norm - 1.0) <= kRotationTolerance)) {
    t.fail("quaternion_wxyz", "expected a unit quaternion (| |q| − 1 | ≤ 1e-6), found |q| = " + short_number(norm) + ": " +
                                  exact_vector(q.data(), 4));
  }
  // Eigen's constructor takes w first; its coeffs() would be x, y, z, w.
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}

}  // namespace

double orthonormality_error(const Mat3& r) { return (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff(); }

Mat3 nearest_rotation(const Mat3& m) {
  const Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 u = svd.matrixU(), v = svd.matrixV();
  Vec3 d(1.0, 1.0, (u * v.transpose()).determinant() < 0 ? -1.0 : 1.0);
  return u * d.asDiagonal() * v.transpose();
}

const char* name(Convention c) { return c == Convention::lps ? "LPS" : "RAS"; }

Mat3 lps_from_ras() { return Vec3(-1.0, -1.0, 1.0).asDiagonal(); }

Vec3 to_lps(const Vec3& p, Convention c) { return c == Convention::lps ? p : Vec3(lps_from_ras() * p); }

Rigid base_from_lps(const Rigid& base_from_image, Convention c) {
  if (c == Convention::lps) return base_from_image;
  return base_from_image * Rigid{lps_from_ras(), Vec3::Zero()};  // T_base←LPS = T_base←RAS · F (F = F⁻¹)
}

Rigid lps_between_images(const Rigid& t, Convention c) {
  if (c == Convention::lps) return t;
  const Rigid f{lps_from_ras(), Vec3::Zero()};
  return f * t * f;
}

Convention read_convention(config::TomlTable& t, std::string_view key) {
  if (!t.has(key)) {
    t.fail(key, "missing key; expected \"LPS\" or \"RAS\" (a file with image coordinates declares its convention, no default)");
  }
  const std::string v = t.string(key);
  if (v == "LPS") return Convention::lps;
  if (v == "RAS") return Convention::ras;
  t.fail(key, "expected \"LPS\" or \"RAS\", found \"" + v + "\"");
}

Rigid read_transform(config::TomlTable& t) {
  const bool has_matrix = t.has("rotation"), has_quaternion = t.has("quaternion_wxyz");
  if (has_matrix && has_quaternion) {
    t.fail("quaternion_wxyz", "expected exactly one of rotation or quaternion_wxyz, found both");
  }
  if (!has_matrix && !has_quaternion) {
    t.fail("rotation", "missing key; expected rotation = [[r11, r12, r13], …] (row-major) or quaternion_wxyz = [w, x, y, z]");
  }
  Rigid out;
  out.rotation = has_matrix ? read_rotation_matrix(t) : read_quaternion(t);
  const auto p = t.numbers<3>("translation_mm");
  out.translation = Vec3(p[0], p[1], p[2]) * 1e-3;
  return out;
}

std::string exact_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v == 0.0 ? 0.0 : v);  // "-0" would read back as the TOML integer 0
  return b;
}

std::string exact_vector(const double* v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + exact_number(v[i]);
  return s + "]";
}

std::string transform_toml(const Rigid& t, RotationStorage storage) {
  std::string s;
  if (storage == RotationStorage::matrix) {
    s = "rotation = " + matrix_text(t.rotation) + "\n";
  } else {
    Eigen::Quaterniond q(t.rotation);
    if (q.w() < 0) q.coeffs() = -q.coeffs();  // the same rotation; files keep w ≥ 0
    const double wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
    s = "quaternion_wxyz = " + exact_vector(wxyz, 4) + "\n";
  }
  const Vec3 mm = t.translation * 1e3;
  return s + "translation_mm = " + exact_vector(mm.data(), 3) + "\n";
}

Mat3 mobile_xyz(double alpha, double beta, double gamma) {
  using Eigen::AngleAxisd;
  return (AngleAxisd(alpha, Vec3::UnitX()) * AngleAxisd(beta, Vec3::UnitY()) * AngleAxisd(gamma, Vec3::UnitZ()))
      .toRotationMatrix();
}

Rigid meca_pose(const std::array<double, 6>& p) {
  return {mobile_xyz(kin::deg_to_rad(p[3]), kin::deg_to_rad(p[4]), kin::deg_to_rad(p[5])), Vec3(p[0], p[1], p[2]) * 1e-3};
}

}  // namespace pcnl::reg
