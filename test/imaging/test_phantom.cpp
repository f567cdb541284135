// pcnl-phantom's synthetic patient (specs/imaging-anatomy.md §5, §7.11) at a coarse 2 mm so the
// suite stays fast: byte-identical output for a seed and different output for another; every
// file read back by our NRRD, .seg.nrrd, NIfTI-1 and NIfTI-2 readers with the same voxels and
// affine; the layered file equal to the plain one; every label of the table present; the
// analytic facts (stone centres, the branched stone's centroid outside it, the poles' distances
// from the midline, the renal artery behind the IVC, the skin-to-calyx distance, the retrorenal
// colon) found in the voxels; the STL surfaces read, rasterised and within a voxel of their
// labels; phantom.toml parsed with every key the lead's loader reads.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <toml++/toml.h>
#include <vector>

#include "src/config/fnv1a.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"
#include "tools/imaging/mesh.hpp"
#include "tools/imaging/nifti.hpp"
#include "tools/imaging/nrrd.hpp"
#include "tools/imaging/rasterize.hpp"
#include "tools/pcnl-phantom/phantom.hpp"

namespace {

using pcnl::anatomy::Grid3;
using pcnl::anatomy::LabelVolume;
using namespace pcnl::phantom;
namespace fs = std::filesystem;

constexpr double kH = 2.0;  // mm: the suite's coarse grid

std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Generated {
  std::string dir;
  Result result;
};

Generated make(const std::string& name, std::uint64_t seed, bool retrorenal = false, Variant variant = Variant::custom,
         double voxel = kH) {
  Options o;
  o.out = ::testing::TempDir() + "pcnl-phantom-test/" + name;
  fs::remove_all(o.out);
  o.seed = seed;
  o.retrorenal = retrorenal;
  o.variant = variant;
  o.voxel_mm = voxel;
  Generated r{o.out, generate(o)};
  return r;
}

class Phantom : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    base_ = new Generated(make("seed0", 0));
    again_ = new Generated(make("seed0-again", 0));
    other_ = new Generated(make("seed7", 7));
    retro_ = new Generated(make("retro", 0, true));
  }
  static void TearDownTestSuite() {
    delete base_;
    delete again_;
    delete other_;
    delete retro_;
  }
  static Generated *base_, *again_, *other_, *retro_;

  static const LabelVolume& vol() { return base_->result.labels; }
  static Anatomy anatomy(std::uint64_t seed = 0, bool retrorenal = false) {
    Params p;
    p.retrorenal = retrorenal;
    return make_anatomy(p, seed);
  }
};
Generated *Phantom::base_, *Phantom::again_, *Phantom::other_, *Phantom::retro_;

const char* kFiles[] = {"phantom.nrrd",     "phantom.seg.nrrd", "phantom-layers.seg.nrrd", "phantom.nii.gz",
                        "phantom-n2.nii",   "kidney_right.stl", "rib_right_11.stl",        "rib_right_12.stl",
                        "colon.stl",        "truth.json",       "phantom.toml"};

/// The label of the voxel nearest an LPS point (0 outside the grid).
std::uint16_t at(const LabelVolume& v, const Vec3& p) {
  const Vec3 q = v.grid.to_index(p);
  const double i = std::round(q.x()), j = std::round(q.y()), k = std::round(q.z());
  if (i < 0 || j < 0 || k < 0 || i >= v.grid.dims[0] || j >= v.grid.dims[1] || k >= v.grid.dims[2]) return 0;
  return v.at(static_cast<std::int64_t>(i), static_cast<std::int64_t>(j), static_cast<std::int64_t>(k));
}

template <class F>
void each_voxel(const LabelVolume& v, F f) {
  for (std::int32_t k = 0; k < v.grid.dims[2]; ++k)
    for (std::int32_t j = 0; j < v.grid.dims[1]; ++j)
      for (std::int32_t i = 0; i < v.grid.dims[0]; ++i) f(i, j, k, v.values[v.grid.linear(i, j, k)]);
}

/// Mean and principal axes of points (columns by increasing variance).
struct Principal {
  Vec3 mean;
  pcnl::anatomy::Mat3 axes;
};
Principal principal(const std::vector<Vec3>& pts) {
  Vec3 m = Vec3::Zero();
  for (const Vec3& p : pts) m += p;
  m /= static_cast<double>(pts.size());
  pcnl::anatomy::Mat3 cov = pcnl::anatomy::Mat3::Zero();
  for (const Vec3& p : pts) cov += (p - m) * (p - m).transpose();
  const Eigen::SelfAdjointEigenSolver<pcnl::anatomy::Mat3> es(cov);
  return {m, es.eigenvectors()};
}

double grid_distance(const Grid3& a, const Grid3& b) {
  return std::max((a.axes - b.axes).cwiseAbs().maxCoeff(), (a.origin - b.origin).cwiseAbs().maxCoeff());
}

// ------------------------------------------------------------------------------ determinism

TEST_F(Phantom, GivenOneSeedTwiceWhenGeneratedThenEveryFileIsByteIdentical) {
  for (const char* f : kFiles) {
    const std::string a = bytes_of(base_->dir + "/" + f), b = bytes_of(again_->dir + "/" + f);
    ASSERT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == b) << f << " differs between two runs of seed 0";
  }
}

TEST_F(Phantom, GivenAnotherSeedWhenGeneratedThenTheAnatomyAndItsFilesDiffer) {
  for (const char* f : {"phantom.nrrd", "phantom.seg.nrrd", "phantom.nii.gz", "kidney_right.stl", "truth.json", "phantom.toml"})
    EXPECT_FALSE(bytes_of(base_->dir + "/" + f) == bytes_of(other_->dir + "/" + f)) << f << " is the same for seeds 0 and 7";
  std::size_t changed = 0;
  for (std::size_t n = 0; n < vol().values.size(); ++n) changed += vol().values[n] != other_->result.labels.values[n];
  EXPECT_GT(changed, 1000u);
  // Still the spec's skin-to-calyx distance: the fat is solved per anatomy.
  EXPECT_NEAR(other_->result.skin_calyx_mm, 95.0, 1e-6);
  EXPECT_NE(other_->result.fat_mm, base_->result.fat_mm);
}

