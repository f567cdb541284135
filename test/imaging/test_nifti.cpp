// The NIfTI reader and writer on the known oblique volume (specs/imaging-anatomy.md §2, §7.1):
// every voxel centre at o + A n (1e-4 mm for NIfTI-1's float32 fields, 1e-9 mm for NIfTI-2),
// ξ(p(n)) = n, every supported row of §1.2's table, and nibabel as the independent reader and
// writer. The truth is oblique_volume.hpp (built from the angles); files come from our writer
// (niftilib), from nifti_raw.hpp (byte by byte, quaternions by Eigen) or from nibabel.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "src/config/fnv1a.hpp"
#include "test/imaging/nifti_fixture.hpp"
#include "test/imaging/oblique_volume.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace pcnl::imaging::testing {
namespace {

using anatomy::Grid3;
using anatomy::LabelVolume;
using anatomy::Vec3;
using anatomy::testing::oblique_grid;
using anatomy::testing::oblique_volume;

using NiftiFrames = NiftiDir;
using NiftiRows = NiftiDir;
using NiftiWrite = NiftiDir;
using NiftiNibabel = NiftiDir;

/// Largest ‖got(n) − want(n)‖ over every voxel centre [mm].
double voxel_error(const Grid3& got, const Grid3& want) {
  double worst = 0;
  for (int k = 0; k < want.dims[2]; ++k)
    for (int j = 0; j < want.dims[1]; ++j)
      for (int i = 0; i < want.dims[0]; ++i) {
        const Vec3 n(i, j, k);
        worst = std::fmax(worst, (got.to_lps(n) - want.to_lps(n)).norm());
      }
  return worst;
}

/// Largest |ξ(p(n)) − n| over every voxel.
double index_error(const Grid3& g) {
  double worst = 0;
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j)
      for (int i = 0; i < g.dims[0]; ++i) {
        const Vec3 n(i, j, k);
        worst = std::fmax(worst, (g.to_index(g.to_lps(n)) - n).cwiseAbs().maxCoeff());
      }
  return worst;
}

std::uint64_t file_fnv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return config::fnv1a64(ss.str());
}

/// The whole check of one oblique file: values, geometry within `tol_mm`, ξ round trip.
void expect_oblique(const NiftiImage& img, double tol_mm, const Grid3& want = oblique_grid()) {
  const LabelVolume truth = oblique_volume();
  ASSERT_EQ(img.volume.grid.dims, truth.grid.dims);
  EXPECT_EQ(img.volume.layers, 1);
  EXPECT_TRUE(img.volume.values == truth.values) << "voxel values differ";
  EXPECT_LE(voxel_error(img.volume.grid, want), tol_mm);
  EXPECT_LE(index_error(img.volume.grid), 1e-9);
  EXPECT_TRUE(img.warnings.empty()) << img.warnings.front();
}

RawNifti oblique_raw(int version) {
  RawNifti r;
  r.version = version;
  r.set_volume(oblique_volume());
  r.sform_code = 0;
  return r;
}

TEST_F(NiftiFrames, GivenTheObliqueVolumeWrittenAsNifti1_WhenRead_ThenEveryVoxelIsAtOPlusAnWithin1e4mm) {
  for (const char* name : {"oblique.nii", "oblique_gz.nii.gz"}) {
    const std::uint64_t written = write_nifti(oblique_volume(), path(name));
    const NiftiImage img = read_nifti(path(name));
    expect_oblique(img, 1e-4);
    EXPECT_EQ(img.version, 1);
    EXPECT_EQ(img.qform_code, 1);
    EXPECT_EQ(img.sform_code, 1);
    EXPECT_GE(img.disagreement_mm, 0.0);   // both forms were compared …
    EXPECT_LE(img.disagreement_mm, 1e-4);  // … and agree to float32 round-off
    EXPECT_EQ(img.volume.fnv1a, file_fnv(path(name)));
    EXPECT_EQ(img.volume.fnv1a, written);
    EXPECT_EQ(img.volume.source, path(name));
  }
}

