// NRRD reader and writer on the known oblique volume (specs/imaging-anatomy.md §2, §7.1–2): every
// encoding gives the same voxels and p = o + A n, ξ(p(n)) = n to 1e-9; the supported cells of
// §1.1's table read; teem-unu (an independent NRRD writer) where installed.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "src/config/fnv1a.hpp"
#include "test/imaging/nrrd_fixture.hpp"
#include "test/imaging/oblique_volume.hpp"
#include "test/support/process.hpp"
#include "tools/imaging/gzip.hpp"

namespace {

using pcnl::anatomy::LabelVolume;
using pcnl::anatomy::Vec3;
using pcnl::anatomy::testing::oblique_grid;
using pcnl::anatomy::testing::oblique_value;
using pcnl::anatomy::testing::oblique_volume;
using namespace pcnl::imaging;
using namespace pcnl::imaging::testing;

struct FrameError {
  double position_mm = 0;  ///< max |p_read(n) − p_truth(n)|
  double index = 0;        ///< max |ξ_read(p_truth(n)) − n|
};

FrameError frame_error(const LabelVolume& v) {
  const auto truth = oblique_grid();
  FrameError e;
  for (int k = 0; k < truth.dims[2]; ++k)
    for (int j = 0; j < truth.dims[1]; ++j)
      for (int i = 0; i < truth.dims[0]; ++i) {
        const Vec3 n(i, j, k);
        const Vec3 p = truth.to_lps(n);
        e.position_mm = std::max(e.position_mm, (v.grid.to_lps(n) - p).cwiseAbs().maxCoeff());
        e.index = std::max(e.index, (v.grid.to_index(p) - n).cwiseAbs().maxCoeff());
      }
  return e;
}

// Every voxel holds the value that names its own index.
bool voxels_say_where_they_belong(const LabelVolume& v) {
  const auto& d = v.grid.dims;
  if (d != pcnl::anatomy::testing::kObliqueDims || v.layers != 1) return false;
  for (int k = 0; k < d[2]; ++k)
    for (int j = 0; j < d[1]; ++j)
      for (int i = 0; i < d[0]; ++i)
        if (v.at(i, j, k) != oblique_value(i, j, k)) return false;
  return true;
}

struct Encoding {
  const char* name;
  NrrdWriteOptions options;
};

std::vector<Encoding> every_encoding() {
  std::vector<Encoding> out;
  const char* spaces[] = {"lps", "ras", "las"};
  for (int s = 0; s < 3; ++s)
    for (const bool gz : {false, true})
      for (const bool detached : {false, true})
        for (const bool big : {false, true}) {
          NrrdWriteOptions o;
          o.space = static_cast<NrrdSpace>(s);
          o.encoding = gz ? NrrdEncoding::gzip : NrrdEncoding::raw;
          o.detached = detached;
          o.big_endian = big;
          static std::vector<std::string> names;  // keeps the c_str alive for the test's life
          names.push_back(std::string(spaces[s]) + (gz ? "-gzip" : "-raw") + (detached ? "-nhdr" : "-nrrd") +
                          (big ? "-big" : "-little"));
          out.push_back({names.back().c_str(), o});
        }
  return out;
}

TEST(Nrrd, GivenTheObliqueVolumeInEveryEncodingWhenReadThenVoxelsAndFrameMatchTheTruth) {
  const std::string dir = fresh_dir("enc");
  const LabelVolume truth = oblique_volume();
  int files = 0;
  for (const Encoding& e : every_encoding()) {
    SCOPED_TRACE(e.name);
    const std::string path = dir + "/" + e.name + (e.options.detached ? ".nhdr" : ".nrrd");
    write_nrrd(truth, path, e.options);
    const NrrdImage img = read_nrrd(path);
    EXPECT_EQ(img.space, e.options.space);
    EXPECT_FALSE(img.segmentation);
    EXPECT_TRUE(img.warnings.empty());
    EXPECT_TRUE(voxels_say_where_they_belong(img.volume));
    EXPECT_EQ(img.volume.values, truth.values);
    const FrameError err = frame_error(img.volume);
    EXPECT_LE(err.position_mm, 1e-9);
    EXPECT_LE(err.index, 1e-9);
    ++files;
  }
  EXPECT_EQ(files, 24);
}

TEST(Nrrd, GivenLpsRasAndLasFilesOfOneVolumeWhenReadThenTheirLpsGridsAreBitIdentical) {
  const std::string dir = fresh_dir("spaces");
  const LabelVolume truth = oblique_volume();
  std::vector<pcnl::anatomy::Grid3> grids;
  std::vector<std::string> headers;
  for (const NrrdSpace s : {NrrdSpace::lps, NrrdSpace::ras, NrrdSpace::las}) {
    NrrdWriteOptions o;
    o.space = s;
    o.encoding = NrrdEncoding::raw;
    const std::string path = dir + "/v" + std::to_string(static_cast<int>(s)) + ".nrrd";
    write_nrrd(truth, path, o);
    grids.push_back(read_nrrd(path).volume.grid);
    const auto b = file_bytes(path);
    headers.emplace_back(b.begin(), b.begin() + 400);
  }
  EXPECT_NE(headers[0], headers[1]);  // the numbers in the files differ …
  EXPECT_NE(headers[0], headers[2]);
  for (int s = 1; s < 3; ++s) {      // … the frame they describe does not
    EXPECT_EQ(grids[s].axes, grids[0].axes);
    EXPECT_EQ(grids[s].origin, grids[0].origin);
  }
}

TEST(Nrrd, GivenARasFileWhenReadThenTheOriginIsFlippedInXAndY) {
  const std::string dir = fresh_dir("ras");
  auto lines = replaced(small_header(), "space:", "space: RAS");
  put_file(dir + "/ras.nrrd", joined(lines), small_data());
  const auto g = read_nrrd(dir + "/ras.nrrd").volume.grid;
  EXPECT_EQ(g.origin, Vec3(-1, -2, 3));  // space origin (1,2,3) RAS is (−1,−2,3) LPS
  EXPECT_EQ(g.axes.col(0), Vec3(-0.5, 0, 0));
  lines = replaced(small_header(), "space:", "space: left-anterior-superior");
  put_file(dir + "/las.nrrd", joined(lines), small_data());
  EXPECT_EQ(read_nrrd(dir + "/las.nrrd").volume.grid.origin, Vec3(1, -2, 3));
}

TEST(Nrrd, GivenAMarkerVoxelWhenReadBackThenItSitsAtItsAnalyticPositionAndSpaceOriginIsTheFirstCentre) {
  const std::string dir = fresh_dir("marker");
  LabelVolume v = oblique_volume();
  write_nrrd(v, dir + "/m.nrrd");
  const auto img = read_nrrd(dir + "/m.nrrd");
  // voxel (5, 7, 11): value 5 + 37·7 + 1517·11; its centre o + A (5, 7, 11)ᵀ from the angles
  EXPECT_EQ(img.volume.at(5, 7, 11), 5 + 37 * 7 + 1517 * 11);
  const Vec3 analytic = oblique_grid().origin + oblique_grid().axes * Vec3(5, 7, 11);
  EXPECT_LE((img.volume.grid.to_lps(Vec3(5, 7, 11)) - analytic).norm(), 1e-9);
  EXPECT_EQ(img.volume.grid.to_lps(Vec3(0, 0, 0)), Vec3(-120.25, 33.5, 17.75));
}

TEST(Nrrd, GivenOneVolumeWrittenTwiceWithGzipWhenComparedThenTheFilesAreByteIdentical) {
  const std::string dir = fresh_dir("det");
  const LabelVolume v = oblique_volume();
  write_nrrd(v, dir + "/a.nrrd");
  write_nrrd(v, dir + "/b.nrrd");
  EXPECT_EQ(file_bytes(dir + "/a.nrrd"), file_bytes(dir + "/b.nrrd"));
}

TEST(Nrrd, GivenAnAttachedAndADetachedFileWhenHashedThenTheHashCoversHeaderAndData) {
  const std::string dir = fresh_dir("hash");
  const LabelVolume v = oblique_volume();
  write_nrrd(v, dir + "/a.nrrd");
  const auto a = file_bytes(dir + "/a.nrrd");
  EXPECT_EQ(read_nrrd(dir + "/a.nrrd").volume.fnv1a,
            pcnl::config::fnv1a64(std::string_view(reinterpret_cast<const char*>(a.data()), a.size())));
  NrrdWriteOptions o;
  o.detached = true;
  write_nrrd(v, dir + "/d.nhdr", o);
  const auto h = file_bytes(dir + "/d.nhdr"), d = file_bytes(dir + "/d.raw.gz");
  const auto header_hash = pcnl::config::fnv1a64(std::string_view(reinterpret_cast<const char*>(h.data()), h.size()));
  const auto img = read_nrrd(dir + "/d.nhdr");
  EXPECT_EQ(img.volume.fnv1a,
            pcnl::config::fnv1a64(std::string_view(reinterpret_cast<const char*>(d.data()), d.size()), header_hash));
  EXPECT_EQ(img.volume.source, dir + "/d.nhdr");
}

TEST(Nrrd, GivenAUint8FileWhenWrittenAndReadThenTheValuesSurviveAndALargeValueIsRefused) {
  const std::string dir = fresh_dir("u8");
  LabelVolume v = oblique_volume();
  for (auto& x : v.values) x = static_cast<std::uint16_t>(x % 251);
  NrrdWriteOptions o;
  o.bytes_per_value = 1;
  write_nrrd(v, dir + "/u8.nrrd", o);
  EXPECT_EQ(read_nrrd(dir + "/u8.nrrd").volume.values, v.values);
  v.values[17] = 256;
  EXPECT_THROW(write_nrrd(v, dir + "/u8b.nrrd", o), NrrdError);
}

// ---------------------------------------------------------------- supported cells of §1.1

// Sample e of the type tests: e·5 in a byte type (fits int8), e·1000 otherwise (23000 fits int16).
int sample(int e, bool narrow) { return narrow ? e * 5 : e * 1000; }

template <class T>
std::vector<std::uint8_t> encoded(bool big) {
  std::vector<std::uint8_t> out;
  for (int e = 0; e < 24; ++e) {
    const T x = static_cast<T>(sample(e, sizeof(T) == 1));
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &x, sizeof(T));
    for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(b[big ? sizeof(T) - 1 - i : i]);
  }
  return out;
}