TEST_F(Phantom, GivenTwelveSeedsWhenSampledThenEachHasThreeSeparateStonesEveryLabelAndAPlausibleFat) {
  Options o;
  o.variant = Variant::custom;
  o.voxel_mm = kH;
  const Grid3 g = variant_grid(o);
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    SCOPED_TRACE(seed);
    const Anatomy a = anatomy(seed);
    EXPECT_GE(a.fat_mm(), 5);
    EXPECT_LE(a.fat_mm(), a.box_fat_limit()) << "the back's skin inside the field of view";
    EXPECT_NEAR(a.skin_calyx_mm(), 95, 1e-6);
    const LabelVolume v = sample(a, g, 2, {});
    std::vector<std::int32_t> rank;
    const std::vector<Component> stones = components(v, kStone, rank);
    ASSERT_EQ(stones.size(), 3u);
    // Largest first: the lower posterior calyx's stone, then the branched one, then the pelvis's.
    EXPECT_LE((stones[0].centroid - a.stone_lower().c).norm(), 0.5 * kH);
    EXPECT_LE((stones[2].centroid - a.stone_pelvis().c).norm(), 0.5 * kH);
    std::set<std::uint16_t> present(v.values.begin(), v.values.end());
    for (const LabelInfo& l : label_table()) EXPECT_TRUE(present.count(l.value)) << l.segment;
  }
}

// ------------------------------------------------------------------------------ readers

TEST_F(Phantom, GivenEveryLabelmapWhenReadByOurReadersThenVoxelsAndAffineAreTheGenerators) {
  const LabelVolume& v = vol();
  for (const char* f : {"phantom.nrrd", "phantom.seg.nrrd"}) {
    const pcnl::imaging::NrrdImage img = pcnl::imaging::read_nrrd(base_->dir + "/" + f);
    EXPECT_LE(grid_distance(img.volume.grid, v.grid), 1e-9) << f;
    EXPECT_EQ(img.volume.layers, 1) << f;
    EXPECT_TRUE(img.volume.values == v.values) << f;
    EXPECT_TRUE(img.warnings.empty()) << f << ": " << (img.warnings.empty() ? "" : img.warnings[0]);
  }
  const pcnl::imaging::NiftiImage n1 = pcnl::imaging::read_nifti(base_->dir + "/phantom.nii.gz");
  EXPECT_EQ(n1.version, 1);
  EXPECT_EQ(n1.qform_code, 1);
  EXPECT_EQ(n1.sform_code, 1);
  EXPECT_EQ(n1.datatype, 2);
  EXPECT_LE(grid_distance(n1.volume.grid, v.grid), 1e-4);
  EXPECT_TRUE(n1.volume.values == v.values);
  const pcnl::imaging::NiftiImage n2 = pcnl::imaging::read_nifti(base_->dir + "/phantom-n2.nii");
  EXPECT_EQ(n2.version, 2);
  EXPECT_LE(grid_distance(n2.volume.grid, v.grid), 1e-9);
  EXPECT_TRUE(n2.volume.values == v.values);
}

TEST_F(Phantom, GivenTheSegNrrdWhenReadThenEverySegmentHasTheTablesNameValueAndColour) {
  const pcnl::imaging::NrrdImage img = pcnl::imaging::read_nrrd(base_->dir + "/phantom.seg.nrrd");
  ASSERT_TRUE(img.segmentation);
  ASSERT_EQ(img.volume.segments.size(), label_table().size());
  for (std::size_t n = 0; n < label_table().size(); ++n) {
    const auto& s = img.volume.segments[n];
    EXPECT_EQ(s.name, label_table()[n].segment);
    EXPECT_EQ(s.label_value, label_table()[n].value);
    EXPECT_EQ(s.layer, 0);
    for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(s.color[static_cast<std::size_t>(c)], label_table()[n].color[static_cast<std::size_t>(c)]);
  }
  EXPECT_EQ(img.keys.at("Segmentation_MasterRepresentation"), "Binary labelmap");
}

TEST_F(Phantom, GivenTheLayeredFileWhenReadThenStonesAreInLayerOneOverWhatLiesUnderThem) {
  const pcnl::imaging::NrrdImage img = pcnl::imaging::read_nrrd(base_->dir + "/phantom-layers.seg.nrrd");
  ASSERT_EQ(img.volume.layers, 2);
  EXPECT_LE(grid_distance(img.volume.grid, vol().grid), 1e-9);
  const auto& lv = img.volume.values;
  std::size_t stones = 0, under_collecting = 0;
  for (std::size_t n = 0; n < vol().values.size(); ++n) {
    const std::uint16_t plain = vol().values[n], l0 = lv[2 * n], l1 = lv[2 * n + 1];
    if (plain == kStone) {
      ++stones;
      EXPECT_EQ(l1, kStone);
      EXPECT_NE(l0, kStone);
      EXPECT_NE(l0, 0);
      under_collecting += (l0 == kPelvis || (l0 >= kCalyxUpperPosterior && l0 <= kCalyxLowerAnterior)) ? 1 : 0;
    } else {
      ASSERT_EQ(l1, 0) << "element " << n;
      ASSERT_EQ(l0, plain) << "element " << n;
    }
  }
  EXPECT_GT(stones, 0u);
  EXPECT_GT(under_collecting, stones / 2) << "the stones lie in the collecting system";
  for (const auto& s : img.volume.segments) EXPECT_EQ(s.layer, s.name == "stone" ? 1 : 0) << s.name;
}

// ------------------------------------------------------------------------------ labels

