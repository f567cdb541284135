// 3D Slicer's .seg.nrrd (specs/imaging-anatomy.md §1.1, §7.3–4): segments read with names, IDs,
// values, layers, colours and tags; a 2-layer file with overlaps gives both masks exactly; the
// segment refusals (representation, layer range, (layer, value) reuse, one-voxel marker, list
// axis) name their key; extent mismatch and empty segments are warnings, returned not printed.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "test/imaging/nrrd_fixture.hpp"
#include "test/imaging/oblique_volume.hpp"

namespace {

using pcnl::anatomy::LabelVolume;
using pcnl::anatomy::Segment;
using namespace pcnl::imaging;
using namespace pcnl::imaging::testing;

Segment seg(const char* name, const char* id, int value, int layer) {
  Segment s;
  s.name = name;
  s.id = id;
  s.label_value = static_cast<std::uint16_t>(value);
  s.layer = layer;
  s.color = {0.25, 0.5, 1.0 / 3.0};
  s.tags = "TerminologyEntry:Segmentation category and type - 3D Slicer General Anatomy list~SCT^85756007^Tissue|";
  return s;
}

// On the oblique grid: layer 0 holds a kidney box (1) and, beside it, a pelvis box (2); layer 1
// holds a stone ball (1) straddling both — the overlap a 3-D labelmap cannot hold.
struct Masks {
  std::vector<bool> kidney, pelvis, stone;
};

LabelVolume layered(Masks& m) {
  LabelVolume v = pcnl::anatomy::testing::oblique_volume();
  const auto& d = v.grid.dims;
  v.layers = 2;
  v.values.assign(v.grid.voxels() * 2, 0);
  m.kidney.assign(v.grid.voxels(), false);
  m.pelvis = m.stone = m.kidney;
  for (int k = 0; k < d[2]; ++k)
    for (int j = 0; j < d[1]; ++j)
      for (int i = 0; i < d[0]; ++i) {
        const std::size_t n = v.grid.linear(i, j, k);
        m.kidney[n] = i >= 4 && i <= 20 && j >= 5 && j <= 30 && k >= 3 && k <= 20;
        m.pelvis[n] = i >= 21 && i <= 30 && j >= 10 && j <= 25 && k >= 8 && k <= 15;
        m.stone[n] = (i - 21) * (i - 21) + (j - 17) * (j - 17) + 4 * (k - 12) * (k - 12) <= 36;
        v.values[2 * n] = m.kidney[n] ? 1 : m.pelvis[n] ? 2 : 0;
        v.values[2 * n + 1] = m.stone[n] ? 1 : 0;
      }
  v.segments = {seg("kidney_right", "Segment_1", 1, 0), seg("renal pelvis", "Segment_2", 2, 0), seg("stone", "Segment_3", 1, 1)};
  return v;
}

std::size_t overlap(const Masks& m) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.stone.size(); ++i) n += m.stone[i] && (m.kidney[i] || m.pelvis[i]) ? 1 : 0;
  return n;
}