std::vector<std::uint8_t> encoded_as(const std::string& kind, bool big) {
  if (kind == "i8") return encoded<std::int8_t>(big);
  if (kind == "u8") return encoded<std::uint8_t>(big);
  if (kind == "i16") return encoded<std::int16_t>(big);
  if (kind == "u16") return encoded<std::uint16_t>(big);
  if (kind == "i32") return encoded<std::int32_t>(big);
  if (kind == "u32") return encoded<std::uint32_t>(big);
  if (kind == "f32") return encoded<float>(big);
  return encoded<double>(big);
}

TEST(NrrdTypes, GivenEverySpellingOfEverySupportedTypeWhenReadInBothByteOrdersThenTheValuesAreExact) {
  const std::string dir = fresh_dir("types");
  const std::vector<std::pair<std::string, std::string>> spellings = {
      {"signed char", "i8"}, {"int8", "i8"}, {"int8_t", "i8"}, {"uchar", "u8"}, {"unsigned char", "u8"},
      {"uint8", "u8"}, {"uint8_t", "u8"}, {"short", "i16"}, {"short int", "i16"}, {"signed short", "i16"},
      {"signed short int", "i16"}, {"int16", "i16"}, {"int16_t", "i16"}, {"ushort", "u16"}, {"unsigned short", "u16"},
      {"unsigned short int", "u16"}, {"uint16", "u16"}, {"uint16_t", "u16"}, {"int", "i32"}, {"signed int", "i32"},
      {"int32", "i32"}, {"int32_t", "i32"}, {"uint", "u32"}, {"unsigned int", "u32"}, {"uint32", "u32"},
      {"uint32_t", "u32"}, {"float", "f32"}, {"double", "f64"}, {"Unsigned  Short", "u16"}};
  int read = 0;
  for (const auto& [spelling, kind] : spellings) {
    for (const bool big : {false, true}) {
      SCOPED_TRACE(spelling + (big ? " big" : " little"));
      const bool narrow = kind == "i8" || kind == "u8";
      auto lines = replaced(small_header(), "type:", "type: " + spelling);
      if (!narrow) lines = replaced(lines, "endian:", big ? "endian: big" : "endian: little");
      const std::string path = dir + "/t" + std::to_string(read) + ".nrrd";
      put_file(path, joined(lines), encoded_as(kind, big));
      const auto v = read_nrrd(path).volume;
      ASSERT_EQ(v.values.size(), 24u);
      for (int e = 0; e < 24; ++e) EXPECT_EQ(v.values[static_cast<std::size_t>(e)], sample(e, narrow)) << "element " << e;
      ++read;
    }
  }
  EXPECT_EQ(read, 58);
}