TEST_F(NiftiFrames, GivenTheObliqueVolumeWithOnlyAnSform_WhenRead_ThenTheSformPlacesIt) {
  RawNifti r = oblique_raw(1);
  r.set_sform(oblique_grid());
  r.write(path("sform.nii"));
  const NiftiImage img = read_nifti(path("sform.nii"));
  expect_oblique(img, 1e-4);
  EXPECT_FALSE(img.qform_used);
  EXPECT_LT(img.disagreement_mm, 0.0);
}

TEST_F(NiftiFrames, GivenTheObliqueVolumeWithOnlyAQform_WhenRead_ThenTheQuaternionPlacesIt) {
  RawNifti r = oblique_raw(1);
  r.set_qform(oblique_grid());
  r.write(path("qform.nii"));
  const NiftiImage img = read_nifti(path("qform.nii"));
  expect_oblique(img, 1e-4);
  EXPECT_TRUE(img.qform_used);
}

TEST_F(NiftiFrames, GivenBothFormsEqual_WhenReadWithEachChoice_ThenAllAgree) {
  RawNifti r = oblique_raw(1);
  r.set_sform(oblique_grid());
  r.set_qform(oblique_grid());
  r.write(path("both.nii"));
  for (NiftiXform x : {NiftiXform::automatic, NiftiXform::sform, NiftiXform::qform}) {
    const NiftiImage img = read_nifti(path("both.nii"), x);
    expect_oblique(img, 1e-4);
    EXPECT_EQ(img.qform_used, x == NiftiXform::qform);
  }
}

TEST_F(NiftiFrames, GivenFormsThatDisagree_WhenReadWithoutAChoice_ThenRefusedNamingBothCodes) {
  Grid3 shifted = oblique_grid();
  shifted.origin += Vec3(0.0, 0.02, 0.0);  // 0.02 mm: just over the 0.01 mm agreement
  RawNifti r = oblique_raw(2);
  r.set_sform(oblique_grid(), 2);
  r.set_qform(shifted, 1);
  r.write(path("unequal.nii"));
  try {
    (void)read_nifti(path("unequal.nii"));
    ADD_FAILURE() << "disagreeing forms accepted";
  } catch (const NiftiError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("qform_code 1 (SCANNER_ANAT)"), std::string::npos) << what;
    EXPECT_NE(what.find("sform_code 2 (ALIGNED_ANAT)"), std::string::npos) << what;
    EXPECT_NE(what.find("nifti_xform"), std::string::npos) << what;
  }
  // WHEN nifti_xform chooses, THEN that form alone places the volume.
  expect_oblique(read_nifti(path("unequal.nii"), NiftiXform::sform), 1e-9);
  expect_oblique(read_nifti(path("unequal.nii"), NiftiXform::qform), 1e-9, shifted);
}

TEST_F(NiftiFrames, GivenFormsWithin10Micrometres_WhenRead_ThenAcceptedWithTheSform) {
  Grid3 shifted = oblique_grid();
  shifted.origin += Vec3(0.0, 0.0, 0.008);
  RawNifti r = oblique_raw(2);
  r.set_sform(oblique_grid());
  r.set_qform(shifted);
  r.write(path("close.nii"));
  const NiftiImage img = read_nifti(path("close.nii"));
  expect_oblique(img, 1e-9);
  EXPECT_NEAR(img.disagreement_mm, 0.008, 1e-9);
}

TEST_F(NiftiFrames, GivenTheObliqueVolumeAsNifti2_WhenRead_ThenEveryVoxelIsAtOPlusAnWithin1e9mm) {
  write_nifti(oblique_volume(), path("ours2.nii"), {.version = 2});
  const NiftiImage ours = read_nifti(path("ours2.nii"));
  expect_oblique(ours, 1e-9);
  EXPECT_EQ(ours.version, 2);
  EXPECT_LE(ours.disagreement_mm, 1e-9);
  for (const bool q : {false, true}) {
    RawNifti r = oblique_raw(2);
    if (q) r.set_qform(oblique_grid());
    else r.set_sform(oblique_grid());
    r.write(path("raw2.nii.gz"));
    const NiftiImage img = read_nifti(path("raw2.nii.gz"));
    expect_oblique(img, 1e-9);
    EXPECT_EQ(img.qform_used, q);
  }
}