TEST_F(Phantom, GivenTheLabelTableWhenCountedThenEveryLabelIsPresentWithAPlausibleVolume) {
  std::map<std::uint16_t, std::size_t> count;
  for (const std::uint16_t x : vol().values) ++count[x];
  const double v = kH * kH * kH;
  for (const LabelInfo& l : label_table()) EXPECT_GE(count[l.value], 10u) << l.segment;
  for (const auto& [value, n] : count) EXPECT_TRUE(value == 0 || find_label(static_cast<std::uint8_t>(value))) << value;
  // The kidney's capsule: every label inside the ellipsoid (cortex … stones) ≈ 4/3 π 55·29·17.
  const Anatomy a = anatomy();
  std::size_t inside = 0, kidney_labels = 0;
  each_voxel(vol(), [&](int i, int j, int k, std::uint16_t x) {
    const Vec3 p = vol().grid.to_lps(Vec3(i, j, k));
    if (a.kidney_signed_distance(p) <= 0) {
      ++inside;
      kidney_labels += (x >= kCortex && x <= kStone) || x == kRenalArtery || x == kRenalVein ? 1 : 0;
    }
  });
  EXPECT_EQ(kidney_labels, inside) << "a voxel inside the capsule carries another structure's label";
  EXPECT_NEAR(static_cast<double>(inside) * v, 4.0 / 3.0 * M_PI * 55 * 29 * 17, 0.03 * 4.0 / 3.0 * M_PI * 55 * 29 * 17);
  EXPECT_GT(count[kCortex], count[kMedulla]) << "cortex 6.5 mm of a 17 mm half-thickness";
  // Discs of 5.5 and 6 voxels' radius: lattice counts within ~10 %.
  EXPECT_NEAR(static_cast<double>(count[kAorta]) * v, M_PI * 11 * 11 * 200, 0.12 * M_PI * 11 * 11 * 200);
  EXPECT_NEAR(static_cast<double>(count[kIvc]) * v, M_PI * 12 * 12 * 200, 0.12 * M_PI * 12 * 12 * 200);
  // Ribs: π·6·4 × their length (~170 and ~110 mm).
  EXPECT_NEAR(static_cast<double>(count[kRib11]) * v / (M_PI * 24), 160, 25);
  EXPECT_NEAR(static_cast<double>(count[kRib12]) * v / (M_PI * 24), 110, 20);
}

// ------------------------------------------------------------------------------ analytic facts

TEST_F(Phantom, GivenTheStonesWhenTheirVoxelsAreAveragedThenTheCentroidsAreWithinHalfAVoxelOfTheCentres) {
  const Anatomy a = anatomy();
  for (const Sphere& s : {a.stone_lower(), a.stone_pelvis()}) {
    Vec3 sum = Vec3::Zero();
    std::size_t n = 0;
    each_voxel(vol(), [&](int i, int j, int k, std::uint16_t x) {
      const Vec3 p = vol().grid.to_lps(Vec3(i, j, k));
      if (x == kStone && (p - s.c).norm() <= s.r + 2 * kH) sum += p, ++n;
    });
    ASSERT_GT(n, 0u);
    EXPECT_LE((sum / static_cast<double>(n) - s.c).norm(), 0.5 * kH) << "stone of radius " << s.r;
    EXPECT_NEAR(static_cast<double>(n) * kH * kH * kH, 4.0 / 3.0 * M_PI * s.r * s.r * s.r, 0.25 * 4.0 / 3.0 * M_PI * s.r * s.r * s.r);
  }
}

TEST_F(Phantom, GivenTheBranchedStoneWhenItsCentroidIsTakenThenItLiesOutsideWhileTheTruthsPointIsInside) {
  // Generated at 0.8 mm around the stone only: the fine grid shows the V's gap.
  const Anatomy a = anatomy();
  Grid3 g;
  g.dims = {60, 60, 60};
  g.axes = 0.5 * pcnl::anatomy::Mat3::Identity();
  g.origin = a.branched()[1].c - Vec3::Constant(15);
  const LabelVolume v = sample(a, g, 2, {});
  Vec3 sum = Vec3::Zero();
  std::size_t n = 0;
  each_voxel(v, [&](int i, int j, int k, std::uint16_t x) {
    const Vec3 p = g.to_lps(Vec3(i, j, k));
    bool near = false;
    for (const Sphere& s : a.branched()) near = near || (p - s.c).norm() <= s.r + 3;
    if (x == kStone && near) sum += p, ++n;
  });
  ASSERT_GT(n, 100u);
  const Vec3 centroid = sum / static_cast<double>(n);
  EXPECT_NE(a.label(centroid), kStone) << "centroid " << centroid.transpose();
  EXPECT_EQ(a.label(a.branched()[0].c), kStone);
  EXPECT_EQ(at(v, a.branched()[0].c), kStone);
  EXPECT_NE(at(v, centroid), kStone);
}

TEST_F(Phantom, GivenTheKidneyWhenItsVoxelsArePrincipalAxedThenThePolesAre51And79mmFromTheMidline) {
  const Anatomy a = anatomy();
  std::vector<Vec3> pts;
  each_voxel(vol(), [&](int i, int j, int k, std::uint16_t) {
    const Vec3 p = vol().grid.to_lps(Vec3(i, j, k));
    if (a.kidney_signed_distance(p) <= 0) pts.push_back(p);
  });
  const Principal pa = principal(pts);
  const Vec3 c = pa.mean;
  Vec3 axis = pa.axes.col(2);
  if (axis.z() < 0) axis = -axis;
  double top = -1e9, bottom = 1e9;
  for (const Vec3& p : pts) {
    top = std::max(top, (p - c).dot(axis));
    bottom = std::min(bottom, (p - c).dot(axis));
  }
  const Vec3 upper = c + (top + 0.5 * kH) * axis, lower = c + (bottom - 0.5 * kH) * axis;
  EXPECT_NEAR(-upper.x(), 51, kH) << "upper pole " << upper.transpose();
  EXPECT_NEAR(-lower.x(), 79, kH) << "lower pole " << lower.transpose();
  EXPECT_LT(lower.y(), upper.y()) << "lower pole anterior";
  EXPECT_NEAR(std::acos(std::fabs(axis.dot(a.kidney_frame().col(0)))) * 180 / M_PI, 0, 2.0);
}

