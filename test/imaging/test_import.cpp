// The importer (tools/imaging/import.hpp, specs/imaging-anatomy.md §3–4): labelmaps written by
// the tools/imaging writers → fields that equal a direct EDT of the masks (int16 floor), ψ equal to
// min(φ_c − m_c) floored at every node, the ROI (and ROI ⊕ D_max equal to the whole volume inside
// it), a layered .seg.nrrd's masks exact and the same fields as the file merged into one layer,
// NIfTI and NRRD giving the same fields, the report's figures.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "src/anatomy/sdf_file.hpp"
#include "test/imaging/test_import_fixture.hpp"
#include "tools/imaging/mesh.hpp"
#include "tools/imaging/nifti.hpp"

namespace {

using namespace pcnl;
using namespace pcnl::imaging;
using namespace pcnl::imaging::testing;
using anatomy::FieldRole;

const StructureReport& structure(const ImportResult& r, const std::string& name) {
  for (const StructureReport& s : r.structures)
    if (s.name == name) return s;
  ADD_FAILURE() << "no structure " << name;
  return r.structures.front();
}

const anatomy::SdfField& field(const ImportResult& r, const std::string& name) {
  const int i = r.sdf.find(name);
  EXPECT_GE(i, 0) << name;
  return r.sdf.fields[static_cast<std::size_t>(std::max(i, 0))];
}

TEST(Import, GIVEN_a_mapped_labelmap_WHEN_imported_THEN_fields_follow_the_roles_and_the_report_counts_the_voxels) {
  const std::string dir = case_dir("imp");
  const anatomy::LabelTable t = write_case(dir, scene(), kSceneTable);
  const ImportResult r = import_anatomy(t);
  std::vector<std::string> names;
  for (const auto& f : r.sdf.fields) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"body", "kidney", "stone", "bone", "organ", "safety"}));
  EXPECT_EQ(field(r, "body").role, FieldRole::entry);
  EXPECT_EQ(field(r, "kidney").role, FieldRole::traversed);
  EXPECT_EQ(field(r, "kidney").rounding, anatomy::Rounding::nearest);
  EXPECT_EQ(field(r, "stone").role, FieldRole::target);
  EXPECT_EQ(field(r, "bone").role, FieldRole::obstacle);
  EXPECT_EQ(field(r, "safety").role, FieldRole::safety);
  EXPECT_DOUBLE_EQ(field(r, "safety").margin_mm, 5.0);  // the largest folded margin (bone)
  EXPECT_TRUE(r.whole);  // 84 480 nodes: small, the whole grid
  const StructureReport& stone = structure(r, "stone");
  EXPECT_EQ(stone.voxels, box_voxels(kStoneLo, kStoneHi));
  EXPECT_EQ(stone.components, 1);
  EXPECT_EQ(stone.lo, kStoneLo);
  EXPECT_EQ(stone.hi, (anatomy::Index3{21, 21, 21}));
  EXPECT_NEAR(stone.lo_mm.x(), -20 + 18, 1e-12);
  EXPECT_NEAR(stone.hi_mm.z(), -24 + 21, 1e-12);
  EXPECT_NEAR(stone.centroid_mm.y(), -22 + 19.5, 1e-12);
  EXPECT_EQ(structure(r, "kidney_right").voxels, box_voxels(kKidneyLo, kKidneyHi) - box_voxels(kStoneLo, kStoneHi));
  EXPECT_EQ(structure(r, "rib 12 right").field, "bone");
  ASSERT_EQ(r.files.size(), 1u);
  EXPECT_EQ(r.sdf.input_hash, anatomy::input_hash(t, r.file_hashes));
  EXPECT_NE(std::find(r.warnings.begin(), r.warnings.end(), "no bowel structure: a retrorenal colon cannot be excluded"),
            r.warnings.end());
}

