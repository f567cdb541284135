// The exact EDT (specs/imaging-anatomy.md §4.1, tests §7.5): squared distances against brute
// force over every node pair on random masks of 1…17 voxels per axis and density 0.01–0.99 —
// bit-exact at spacing 1 (the integer path), 1e-12 relative at (0.7, 1.3, 2.9) (double) — the
// empty, full and one-voxel-thick cases, φ against scipy's distance_transform_edt on 64³ (an
// independent implementation, run by python3 on a file this test writes), the ROI grown by
// D_max against the whole volume, and results independent of the number of threads.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"

namespace pcnl::anatomy {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Grid3 grid_of(const Index3& dims, const Vec3& h) {
  Grid3 g;
  g.dims = dims;
  g.axes = h.asDiagonal();
  g.origin = Vec3(-12.5, 3.25, 40.0);
  return g;
}

/// Each voxel labelled with probability `density`.
std::vector<std::uint8_t> random_mask(const Grid3& g, double density, std::mt19937_64& rng) {
  std::bernoulli_distribution in(density);
  std::vector<std::uint8_t> m(g.voxels());
  for (auto& v : m) v = in(rng) ? 1 : 0;
  return m;
}

/// d² to the nearest node of the set by brute force over every pair: Σ (h_a Δ_a)².
std::vector<double> brute_squared(const Grid3& g, const std::vector<std::uint8_t>& mask, bool to_nonzero) {
  const Vec3 h = g.spacing();
  std::vector<Index3> set;
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j)
      for (int i = 0; i < g.dims[0]; ++i)
        if ((mask[g.linear(i, j, k)] != 0) == to_nonzero) set.push_back({i, j, k});
  std::vector<double> d(g.voxels(), kInf);
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j)
      for (int i = 0; i < g.dims[0]; ++i) {
        double best = kInf;
        for (const Index3& c : set) {
          const double dx = h[0] * (i - c[0]), dy = h[1] * (j - c[1]), dz = h[2] * (k - c[2]);
          best = std::fmin(best, dx * dx + dy * dy + dz * dz);
        }
        d[g.linear(i, j, k)] = best;
      }
  return d;
}

/// Compares both transforms of one mask with brute force (rel = 0: bit-exact).
void expect_brute_force(const Grid3& g, const std::vector<std::uint8_t>& mask, double rel) {
  for (bool to_nonzero : {true, false}) {
    const std::vector<double> got = squared_distance(g, mask, to_nonzero);
    const std::vector<double> want = brute_squared(g, mask, to_nonzero);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      if (rel == 0.0 || std::isinf(want[i])) {
        ASSERT_EQ(got[i], want[i]) << "node " << i << " to_nonzero " << to_nonzero;
      } else {
        ASSERT_NEAR(got[i], want[i], rel * want[i]) << "node " << i << " to_nonzero " << to_nonzero;
      }
    }
  }
}

void random_masks_against_brute_force(const Vec3& h, double rel, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> n(1, 17);
  std::uniform_real_distribution<double> density(0.01, 0.99);
  for (int trial = 0; trial < 120; ++trial) {
    const Index3 dims = trial == 0 ? Index3{17, 17, 17} : Index3{n(rng), n(rng), n(rng)};
    const Grid3 g = grid_of(dims, h);
    const double d = density(rng);
    SCOPED_TRACE("trial " + std::to_string(trial) + ": " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                 std::to_string(dims[2]) + ", density " + std::to_string(d));
    expect_brute_force(g, random_mask(g, d, rng), rel);
  }
}

TEST(Edt, GivenRandomMasksAtUnitSpacingWhenTransformedThenBitExactAgainstBruteForce) {
  EXPECT_EQ(edt_algorithm_for(grid_of({3, 3, 3}, Vec3(1, 1, 1))), EdtAlgorithm::felzenszwalb_integer);
  random_masks_against_brute_force(Vec3(1.0, 1.0, 1.0), 0.0, 11);
}

TEST(Edt, GivenRandomMasksAtAnisotropicSpacingWhenTransformedThenWithin1e12RelativeOfBruteForce) {
  EXPECT_EQ(edt_algorithm_for(grid_of({3, 3, 3}, Vec3(0.7, 1.3, 2.9))), EdtAlgorithm::felzenszwalb_double);
  random_masks_against_brute_force(Vec3(0.7, 1.3, 2.9), 1e-12, 12);
}

TEST(Edt, GivenAnObliqueGridWhenTransformedThenOnlyTheSpacingsMatter) {
  std::mt19937_64 rng(13);
  Grid3 g = grid_of({9, 11, 7}, Vec3(0.7, 1.3, 2.9));
  const Mat3 r = (Eigen::AngleAxisd(0.35, Vec3::UnitZ()) * Eigen::AngleAxisd(-0.6, Vec3::UnitX())).toRotationMatrix();
  const auto mask = random_mask(g, 0.2, rng);
  const auto straight = squared_distance(g, mask, true);
  g.axes = r * g.axes;  // the column norms change in the last bit
  const auto turned = squared_distance(g, mask, true);
  for (std::size_t i = 0; i < straight.size(); ++i) EXPECT_NEAR(turned[i], straight[i], 1e-13 * straight[i]) << i;
  expect_brute_force(g, mask, 1e-12);
}