TEST_F(Phantom, GivenTheRenalVesselsWhenLookedAtBesideTheIvcThenTheArteryIsBehindItAndTheVeinInFront) {
  // In every (x, z) column holding both: every artery voxel posterior (+y) of every IVC voxel.
  std::map<std::pair<int, int>, double> ivc_back;
  each_voxel(vol(), [&](int i, int j, int k, std::uint16_t x) {
    if (x == kIvc) {
      auto [it, fresh] = ivc_back.emplace(std::make_pair(i, k), -1e9);
      it->second = std::max(it->second, vol().grid.to_lps(Vec3(i, j, k)).y());
      (void)fresh;
    }
  });
  std::size_t beside = 0, in_front = 0;
  double artery_y = 0, vein_y = 0;
  std::size_t na = 0, nv = 0;
  const Anatomy a = anatomy();
  const double ivc_x = a.params().ivc_xy.x();
  each_voxel(vol(), [&](int i, int j, int k, std::uint16_t x) {
    const Vec3 p = vol().grid.to_lps(Vec3(i, j, k));
    if (x == kRenalArtery) {
      const auto it = ivc_back.find({i, k});
      if (it != ivc_back.end()) {
        ++beside;
        in_front += p.y() < it->second ? 1 : 0;
      }
      if (p.x() < ivc_x - 12) artery_y += p.y(), ++na;
    }
    if (x == kRenalVein && p.x() < ivc_x - 12) vein_y += p.y(), ++nv;
  });
  EXPECT_GT(beside, 3u) << "the artery crosses the IVC's columns";
  EXPECT_EQ(in_front, 0u) << "artery voxels in front of the IVC";
  ASSERT_GT(na, 0u);
  ASSERT_GT(nv, 0u);
  EXPECT_LT(vein_y / static_cast<double>(nv), artery_y / static_cast<double>(na)) << "the vein in front of the artery";
}

/// Marching from the cup centre along the axis through the voxels (nearest label) to the first
/// voxel outside the body.
double marched_skin_calyx(const LabelVolume& v, const Calyx& c) {
  for (double s = 0; s < 300; s += 0.05)
    if (at(v, c.cup + s * c.axis) == 0) return s;
  return -1;
}

TEST_F(Phantom, GivenTheLowerPosteriorCalyxWhenMarchingAlongItsAxisThenTheSkinIsTheAskedDistanceAway) {
  const Anatomy a = anatomy();
  EXPECT_NEAR(base_->result.skin_calyx_mm, 95, 1e-6);
  EXPECT_NEAR(marched_skin_calyx(vol(), a.lower_posterior()), 95, kH);
  EXPECT_GE(base_->result.fat_mm, 5);
  EXPECT_LE(base_->result.fat_mm, 60);
  // Truth.json says the same.
  const std::string t = bytes_of(base_->dir + "/truth.json");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(t, m, std::regex("\"skin_calyx_mm\": ([-0-9.e]+)")));
  EXPECT_NEAR(std::stod(m[1].str()), 95, 1e-9);
  ASSERT_TRUE(std::regex_search(t, m, std::regex("\"fat_mm\": ([-0-9.e]+)")));
  EXPECT_NEAR(std::stod(m[1].str()), base_->result.fat_mm, 1e-9);
  // The axis runs from the pelvis through the cup: posterior, lateral and caudal.
  const Vec3 u = a.lower_posterior().axis;
  EXPECT_GT(u.y(), 0.3);
  EXPECT_LT(u.x(), -0.3);
  EXPECT_LT(u.z(), 0);
  EXPECT_NEAR(u.norm(), 1, 1e-12);
  EXPECT_EQ(at(vol(), a.lower_posterior().cup), kStone) << "the 12 mm stone sits in the cup";
}

TEST_F(Phantom, GivenTheNominalAnatomyWhenSampledThenTheWholeBodyOutlineIsInsideTheFieldOfView) {
  // Skin clear of the box's posterior (+y) and right (-x) faces: the prone back and the right
  // flank, where entries and fiducials lie, are in the image (the box cuts the abdomen in front,
  // y < -80 mm, by design: nothing is planned there).
  const Grid3& g = vol().grid;
  std::size_t on_border = 0;
  each_voxel(vol(), [&](int i, int j, int, std::uint16_t x) {
    if ((i == 0 || j == g.dims[1] - 1) && (x == kBody || x == kFat)) ++on_border;
  });
  EXPECT_EQ(on_border, 0u) << "skin or fat voxels on the box's posterior or right face";
  EXPECT_TRUE(base_->result.skin_inside_box);
  EXPECT_NE(bytes_of(base_->dir + "/truth.json").find("\"skin_inside_box\": true"), std::string::npos);
  // The calyx axis points from the cup at the pelvis centre (the approach rule of spec §3).
  const Anatomy a = anatomy();
  const Vec3 to_pelvis = (a.pelvis_center() - a.lower_posterior().cup).normalized();
  EXPECT_GT(to_pelvis.dot(-a.lower_posterior().axis), std::cos(1e-6));
}

TEST_F(Phantom, GivenAFatThicknessInsteadWhenGeneratedThenTheDistanceIsMeasuredAndMatchesTheVoxels) {
  Options o;
  o.out = ::testing::TempDir() + "pcnl-phantom-test/fat";
  o.variant = Variant::custom;
  o.voxel_mm = kH;
  o.nifti = false;
  o.fat_mm = 10;
  const Result r = generate(o);
  EXPECT_DOUBLE_EQ(r.fat_mm, 10);
  EXPECT_LT(r.skin_calyx_mm, 95);
  EXPECT_NEAR(marched_skin_calyx(r.labels, anatomy().lower_posterior()), r.skin_calyx_mm, kH);
  o.fat_mm.reset();
  o.skin_calyx_mm = 110;
  const Result s = generate(o);
  EXPECT_NEAR(s.skin_calyx_mm, 110, 1e-6);
  EXPECT_GT(s.fat_mm, base_->result.fat_mm);
  o.skin_calyx_mm = 40;  // would need negative fat
  EXPECT_THROW(generate(o), FatRangeError);
}

