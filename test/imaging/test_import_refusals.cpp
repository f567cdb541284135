// The importer's refusals (tools/imaging/import.hpp): each names the file and the field, says
// what was expected and what was found, and writes nothing — an unmapped label (with its voxel
// count and an LPS position), a pinned hash that differs, two grids that differ, an empty target
// segment, an obstacle overlapping a target, a coarse grid; and what is only a warning.
#include <gtest/gtest.h>

#include <filesystem>

#include "test/imaging/test_import_fixture.hpp"

namespace {

using namespace pcnl;
using namespace pcnl::imaging;
using namespace pcnl::imaging::testing;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(ImportRefusal, GIVEN_an_unmapped_label_WHEN_imported_THEN_its_value_count_and_a_voxel_position_are_listed) {
  const std::string dir = case_dir("ref");
  LabelVolume v = scene();
  box(v, {30, 3, 3}, {31, 4, 8}, 7);  // 5 voxels of 7, the first at index (30, 3, 3)
  const anatomy::LabelTable t = write_case(dir, v, kSceneTable);
  const std::string e = error_of(t);
  EXPECT_EQ(e.rfind(dir + "/scene.nrrd: labels: ", 0), 0u) << e;
  EXPECT_TRUE(has(e, "found 1 unmapped")) << e;
  EXPECT_TRUE(has(e, "value 7: 5 voxels, e.g. at LPS (10.00, -19.00, -21.00) mm")) << e;
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.sdf"));
  // Listed in ignore: accepted.
  std::string table = kSceneTable;
  table.replace(table.find("labelmaps"), 9, "ignore = [7]\nlabelmaps");
  EXPECT_EQ(error_of(write_case(dir, v, table)), "(no error)");
}

TEST(ImportRefusal, GIVEN_a_pinned_hash_that_differs_WHEN_imported_THEN_file_expected_and_found_are_named) {
  const std::string dir = case_dir("ref");
  std::string table = kSceneTable;
  table.replace(table.find("[[structure]]"), 0, "[imaging.fnv1a]\n\"scene.nrrd\" = \"0000000000000001\"\n");
  const anatomy::LabelTable t = write_case(dir, scene(), table);
  const std::string e = error_of(t);
  EXPECT_EQ(e.rfind(dir + "/scene.nrrd: fnv1a: expected 0000000000000001", 0), 0u) << e;
  const std::string actual = anatomy::hex16(read_nrrd(dir + "/scene.nrrd").volume.fnv1a);
  EXPECT_TRUE(has(e, "found " + actual)) << e;
  // The right pin loads.
  table.replace(table.find("0000000000000001"), 16, actual);
  EXPECT_EQ(error_of(write_case(dir, scene(), table)), "(no error)");
}

TEST(ImportRefusal, GIVEN_two_labelmaps_on_different_grids_WHEN_imported_THEN_it_says_resample_onto_a_common_reference) {
  const std::string dir = case_dir("ref");
  LabelVolume colon = blank(kDims, Vec3(1, 1, 1), Vec3(-20, -22, -24 + 1e-3));  // 1 µm off
  box(colon, {3, 3, 3}, {6, 6, 6}, 9);
  write_nrrd(colon, dir + "/colon.nrrd", raw());
  std::string table = kSceneTable;
  table.replace(table.find("[\"scene.nrrd\"]"), 14, "[\"scene.nrrd\", \"colon.nrrd\"]");
  std::string t2 = table;
  for (auto at = t2.find("class = "); at != std::string::npos; at = t2.find("class = ", at + 30))
    t2.replace(at, 0, "labelmap = \"scene.nrrd\"\n");
  t2 += "[[structure]]\nname = \"colon\"\nlabelmap = \"colon.nrrd\"\nlabel = 9\nclass = \"bowel\"\n";
  std::string e = error_of(write_case(dir, scene(), t2));
  EXPECT_EQ(e.rfind(dir + "/colon.nrrd: grid: expected the origin of " + dir + "/scene.nrrd", 0), 0u) << e;
  EXPECT_TRUE(has(e, "resample onto a common reference in Slicer")) << e;
  // Within 1e-4 mm: one grid.
  colon.grid.origin.z() = -24 + 5e-5;
  write_nrrd(colon, dir + "/colon.nrrd", raw());
  EXPECT_EQ(error_of(write_case(dir, scene(), t2)), "(no error)");
  // Other dimensions.
  LabelVolume small = blank({40, 44, 47});
  box(small, {3, 3, 3}, {6, 6, 6}, 9);
  write_nrrd(small, dir + "/colon.nrrd", raw());
  e = error_of(write_case(dir, scene(), t2));
  EXPECT_TRUE(has(e, "colon.nrrd: grid: expected the dimensions of")) << e;
  EXPECT_TRUE(has(e, "found 40 x 44 x 47")) << e;
}

const char* const kSegTable = R"([imaging]
labelmaps = ["seg.seg.nrrd"]
[[structure]]
name = "body"
segment = "body"
class = "body"
[[structure]]
name = "stone"
segment = "stone"
class = "stone"
[[structure]]
name = "rib"
segment = "rib"
class = "bone"
)";