TEST(SegNrrd, GivenATwoLayerSegmentationWithOverlapsWhenReadThenEveryMaskIsExact) {
  const std::string dir = fresh_dir("layers");
  Masks m;
  const LabelVolume v = layered(m);
  ASSERT_GT(overlap(m), 50u);  // the stone really lies over both layer-0 segments
  write_nrrd(v, dir + "/two.seg.nrrd");
  const NrrdImage img = read_nrrd(dir + "/two.seg.nrrd");
  EXPECT_TRUE(img.segmentation);
  EXPECT_TRUE(img.warnings.empty()) << img.warnings.front();
  const LabelVolume& r = img.volume;
  ASSERT_EQ(r.layers, 2);
  ASSERT_EQ(r.segments.size(), 3u);
  const std::vector<bool>* masks[] = {&m.kidney, &m.pelvis, &m.stone};
  for (std::size_t s = 0; s < 3; ++s) {
    const Segment& g = r.segments[s];
    EXPECT_EQ(g.name, v.segments[s].name);
    EXPECT_EQ(g.id, v.segments[s].id);
    EXPECT_EQ(g.label_value, v.segments[s].label_value);
    EXPECT_EQ(g.layer, v.segments[s].layer);
    EXPECT_EQ(g.color, v.segments[s].color);  // %.17g: bit-exact, 1/3 included
    EXPECT_EQ(g.tags, v.segments[s].tags);
    std::size_t wrong = 0, inside = 0;
    for (std::size_t n = 0; n < r.grid.voxels(); ++n) {
      const bool in = r.values[static_cast<std::size_t>(g.layer) + 2 * n] == g.label_value;
      wrong += in != (*masks[s])[n] ? 1 : 0;
      inside += in ? 1 : 0;
    }
    EXPECT_EQ(wrong, 0u) << g.name;
    EXPECT_GT(inside, 0u) << g.name;
  }
  EXPECT_EQ(r.segments[0].extent, (std::array<std::int32_t, 6>{4, 20, 5, 30, 3, 20}));
  const auto truth = pcnl::anatomy::testing::oblique_grid();  // the frame survives the 4-D layout
  EXPECT_LE((r.grid.axes - truth.axes).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((r.grid.origin - truth.origin).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SegNrrd, GivenOurLayeredFileRewrittenByUnuWhenReadThenLayersSegmentsAndFrameAreUnchanged) {
  if (!have_unu()) GTEST_SKIP() << "teem-unu not installed (Debian teem-apps): the independent NRRD writer is skipped";
  const std::string dir = fresh_dir("unu");
  Masks m;
  const LabelVolume v = layered(m);
  write_nrrd(v, dir + "/ours.seg.nrrd");
  const auto run = pcnl::testing::run_shell("cd " + dir + " && teem-unu save -f nrrd -e raw -en big -i ours.seg.nrrd -o unu.seg.nrrd");
  ASSERT_EQ(run.status, 0) << run.out;
  const NrrdImage ours = read_nrrd(dir + "/ours.seg.nrrd"), theirs = read_nrrd(dir + "/unu.seg.nrrd");
  EXPECT_EQ(theirs.volume.layers, 2);
  EXPECT_EQ(theirs.volume.values, ours.volume.values);
  EXPECT_EQ(theirs.volume.grid.axes, ours.volume.grid.axes);
  EXPECT_EQ(theirs.volume.grid.origin, ours.volume.grid.origin);
  ASSERT_EQ(theirs.volume.segments.size(), 3u);
  EXPECT_EQ(theirs.volume.segments[2].name, "stone");
  EXPECT_EQ(theirs.volume.segments[2].color, ours.volume.segments[2].color);
  EXPECT_TRUE(theirs.warnings.empty());
}

TEST(SegNrrd, GivenAThreeDimensionalSegmentationWhenReadThenItHasOneLayerAndItsSegments) {
  const std::string dir = fresh_dir("3d");
  Masks m;
  LabelVolume v = layered(m);
  std::vector<std::uint16_t> one(v.grid.voxels());
  for (std::size_t n = 0; n < one.size(); ++n) one[n] = v.values[2 * n];
  v.values = one;
  v.layers = 1;
  v.segments.pop_back();
  NrrdWriteOptions o;
  o.space = NrrdSpace::ras;
  o.detached = true;
  write_nrrd(v, dir + "/flat.seg.nhdr", o);
  const NrrdImage img = read_nrrd(dir + "/flat.seg.nhdr");
  EXPECT_EQ(img.volume.layers, 1);
  EXPECT_EQ(img.volume.values, v.values);
  ASSERT_EQ(img.volume.segments.size(), 2u);
  EXPECT_EQ(img.volume.segments[1].name, "renal pelvis");
  EXPECT_EQ(img.volume.segments[1].extent, (std::array<std::int32_t, 6>{21, 30, 10, 25, 8, 15}));
}

// A small hand-made .seg.nrrd: 3-D, 3 × 4 × 2, values 0 … 2, two segments.
std::vector<std::string> small_seg() {
  auto lines = small_header();
  lines.insert(lines.end(), {"Segment0_ID:=Segment_1", "Segment0_Name:=kidney", "Segment0_LabelValue:=1",
                             "Segment0_Layer:=0", "Segment0_Extent:=0 2 0 3 0 1", "Segment1_ID:=Segment_2",
                             "Segment1_Name:=stone", "Segment1_LabelValue:=2", "Segment1_Layer:=0",
                             "Segment1_Color:=1 0.5 0", "Segment1_Extent:=0 2 0 3 0 1",
                             "Segmentation_MasterRepresentation:=Binary labelmap"});
  return lines;
}

std::vector<std::uint8_t> small_seg_data() {
  std::vector<std::uint8_t> d(24, 0);
  d[5] = 1;
  d[6] = 2;
  d[20] = 1;
  return d;
}

TEST(SegNrrd, GivenASmallHandWrittenSegmentationWhenReadThenKeysDefaultsAndColoursAreRead) {
  const std::string dir = fresh_dir("small");
  put_file(dir + "/s.seg.nrrd", joined(small_seg()), small_seg_data());
  const NrrdImage img = read_nrrd(dir + "/s.seg.nrrd");
  ASSERT_EQ(img.volume.segments.size(), 2u);
  EXPECT_EQ(img.volume.segments[1].color, (std::array<double, 3>{1, 0.5, 0}));
  EXPECT_EQ(img.volume.segments[0].color, (std::array<double, 3>{0.5, 0.5, 0.5}));  // none given
  EXPECT_EQ(img.volume.segments[0].extent, (std::array<std::int32_t, 6>{2, 2, 1, 2, 0, 1}));
  EXPECT_TRUE(img.warnings.empty());
  // the newer key name is read too
  put_file(dir + "/n.seg.nrrd",
           joined(replaced(small_seg(), "Segmentation_Master", "Segmentation_SourceRepresentation:=Binary labelmap")),
           small_seg_data());
  EXPECT_EQ(refusal(dir + "/n.seg.nrrd"), "");
}

struct SegCell {
  const char* what;
  const char* prefix;
  const char* line;
  const char* field;
};

TEST(SegNrrdRefusals, GivenOneFilePerSegmentRefusalWhenReadThenEachNamesItsKey) {
  const std::string dir = fresh_dir("refuse");
  const SegCell cells[] = {
      {"fractional", "Segmentation_Master", "Segmentation_MasterRepresentation:=Fractional labelmap",
       "Segmentation_MasterRepresentation"},
      {"closed surface", "Segmentation_Master", "Segmentation_SourceRepresentation:=Closed surface",
       "Segmentation_SourceRepresentation"},
      {"no representation", "Segmentation_Master", "", "Segmentation_SourceRepresentation"},
      {"layer out of range", "Segment1_Layer", "Segment1_Layer:=1", "Segment1_Layer"},
      {"negative layer", "Segment1_Layer", "Segment1_Layer:=-1", "Segment1_Layer"},
      {"duplicate (layer, value)", "Segment1_LabelValue", "Segment1_LabelValue:=1", "Segment1_LabelValue"},
      {"label value 0", "Segment1_LabelValue", "Segment1_LabelValue:=0", "Segment1_LabelValue"},
      {"label value text", "Segment1_LabelValue", "Segment1_LabelValue:=two", "Segment1_LabelValue"},
      {"duplicate ID", "Segment1_ID", "Segment1_ID:=Segment_1", "Segment1_ID"},
      {"missing ID", "Segment1_ID", "", "Segment1_ID"},
      {"missing name", "Segment1_Name", "", "Segment1_Name"},
      {"gap in numbering", "", "Segment3_Name:=extra", "Segment2_ID"},
      {"colour out of 0-1", "Segment1_Color", "Segment1_Color:=1 2 0", "Segment1_Color"},
      {"colour of two numbers", "Segment1_Color", "Segment1_Color:=1 0", "Segment1_Color"},
      {"one voxel (no image data)", "sizes:", "sizes: 1 1 1", "sizes"},
      {"legacy layer default out of range", "Segment1_Layer", "", "Segment1_Layer"},
  };
  int n = 0;
  for (const SegCell& c : cells) {
    SCOPED_TRACE(c.what);
    const std::string path = dir + "/c" + std::to_string(n++) + ".seg.nrrd";
    const bool one = std::string(c.line) == "sizes: 1 1 1";
    put_file(path, joined(mutated(small_seg(), c.prefix, c.line)), one ? std::vector<std::uint8_t>{0} : small_seg_data());
    EXPECT_TRUE(refused_naming(path, c.field));
  }
}

// The 4-D list axis: first, `none` direction, list kind; anywhere else refused naming kinds.
std::vector<std::string> four_d(const char* kinds, const char* dirs) {
  auto lines = replaced(replaced(replaced(small_seg(), "dimension:", "dimension: 4"), "sizes:", "sizes: 2 3 4 2"), "kinds:", kinds);
  return replaced(lines, "space directions:", dirs);
}

TEST(SegNrrdRefusals, GivenAListAxisThatIsNotFirstOrHasADirectionWhenReadThenKindsOrDirectionsIsNamed) {
  const std::string dir = fresh_dir("list");
  const std::vector<std::uint8_t> data(48, 0);
  put_file(dir + "/ok.seg.nrrd",
           joined(four_d("kinds: list domain domain domain", "space directions: none (0.5,0,0) (0,0.75,0) (0,0,2)")), data);
  const auto ok = read_nrrd(dir + "/ok.seg.nrrd");
  EXPECT_EQ(ok.volume.layers, 2);
  EXPECT_EQ(ok.volume.grid.dims, (pcnl::anatomy::Index3{3, 4, 2}));
  put_file(dir + "/second.seg.nrrd",
           joined(four_d("kinds: domain list domain domain", "space directions: (0.5,0,0) none (0,0.75,0) (0,0,2)")), data);
  EXPECT_TRUE(refused_naming(dir + "/second.seg.nrrd", "kinds"));
  put_file(dir + "/vec.seg.nrrd",
           joined(four_d("kinds: list domain domain domain", "space directions: (1,0,0) (0.5,0,0) (0,0.75,0) (0,0,2)")), data);
  EXPECT_TRUE(refused_naming(dir + "/vec.seg.nrrd", "space directions"));
  put_file(dir + "/nokinds.seg.nrrd",
           joined(four_d("", "space directions: none (0.5,0,0) (0,0.75,0) (0,0,2)")), data);
  EXPECT_TRUE(refused_naming(dir + "/nokinds.seg.nrrd", "kinds"));
}

TEST(SegNrrdWarnings, GivenAnEmptySegmentAStaleExtentAndAnUnownedValueWhenReadThenEachIsAWarningNotARefusal) {
  const std::string dir = fresh_dir("warn");
  auto lines = replaced(small_seg(), "Segment0_Extent", "Segment0_Extent:=2 2 1 1 0 0");  // misses voxel (2, 2, 1)
  lines.insert(lines.end(), {"Segment2_ID:=Segment_3", "Segment2_Name:=calyx", "Segment2_LabelValue:=5",
                             "Segment2_Layer:=0", "Segment2_Extent:=0 -1 0 -1 0 -1"});
  auto data = small_seg_data();
  data[11] = 9;  // a value no segment declares
  put_file(dir + "/w.seg.nrrd", joined(lines), data);
  const NrrdImage img = read_nrrd(dir + "/w.seg.nrrd");
  ASSERT_EQ(img.warnings.size(), 3u);
  const std::string all = img.warnings[0] + "\n" + img.warnings[1] + "\n" + img.warnings[2];
  EXPECT_NE(all.find("Segment0_Extent: \"2 2 1 1 0 0\" does not hold the segment's voxels (2 2 1 2 0 1)"), std::string::npos) << all;
  EXPECT_NE(all.find("Segment2_Name: segment \"calyx\" (layer 0 value 5) has no voxel"), std::string::npos) << all;
  EXPECT_NE(all.find("data: 1 non-zero samples belong to no segment"), std::string::npos) << all;
  EXPECT_EQ(img.volume.segments[2].extent, (std::array<std::int32_t, 6>{0, -1, 0, -1, 0, -1}));
}

}  // namespace