TEST_F(Phantom, GivenTheRetrorenalVariantWhenLookingBehindTheLowerPoleThenColonLiesBehindItsLateralHalfOnly) {
  // Colon voxels in (x, z) columns where the kidney's lower-pole lateral half lies in front of them.
  const auto behind = [&](const LabelVolume& v) {
    const Anatomy a = anatomy();
    const pcnl::anatomy::Mat3 k = a.kidney_frame();
    std::map<std::pair<int, int>, double> kidney_back;  // column → most posterior lower-lateral kidney voxel
    each_voxel(v, [&](int i, int j, int kk, std::uint16_t) {
      const Vec3 p = v.grid.to_lps(Vec3(i, j, kk));
      const Vec3 q = k.transpose() * (p - a.params().kidney_center);
      if (a.kidney_signed_distance(p) <= 0 && q.x() < -20 && q.y() > 0) {
        auto [it, fresh] = kidney_back.emplace(std::make_pair(i, kk), -1e9);
        it->second = std::max(it->second, p.y());
        (void)fresh;
      }
    });
    std::size_t n = 0;
    each_voxel(v, [&](int i, int j, int kk, std::uint16_t x) {
      if (x != kColon) return;
      const auto it = kidney_back.find({i, kk});
      n += it != kidney_back.end() && v.grid.to_lps(Vec3(i, j, kk)).y() > it->second ? 1 : 0;
    });
    return n;
  };
  EXPECT_EQ(behind(vol()), 0u) << "the default colon is lateral-anterior";
  EXPECT_GT(behind(retro_->result.labels), 100u) << "the retrorenal colon";
  // …and the skin-to-calyx line crosses it there.
  const Calyx& c = anatomy(0, true).lower_posterior();
  bool crosses = false;
  for (double s = 0; s < 95 && !crosses; s += 0.5) crosses = at(retro_->result.labels, c.cup + s * c.axis) == kColon;
  EXPECT_TRUE(crosses);
  EXPECT_FALSE(bytes_of(retro_->dir + "/colon.stl") == bytes_of(base_->dir + "/colon.stl"));
}

// ------------------------------------------------------------------------------ surfaces

/// Voxels of `raster` farther than one voxel (26-neighbourhood) from any voxel of `labels`.
std::size_t beyond_a_voxel(const LabelVolume& raster, const LabelVolume& v, const std::set<std::uint16_t>& labels) {
  const auto& d = v.grid.dims;
  std::size_t bad = 0;
  each_voxel(raster, [&](int i, int j, int k, std::uint16_t x) {
    if (x == 0) return;
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = i + di, b = j + dj, c = k + dk;
          if (a >= 0 && b >= 0 && c >= 0 && a < d[0] && b < d[1] && c < d[2] && labels.count(v.at(a, b, c))) return;
        }
    ++bad;
  });
  return bad;
}

TEST_F(Phantom, GivenTheStlSurfacesWhenReadAndRasterisedThenEachIsWithinAVoxelOfItsLabels) {
  struct Case {
    const char* file;
    std::set<std::uint16_t> covered;  // what the surface's inside may be labelled (priority)
    std::set<std::uint16_t> own;      // the structure's own labels: each within a voxel of the inside
  };
  std::set<std::uint16_t> kidney;
  for (std::uint16_t x = kCortex; x <= kStone; ++x) kidney.insert(x);
  kidney.insert(kRenalArtery);
  kidney.insert(kRenalVein);
  const Case cases[] = {
      {"kidney_right.stl", kidney, {kCortex, kMedulla, kSinus}},
      {"rib_right_11.stl", {kRib11}, {kRib11}},
      {"rib_right_12.stl", {kRib12}, {kRib12}},
      {"colon.stl", {kColon, kCortex, kMedulla, kRib11, kRib12, kVertebrae, kRenalArtery, kRenalVein, kPelvis}, {kColon}},
  };
  for (const Case& c : cases) {
    const pcnl::imaging::Mesh m = pcnl::imaging::read_mesh(base_->dir + "/" + c.file);
    EXPECT_EQ(m.file_space, pcnl::imaging::MeshSpace::lps) << c.file;
    EXPECT_GT(m.volume_mm3, 0) << c.file << ": outward normals";
    const LabelVolume raster = pcnl::imaging::rasterize(m, vol().grid, 1);
    std::size_t inside = 0;
    for (const std::uint16_t x : raster.values) inside += x != 0;
    EXPECT_GT(inside, 100u) << c.file;
    EXPECT_EQ(beyond_a_voxel(raster, vol(), c.covered), 0u) << c.file << ": inside the surface, far from its labels";
    // The other way: each own-label voxel within a voxel of the surface's inside.
    LabelVolume own = vol();
    for (std::uint16_t& x : own.values) x = c.own.count(x) ? 1 : 0;
    EXPECT_EQ(beyond_a_voxel(own, raster, {1}), 0u) << c.file << ": labelled, far from the surface's inside";
  }
}

// ------------------------------------------------------------------------------ the scenario