std::vector<std::uint16_t> widened(const std::vector<std::uint8_t>& b) { return {b.begin(), b.end()}; }

TEST(NrrdCells, GivenEveryMagicVersionCrLfCommentsAndIgnoredFieldsWhenReadThenTheyAreAccepted) {
  const std::string dir = fresh_dir("cells");
  for (int version = 1; version <= 5; ++version) {
    const std::string path = dir + "/v" + std::to_string(version) + ".nrrd";
    put_file(path, joined(replaced(small_header(), "NRRD", "NRRD000" + std::to_string(version))), small_data());
    EXPECT_EQ(read_nrrd(path).volume.values.size(), 24u) << version;
  }
  auto lines = replaced(small_header(), "kinds:", "Kinds: space space space");
  lines.insert(lines.begin() + 1, "# a comment");
  for (const char* f : {"centers: cell cell cell", "thicknesses: nan nan nan", "labels: \"i\" \"j\" \"k\"",
                        "units: \"mm\" \"mm\" \"mm\"", "content: test", "min: 0", "max: 23", "old min: 0", "oldmax: 23",
                        "measurement frame: (1,0,0) (0,1,0) (0,0,1)", "sample units: label", "number: 24",
                        "space units: \"mm\" \"mm\" \"mm\"", "byteskip: 0", "line skip: 0", "my key:=a\\nb \\\\ c"})
    lines.push_back(f);
  put_file(dir + "/crlf.nrrd", joined(lines, "\r\n"), small_data());
  const NrrdImage img = read_nrrd(dir + "/crlf.nrrd");
  EXPECT_EQ(img.volume.values, widened(small_data()));
  EXPECT_EQ(img.keys.at("my key"), "a\nb \\ c");
  EXPECT_EQ(img.volume.grid.axes.col(1), Vec3(0, 0.75, 0));
  EXPECT_EQ(img.volume.grid.origin, Vec3(1, 2, 3));
}