TEST_F(NiftiFrames, GivenBigEndianFiles_WhenRead_ThenTheSameVoxelsAndGeometry) {
  for (int version : {1, 2}) {
    RawNifti r = oblique_raw(version);
    r.big_endian = true;
    r.set_volume(oblique_volume());
    r.set_sform(oblique_grid());
    r.set_qform(oblique_grid());
    r.write(path("big.nii"));
    const NiftiImage img = read_nifti(path("big.nii"));
    expect_oblique(img, version == 1 ? 1e-4 : 1e-9);
    EXPECT_TRUE(img.big_endian);
  }
}

TEST_F(NiftiFrames, GivenAHdrImgPair_WhenRead_ThenAcceptedAndTheHashCoversTheImageFile) {
  for (int version : {1, 2}) {
    RawNifti r = oblique_raw(version);
    r.pair = true;
    r.set_sform(oblique_grid());
    r.write(path("pair.hdr"));
    const NiftiImage img = read_nifti(path("pair.hdr"));
    expect_oblique(img, version == 1 ? 1e-4 : 1e-9);
    EXPECT_TRUE(img.pair);
    r.data[0] ^= 1;  // one voxel of the .img changes, the .hdr does not
    r.write(path("pair.hdr"));
    EXPECT_NE(read_nifti(path("pair.hdr")).volume.fnv1a, img.volume.fnv1a);
  }
}

TEST_F(NiftiFrames, GivenALeftHandedGridAsAQformWithQfacMinusOne_WhenRead_ThenItIsPlacedExactly) {
  Grid3 left = oblique_grid();
  left.axes.col(2) *= -1;  // k runs the other way: det A < 0
  RawNifti r = oblique_raw(2);
  r.set_qform(left);
  ASSERT_EQ(r.pixdim[0], -1.0);
  r.write(path("left.nii"));
  expect_oblique(read_nifti(path("left.nii")), 1e-9, left);
}

TEST_F(NiftiWrite, GivenALeftHandedGrid_WhenWrittenAndRead_ThenNiftilibsQfacMinusOneRoundTrips) {
  LabelVolume v = oblique_volume();
  v.grid.axes.col(2) *= -1;
  for (int version : {1, 2}) {
    write_nifti(v, path("left" + std::to_string(version) + ".nii"), {.version = version});
    for (NiftiXform x : {NiftiXform::automatic, NiftiXform::qform}) {
      const NiftiImage img = read_nifti(path("left" + std::to_string(version) + ".nii"), x);
      expect_oblique(img, version == 1 ? 1e-4 : 1e-9, v.grid);
    }
  }
}

TEST_F(NiftiRows, GivenQfacZero_WhenRead_ThenReadAsOne) {
  RawNifti r = oblique_raw(2);
  r.set_qform(oblique_grid());
  r.pixdim[0] = 0;
  r.write(path("qfac0.nii"));
  expect_oblique(read_nifti(path("qfac0.nii")), 1e-9);
}