TEST(Import, GIVEN_pieces_touching_at_a_corner_and_a_u_shape_WHEN_imported_THEN_26_connected_components_are_counted) {
  const std::string dir = case_dir("imp");
  LabelVolume v = scene();
  box(v, kStoneLo, kStoneHi, 2);         // the stone's hole closed: kidney again
  box(v, {11, 11, 11}, {13, 13, 13}, 3);  // A
  box(v, {13, 13, 13}, {14, 14, 14}, 3);  // B: touches A only at a corner
  box(v, {24, 24, 24}, {26, 26, 26}, 3);  // C: apart
  box(v, {15, 20, 12}, {16, 26, 13}, 3);  // a U: two legs along j …
  box(v, {19, 20, 12}, {20, 26, 13}, 3);
  box(v, {15, 26, 12}, {20, 27, 13}, 3);  // … joined at the far end (found after both legs)
  const ImportResult r = import_anatomy(write_case(dir, v, kSceneTable));
  EXPECT_EQ(structure(r, "stone").components, 3);  // A + B, C, the U
  EXPECT_EQ(structure(r, "stone").voxels, 8u + 1u + 8u + 6u + 6u + 5u);
  EXPECT_EQ(structure(r, "body").components, 1);
}

TEST(Import, GIVEN_the_scene_WHEN_imported_THEN_every_field_equals_a_direct_EDT_of_its_mask_and_psi_the_floor_of_the_min) {
  const std::string dir = case_dir("imp");
  const LabelVolume v = scene();
  const anatomy::LabelTable t = write_case(dir, v, kSceneTable);
  const ImportResult r = import_anatomy(t);
  const double clamp = t.imaging.clamp_mm;
  const std::pair<const char*, std::vector<std::uint16_t>> cases[] = {
      // the entry filled: the body box with the organs in it
      {"body", {1, 2, 3, 4, 5}}, {"kidney", {2}}, {"stone", {3}}, {"bone", {4}}, {"organ", {5}}};
  for (const auto& [name, values] : cases) {
    const std::vector<double> phi = direct_phi(v.grid, mask_of(v, values), clamp, r.roi);
    const anatomy::SdfField& f = field(r, name);
    const anatomy::SdfField want = anatomy::make_field(name, phi, anatomy::Encoding::int16, f.rounding);
    EXPECT_EQ(f.i16, want.i16) << name;
  }
  // ψ = min(φ_bone − 5, φ_organ − 3), floored to int16, node by node.
  const std::vector<double> bone = direct_phi(v.grid, mask_of(v, {4}), clamp, r.roi);
  const std::vector<double> organ = direct_phi(v.grid, mask_of(v, {5}), clamp, r.roi);
  const anatomy::SdfField& psi = field(r, "safety");
  ASSERT_EQ(psi.i16.size(), bone.size());
  for (std::size_t k = 0; k < bone.size(); ++k) {
    const double m = std::min(bone[k] - 5.0, organ[k] - 3.0);
    ASSERT_EQ(psi.i16[k], static_cast<std::int16_t>(std::max(-32768.0, std::floor(m / anatomy::kInt16Lsb)))) << k;
    ASSERT_LE(psi.value(k), m);
  }
}

TEST(Import, GIVEN_a_structure_with_its_own_margin_WHEN_imported_THEN_it_gets_its_own_obstacle_field_folded_with_that_margin) {
  const std::string dir = case_dir("imp");
  const LabelVolume v = scene();
  std::string table = kSceneTable;
  table.replace(table.find("class = \"bone\""), 14, "class = \"bone\"\nmargin_mm = 8");
  const ImportResult r = import_anatomy(write_case(dir, v, table));
  ASSERT_GE(r.sdf.find("rib 12 right"), 0);
  EXPECT_LT(r.sdf.find("bone"), 0);  // its only member has its own field
  const std::vector<double> rib = direct_phi(v.grid, mask_of(v, {4}), 40, r.roi);
  const std::vector<double> organ = direct_phi(v.grid, mask_of(v, {5}), 40, r.roi);
  const anatomy::SdfField& psi = field(r, "safety");
  for (std::size_t k = 0; k < rib.size(); ++k)
    ASSERT_EQ(psi.i16[k], static_cast<std::int16_t>(std::floor(std::min(rib[k] - 8.0, organ[k] - 3.0) / anatomy::kInt16Lsb)));
  EXPECT_DOUBLE_EQ(psi.margin_mm, 8.0);
}

// A grid above kWholeGridNodes: 132 × 128 × 128 at 1 mm; a stone at the centre, the body all round.
struct Big {
  LabelVolume v = blank({132, 128, 128});
  Big() {
    box(v, {4, 4, 4}, {128, 124, 124}, 1);
    box(v, {60, 60, 60}, {66, 64, 70}, 3);
    box(v, {20, 100, 20}, {110, 104, 110}, 4);
  }
};

