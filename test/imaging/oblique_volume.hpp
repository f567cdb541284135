// The known oblique volume of specs/imaging-anatomy.md §2, shared by the NRRD and NIfTI tests:
// 37 × 41 × 29 voxels, spacing (0.7, 0.9, 1.6) mm, direction R_z(20°)·R_x(−35°), origin
// (−120.25, 33.5, 17.75) LPS [mm], value i + 37 j + 37·41 k (uint16: every voxel says where it
// belongs, so a flipped or transposed reader cannot pass by accident). The analytic truth is
// built here from the angles, never read back from a file.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include "src/anatomy/label_volume.hpp"

namespace pcnl::anatomy::testing {

inline constexpr Index3 kObliqueDims{37, 41, 29};

/// R_z(20°)·R_x(−35°): the direction cosines (columns = axis directions, LPS).
inline Mat3 oblique_direction() {
  const double z = 20.0 * std::numbers::pi / 180.0, x = -35.0 * std::numbers::pi / 180.0;
  Mat3 rz, rx;
  rz << std::cos(z), -std::sin(z), 0, std::sin(z), std::cos(z), 0, 0, 0, 1;
  rx << 1, 0, 0, 0, std::cos(x), -std::sin(x), 0, std::sin(x), std::cos(x);
  return rz * rx;
}

/// The grid: A = R·diag(0.7, 0.9, 1.6) [mm per voxel], o = centre of voxel (0, 0, 0) in LPS [mm].
inline Grid3 oblique_grid() {
  Grid3 g;
  g.dims = kObliqueDims;
  g.axes = oblique_direction() * Vec3(0.7, 0.9, 1.6).asDiagonal();
  g.origin = Vec3(-120.25, 33.5, 17.75);
  return g;
}

/// The value every voxel (i, j, k) holds.
inline std::uint16_t oblique_value(std::int64_t i, std::int64_t j, std::int64_t k) {
  return static_cast<std::uint16_t>(i + 37 * j + 37 * 41 * k);
}

/// The whole volume: one layer, no segments, no source file.
inline LabelVolume oblique_volume() {
  LabelVolume v;
  v.grid = oblique_grid();
  v.values.resize(v.grid.voxels());
  for (std::int32_t k = 0; k < v.grid.dims[2]; ++k)
    for (std::int32_t j = 0; j < v.grid.dims[1]; ++j)
      for (std::int32_t i = 0; i < v.grid.dims[0]; ++i) v.values[v.grid.linear(i, j, k)] = oblique_value(i, j, k);
  return v;
}

}  // namespace pcnl::anatomy::testing