TEST(ImportRefusal, GIVEN_an_empty_target_segment_WHEN_imported_THEN_it_is_refused_and_an_empty_obstacle_only_warns) {
  const std::string dir = case_dir("ref");
  LabelVolume v = blank(kDims);
  box(v, kBodyLo, kBodyHi, 1);
  box(v, kRibLo, kRibHi, 3);
  v.segments = {seg("body", 1, 0), seg("stone", 2, 0), seg("rib", 3, 0)};  // no voxel of 2
  const std::string e = error_of(write_case(dir, v, kSegTable, "seg.seg.nrrd"));
  EXPECT_EQ(e.rfind(dir + "/t.toml:7: structure[2] (\"stone\"): expected voxels for a target structure, found none", 0), 0u) << e;
  // The rib empty instead: a warning, no field.
  box(v, kRibLo, kRibHi, 1);
  box(v, kStoneLo, kStoneHi, 2);
  const ImportResult r = import_anatomy(write_case(dir, v, kSegTable, "seg.seg.nrrd"));
  EXPECT_LT(r.sdf.find("bone"), 0);
  bool warned = false;
  for (const std::string& w : r.warnings) warned = warned || (has(w, "structure[3] (\"rib\")") && has(w, "is empty"));
  EXPECT_TRUE(warned);
}

TEST(ImportRefusal, GIVEN_a_segment_name_not_in_the_file_WHEN_imported_THEN_the_table_key_and_the_file_segments_are_named) {
  const std::string dir = case_dir("ref");
  LabelVolume v = blank(kDims);
  box(v, kBodyLo, kBodyHi, 1);
  v.segments = {seg("body", 1, 0), seg("Stone", 2, 0), seg("rib", 3, 0)};
  const std::string e = error_of(write_case(dir, v, kSegTable, "seg.seg.nrrd"));
  EXPECT_EQ(e.rfind(dir + "/t.toml:7: structure[2].segment (\"stone\"): expected a segment named \"stone\"", 0), 0u) << e;
  EXPECT_TRUE(has(e, "\"Stone\"")) << e;
}

TEST(ImportRefusal, GIVEN_an_obstacle_overlapping_a_target_in_another_layer_WHEN_imported_THEN_the_voxel_count_is_given) {
  const std::string dir = case_dir("ref");
  LabelVolume v = blank(kDims, Vec3(1, 1, 1), Vec3(-20, -22, -24), 2);
  box(v, kBodyLo, kBodyHi, 1, 0);
  box(v, {10, 10, 10}, {20, 20, 20}, 3, 0);  // rib
  box(v, {18, 18, 18}, {22, 22, 22}, 2, 1);  // stone: 2 × 2 × 2 voxels inside the rib
  v.segments = {seg("body", 1, 0), seg("stone", 2, 1), seg("rib", 3, 0)};
  const std::string e = error_of(write_case(dir, v, kSegTable, "seg.seg.nrrd"));
  EXPECT_EQ(e.rfind(dir + "/t.toml:11: structure[3].role (\"rib\"): expected an obstacle disjoint from the target \"stone\"", 0), 0u)
      << e;
  EXPECT_TRUE(has(e, "found 8 voxels in both")) << e;
}

TEST(ImportRefusal, GIVEN_a_coarse_grid_WHEN_imported_THEN_it_is_refused_unless_allowed_and_warned_between_2_and_4_mm) {
  const std::string dir = case_dir("ref");
  const LabelVolume coarse = scene(Vec3(3, 3, 3));  // ‖h‖ = 5.2 mm
  std::string e = error_of(write_case(dir, coarse, kSceneTable));
  EXPECT_EQ(e.rfind(dir + "/scene.nrrd: grid: expected a voxel diagonal", 0), 0u) << e;
  EXPECT_TRUE(has(e, "found 5.20 mm") && has(e, "allow_coarse_grid = true")) << e;
  std::string table = kSceneTable;
  table.replace(table.find("labelmaps"), 9, "allow_coarse_grid = true\nlabelmaps");
  const ImportResult r = import_anatomy(write_case(dir, coarse, table));
  EXPECT_TRUE(has(r.warnings.front(), "5.20 mm > 2 mm")) << r.warnings.front();
  const ImportResult m = import_anatomy(write_case(dir, scene(Vec3(1.5, 1.5, 1.5)), kSceneTable));  // 2.6 mm: a warning
  EXPECT_TRUE(has(m.warnings.front(), "2.60 mm > 2 mm")) << m.warnings.front();
}

TEST(ImportPlausibility, GIVEN_a_left_right_flipped_volume_WHEN_imported_THEN_right_organs_and_the_liver_are_flagged) {
  const std::string dir = case_dir("pl");
  LabelVolume v = scene();
  box(v, {20, 26, 10}, {24, 30, 40}, 6);  // a spine at x ≈ 2 mm, behind the aorta
  box(v, {20, 12, 10}, {22, 14, 40}, 8);  // aorta at y ≈ -9 mm
  std::string table = kSceneTable;
  table += "[[structure]]\nname = \"vertebrae_L1\"\nlabel = 6\nclass = \"bone\"\n"
           "[[structure]]\nname = \"aorta\"\nlabel = 8\nclass = \"vessel\"\n";
  ImportResult r = import_anatomy(write_case(dir, v, table));
  for (const std::string& w : r.warnings) EXPECT_FALSE(has(w, "flipped")) << w;  // kidney_right and liver right of the spine
  // Mirror x (what a flipped header does): the right kidney and the liver end up on the left.
  LabelVolume m = v;
  for (int k = 0; k < kDims[2]; ++k)
    for (int j = 0; j < kDims[1]; ++j)
      for (int i = 0; i < kDims[0]; ++i) m.values[v.grid.linear(i, j, k)] = v.values[v.grid.linear(kDims[0] - 1 - i, j, k)];
  r = import_anatomy(write_case(dir, m, table));
  int flipped = 0;
  for (const std::string& w : r.warnings) flipped += has(w, "flipped left-right");
  EXPECT_GE(flipped, 3) << "kidney_right, rib 12 right, liver";
}

}  // namespace