const char* const kBigTable = R"([imaging]
labelmaps = ["big.nrrd"]
roi_margin_mm = 10
clamp_mm = 12
[[structure]]
name = "body"
label = 1
class = "body"
[[structure]]
name = "stone"
label = 3
class = "stone"
[[structure]]
name = "rib"
label = 4
class = "bone"
)";

TEST(ImportRoi, GIVEN_a_large_grid_and_an_entry_patch_WHEN_imported_THEN_the_roi_is_the_targets_and_patch_box_grown_by_the_margin) {
  const std::string dir = case_dir("roi");
  Big b;
  std::string table = kBigTable;
  table += "[entry_patch]\ncenter_mm = [0, 100, 0]\nradius_mm = 5\n";  // LPS; index = p + (20, 22, 24)
  const ImportResult r = import_anatomy(write_case(dir, b.v, table, "big.nrrd"));
  EXPECT_FALSE(r.whole);
  // Stone voxels 60…65, 60…63, 60…69; patch index box (15…25, 117…127, 19…29); ⊕ 10 voxels, cut at the grid.
  EXPECT_EQ(r.roi.lo, (anatomy::Index3{5, 50, 9}));
  EXPECT_EQ(r.roi.size, (anatomy::Index3{71 - 5 + 5, 128 - 50, 79 - 9 + 1}));
  EXPECT_EQ(r.sdf.grid.dims, r.roi.size);
  EXPECT_TRUE(r.sdf.grid.origin.isApprox(b.v.grid.to_lps(Vec3(5, 50, 9))));
}

TEST(ImportRoi, GIVEN_no_entry_patch_WHEN_imported_THEN_the_roi_reaches_the_skin_nearest_the_target_and_equals_the_whole_import_inside) {
  const std::string dir = case_dir("roi");
  Big b;
  const anatomy::LabelTable t = write_case(dir, b.v, kBigTable, "big.nrrd");
  const ImportResult r = import_anatomy(t);
  ImportOptions whole;
  whole.whole = true;
  const ImportResult w = import_anatomy(t, whole);
  EXPECT_FALSE(r.whole);
  EXPECT_TRUE(w.whole);
  // The target's centre (62.5, 61.5, 64.5) is nearest the body's surface at j = 4 (the y face).
  EXPECT_EQ(r.roi.lo[1], 0);
  EXPECT_EQ(r.roi.lo[0], 50);
  EXPECT_EQ(r.roi.size[0], 65 + 10 - 50 + 1);
  ASSERT_EQ(r.sdf.fields.size(), w.sdf.fields.size());
  for (std::size_t f = 0; f < r.sdf.fields.size(); ++f) {
    const anatomy::Grid3& g = w.sdf.grid;
    for (int k = 0; k < r.roi.size[2]; ++k)
      for (int j = 0; j < r.roi.size[1]; ++j)
        for (int i = 0; i < r.roi.size[0]; ++i) {
          const auto a = r.sdf.fields[f].i16[r.sdf.grid.linear(i, j, k)];
          const auto c = w.sdf.fields[f].i16[g.linear(r.roi.lo[0] + i, r.roi.lo[1] + j, r.roi.lo[2] + k)];
          ASSERT_EQ(a, c) << r.sdf.fields[f].name << " at " << i << "," << j << "," << k;
        }
  }
}

// ------------------------------------------------------------------- layers, merged, NIfTI

const char* const kSegTable = R"([imaging]
labelmaps = ["seg.seg.nrrd"]
[[structure]]
name = "body"
segment = "body"
class = "body"
[[structure]]
name = "kidney"
segment = "kidney"
class = "kidney"
[[structure]]
name = "stone"
segment_id = "Segment_stone"
class = "stone"
[[structure]]
name = "rib"
segment = "rib"
class = "bone"
)";