TEST_F(NiftiRows, GivenAQuaternionAHairLongerThanOne_WhenRead_ThenAIsClampedToZero) {
  // b² + c² + d² = 1 + 5e-7: within the 1e-6 tolerance, so a = 0 (a 180° rotation about (b, c, d)).
  RawNifti r = small_raw(2);
  r.sform_code = 0;
  r.qform_code = 1;
  r.quatern_b = std::sqrt(1 + 5e-7);
  r.pixdim = {1, 0.8, 0.8, 2.5, 0, 0, 0, 0};
  r.write(path("clamp.nii"));
  const Grid3 g = read_nifti(path("clamp.nii")).volume.grid;
  // R(a=0, b≈1) = diag(1, −1, −1) in RAS, so LPS A = F·R·h = diag(−0.8, 0.8, −2.5); clamping a
  // does not renormalise (b, c, d), so R is off by the 5e-7 excess: 2.5 · 5e-7 = 1.25e-6 mm.
  EXPECT_NEAR((g.axes - Vec3(-0.8, 0.8, -2.5).asDiagonal().toDenseMatrix()).cwiseAbs().maxCoeff(), 0.0, 1.3e-6);
}

TEST_F(NiftiRows, GivenEachSupportedDatatype_WhenWrittenAndRead_ThenTheSameLabels) {
  const NiftiDatatype types[] = {NiftiDatatype::uint8,   NiftiDatatype::int8,    NiftiDatatype::int16,
                                 NiftiDatatype::uint16,  NiftiDatatype::int32,   NiftiDatatype::uint32,
                                 NiftiDatatype::float32, NiftiDatatype::float64};
  for (const NiftiDatatype t : types) {
    LabelVolume v = oblique_volume();
    const std::uint16_t top = t == NiftiDatatype::uint8   ? 255
                              : t == NiftiDatatype::int8  ? 127
                              : t == NiftiDatatype::int16 ? 32767
                                                          : 65535;
    for (auto& x : v.values) x = static_cast<std::uint16_t>(x % (top + 1u));
    v.values.back() = top;  // the largest label the type holds
    for (int version : {1, 2}) {
      write_nifti(v, path("type.nii.gz"), {.version = version, .datatype = t});
      const NiftiImage img = read_nifti(path("type.nii.gz"));
      EXPECT_EQ(img.datatype, static_cast<int>(t));
      EXPECT_TRUE(img.volume.values == v.values) << "datatype " << static_cast<int>(t) << " version " << version;
    }
  }
}

TEST_F(NiftiRows, GivenFourOrFiveDimensionsWithTrailingOnes_WhenRead_ThenOneVolume) {
  RawNifti r = small_raw();
  r.dim = {4, 4, 3, 2, 1, 1, 1, 1};
  r.write(path("d4.nii"));
  EXPECT_EQ(read_nifti(path("d4.nii")).volume.at(3, 2, 1), 23);
  r.dim = {5, 4, 3, 2, 1, 1, 1, 1};
  r.write(path("d5.nii"));
  EXPECT_EQ(read_nifti(path("d5.nii")).volume.at(3, 2, 1), 23);
}

TEST_F(NiftiRows, GivenTheIdentityScalings_WhenRead_ThenTheValuesAreTheLabels) {
  const double slopes[][2] = {{0, 0}, {0, 7}, {std::nan(""), 3}, {1, 0}};
  for (const auto& s : slopes) {
    RawNifti r = small_raw();
    r.scl_slope = s[0];
    r.scl_inter = s[1];
    r.write(path("scale.nii"));
    EXPECT_EQ(read_nifti(path("scale.nii")).volume.at(3, 2, 1), 23) << s[0] << " " << s[1];
  }
}

TEST_F(NiftiRows, GivenMetresMicrometresOrUnknownUnits_WhenRead_ThenTheGridIsInMillimetres) {
  const struct {
    int units;
    double file_units_per_mm;
  } cases[] = {{1, 1e-3}, {3, 1e3}, {0, 1}, {2 | 8, 1}};
  for (const auto& c : cases) {
    RawNifti r = oblique_raw(2);
    Grid3 g = oblique_grid();
    g.axes *= c.file_units_per_mm;
    g.origin *= c.file_units_per_mm;
    r.set_sform(g);
    r.xyzt_units = c.units;
    r.write(path("units.nii"));
    const NiftiImage img = read_nifti(path("units.nii"));
    EXPECT_LE(voxel_error(img.volume.grid, oblique_grid()), 1e-9) << "units " << c.units;
    EXPECT_EQ(img.warnings.size(), c.units == 0 ? 1u : 0u);
    if (c.units == 0) {
      EXPECT_NE(img.warnings[0].find("xyzt_units"), std::string::npos) << img.warnings[0];
    }
  }
}