TEST(Edt, GivenAnEmptyMaskWhenSignedDistanceIsAskedThenRefused) {
  const Grid3 g = grid_of({5, 4, 3}, Vec3(1, 1, 1));
  const std::vector<std::uint8_t> empty(g.voxels(), 0);
  try {
    signed_distance(g, empty);
    FAIL() << "an empty mask was accepted";
  } catch (const EdtError& e) {
    EXPECT_NE(std::string(e.what()).find("no voxel"), std::string::npos) << e.what();
  }
  // The raw transform of an empty set is +∞ everywhere (never ∞ − ∞ or a NaN).
  for (double d : squared_distance(g, empty, true)) EXPECT_EQ(d, kInf);
}

TEST(Edt, GivenAFullMaskWhenTransformedThenInsideIsTheClampAndDistancesToItZero) {
  const Grid3 g = grid_of({6, 5, 4}, Vec3(0.7, 1.3, 2.9));
  const std::vector<std::uint8_t> full(g.voxels(), 1);
  for (double d : squared_distance(g, full, true)) EXPECT_EQ(d, 0.0);
  for (double d : squared_distance(g, full, false)) EXPECT_EQ(d, kInf);
  EdtOptions o;
  o.clamp_mm = 8.0;
  for (double phi : signed_distance(g, full, o).phi) EXPECT_EQ(phi, -8.0);
  for (double phi : signed_distance(g, full).phi) EXPECT_EQ(phi, -kInf);
}

TEST(Edt, GivenOneVoxelThickSheetsLinesAndPointsWhenTransformedThenExactAndAnalytic) {
  const Vec3 h(0.7, 1.3, 2.9);
  const Grid3 g = grid_of({13, 12, 11}, h);
  std::vector<std::uint8_t> sheet(g.voxels(), 0), line(g.voxels(), 0), point(g.voxels(), 0);
  for (int k = 0; k < 11; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 13; ++i) {
        sheet[g.linear(i, j, k)] = k == 5;
        line[g.linear(i, j, k)] = i == 6 && j == 0;
        point[g.linear(i, j, k)] = i == 12 && j == 11 && k == 0;
      }
  for (const auto* m : {&sheet, &line, &point}) expect_brute_force(g, *m, 1e-12);
  const SignedDistance s = signed_distance(g, sheet);
  for (int k = 0; k < 11; ++k) {
    const double want = k == 5 ? -h[2] : std::abs(k - 5) * h[2];  // the nearest other voxel is one slice away
    EXPECT_NEAR(s.phi[g.linear(4, 7, k)], want, 1e-12) << "slice " << k;
  }
}

TEST(Edt, GivenOneOrTwoThreadsWhenTransformedThenIdenticalResults) {
  std::mt19937_64 rng(14);
  for (const Vec3& h : {Vec3(1, 1, 1), Vec3(0.7, 1.3, 2.9)}) {
    const Grid3 g = grid_of({37, 23, 19}, h);
    const auto mask = random_mask(g, 0.05, rng);
    EdtOptions one, two;
    one.threads = 1, two.threads = 2;
    EXPECT_EQ(signed_distance(g, mask, one).phi, signed_distance(g, mask, two).phi);
  }
}