TEST(ImportLayers, GIVEN_a_two_layer_seg_nrrd_with_overlaps_WHEN_imported_THEN_both_masks_are_exact) {
  const std::string dir = case_dir("lay");
  LabelVolume v = blank(kDims, Vec3(1, 1, 1), Vec3(-20, -22, -24), 2);
  box(v, kBodyLo, kBodyHi, 1, 0);
  box(v, kKidneyLo, kKidneyHi, 2, 0);  // a whole kidney in layer 0 …
  box(v, kRibLo, kRibHi, 3, 0);
  box(v, kStoneLo, kStoneHi, 1, 1);    // … and the stone inside it in layer 1
  v.segments = {seg("body", 1, 0), seg("kidney", 2, 0), seg("rib", 3, 0), seg("stone", 1, 1)};
  const ImportResult r = import_anatomy(write_case(dir, v, kSegTable, "seg.seg.nrrd"));
  EXPECT_EQ(structure(r, "kidney").voxels, box_voxels(kKidneyLo, kKidneyHi));
  EXPECT_EQ(structure(r, "stone").voxels, box_voxels(kStoneLo, kStoneHi));
  const std::vector<double> kidney = direct_phi(v.grid, mask_of(v, {2}, 0), 40, r.roi);
  const std::vector<double> stone = direct_phi(v.grid, mask_of(v, {1}, 1), 40, r.roi);
  EXPECT_EQ(field(r, "kidney").i16, anatomy::make_field("k", kidney, anatomy::Encoding::int16, anatomy::Rounding::nearest).i16);
  EXPECT_EQ(field(r, "stone").i16, anatomy::make_field("s", stone, anatomy::Encoding::int16).i16);
}

TEST(ImportLayers, GIVEN_disjoint_segments_in_two_layers_WHEN_merged_into_one_layer_THEN_the_fields_are_the_same) {
  LabelVolume two = blank(kDims, Vec3(1, 1, 1), Vec3(-20, -22, -24), 2);
  box(two, kBodyLo, kBodyHi, 1, 0);
  box(two, kKidneyLo, kKidneyHi, 2, 0);
  box(two, kStoneLo, kStoneHi, 0, 0);  // the stone's hole
  box(two, kRibLo, kRibHi, 3, 0);
  box(two, kStoneLo, kStoneHi, 1, 1);
  two.segments = {seg("body", 1, 0), seg("kidney", 2, 0), seg("rib", 3, 0), seg("stone", 1, 1)};
  LabelVolume one = blank(kDims);
  box(one, kBodyLo, kBodyHi, 1);
  box(one, kKidneyLo, kKidneyHi, 2);
  box(one, kRibLo, kRibHi, 3);
  box(one, kStoneLo, kStoneHi, 4);
  one.segments = {seg("body", 1, 0), seg("kidney", 2, 0), seg("rib", 3, 0), seg("stone", 4, 0)};
  const ImportResult a = import_anatomy(write_case(case_dir("two"), two, kSegTable, "seg.seg.nrrd"));
  const ImportResult b = import_anatomy(write_case(case_dir("one"), one, kSegTable, "seg.seg.nrrd"));
  ASSERT_EQ(a.sdf.fields.size(), b.sdf.fields.size());
  for (std::size_t f = 0; f < a.sdf.fields.size(); ++f) {
    EXPECT_EQ(a.sdf.fields[f].name, b.sdf.fields[f].name);
    EXPECT_EQ(a.sdf.fields[f].i16, b.sdf.fields[f].i16) << a.sdf.fields[f].name;
  }
  EXPECT_NE(a.sdf.input_hash, b.sdf.input_hash);  // other file bytes
}

TEST(ImportNifti, GIVEN_the_scene_as_nifti_WHEN_imported_THEN_the_fields_equal_the_nrrd_ones) {
  const std::string dir = case_dir("nii");
  const LabelVolume v = scene();
  write_nifti(v, dir + "/scene.nii.gz");
  std::string table = kSceneTable;
  table.replace(table.find("scene.nrrd"), 10, "scene.nii.gz");
  put_text(dir + "/t.toml", table);
  const ImportResult n = import_anatomy(anatomy::load_label_table(dir + "/t.toml"));
  const ImportResult r = import_anatomy(write_case(case_dir("nrrd"), v, kSceneTable));
  ASSERT_EQ(n.sdf.fields.size(), r.sdf.fields.size());
  for (std::size_t f = 0; f < n.sdf.fields.size(); ++f) EXPECT_EQ(n.sdf.fields[f].i16, r.sdf.fields[f].i16) << n.sdf.fields[f].name;
  EXPECT_LT((n.grid.origin - r.grid.origin).norm(), 1e-4);
}