TEST_F(NiftiRows, GivenBytesAfterTheVoxels_WhenRead_ThenAcceptedWithAWarning) {
  small_raw().write(path("tail.nii"));
  std::ofstream(path("tail.nii"), std::ios::binary | std::ios::app) << "xyz";
  const NiftiImage img = read_nifti(path("tail.nii"));
  EXPECT_EQ(img.volume.at(3, 2, 1), 23);
  ASSERT_EQ(img.warnings.size(), 1u);  // no units warning: the base file says mm
  EXPECT_NE(img.warnings[0].find("3 bytes after the voxels"), std::string::npos) << img.warnings[0];
}

TEST_F(NiftiRows, GivenTheXformNames_WhenParsed_ThenTheThreeChoicesAndARefusal) {
  EXPECT_EQ(parse_nifti_xform("auto"), NiftiXform::automatic);
  EXPECT_EQ(parse_nifti_xform("sform"), NiftiXform::sform);
  EXPECT_EQ(parse_nifti_xform("qform"), NiftiXform::qform);
  for (NiftiXform x : {NiftiXform::automatic, NiftiXform::sform, NiftiXform::qform})
    EXPECT_EQ(parse_nifti_xform(to_string(x)), x);
  EXPECT_THROW(parse_nifti_xform("best"), std::invalid_argument);
}

TEST_F(NiftiWrite, GivenTheSameVolume_WhenWrittenTwice_ThenTheSameBytes) {
  for (int version : {1, 2})
    for (const char* ext : {".nii", ".nii.gz"}) {
      const std::string a = path(std::string("a") + ext), b = path(std::string("b") + ext);
      EXPECT_EQ(write_nifti(oblique_volume(), a, {.version = version}),
                write_nifti(oblique_volume(), b, {.version = version}))
          << version << ext;
    }
}

TEST_F(NiftiWrite, GivenWhatNoNiftiLabelmapCanHold_WhenWritten_ThenRefusedAndNothingIsLeft) {
  LabelVolume v = oblique_volume();
  EXPECT_THROW(write_nifti(v, path("small.nii"), {.datatype = NiftiDatatype::uint8}), NiftiError);
  EXPECT_THROW(write_nifti(v, path("v3.nii"), {.version = 3}), NiftiError);
  EXPECT_THROW(write_nifti(v, path("name.nrrd")), NiftiError);
  v.layers = 2;
  EXPECT_THROW(write_nifti(v, path("layers.nii")), NiftiError);
  v = oblique_volume();
  v.grid.axes(0, 1) += 0.01;  // sheared
  EXPECT_THROW(write_nifti(v, path("shear.nii")), NiftiError);
  EXPECT_TRUE(std::filesystem::is_empty(path("")));
}

// ---------------------------------------------------------------------------------- nibabel

bool have_nibabel() { return std::system("/usr/bin/python3 -c 'import nibabel' >/dev/null 2>&1") == 0; }

struct NibabelView {
  Eigen::Matrix4d affine = Eigen::Matrix4d::Zero();  ///< RAS
  std::string json;
};

/// nibabel's view of each file (one python start for all: it is the slow part).
std::vector<NibabelView> nibabel_read(const std::vector<std::string>& files) {
  std::string cmd = "/usr/bin/python3 " + pcnl::testing::repo_path("test/imaging/nibabel_read.py");
  for (const auto& f : files) cmd += " " + f;
  const auto run = pcnl::testing::run_shell(cmd);
  EXPECT_EQ(run.status, 0) << run.out;
  std::vector<NibabelView> views;
  std::istringstream lines(run.out);
  for (std::string line; std::getline(lines, line);) {
    NibabelView v;
    v.json = line;
    const auto at = line.find("\"affine\": ");
    const auto end = line.find("]]", at);
    if (at == std::string::npos || end == std::string::npos) continue;
    std::string numbers = line.substr(at + 10, end - at - 10);
    for (char& ch : numbers)
      if (ch == '[' || ch == ']' || ch == ',') ch = ' ';
    std::istringstream in(numbers);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) in >> v.affine(r, c);
    views.push_back(v);
  }
  EXPECT_EQ(views.size(), files.size()) << run.out;
  views.resize(files.size());
  return views;
}