TEST_F(Phantom, GivenPhantomTomlWhenParsedThenEveryKeyTheLoaderReadsIsThere) {
  const toml::table t = toml::parse_file(base_->dir + "/phantom.toml");
  EXPECT_EQ(t["scenario"]["name"].value_or(std::string()), "synthetic phantom");
  EXPECT_NE(t["scenario"]["description"].value_or(std::string()).find("seed 0 variant voxel-2"), std::string::npos);
  EXPECT_EQ(t["frame"]["name"].value_or(std::string()), "image");
  EXPECT_EQ(t["frame"]["convention"].value_or(std::string()), "LPS");
  const toml::array* maps = t["imaging"]["labelmaps"].as_array();
  ASSERT_TRUE(maps && maps->size() == 1);
  EXPECT_EQ((*maps)[0].value_or(std::string()), "phantom.seg.nrrd");
  EXPECT_EQ(t["imaging"]["sdf_file"].value_or(std::string()), "phantom.sdf");
  EXPECT_EQ(t["imaging"]["roi_margin_mm"].value_or(0.0), 20);
  EXPECT_EQ(t["imaging"]["clamp_mm"].value_or(0.0), 40);
  ASSERT_TRUE(t["imaging"]["ignore"].as_array());
  const std::string hash = t["imaging"]["fnv1a"]["phantom.seg.nrrd"].value_or(std::string());
  char want[17];
  std::snprintf(want, sizeof want, "%016llx",
                static_cast<unsigned long long>(pcnl::config::fnv1a64(bytes_of(base_->dir + "/phantom.seg.nrrd"))));
  EXPECT_EQ(hash, want);
  EXPECT_EQ(t["tool"]["radius_mm"].value_or(0.0), 0.64);
  EXPECT_EQ(t["tool"]["min_bend_radius_mm"].value_or(0.0), 150);
  for (const char* k : {"stiffness_n_per_mm", "max_stretch_mm", "max_entry_angle_deg"}) EXPECT_TRUE(t["skin"][k].is_number()) << k;
  EXPECT_FALSE(t["skin"]["center_mm"]) << "[skin] holds the mechanics only";
  for (const char* k : {"bone", "organ", "vessel", "tissue_surface", "bowel", "collecting_system"})
    EXPECT_TRUE(t["margins_mm"][k].is_number()) << k;
  for (const char* k : {"control_points", "corridor_radius_mm", "samples", "influence_mm", "population", "generations", "seed"})
    EXPECT_TRUE(t["planner"][k].is_number()) << k;

  // One structure per segment, by segment name, with a class; names unique.
  const pcnl::imaging::NrrdImage img = pcnl::imaging::read_nrrd(base_->dir + "/phantom.seg.nrrd");
  std::set<std::string> segments, names;
  for (const auto& s : img.volume.segments) segments.insert(s.name);
  const toml::array* st = t["structure"].as_array();
  ASSERT_TRUE(st);
  EXPECT_EQ(st->size(), label_table().size());
  for (const auto& node : *st) {
    const toml::table& s = *node.as_table();
    EXPECT_TRUE(segments.count(s["segment"].value_or(std::string()))) << s["segment"].value_or(std::string());
    pcnl::anatomy::TissueClass c = pcnl::anatomy::TissueClass::body;
    EXPECT_TRUE(pcnl::anatomy::parse_class(s["class"].value_or(std::string()), c));
    EXPECT_TRUE(names.insert(s["name"].value_or(std::string())).second);
    if (const auto role = s["role"].value<std::string>()) {
      pcnl::anatomy::Role r;
      EXPECT_TRUE(pcnl::anatomy::parse_role(*role, r));
      EXPECT_NE(r, pcnl::anatomy::default_role(c)) << "role only where it differs";
    }
  }
  // Targets name structures; the stone's is the largest component.
  const toml::array* targets = t["target"].as_array();
  ASSERT_TRUE(targets && targets->size() >= 2);
  bool stone = false, calyx = false;
  for (const auto& node : *targets) {
    const toml::table& g = *node.as_table();
    std::string from = g["from_structure"].value_or(std::string());
    if (const auto hash_at = from.find('#'); hash_at != std::string::npos) from.resize(hash_at);
    EXPECT_TRUE(names.count(from)) << from;
    stone = stone || (g["name"].value_or(std::string()) == "lower posterior calyx stone" &&
                      g["from_structure"].value_or(std::string()) == "stone" && g["point"].value_or(std::string()) == "centroid");
    calyx = calyx || (g["from_structure"].value_or(std::string()) == "calyx lower posterior" &&
                      g["approach"].value_or(std::string()) == "infundibulum" && g["max_approach_deg"].value_or(0.0) == 25);
  }
  EXPECT_TRUE(stone);
  EXPECT_TRUE(calyx);

  // The entry patch: on the skin of the back over the lower pole, inside the field of view.
  const Anatomy a = anatomy();
  const toml::array* c = t["entry_patch"]["center_mm"].as_array();
  ASSERT_TRUE(c && c->size() == 3);
  const Vec3 centre((*c)[0].value_or(0.0), (*c)[1].value_or(0.0), (*c)[2].value_or(0.0));
  EXPECT_EQ(t["entry_patch"]["from_structure"].value_or(std::string()), "body");
  EXPECT_EQ(t["entry_patch"]["radius_mm"].value_or(0.0), 50);
  const Vec3 n = a.skin_normal(centre);
  EXPECT_GT(n.y(), 0.5) << "the back (posterior +y)";
  EXPECT_EQ(a.label(centre - 0.5 * n), kBody);
  EXPECT_EQ(a.label(centre + 0.5 * n), 0);
  EXPECT_LT(std::fabs(centre.z() - a.lower_posterior().cup.z()), 50) << "over the lower pole";
  // Every skin point within 50 mm of the centre lies inside the grid (the patch never reaches
  // the image border), and the skin voxels there fit a plane whose normal is the analytic one.
  const Grid3& g = vol().grid;
  std::vector<Vec3> skin;
  each_voxel(vol(), [&](int i, int j, int k, std::uint16_t x) {
    const Vec3 p = g.to_lps(Vec3(i, j, k));
    if (x == kBody && (p - centre).norm() <= 50) skin.push_back(p);
  });
  for (double ang = 0; ang < 360; ang += 5) {
    for (double rr = 10; rr <= 50; rr += 10) {
      const Vec3 tdir = Vec3(0, 0, 1).cross(n).normalized();
      const Vec3 guess = centre + rr * (std::cos(ang * M_PI / 180) * tdir + std::sin(ang * M_PI / 180) * Vec3(0, 0, 1));
      const Vec3 s = a.skin_point(guess.x(), guess.y(), guess.z());
      const Vec3 xi = g.to_index(s);
      for (int ax = 0; ax < 3; ++ax) {
        EXPECT_GE(xi[ax], 1) << s.transpose();
        EXPECT_LE(xi[ax], g.dims[ax] - 2) << s.transpose();
      }
    }
  }
  ASSERT_GT(skin.size(), 100u);
  EXPECT_LT(std::acos(std::fabs(principal(skin).axes.col(0).dot(n))) * 180 / M_PI, 5.0) << "the patch's plane normal";

  // Fiducials: ≥ 4 fit + 1 check on the skin of the back, spread > 100 mm, approach = outward normal.
  const toml::array* f = t["fiducial"].as_array();
  ASSERT_TRUE(f);
  int fit = 0, check = 0;
  std::vector<Vec3> fp;
  for (const auto& node : *f) {
    const toml::table& q = *node.as_table();
    const toml::array& p = *q["position_mm"].as_array();
    const toml::array& ap = *q["approach"].as_array();
    const Vec3 pos(p[0].value_or(0.0), p[1].value_or(0.0), p[2].value_or(0.0));
    const Vec3 app(ap[0].value_or(0.0), ap[1].value_or(0.0), ap[2].value_or(0.0));
    fit += q["role"].value_or(std::string()) == "fit";
    check += q["role"].value_or(std::string()) == "check";
    EXPECT_NEAR(app.norm(), 1, 1e-5);
    EXPECT_GT(app.dot(a.skin_normal(pos)), std::cos(0.5 * M_PI / 180));
    EXPECT_EQ(at(vol(), pos - 1.5 * kH * app) != 0, true) << "inside the body under " << pos.transpose();
    EXPECT_EQ(at(vol(), pos + 1.5 * kH * app), 0) << "outside above " << pos.transpose();
    EXPECT_GT(app.y(), 0) << "on the back";
    fp.push_back(pos);
  }
  EXPECT_GE(fit, 4);
  EXPECT_GE(check, 1);
  double spread = 0;
  for (const Vec3& p : fp)
    for (const Vec3& q : fp) spread = std::max(spread, (p - q).norm());
  EXPECT_GT(spread, 100);
}

