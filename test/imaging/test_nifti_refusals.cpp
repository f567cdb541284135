// One file per refused cell of specs/imaging-anatomy.md §1.2's table (§7.3), each built byte by
// byte (nifti_raw.hpp) from a valid volume with one field changed; every message must read
// "FILE: FIELD: expected …, found …" with the field named. Plus the damage niftilib would let
// through (a short file zero-filled, x.nii's voxels for x.nii.gz, a bad gzip trailer).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "test/imaging/nifti_fixture.hpp"

namespace pcnl::imaging::testing {
namespace {

using NiftiRefusal = NiftiDir;

TEST_F(NiftiRefusal, GivenTheValidBaseFiles_WhenRead_ThenTheyAreAccepted) {
  for (int version : {1, 2}) {
    const std::string file = path("base" + std::to_string(version) + ".nii");
    small_raw(version).write(file);
    const NiftiImage img = read_nifti(file);
    EXPECT_EQ(img.version, version);
    EXPECT_EQ(img.volume.at(3, 2, 1), 23);
  }
}

TEST_F(NiftiRefusal, GivenAnalyze75_WhenRead_ThenRefusedNamingTheMagic) {
  RawNifti r = small_raw();
  r.magic = std::string(4, '\0');
  expect_refused(r, "analyze.hdr", "magic");
}

TEST_F(NiftiRefusal, GivenNiftiAscii_WhenRead_ThenRefusedNamingTheType) {
  std::ofstream(path("ascii.nia")) << "<nifti_image\n  image_offset = '352'\n  ndim = '3'\n/>\n";
  expect_refused_file(path("ascii.nia"), "nifti_type");
}

TEST_F(NiftiRefusal, GivenAnotherHeaderSize_WhenRead_ThenRefusedNamingSizeofHdr) {
  RawNifti r = small_raw();
  r.sizeof_hdr = 100;
  expect_refused(r, "size.nii", "sizeof_hdr");
}

TEST_F(NiftiRefusal, GivenANifti2HeaderWithoutItsSignature_WhenRead_ThenRefusedNamingTheMagic) {
  RawNifti r = small_raw(2);
  r.magic = std::string("n+2\0\n\r\032\n", 8);  // the line-ending check bytes swapped by a transfer
  expect_refused(r, "magic2.nii", "magic");
}

TEST_F(NiftiRefusal, GivenTwoOrSixDimensions_WhenRead_ThenRefusedNamingDim0) {
  RawNifti r = small_raw();
  r.dim[0] = 2;
  expect_refused(r, "dim2.nii", "dim[0]");
  r.dim = {6, 4, 3, 2, 1, 1, 1, 1};
  expect_refused(r, "dim6.nii", "dim[0]");
}

TEST_F(NiftiRefusal, GivenSeveralVolumes_WhenRead_ThenRefusedNamingDim4) {
  RawNifti r = small_raw(2);
  r.dim = {4, 4, 3, 1, 2, 1, 1, 1};  // same 24 values, as 2 volumes of 4 × 3 × 1
  expect_refused(r, "time.nii", "dim[4]");
}

TEST_F(NiftiRefusal, GivenVectorVoxels_WhenRead_ThenRefusedNamingDim5) {
  RawNifti r = small_raw();
  r.dim = {5, 4, 3, 1, 1, 2, 1, 1};
  expect_refused(r, "vector.nii", "dim[5]");
}

TEST_F(NiftiRefusal, GivenAZeroDimension_WhenRead_ThenRefusedNamingIt) {
  RawNifti r = small_raw();
  r.dim[2] = 0;
  expect_refused(r, "zero.nii", "dim[2]");
}

TEST_F(NiftiRefusal, GivenEachUnsupportedDatatype_WhenRead_ThenRefusedNamingDatatype) {
  // RGB24, COMPLEX64, COMPLEX128, INT64, UINT64, FLOAT128, BINARY, RGBA32: with matching bitpix
  // and enough bytes, so only the datatype is wrong.
  const int types[][2] = {{128, 24}, {32, 64}, {1792, 128}, {1024, 64}, {1280, 64}, {1536, 128}, {1, 1}, {2304, 32}};
  for (const auto& t : types) {
    RawNifti r = small_raw();
    r.datatype = t[0];
    r.bitpix = t[1];
    r.data.assign(24 * 16, 0);
    expect_refused(r, "type" + std::to_string(t[0]) + ".nii", "datatype");
  }
}

TEST_F(NiftiRefusal, GivenABitpixThatContradictsTheDatatype_WhenRead_ThenRefusedNamingBitpix) {
  RawNifti r = small_raw();
  r.bitpix = 8;
  expect_refused(r, "bitpix.nii", "bitpix");
}

TEST_F(NiftiRefusal, GivenFloatsThatAreNotLabels_WhenRead_ThenRefusedNamingTheDataAndTheVoxel) {
  const float bad[] = {2.5f, -1.0f, 65536.0f, std::numeric_limits<float>::quiet_NaN()};
  for (const float b : bad) {
    RawNifti r = small_raw();
    r.datatype = 16;
    std::vector<float> v(24, 7.0f);
    v[4 + 4 * 3 * 1] = b;  // voxel (0, 1, 1)
    r.set_values(v);
    r.write(path("float.nii"));
    try {
      (void)read_nifti(path("float.nii"));
      ADD_FAILURE() << b << " accepted";
    } catch (const NiftiError& e) {
      EXPECT_EQ(e.field(), "data");
      EXPECT_NE(std::string(e.what()).find("(0, 1, 1)"), std::string::npos) << e.what();
    }
  }
}

TEST_F(NiftiRefusal, GivenIntegersOutsideTheLabelRange_WhenRead_ThenRefusedNamingTheData) {
  RawNifti r = small_raw();
  r.datatype = 4;
  std::vector<std::int16_t> v(24, 1);
  v[5] = -3;
  r.set_values(v);
  expect_refused(r, "negative.nii", "data");
  r.datatype = 8;
  std::vector<std::int32_t> w(24, 1);
  w[23] = 70000;
  r.set_values(w);
  expect_refused(r, "big.nii", "data");
}

TEST_F(NiftiRefusal, GivenAnyRealScaling_WhenRead_ThenRefusedNamingSclSlope) {
  RawNifti r = small_raw();
  r.scl_slope = 2;
  expect_refused(r, "slope.nii", "scl_slope");
  r.scl_slope = 1;
  r.scl_inter = 5;
  expect_refused(r, "inter.nii", "scl_inter");
  r.scl_slope = -1;
  r.scl_inter = 0;
  expect_refused(r, "negslope.nii", "scl_slope");
}

TEST_F(NiftiRefusal, GivenSpatialUnitsOtherThanMetreMillimetreMicrometreOrUnknown_WhenRead_ThenRefusedNamingXyztUnits) {
  RawNifti r = small_raw();
  r.xyzt_units = 5 | 8;  // an undefined spatial code, seconds
  expect_refused(r, "units.nii", "xyzt_units");
}

TEST_F(NiftiRefusal, GivenNoForm_WhenRead_ThenRefusedNamingBothCodes) {
  RawNifti r = small_raw();
  r.sform_code = 0;
  expect_refused(r, "method1.nii", "qform_code, sform_code");
}

TEST_F(NiftiRefusal, GivenANegativeFormCode_WhenRead_ThenRefusedNamingIt) {
  RawNifti r = small_raw();
  r.qform_code = -2;
  expect_refused(r, "negcode.nii", "qform_code");
}

TEST_F(NiftiRefusal, GivenAShearedSform_WhenRead_ThenRefusedNamingTheRows) {
  RawNifti r = small_raw(2);
  r.srow[0][1] = 0.01;  // |cos| between axes 0 and 1 ≈ 0.0125 > 1e-4
  expect_refused(r, "shear.nii", "srow");
}

TEST_F(NiftiRefusal, GivenAnSformWithAZeroAxis_WhenRead_ThenRefusedNamingTheRows) {
  RawNifti r = small_raw();
  r.srow[2][2] = 0;
  expect_refused(r, "flat.nii", "srow");
}

TEST_F(NiftiRefusal, GivenAQuaternionLongerThanOne_WhenRead_ThenRefusedNamingTheQuaternFields) {
  RawNifti r = small_raw(2);
  r.sform_code = 0;
  r.qform_code = 1;
  r.quatern_b = 0.6;
  r.quatern_c = 0.6;
  r.quatern_d = 0.53;  // b² + c² + d² = 1.0009: radicand −9e-4 < −1e-6
  expect_refused(r, "quat.nii", "quatern_b");
}

TEST_F(NiftiRefusal, GivenAQformWithoutVoxelSizes_WhenRead_ThenRefusedNamingPixdim) {
  RawNifti r = small_raw();
  r.sform_code = 0;
  r.qform_code = 1;
  r.pixdim[2] = 0;
  expect_refused(r, "pixdim.nii", "pixdim[2]");
  r.pixdim[2] = 1;
  r.pixdim[0] = 0.5;
  expect_refused(r, "qfac.nii", "pixdim[0]");
}

TEST_F(NiftiRefusal, GivenAChosenFormThatIsAbsent_WhenRead_ThenRefusedNamingItsCode) {
  RawNifti r = small_raw();  // sform only
  expect_refused(r, "noq.nii", "qform_code", NiftiXform::qform);
  r.sform_code = 0;
  r.qform_code = 1;
  expect_refused(r, "nos.nii", "sform_code", NiftiXform::sform);
}

TEST_F(NiftiRefusal, GivenVoxelsInsideTheHeader_WhenRead_ThenRefusedNamingVoxOffset) {
  RawNifti r = small_raw();
  r.vox_offset = 100;
  expect_refused(r, "offset.nii", "vox_offset");
  r.vox_offset = 352.5;
  expect_refused(r, "half.nii", "vox_offset");
}

TEST_F(NiftiRefusal, GivenAShortFile_WhenRead_ThenRefusedNamingTheData) {
  // niftilib alone zero-fills missing voxels with a warning on stderr.
  RawNifti r = small_raw();
  r.data.resize(r.data.size() - 2);
  expect_refused(r, "short.nii", "data");
  expect_refused(r, "short.nii.gz", "data");
}

TEST_F(NiftiRefusal, GivenAShortHeader_WhenRead_ThenRefusedNamingTheHeader) {
  RawNifti r = small_raw();
  const auto h = r.header();
  RawNifti::save(path("cut.nii"), std::vector<std::uint8_t>(h.begin(), h.begin() + 200));
  expect_refused_file(path("cut.nii"), "header");
}

TEST_F(NiftiRefusal, GivenADamagedGzipTrailer_WhenRead_ThenRefusedNamingGzip) {
  small_raw().write(path("crc.nii.gz"));
  std::stringstream ss;
  ss << std::ifstream(path("crc.nii.gz"), std::ios::binary).rdbuf();
  std::string gz = ss.str();
  gz[gz.size() - 6] = static_cast<char>(gz[gz.size() - 6] ^ 0x5a);  // inside the trailer's CRC-32
  std::ofstream(path("crc.nii.gz"), std::ios::binary | std::ios::trunc) << gz;
  expect_refused_file(path("crc.nii.gz"), "gzip");
}

TEST_F(NiftiRefusal, GivenBytesAfterTheGzipMember_WhenRead_ThenRefusedNamingGzip) {
  small_raw().write(path("tail.nii.gz"));
  std::ofstream(path("tail.nii.gz"), std::ios::binary | std::ios::app) << "extra";
  expect_refused_file(path("tail.nii.gz"), "gzip");
}

TEST_F(NiftiRefusal, GivenXniiBesideXniigz_WhenXniigzIsRead_ThenRefusedRatherThanMixingTheFiles) {
  // niftilib finds the voxels by name and prefers x.nii: the header of one, the voxels of the other.
  small_raw().write(path("x.nii.gz"));
  RawNifti other = small_raw();
  other.set_values(std::vector<std::uint16_t>(24, 9));
  other.write(path("x.nii"));
  expect_refused_file(path("x.nii.gz"), "data");
  EXPECT_EQ(read_nifti(path("x.nii")).volume.at(0, 0, 0), 9);
}

TEST_F(NiftiRefusal, GivenXimgBesideXimggz_WhenTheHeaderIsRead_ThenRefusedNamingBoth) {
  RawNifti r = small_raw();
  r.pair = true;
  r.write(path("y.hdr"));
  RawNifti::save(path("y.img.gz"), r.data);
  try {
    (void)read_nifti(path("y.hdr"));
    ADD_FAILURE() << "accepted";
  } catch (const NiftiError& e) {
    EXPECT_EQ(e.field(), "data");
    EXPECT_NE(std::string(e.what()).find("y.img.gz"), std::string::npos) << e.what();
  }
}

TEST_F(NiftiRefusal, GivenAMissingFile_WhenRead_ThenRefusedNamingTheFile) {
  try {
    (void)read_nifti(path("absent.nii"));
    ADD_FAILURE() << "accepted";
  } catch (const NiftiError& e) {
    EXPECT_EQ(e.field(), "file");
    EXPECT_NE(std::string(e.what()).find("absent.nii"), std::string::npos);
  }
}

}  // namespace
}  // namespace pcnl::imaging::testing
