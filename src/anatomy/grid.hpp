// The image grid of specs/imaging-anatomy.md §2: voxel index n = (i, j, k) (integers are voxel
// CENTRES), p_LPS = A·n + o in millimetres of the image frame (LPS, DICOM's patient coordinates).
// A's columns are the axis vectors (spacing × direction), orthogonal (shear and gantry tilt are
// refused by the readers); h_a = ‖A e_a‖. The box never reads NRRD or NIfTI: this type is what the
// importers hand to the distance transform and what the SDF file stores (§4.4).
// Millimetres here, like the image files; SI starts at the image → base transform.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/LU>

namespace pcnl::anatomy {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Index3 = std::array<std::int32_t, 3>;

struct Grid3 {
  Index3 dims{0, 0, 0};            ///< voxels per axis, i fastest in memory
  Mat3 axes = Mat3::Identity();    ///< A: column a = axis a's vector [mm per voxel], LPS
  Vec3 origin = Vec3::Zero();      ///< o: the centre of voxel (0, 0, 0), LPS [mm]

  std::size_t voxels() const {
    return static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) * static_cast<std::size_t>(dims[2]);
  }
  /// Linear index of (i, j, k), i fastest.
  std::size_t linear(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return static_cast<std::size_t>(i + dims[0] * (j + static_cast<std::int64_t>(dims[1]) * k));
  }
  /// h_a = ‖A e_a‖ [mm].
  Vec3 spacing() const { return {axes.col(0).norm(), axes.col(1).norm(), axes.col(2).norm()}; }
  /// The centre of voxel n in LPS [mm] (n may be fractional: a continuous index).
  Vec3 to_lps(const Vec3& n) const { return axes * n + origin; }
  /// The continuous index ξ = A⁻¹(p − o) of an LPS point [mm].
  Vec3 to_index(const Vec3& p) const { return axes.inverse() * (p - origin); }
  /// The sub-grid starting at voxel n0 with `size` voxels: same A, origin o + A·n0 (§2 "crop").
  Grid3 crop(const Index3& n0, const Index3& size) const {
    Grid3 g = *this;
    g.dims = size;
    g.origin = to_lps(Vec3(n0[0], n0[1], n0[2]));
    return g;
  }
};

/// Largest |cos| between two distinct axis directions (0 for an orthogonal grid).
inline double axis_obliquity(const Mat3& a) {
  double worst = 0.0;
  for (int p = 0; p < 3; ++p)
    for (int q = p + 1; q < 3; ++q) {
      const double np = a.col(p).norm(), nq = a.col(q).norm();
      if (np > 0 && nq > 0) worst = std::fmax(worst, std::fabs(a.col(p).dot(a.col(q))) / (np * nq));
    }
  return worst;
}

/// The tolerance on axis orthogonality of every reader (§1.1: |cos| > 1e-4 refused).
inline constexpr double kMaxAxisCos = 1e-4;

}  // namespace pcnl::anatomy