TEST_F(Phantom, GivenTheNiftiFormatAloneWhenGeneratedThenTheScenarioMapsLabelsOfTheNifti) {
  Options o;
  o.out = ::testing::TempDir() + "pcnl-phantom-test/nifti";
  fs::remove_all(o.out);
  o.variant = Variant::custom;
  o.voxel_mm = 4;
  o.nrrd = false;
  const Result r = generate(o);
  EXPECT_FALSE(fs::exists(o.out + "/phantom.nrrd"));
  ASSERT_TRUE(fs::exists(o.out + "/phantom.nii.gz"));
  const toml::table t = toml::parse_file(o.out + "/phantom.toml");
  EXPECT_EQ((*t["imaging"]["labelmaps"].as_array())[0].value_or(std::string()), "phantom.nii.gz");
  const toml::table& s0 = *(*t["structure"].as_array())[0].as_table();
  EXPECT_EQ(s0["label"].value_or(0), 1);
  EXPECT_FALSE(s0["segment"]);
  char want[17];
  std::snprintf(want, sizeof want, "%016llx",
                static_cast<unsigned long long>(pcnl::config::fnv1a64(bytes_of(o.out + "/phantom.nii.gz"))));
  EXPECT_EQ(t["imaging"]["fnv1a"]["phantom.nii.gz"].value_or(std::string()), want);
  (void)r;
}

// ------------------------------------------------------------------------------ variants

TEST_F(Phantom, GivenTheVariantsWhenTheirGridsAreBuiltThenTheyCoverTheSpecsBox) {
  Options o;
  o.variant = Variant::standard;
  Grid3 g = variant_grid(o);
  EXPECT_EQ(g.dims, (pcnl::anatomy::Index3{250, 250, 250}));
  EXPECT_LE((g.origin - Vec3(-169.6, -79.6, -119.6)).norm(), 1e-12);
  EXPECT_LE((g.spacing() - Vec3(0.8, 0.8, 0.8)).norm(), 1e-12);
  o.variant = Variant::mm1;
  g = variant_grid(o);
  EXPECT_EQ(g.dims, (pcnl::anatomy::Index3{200, 200, 200}));
  EXPECT_LE((g.origin - Vec3(-169.5, -79.5, -119.5)).norm(), 1e-12);
  o.variant = Variant::aniso;
  g = variant_grid(o);
  EXPECT_EQ(g.dims, (pcnl::anatomy::Index3{256, 256, 80}));
  EXPECT_LE((g.spacing() - Vec3(0.78, 0.78, 2.5)).norm(), 1e-12);
  o.variant = Variant::oblique;
  g = variant_grid(o);
  EXPECT_EQ(g.dims, (pcnl::anatomy::Index3{250, 250, 250}));
  EXPECT_LE(pcnl::anatomy::axis_obliquity(g.axes), 1e-12);
  // The grid's first axis turned 12° about S from L, its third 7° from S.
  EXPECT_NEAR(std::acos(g.axes.col(0).normalized().dot(Vec3(1, 0, 0))) * 180 / M_PI, 12, 1e-9);
  EXPECT_NEAR(std::acos(g.axes.col(2).normalized().dot(Vec3(0, 0, 1))) * 180 / M_PI, 7, 1e-9);
  EXPECT_LE((g.to_lps(Vec3(124.5, 124.5, 124.5)) - Vec3(-70, 20, -20)).norm(), 1e-9);
}