TEST(Edt, GivenBadInputWhenTransformedThenRefusedNamingTheFault) {
  const Grid3 g = grid_of({5, 4, 3}, Vec3(1, 1, 1));
  std::vector<std::uint8_t> mask(g.voxels(), 1);
  auto message = [&](auto&& call) {
    try {
      call();
    } catch (const EdtError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EdtOptions finite;
  finite.clamp_mm = 5;
  EXPECT_NE(message([&] { signed_distance(g, std::vector<std::uint8_t>(7, 1)); }).find("mask of 7 values, expected 60"),
            std::string::npos);
  EdtOptions zero;
  zero.clamp_mm = 0;
  EXPECT_NE(message([&] { signed_distance(g, mask, zero); }).find("clamp_mm"), std::string::npos);
  EXPECT_NE(message([&] { signed_distance_roi(g, mask, Roi{{0, 0, 0}, {2, 2, 2}}, EdtOptions{}); }).find("finite clamp_mm"),
            std::string::npos);
  EXPECT_NE(message([&] { signed_distance_roi(g, mask, Roi{{4, 0, 0}, {2, 2, 2}}, finite); }).find("ROI axis 1"),
            std::string::npos);
  Grid3 flat = g;
  flat.dims = {5, 0, 3};
  EXPECT_NE(message([&] { squared_distance(flat, {}, true); }).find("grid dimension 2"), std::string::npos);
}

/// Balls of random centres and radii: an anatomy-like mask (blobs, not noise).
std::vector<std::uint8_t> balls(const Grid3& g, int count, std::mt19937_64& rng) {
  std::vector<std::uint8_t> m(g.voxels(), 0);
  const Vec3 span = g.axes * Vec3(g.dims[0] - 1, g.dims[1] - 1, g.dims[2] - 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int b = 0; b < count; ++b) {
    const Vec3 c = g.origin + span.cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
    const double r = 2.0 + 6.0 * u(rng);
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i)
          if ((g.to_lps(Vec3(i, j, k)) - c).norm() <= r) m[g.linear(i, j, k)] = 1;
  }
  return m;
}

std::filesystem::path temp_dir(const char* what) {
  const auto d = std::filesystem::temp_directory_path() / ("pcnl_edt_" + std::string(what) + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

TEST(Edt, GivenA64CubedMaskWhenComparedWithScipyThenPhiEqualsTheDifferenceOfItsTwoTransforms) {
  if (std::system("/usr/bin/python3 -c 'import numpy, scipy.ndimage' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-scipy is not installed (make deps installs it): not cross-checked";
  }
  std::mt19937_64 rng(15);
  const Vec3 h(0.78, 0.86, 2.5);
  const Grid3 g = grid_of({64, 64, 64}, h);
  const auto mask = balls(g, 12, rng);
  const auto dir = temp_dir("scipy");
  {
    std::ofstream out(dir / "mask.u8", std::ios::binary);
    out.write(reinterpret_cast<const char*>(mask.data()), static_cast<std::streamsize>(mask.size()));
  }
  // numpy's C order (k, j, i) is our i-fastest order; sampling per numpy axis (h_z, h_y, h_x).
  const std::string script =
      "import numpy as np, scipy.ndimage as nd\n"
      "m = np.fromfile('" + (dir / "mask.u8").string() + "', dtype=np.uint8).reshape(64, 64, 64) != 0\n"
      "h = (" + std::to_string(h[2]) + ", " + std::to_string(h[1]) + ", " + std::to_string(h[0]) + ")\n"
      "phi = nd.distance_transform_edt(~m, sampling=h) - nd.distance_transform_edt(m, sampling=h)\n"
      "phi.astype('<f8').tofile('" + (dir / "phi.f8").string() + "')\n";
  {
    std::ofstream out(dir / "edt.py");
    out << script;
  }
  ASSERT_EQ(std::system(("/usr/bin/python3 " + (dir / "edt.py").string()).c_str()), 0) << "the scipy script failed";
  std::vector<double> want(g.voxels());
  {
    std::ifstream in(dir / "phi.f8", std::ios::binary);
    in.read(reinterpret_cast<char*>(want.data()), static_cast<std::streamsize>(want.size() * sizeof(double)));
    ASSERT_TRUE(in) << "scipy's output is short";
  }
  const SignedDistance s = signed_distance(g, mask);
  double worst = 0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    ASSERT_NEAR(s.phi[i], want[i], 1e-12 * std::fmax(1.0, std::fabs(want[i]))) << "node " << i;
    worst = std::fmax(worst, std::fabs(s.phi[i] - want[i]));
  }
  std::printf("  [scipy] 64^3 at (%.2f, %.2f, %.2f) mm: largest |phi - scipy| = %.3g mm\n", h[0], h[1], h[2], worst);
  std::filesystem::remove_all(dir);
}

TEST(Edt, GivenARoiGrownByDmaxWhenTransformedThenEqualToTheWholeVolumeInsideTheRoi) {
  std::mt19937_64 rng(16);
  for (const Vec3& h : {Vec3(0.8, 0.8, 0.8), Vec3(0.7, 1.3, 2.9)}) {
    const Grid3 g = grid_of({48, 40, 30}, h);
    const auto mask = balls(g, 8, rng);
    EdtOptions o;
    o.clamp_mm = 6.0;
    const SignedDistance whole = signed_distance(g, mask, o);
    for (const Roi& roi : {Roi{{14, 9, 8}, {17, 15, 9}}, Roi{{0, 0, 0}, {10, 12, 5}}, Roi{{40, 33, 27}, {8, 7, 3}}}) {
      const SignedDistance part = signed_distance_roi(g, mask, roi, o);
      EXPECT_EQ(part.grid.dims, roi.size);
      EXPECT_TRUE(part.grid.origin.isApprox(g.to_lps(Vec3(roi.lo[0], roi.lo[1], roi.lo[2]))));
      for (int k = 0; k < roi.size[2]; ++k)
        for (int j = 0; j < roi.size[1]; ++j)
          for (int i = 0; i < roi.size[0]; ++i) {
            const double w = whole.phi[g.linear(roi.lo[0] + i, roi.lo[1] + j, roi.lo[2] + k)];
            ASSERT_NEAR(part.phi[part.grid.linear(i, j, k)], w, 1e-12 * std::fabs(w)) << i << " " << j << " " << k;
            ASSERT_LE(std::fabs(w), 6.0);
          }
    }
  }
}

}  // namespace
}  // namespace pcnl::anatomy