TEST(ImportMasks, GIVEN_an_stl_mask_and_a_nifti_mask_WHEN_imported_THEN_each_is_its_structure_and_pinned_like_a_labelmap) {
  const std::string dir = case_dir("mask");
  const LabelVolume v = scene();
  // A closed box surface with faces half-way between nodes 4|5 and 8|9: nodes 5…8 inside.
  Mesh m;
  for (int c = 0; c < 8; ++c) m.vertices.push_back(v.grid.to_lps(Vec3(c & 1 ? 8.5 : 4.5, c & 2 ? 8.5 : 4.5, c & 4 ? 8.5 : 4.5)));
  m.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  save_mesh_file(write_stl_ascii(m), dir + "/colon.stl");
  LabelVolume small_bowel = blank(kDims);
  box(small_bowel, {30, 5, 5}, {33, 8, 8}, 255);
  write_nifti(small_bowel, dir + "/bowel.nii.gz");
  std::string table = kSceneTable;
  table += "[[structure]]\nname = \"colon\"\nfile = \"colon.stl\"\nclass = \"bowel\"\n"
           "[[structure]]\nname = \"small bowel\"\nfile = \"bowel.nii.gz\"\nclass = \"bowel\"\n";
  const ImportResult r = import_anatomy(write_case(dir, v, table));
  EXPECT_EQ(structure(r, "colon").voxels, 64u);
  EXPECT_EQ(structure(r, "colon").lo, (anatomy::Index3{5, 5, 5}));
  EXPECT_EQ(structure(r, "small bowel").voxels, 27u);
  EXPECT_EQ(structure(r, "colon").field, "bowel");
  EXPECT_EQ(r.files.size(), 3u);
  // The mesh's hash is pinned like any file's.
  std::string pinned = table;
  pinned.replace(pinned.find("[[structure]]"), 0, "[imaging.fnv1a]\n\"colon.stl\" = \"00000000000000ff\"\n");
  const std::string e = error_of(write_case(dir, v, pinned));
  EXPECT_EQ(e.rfind(dir + "/colon.stl: fnv1a: expected 00000000000000ff", 0), 0u) << e;
  // Without SPACE= and without mesh_space: refused by the mesh reader.
  MeshWriteOptions bare;
  bare.declare_space = false;
  save_mesh_file(write_stl_ascii(m, bare), dir + "/colon.stl");
  const std::string s = error_of(write_case(dir, v, table));
  EXPECT_TRUE(s.find("colon.stl") != std::string::npos && s.find("mesh_space") != std::string::npos) << s;
}

TEST(ImportFile, GIVEN_an_import_WHEN_written_THEN_the_file_loads_back_with_the_same_fields_and_hash) {
  const std::string dir = case_dir("file");
  const ImportResult r = import_to_file(write_case(dir, scene(), kSceneTable), dir + "/o.sdf");
  const anatomy::Sdf s = anatomy::load_sdf(dir + "/o.sdf");
  EXPECT_EQ(s.input_hash, r.sdf.input_hash);
  ASSERT_EQ(s.fields.size(), r.sdf.fields.size());
  for (std::size_t f = 0; f < s.fields.size(); ++f) EXPECT_EQ(s.fields[f].i16, r.sdf.fields[f].i16);
  EXPECT_EQ(r.file_bytes, std::filesystem::file_size(dir + "/o.sdf"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.sdf.tmp"));
}

TEST(ImportProgress, GIVEN_a_progress_callback_WHEN_importing_THEN_fractions_rise_to_one_through_the_stages) {
  const std::string dir = case_dir("prog");
  std::vector<std::pair<std::string, double>> seen;
  ImportOptions o;
  o.progress = [&](const std::string& s, double f) { seen.emplace_back(s, f); };
  import_to_file(write_case(dir, scene(), kSceneTable), dir + "/o.sdf", o);
  ASSERT_GE(seen.size(), 5u);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i].second, seen[i - 1].second);
  EXPECT_EQ(seen.back(), (std::pair<std::string, double>{"done", 1.0}));
  EXPECT_EQ(seen.front().first.rfind("read ", 0), 0u);
}

}  // namespace