TEST_F(Phantom, GivenTheObliqueVariantWhenGeneratedCoarseThenTheAnatomyStaysInLpsAndTheReadersAgree) {
  const Generated r = make("oblique", 0, false, Variant::oblique, 2.0);
  const LabelVolume& v = r.result.labels;
  const Anatomy a = anatomy();
  EXPECT_EQ(at(v, a.stone_lower().c), kStone);
  EXPECT_EQ(at(v, a.params().kidney_center + Vec3(0, 0, 0)) != 0, true);
  const pcnl::imaging::NrrdImage img = pcnl::imaging::read_nrrd(r.dir + "/phantom.nrrd");
  EXPECT_LE(grid_distance(img.volume.grid, v.grid), 1e-9);
  EXPECT_TRUE(img.volume.values == v.values);
  const pcnl::imaging::NiftiImage n1 = pcnl::imaging::read_nifti(r.dir + "/phantom.nii.gz");
  EXPECT_LE(grid_distance(n1.volume.grid, v.grid), 1e-4);
  EXPECT_TRUE(n1.volume.values == v.values);
  // Same counts as the aligned grid for structures well inside the box (its turned corners cut
  // the ones near its faces), within a few per cent: a turned grid samples other points.
  std::map<std::uint16_t, std::size_t> ca, cb;
  for (const std::uint16_t x : v.values) ++ca[x];
  for (const std::uint16_t x : vol().values) ++cb[x];
  for (const std::uint16_t x : {kCortex, kMedulla, kRib11, kRib12})
    EXPECT_NEAR(static_cast<double>(ca[x]), static_cast<double>(cb[x]), 0.08 * static_cast<double>(cb[x])) << x;
}

// ------------------------------------------------------------------------------ independent readers

bool have_nibabel() { return std::system("/usr/bin/python3 -c 'import nibabel' >/dev/null 2>&1") == 0; }

/// The 16 numbers after `"key": ` in `json` (a 4 × 4 matrix, row by row).
Eigen::Matrix4d matrix_after(const std::string& json, const std::string& key) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Constant(std::nan(""));
  const auto at = json.find("\"" + key + "\": [[");
  if (at == std::string::npos) return m;
  std::string numbers = json.substr(at + key.size() + 4, json.find("]]", at) - at - key.size() - 4);
  for (char& ch : numbers)
    if (ch == '[' || ch == ']' || ch == ',') ch = ' ';
  std::istringstream in(numbers);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) in >> m(r, c);
  return m;
}

TEST_F(Phantom, GivenTheNiftiFilesWhenNibabelReadsThemThenItsAffineMappedByFIsTheNrrdsAndTheVoxelsAgree) {
  if (!have_nibabel()) GTEST_SKIP() << "python3-nibabel is not installed (make deps installs it): not cross-checked";
  const Generated oblique = make("oblique-nibabel", 0, false, Variant::oblique, 4.0);
  for (const Generated* g : {static_cast<const Generated*>(base_), &oblique}) {
    SCOPED_TRACE(g->dir);
    const auto run = pcnl::testing::run_shell("/usr/bin/python3 " + pcnl::testing::repo_path("test/imaging/nibabel_phantom.py") +
                                              " " + g->dir);
    ASSERT_EQ(run.status, 0) << run.out;
    const std::string& j = run.out;
    // Python's own parse of the NRRD header equals the generator's grid (bit-exact: %.17g).
    const Eigen::Matrix4d nrrd = matrix_after(j, "nrrd_affine");
    const Grid3& grid = g->result.labels.grid;
    EXPECT_LE((nrrd.topLeftCorner<3, 3>() - grid.axes).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((nrrd.topRightCorner<3, 1>() - grid.origin).cwiseAbs().maxCoeff(), 1e-12);
    // nibabel: NIfTI-1 (float32 forms) to 1e-4 mm, NIfTI-2 to 1e-9 mm; voxels equal.
    const auto n2 = j.find("\"nifti2\"");
    ASSERT_NE(n2, std::string::npos);
    const std::string j1 = j.substr(0, n2), j2 = j.substr(n2);
    const Eigen::Matrix4d a1 = matrix_after(j1, "affine_lps"), a2 = matrix_after(j2, "affine_lps");
    EXPECT_LE((a1 - nrrd).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LE((a2 - nrrd).cwiseAbs().maxCoeff(), 1e-9);
    for (const std::string* part : {&j1, &j2}) {
      EXPECT_NE(part->find("\"voxels_equal_nrrd\": true"), std::string::npos) << *part;
      EXPECT_NE(part->find("\"sform_code\": 1, \"qform_code\": 1"), std::string::npos) << *part;
      EXPECT_NE(part->find("\"dtype\": \"uint8\""), std::string::npos) << *part;
    }
    EXPECT_NE(j1.find("\"version\": 1"), std::string::npos);
    EXPECT_NE(j2.find("\"version\": 2"), std::string::npos);
    EXPECT_NE(j.find("\"truth_skin_calyx_mm\": 9"), std::string::npos) << "truth.json parses, 95 mm";
  }
}

TEST_F(Phantom, GivenTeemUnuWhenItResavesTheNrrdRawThenOurReaderReadsTheSameVoxels) {
  if (pcnl::testing::run_shell("command -v teem-unu").status != 0) GTEST_SKIP() << "teem-unu (teem-apps) is not installed";
  const std::string out = base_->dir + "/unu-raw.nrrd";
  const auto run = pcnl::testing::run_shell("teem-unu save -f nrrd -e raw -i " + base_->dir + "/phantom.nrrd -o " + out);
  ASSERT_EQ(run.status, 0) << run.out;
  const pcnl::imaging::NrrdImage img = pcnl::imaging::read_nrrd(out);
  EXPECT_LE(grid_distance(img.volume.grid, vol().grid), 1e-9);
  EXPECT_TRUE(img.volume.values == vol().values);
  EXPECT_NE(bytes_of(out), bytes_of(base_->dir + "/phantom.nrrd")) << "unu wrote its own file";
  fs::remove(out);
}

}  // namespace