TEST(NrrdCells, GivenSpaceAbbreviationsAndByteSkipMinusOneWhenReadThenTheyAreAccepted) {
  const std::string dir = fresh_dir("abbrev");
  for (const char* s : {"LPS", "RAS", "LAS"}) {
    put_file(dir + "/" + s + ".nrrd", joined(replaced(small_header(), "space:", std::string("space: ") + s)), small_data());
    EXPECT_EQ(read_nrrd(dir + "/" + s + ".nrrd").volume.values.size(), 24u) << s;
  }
  // byte skip −1: the data are the file's last bytes, whatever precedes them
  std::vector<std::uint8_t> body(7, 0xEE);
  const auto d = small_data();
  body.insert(body.end(), d.begin(), d.end());
  put_file(dir + "/skip.nrrd", joined(replaced(small_header(), "byte skip:", "byte skip: -1")), body);
  EXPECT_EQ(read_nrrd(dir + "/skip.nrrd").volume.values, widened(d));
}

TEST(NrrdCells, GivenADetachedHeaderWhenReadFromAnotherFolderThenTheDataFileIsFoundBesideTheHeader) {
  const std::string dir = fresh_dir("nhdr");
  std::filesystem::create_directories(dir + "/sub");
  auto lines = replaced(small_header(), "data file:", "data file: small.raw");
  put_file(dir + "/sub/small.nhdr", joined(lines));
  put_file(dir + "/sub/small.raw", "", small_data());
  EXPECT_EQ(read_nrrd(dir + "/sub/small.nhdr").volume.values, widened(small_data()));
  // a header with no empty line at its end (a detached header may stop at the end of the file)
  std::string text = joined(lines);
  text.pop_back();
  put_file(dir + "/sub/noblank.nhdr", text);
  EXPECT_EQ(read_nrrd(dir + "/sub/noblank.nhdr").volume.values, widened(small_data()));
  // gzip data in a .raw.gz
  lines = replaced(replaced(lines, "data file:", "datafile: small.raw.gz"), "encoding:", "encoding: gz");
  put_file(dir + "/sub/gz.nhdr", joined(lines));
  const auto d = small_data();
  put_file(dir + "/sub/small.raw.gz", "", gzip(d.data(), d.size()));
  EXPECT_EQ(read_nrrd(dir + "/sub/gz.nhdr").volume.values, widened(small_data()));
}

