// A small imaged anatomy for the tests of the ψ guard (test_shaft_trace, test_anatomy_imaged,
// test_anatomy_guard_sdf): two obstacle classes on one 48 × 40 × 36 grid — a bone box (voxels
// i 20–27, j 15–24, k 10–25, margin 3 mm) and a collecting-system ball (r 4.2 voxels about
// (11.3, 28.6, 18.2), margin 1.5 mm) — their exact EDTs, ψ folded from them (int16, floor) and
// each class's own field (f32), with the brute-force truth: the exact distance from a point to
// the union of a class's voxel cells (point-to-box in index space, mapped by the grid's axes),
// never the field itself.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/sdf.hpp"

namespace pcnl::testing {

inline constexpr double kBoneMarginMm = 3.0, kCollectingMarginMm = 1.5;
/// The fields of ImagedWorld::sdf.
inline constexpr int kPsiField = 0, kBoneField = 1, kCollectingField = 2;

/// The grid: spacing h turned by `turn` [rad] about a fixed axis, origin in LPS mm.
inline anatomy::Grid3 imaged_grid(const anatomy::Vec3& h, double turn) {
  anatomy::Grid3 g;
  g.dims = {48, 40, 36};
  g.axes = Eigen::AngleAxisd(turn, anatomy::Vec3(0.2, 0.9, -0.4).normalized()).toRotationMatrix() * h.asDiagonal();
  g.origin = anatomy::Vec3(-60.25, 12.5, -33.75);
  return g;
}

struct ImagedWorld {
  using Vec3 = anatomy::Vec3;
  anatomy::Grid3 g;
  std::vector<std::uint8_t> bone, collecting;
  std::vector<anatomy::Index3> bone_cells, collecting_cells;  // their boundary cells
  anatomy::Sdf sdf;

  explicit ImagedWorld(const anatomy::Grid3& grid) : g(grid), bone(g.voxels(), 0), collecting(g.voxels(), 0) {
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i) {
          if (i >= 20 && i <= 27 && j >= 15 && j <= 24 && k >= 10 && k <= 25) bone[g.linear(i, j, k)] = 1;
          if (Vec3(i - 11.3, j - 28.6, k - 18.2).norm() <= 4.2) collecting[g.linear(i, j, k)] = 1;
        }
    bone_cells = boundary(bone), collecting_cells = boundary(collecting);
    anatomy::EdtOptions o;
    o.clamp_mm = 40.0;
    const anatomy::SignedDistance a = anatomy::signed_distance(g, bone, o), b = anatomy::signed_distance(g, collecting, o);
    sdf.grid = g;
    sdf.clamp_mm = o.clamp_mm;
    sdf.fields.push_back(anatomy::safety_field("psi", {&a.phi, &b.phi}, {kBoneMarginMm, kCollectingMarginMm}, anatomy::Encoding::int16));
    sdf.fields.push_back(anatomy::make_field("bone", a.phi, anatomy::Encoding::f32));
    sdf.fields.push_back(anatomy::make_field("collecting_system", b.phi, anatomy::Encoding::f32));
    sdf.fields[kBoneField].tissue_class = 0;        // anatomy::TissueClass::bone
    sdf.fields[kCollectingField].tissue_class = 5;  // collecting_system
  }
  bool labelled(const std::vector<std::uint8_t>& m, long i, long j, long k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < g.dims[0] && j < g.dims[1] && k < g.dims[2] && m[g.linear(i, j, k)] != 0;
  }
  /// [mm] the exact distance from x (LPS mm) to the cells of one mask (0 inside one).
  double dist(const Vec3& x, const std::vector<std::uint8_t>& m, const std::vector<anatomy::Index3>& cells) const {
    const Vec3 xi = g.to_index(x);
    if (labelled(m, std::lround(xi[0]), std::lround(xi[1]), std::lround(xi[2]))) return 0.0;
    double best = std::numeric_limits<double>::infinity();
    for (const anatomy::Index3& c : cells) {
      const Vec3 lo(c[0] - 0.5, c[1] - 0.5, c[2] - 0.5);
      const Vec3 nearest = xi.cwiseMax(lo).cwiseMin(lo + Vec3::Ones());
      best = std::fmin(best, (g.axes * (xi - nearest)).squaredNorm());
    }
    return std::sqrt(best);
  }
  double dist_bone(const Vec3& x) const { return dist(x, bone, bone_cells); }
  double dist_collecting(const Vec3& x) const { return dist(x, collecting, collecting_cells); }
  /// [mm] the true clearance less margin: min over the classes of dist − m_c.
  double truth(const Vec3& x) const {
    return std::fmin(dist_bone(x) - kBoneMarginMm, dist_collecting(x) - kCollectingMarginMm);
  }
  /// LPS mm of the continuous index (i, j, k).
  Vec3 at(double i, double j, double k) const { return g.to_lps(Vec3(i, j, k)); }

 private:
  /// Every labelled cell with an unlabelled (or missing) 6-neighbour: from outside the union,
  /// the nearest point of U lies on one of them.
  std::vector<anatomy::Index3> boundary(const std::vector<std::uint8_t>& m) const {
    std::vector<anatomy::Index3> out;
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i)
          if (labelled(m, i, j, k) && !(labelled(m, i - 1, j, k) && labelled(m, i + 1, j, k) && labelled(m, i, j - 1, k) &&
                                        labelled(m, i, j + 1, k) && labelled(m, i, j, k - 1) && labelled(m, i, j, k + 1)))
            out.push_back({i, j, k});
    return out;
  }
};

}  // namespace pcnl::testing
