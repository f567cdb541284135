// One file per refused cell of specs/imaging-anatomy.md §1.1's table (§7.3), plus damaged data
// (§7.2: truncation, trailing bytes, a bad gzip CRC): each refusal names the file and the field.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "test/imaging/nrrd_fixture.hpp"
#include "tools/imaging/gzip.hpp"

namespace {

using namespace pcnl::imaging;
using namespace pcnl::imaging::testing;

struct Cell {
  const char* what;              ///< the refused form
  const char* prefix;            ///< the line of small_header() it replaces ("" appends)
  std::string line;              ///< the replacement ("" drops the line)
  const char* field;             ///< the FIELD the message must name
};

std::vector<Cell> refused_cells() {
  return {
      {"other magic", "NRRD", "NRRD0006", "magic"},
      {"not NRRD", "NRRD", "P5 3 4 255", "magic"},
      {"dimension 2", "dimension:", "dimension: 2", "dimension"},
      {"dimension 4 outside a .seg.nrrd", "dimension:", "dimension: 4", "dimension"},
      {"64-bit signed", "type:", "type: int64", "type"},
      {"64-bit unsigned", "type:", "type: unsigned long long", "type"},
      {"long long int", "type:", "type: long long int", "type"},
      {"block", "type:", "type: block", "type"},
      {"unknown type", "type:", "type: complex", "type"},
      {"missing type", "type:", "", "type"},
      {"one voxel thick", "sizes:", "sizes: 3 1 2", "sizes"},
      {"size count", "sizes:", "sizes: 3 4", "sizes"},
      {"space-time RAS", "space:", "space: right-anterior-superior-time", "space"},
      {"space-time LPS", "space:", "space: LPST", "space"},
      {"scanner-xyz", "space:", "space: scanner-xyz", "space"},
      {"3D-right-handed", "space:", "space: 3D-right-handed", "space"},
      {"3D-left-handed", "space:", "space: 3D-left-handed", "space"},
      {"missing space", "space:", "", "space"},
      {"bare space dimension", "space:", "space dimension: 3", "space dimension"},
      {"directions missing", "space directions:", "", "space directions"},
      {"zero direction", "space directions:", "space directions: (0.5,0,0) (0,0,0) (0,0,2)", "space directions"},
      {"non-finite direction", "space directions:", "space directions: (0.5,0,0) (0,nan,0) (0,0,2)", "space directions"},
      {"infinite direction", "space directions:", "space directions: (inf,0,0) (0,1,0) (0,0,2)", "space directions"},
      {"non-orthogonal (gantry tilt)", "space directions:", "space directions: (0.5,0,0) (0,0.75,0) (0,0.01,2)",
       "space directions"},
      {"none on a spatial axis", "space directions:", "space directions: none (0,0.75,0) (0,0,2)", "space directions"},
      {"two vectors", "space directions:", "space directions: (0.5,0,0) (0,0.75,0)", "space directions"},
      {"origin missing", "space origin:", "", "space origin"},
      {"origin malformed", "space origin:", "space origin: (1,2)", "space origin"},
      {"units cm", "space units:", "space units: \"cm\" \"cm\" \"cm\"", "space units"},
      {"units mixed", "space units:", "space units: \"mm\" \"mm\" \"m\"", "space units"},
      {"kind vector", "kinds:", "kinds: vector domain domain", "kinds"},
      {"kind RGB-color", "kinds:", "kinds: domain RGB-color domain", "kinds"},
      {"kind time", "kinds:", "kinds: domain domain time", "kinds"},
      {"kind list in 3-D", "kinds:", "kinds: list domain domain", "kinds"},
      {"encoding txt", "encoding:", "encoding: txt", "encoding"},
      {"encoding text", "encoding:", "encoding: text", "encoding"},
      {"encoding ascii", "encoding:", "encoding: ascii", "encoding"},
      {"encoding hex", "encoding:", "encoding: hex", "encoding"},
      {"encoding bzip2", "encoding:", "encoding: bzip2", "encoding"},
      {"encoding bz2", "encoding:", "encoding: bz2", "encoding"},
      {"encoding missing", "encoding:", "", "encoding"},
      {"endian other", "endian:", "endian: middle", "endian"},
      {"data file LIST", "data file:", "data file: LIST", "data file"},
      {"data file LIST subdim", "data file:", "data file: LIST 2", "data file"},
      {"data file formatted", "data file:", "data file: slice%03d.raw 0 1 1", "data file"},
      {"data file formatted subdim", "data file:", "data file: slice%03d.raw 0 1 1 2", "data file"},
      {"data file missing", "data file:", "data file: nowhere.raw", "data file"},
      {"byte skip 10", "byte skip:", "byte skip: 10", "byte skip"},
      {"line skip 1", "line skip:", "line skip: 1", "line skip"},
      {"spacings next to directions", "spacings:", "spacings: 0.5 0.75 2", "spacings"},
      {"axis mins", "axis mins:", "axis mins: 0 0 0", "axis mins"},
      {"axis maxs", "axis maxs:", "axismaxs: 1 3 4", "axis maxs"},
      {"unknown field", "", "frobnication: 3", "frobnication"},
      {"field given twice", "", "type: uint8", "type"},
      {"key given twice", "", "", "k"},  // built below
      {"not a field line", "", "sizes 3 4 2", "line 10"},
  };
}

TEST(NrrdRefusals, GivenOneFilePerRefusedCellWhenReadThenEachIsRefusedNamingFileAndField) {
  const std::string dir = fresh_dir("cells");
  int n = 0;
  for (const Cell& c : refused_cells()) {
    SCOPED_TRACE(c.what);
    std::vector<std::string> lines = mutated(small_header(), c.prefix, c.line);
    if (std::string(c.what) == "key given twice") lines.insert(lines.end(), {"k:=1", "k:=2"});
    const std::string path = dir + "/cell" + std::to_string(n++) + ".nrrd";
    put_file(path, joined(lines), small_data());
    EXPECT_TRUE(refused_naming(path, c.field));
  }
  EXPECT_GE(n, 55);
}

TEST(NrrdRefusals, GivenSpacingsAsTheOnlyGeometryWhenReadThenSpacingsIsNamedAsHavingNoOrientation) {
  const std::string dir = fresh_dir("spacings");
  auto lines = replaced(replaced(small_header(), "space directions:", ""), "spacings:", "spacings: 0.5 0.75 2");
  put_file(dir + "/s.nrrd", joined(lines), small_data());
  const std::string msg = refusal(dir + "/s.nrrd");
  EXPECT_NE(msg.find(": spacings: "), std::string::npos) << msg;
  EXPECT_NE(msg.find("no orientation"), std::string::npos) << msg;
}

TEST(NrrdRefusals, GivenAWideTypeWithoutEndianWhenReadThenEndianIsNamed) {
  const std::string dir = fresh_dir("endian");
  put_file(dir + "/e.nrrd", joined(replaced(small_header(), "type:", "type: ushort")), std::vector<std::uint8_t>(48));
  EXPECT_NE(refusal(dir + "/e.nrrd").find(": endian: missing"), std::string::npos) << refusal(dir + "/e.nrrd");
}

TEST(NrrdRefusals, GivenByteSkipMinusOneWithGzipWhenReadThenByteSkipIsNamed) {
  const std::string dir = fresh_dir("skipgz");
  const auto d = small_data();
  auto lines = replaced(replaced(small_header(), "encoding:", "encoding: gzip"), "byte skip:", "byte skip: -1");
  put_file(dir + "/b.nrrd", joined(lines), gzip(d.data(), d.size()));
  EXPECT_NE(refusal(dir + "/b.nrrd").find(": byte skip: "), std::string::npos) << refusal(dir + "/b.nrrd");
}

TEST(NrrdRefusals, GivenAHeaderLongerThanOneMebibyteWhenReadThenHeaderIsNamed) {
  const std::string dir = fresh_dir("long");
  auto lines = small_header();
  for (int i = 0; i < 20000; ++i) lines.push_back("# " + std::string(60, 'x'));
  put_file(dir + "/l.nrrd", joined(lines), small_data());
  EXPECT_NE(refusal(dir + "/l.nrrd").find(": header: "), std::string::npos) << refusal(dir + "/l.nrrd");
}

TEST(NrrdRefusals, GivenNegativeAndTooLargeIntegerLabelsWhenReadThenDataIsNamedWithTheVoxel) {
  const std::string dir = fresh_dir("range");
  std::vector<std::uint8_t> body(24 * 4, 0);
  body[4 * 7 + 2] = 1;  // element 7 = voxel (1, 2, 0) holds 65536 as little-endian int32
  auto lines = replaced(replaced(small_header(), "type:", "type: int32"), "endian:", "endian: little");
  put_file(dir + "/big.nrrd", joined(lines), body);
  std::string msg = refusal(dir + "/big.nrrd");
  EXPECT_NE(msg.find(": data: expected labels 0…65535; voxel (1, 2, 0) holds 65536"), std::string::npos) << msg;
  std::vector<std::uint8_t> neg(24, 0);
  neg[23] = 0xFF;  // int8 −1 at voxel (2, 3, 1)
  put_file(dir + "/neg.nrrd", joined(replaced(small_header(), "type:", "type: int8")), neg);
  msg = refusal(dir + "/neg.nrrd");
  EXPECT_NE(msg.find("voxel (2, 3, 1) holds -1"), std::string::npos) << msg;
}

// ---------------------------------------------------------------- damaged data (§7.2)

TEST(NrrdData, GivenRawDataOneByteShortOrLongWhenReadThenDataIsNamedWithBothSizes) {
  const std::string dir = fresh_dir("raw");
  auto d = small_data();
  d.pop_back();
  put_file(dir + "/short.nrrd", joined(small_header()), d);
  EXPECT_NE(refusal(dir + "/short.nrrd").find(": data: expected 24 bytes, found 23 (truncated)"), std::string::npos)
      << refusal(dir + "/short.nrrd");
  d.push_back(1);
  d.push_back(2);
  put_file(dir + "/long.nrrd", joined(small_header()), d);
  EXPECT_NE(refusal(dir + "/long.nrrd").find(": data: expected 24 bytes, found 25 (trailing bytes)"), std::string::npos)
      << refusal(dir + "/long.nrrd");
}

TEST(NrrdData, GivenGzipDataTruncatedWithTrailingBytesOrABadCrcWhenReadThenEachIsRefused) {
  const std::string dir = fresh_dir("gz");
  const auto d = small_data();
  const auto z = gzip(d.data(), d.size());
  const auto lines = replaced(small_header(), "encoding:", "encoding: gzip");
  put_file(dir + "/ok.nrrd", joined(lines), z);
  ASSERT_EQ(refusal(dir + "/ok.nrrd"), "");

  put_file(dir + "/cut.nrrd", joined(lines), {z.begin(), z.end() - 5});  // trailer cut
  std::string msg = refusal(dir + "/cut.nrrd");
  EXPECT_NE(msg.find(": data: gzip stream ends early"), std::string::npos) << msg;

  auto tail = z;
  tail.push_back(0);
  put_file(dir + "/tail.nrrd", joined(lines), tail);
  msg = refusal(dir + "/tail.nrrd");
  EXPECT_NE(msg.find(": data: 1 bytes follow the gzip stream"), std::string::npos) << msg;

  auto twice = z;
  twice.insert(twice.end(), z.begin(), z.end());  // a second member is trailing data too
  put_file(dir + "/twice.nrrd", joined(lines), twice);
  EXPECT_NE(refusal(dir + "/twice.nrrd").find("follow the gzip stream"), std::string::npos);

  auto crc = z;
  crc[crc.size() - 8] ^= 0x01;  // the CRC-32 is the trailer's first 4 bytes
  put_file(dir + "/crc.nrrd", joined(lines), crc);
  msg = refusal(dir + "/crc.nrrd");
  EXPECT_NE(msg.find(": data: damaged gzip stream"), std::string::npos) << msg;
  EXPECT_NE(msg.find("incorrect data check"), std::string::npos) << msg;

  const auto more = std::vector<std::uint8_t>(d.begin(), d.end() - 1);
  put_file(dir + "/size.nrrd", joined(lines), gzip(more.data(), more.size()));
  msg = refusal(dir + "/size.nrrd");
  EXPECT_NE(msg.find(": data: expected 24 bytes after inflation, found 23"), std::string::npos) << msg;
  auto longer = d;
  longer.push_back(9);
  put_file(dir + "/longer.nrrd", joined(lines), gzip(longer.data(), longer.size()));
  EXPECT_NE(refusal(dir + "/longer.nrrd").find("found more"), std::string::npos) << refusal(dir + "/longer.nrrd");
}

TEST(NrrdData, GivenAHeaderClaimingTwoGigabytesOverAFewGzipBytesWhenReadThenItIsRefusedAsTruncated) {
  const std::string dir = fresh_dir("claim");
  const auto d = small_data();
  auto lines = replaced(replaced(replaced(small_header(), "encoding:", "encoding: gzip"), "sizes:", "sizes: 1000 1000 1000"),
                        "type:", "type: ushort");
  lines.push_back("endian: little");
  put_file(dir + "/claim.nrrd", joined(lines), gzip(d.data(), d.size()));
  const std::string msg = refusal(dir + "/claim.nrrd");
  EXPECT_NE(msg.find(": data: expected 2000000000 bytes after inflation, found 24"), std::string::npos) << msg;
}

TEST(NrrdData, GivenADetachedGzipFileThatIsDamagedWhenReadThenTheMessageNamesTheDataFile) {
  const std::string dir = fresh_dir("nhdrgz");
  const auto d = small_data();
  auto z = gzip(d.data(), d.size());
  z[z.size() - 8] ^= 0x40;
  put_file(dir + "/v.raw.gz", "", z);
  put_file(dir + "/v.nhdr", joined(replaced(replaced(small_header(), "encoding:", "encoding: gzip"), "data file:",
                                            "data file: v.raw.gz")));
  const std::string msg = refusal(dir + "/v.nhdr");
  EXPECT_NE(msg.find("v.nhdr: data (" + dir + "/v.raw.gz): damaged gzip stream"), std::string::npos) << msg;
}

TEST(NrrdData, GivenAMissingFileWhenReadThenFileIsNamed) {
  EXPECT_NE(refusal("/nonexistent/x.nrrd").find("/nonexistent/x.nrrd: file: cannot open"), std::string::npos);
}

}  // namespace