TEST(NrrdCells, GivenExactlyIntegralFloatDataWhenReadThenItIsAcceptedAndAFractionIsRefusedNamingType) {
  const std::string dir = fresh_dir("float");
  std::vector<std::uint8_t> body;
  for (int e = 0; e < 24; ++e) {
    const float x = static_cast<float>(e * 2000);
    std::uint8_t b[4];
    std::memcpy(b, &x, 4);
    body.insert(body.end(), b, b + 4);
  }
  auto lines = replaced(replaced(small_header(), "type:", "type: float"), "endian:", "endian: little");
  put_file(dir + "/f.nrrd", joined(lines), body);
  EXPECT_EQ(read_nrrd(dir + "/f.nrrd").volume.values[23], 46000);
  const float half = 2.5f;
  std::memcpy(body.data() + 4 * 5, &half, 4);
  put_file(dir + "/g.nrrd", joined(lines), body);
  const std::string msg = refusal(dir + "/g.nrrd");
  EXPECT_NE(msg.find(": type: "), std::string::npos) << msg;
  EXPECT_NE(msg.find("voxel (2, 1, 0)"), std::string::npos) << msg;
}

// ---------------------------------------------------------------- an independent writer: teem

TEST(NrrdTeem, GivenOurRawFileWhenUnuSavesItAsGzipAndBigEndianThenWeReadIdenticalVoxelsAndFrame) {
  if (!have_unu()) GTEST_SKIP() << "teem-unu not installed (Debian teem-apps): the independent NRRD writer is skipped";
  const std::string dir = fresh_dir("unu");
  const LabelVolume truth = oblique_volume();
  NrrdWriteOptions o;
  o.encoding = NrrdEncoding::raw;
  write_nrrd(truth, dir + "/ours.nrrd", o);
  const auto run = pcnl::testing::run_shell("cd " + dir + " && teem-unu save -f nrrd -e gzip -en big -i ours.nrrd -o unu.nrrd" +
                                            " && teem-unu save -f nrrd -e raw -i ours.nrrd -o unu.nhdr");
  ASSERT_EQ(run.status, 0) << run.out;
  for (const char* f : {"/unu.nrrd", "/unu.nhdr"}) {
    SCOPED_TRACE(f);
    const NrrdImage img = read_nrrd(dir + f);
    EXPECT_TRUE(voxels_say_where_they_belong(img.volume));
    EXPECT_EQ(img.volume.grid.axes, read_nrrd(dir + "/ours.nrrd").volume.grid.axes);
    EXPECT_LE(frame_error(img.volume).position_mm, 1e-9);
  }
}

TEST(NrrdTeem, GivenAHeaderMadeByUnuMakeFromTheAnalyticGeometryWhenReadThenTheFrameMatches) {
  if (!have_unu()) GTEST_SKIP() << "teem-unu not installed (Debian teem-apps): the independent NRRD writer is skipped";
  const std::string dir = fresh_dir("unumake");
  const LabelVolume truth = oblique_volume();
  std::vector<std::uint8_t> raw;
  for (const auto x : truth.values) {
    raw.push_back(static_cast<std::uint8_t>(x >> 8));  // big endian, to exercise the swap
    raw.push_back(static_cast<std::uint8_t>(x & 0xff));
  }
  put_file(dir + "/data.raw", "", raw);
  const auto g = oblique_grid();
  const Vec3 m(-1, -1, 1);  // written in RAS
  std::string dirs;
  for (int a = 0; a < 3; ++a) {
    const Vec3 d = m.asDiagonal() * g.axes.col(a);
    char buf[128];
    std::snprintf(buf, sizeof buf, "(%.17g,%.17g,%.17g) ", d[0], d[1], d[2]);
    dirs += buf;
  }
  const Vec3 o = m.asDiagonal() * g.origin;
  char orig[128];
  std::snprintf(orig, sizeof orig, "(%.17g,%.17g,%.17g)", o[0], o[1], o[2]);
  const auto run = pcnl::testing::run_shell("cd " + dir + " && teem-unu make -i data.raw -t ushort -s 37 41 29 -e raw -en big " +
                                            "-spc RAS -orig '" + orig + "' -dirs '" + dirs + "' -k domain domain domain " +
                                            "-o made.nrrd");
  ASSERT_EQ(run.status, 0) << run.out;
  const NrrdImage img = read_nrrd(dir + "/made.nrrd");
  EXPECT_EQ(img.space, NrrdSpace::ras);
  EXPECT_TRUE(voxels_say_where_they_belong(img.volume));
  EXPECT_LE(frame_error(img.volume).position_mm, 1e-9);
  EXPECT_LE(frame_error(img.volume).index, 1e-9);
}

}  // namespace