/// nibabel's affine mapped to LPS by F, as a grid of the oblique volume's size.
Grid3 lps_of(const Eigen::Matrix4d& ras) {
  Grid3 g;
  g.dims = anatomy::testing::kObliqueDims;
  const anatomy::Mat3 flip = Vec3(-1, -1, 1).asDiagonal();
  g.axes = flip * ras.topLeftCorner<3, 3>();
  g.origin = flip * ras.topRightCorner<3, 1>();
  return g;
}

TEST_F(NiftiNibabel, GivenOurFiles_WhenNibabelReadsThem_ThenItsAffineMappedByFAndItsVoxelsAgree) {
  if (!have_nibabel()) GTEST_SKIP() << "python3-nibabel is not installed (make deps installs it): not cross-checked";
  const struct {
    const char* name;
    int version;
    double tol;
  } cases[] = {{"ours1.nii", 1, 1e-4}, {"ours1_gz.nii.gz", 1, 1e-4}, {"ours2.nii", 2, 1e-9}};
  std::vector<std::string> files;
  for (const auto& c : cases) {
    write_nifti(oblique_volume(), path(c.name), {.version = c.version});
    files.push_back(path(c.name));
  }
  const std::vector<NibabelView> views = nibabel_read(files);
  for (std::size_t n = 0; n < files.size(); ++n) {
    const auto& c = cases[n];
    const NibabelView& nb = views[n];
    EXPECT_NE(nb.json.find("\"values_ok\": true"), std::string::npos) << nb.json;
    EXPECT_NE(nb.json.find("\"version\": " + std::to_string(c.version)), std::string::npos) << nb.json;
    EXPECT_NE(nb.json.find("\"sform_code\": 1, \"qform_code\": 1"), std::string::npos) << nb.json;
    EXPECT_LE(voxel_error(lps_of(nb.affine), oblique_grid()), c.tol) << c.name;
    // And nibabel's view equals ours voxel by voxel (the same file, two readers).
    EXPECT_LE(voxel_error(lps_of(nb.affine), read_nifti(files[n]).volume.grid), c.tol) << c.name;
  }
}

TEST_F(NiftiNibabel, GivenNibabelsFiles_WhenRead_ThenTheObliqueVolume) {
  if (!have_nibabel()) GTEST_SKIP() << "python3-nibabel is not installed (make deps installs it): not cross-checked";
  const struct {
    const char* mode;
    double tol;
    bool qform_used, big_endian;
  } cases[] = {{"sform", 1e-4, false, false}, {"qform", 1e-4, true, false}, {"big", 1e-4, false, true},
               {"nifti2", 1e-9, false, false}};
  std::string cmd = "/usr/bin/python3 " + pcnl::testing::repo_path("test/imaging/nibabel_write.py");
  for (const auto& c : cases) cmd += std::string(" ") + c.mode + " " + path(std::string("nb_") + c.mode + ".nii");
  const auto run = pcnl::testing::run_shell(cmd);
  ASSERT_EQ(run.status, 0) << run.out;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.mode);
    const NiftiImage img = read_nifti(path(std::string("nb_") + c.mode + ".nii"));
    expect_oblique(img, c.tol);
    EXPECT_EQ(img.qform_used, c.qform_used);
    EXPECT_EQ(img.big_endian, c.big_endian);
  }
}

}  // namespace
}  // namespace pcnl::imaging::testing
