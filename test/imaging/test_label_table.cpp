// The label table (src/anatomy/label_table.hpp, specs/imaging-anatomy.md §3): defaults, every
// refusal naming file:line:col and the key, paths resolved against the table's folder, the
// canonical text (stable under key order, whitespace and comments; changed by any value that
// decides a field), the input hash, scenario files read for their imaged structures.
#include <gtest/gtest.h>

#include <cctype>
#include <string>
#include <vector>

#include "src/anatomy/label_table.hpp"
#include "src/config/config_error.hpp"

namespace {

using namespace pcnl::anatomy;
using pcnl::config::ConfigError;

// Line numbers below count from this text's first line.
const char* const kTable = R"([imaging]
labelmaps = ["ct/seg.seg.nrrd", "ts/total.nii.gz"]
sdf_file = "ct/seg.sdf"
ignore = [17, 18]
[imaging.fnv1a]
"ct/seg.seg.nrrd" = "9f0c2a1be83d4471"
"masks/colon.nii.gz" = "5b1e07d2c4a99f13"
[[structure]]
name = "right kidney"
segment = "kidney_right"
labelmap = "ct/seg.seg.nrrd"
class = "kidney"
[[structure]]
name = "rib 11 right"
labelmap = "ts/total.nii.gz"
label = 114
class = "bone"
margin_mm = 6
[[structure]]
name = "colon"
file = "masks/colon.nii.gz"
class = "bowel"
[[structure]]
name = "lower posterior calyx"
segment_id = "Segment_7"
labelmap = "ct/seg.seg.nrrd"
class = "collecting_system"
role = "target"
)";

LabelTable parse(const std::string& text, const std::string& name = "case/t.toml") { return parse_label_table(text, name); }

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(LabelTable, GIVEN_the_spec_example_WHEN_parsed_THEN_classes_roles_margins_selectors_and_paths_are_read) {
  const LabelTable t = parse(kTable);
  ASSERT_EQ(t.structures.size(), 4u);
  EXPECT_EQ(t.imaging.labelmaps, (std::vector<std::string>{"case/ct/seg.seg.nrrd", "case/ts/total.nii.gz"}));
  EXPECT_EQ(t.imaging.sdf_file, "case/ct/seg.sdf");
  EXPECT_EQ(t.imaging.ignore, (std::vector<int>{17, 18}));
  ASSERT_EQ(t.imaging.fnv1a.size(), 2u);
  EXPECT_EQ(t.imaging.fnv1a[0].key, "ct/seg.seg.nrrd");
  EXPECT_EQ(t.imaging.fnv1a[0].path, "case/ct/seg.seg.nrrd");
  EXPECT_EQ(t.imaging.fnv1a[0].hash, 0x9f0c2a1be83d4471ull);

  const ImagedStructure& kidney = t.structures[0];
  EXPECT_EQ(kidney.tissue, TissueClass::kidney);
  EXPECT_EQ(kidney.role, Role::traversed);
  EXPECT_EQ(kidney.sel.kind, LabelSelector::Kind::segment);
  EXPECT_EQ(kidney.sel.segment, "kidney_right");
  EXPECT_EQ(kidney.sel.labelmap, "case/ct/seg.seg.nrrd");
  EXPECT_EQ(kidney.line, 8);
  EXPECT_EQ(kidney.key, "structure[1]");

  const ImagedStructure& rib = t.structures[1];
  EXPECT_EQ(rib.role, Role::obstacle);
  EXPECT_EQ(rib.sel.label, 114);
  EXPECT_EQ(rib.sel.layer, -1);
  EXPECT_DOUBLE_EQ(rib.margin_mm, 6.0);
  EXPECT_TRUE(rib.margin_given);

  const ImagedStructure& colon = t.structures[2];
  EXPECT_EQ(colon.sel.kind, LabelSelector::Kind::file);
  EXPECT_EQ(colon.sel.file, "case/masks/colon.nii.gz");
  EXPECT_FALSE(colon.margin_given);
  EXPECT_DOUBLE_EQ(colon.margin_mm, 3.0);  // bowel = organ's default

  const ImagedStructure& calyx = t.structures[3];
  EXPECT_EQ(calyx.role, Role::target);  // a collecting_system target: allowed
  EXPECT_EQ(calyx.sel.kind, LabelSelector::Kind::segment_id);
  EXPECT_DOUBLE_EQ(calyx.margin_mm, 2.0);

  EXPECT_EQ(input_files(t), (std::vector<std::string>{"case/ct/seg.seg.nrrd", "case/ts/total.nii.gz", "case/masks/colon.nii.gz"}));
}

TEST(LabelTable, GIVEN_a_minimal_table_WHEN_parsed_THEN_every_default_holds) {
  const LabelTable t = parse("[imaging]\nlabelmaps = [\"a.nrrd\"]\n[[structure]]\nname = \"s\"\nlabel = 3\nclass = \"stone\"\n");
  EXPECT_EQ(t.imaging.nifti_xform, "auto");
  EXPECT_DOUBLE_EQ(t.imaging.roi_margin_mm, 20.0);
  EXPECT_DOUBLE_EQ(t.imaging.clamp_mm, 40.0);
  EXPECT_FALSE(t.imaging.allow_coarse_grid);
  EXPECT_TRUE(t.imaging.sdf_file.empty());
  for (int c = 0; c < kTissueClasses; ++c) EXPECT_DOUBLE_EQ(t.margins_mm[static_cast<std::size_t>(c)], kDefaultMarginsMm[static_cast<std::size_t>(c)]);
  ASSERT_EQ(t.structures.size(), 1u);
  EXPECT_EQ(t.structures[0].role, Role::target);
  EXPECT_EQ(t.structures[0].sel.labelmap, "");  // the only one
  EXPECT_DOUBLE_EQ(t.structures[0].margin_mm, 0.0);
  EXPECT_FALSE(t.entry_patch.given);
}

TEST(LabelTable, GIVEN_margins_mm_WHEN_parsed_THEN_structures_default_to_their_class_and_bowel_to_organ) {
  const LabelTable t = parse("[margins_mm]\nbone = 7\norgan = 4.5\n[imaging]\nlabelmaps = [\"a.nrrd\"]\n"
                             "[[structure]]\nname = \"r\"\nlabel = 3\nclass = \"bone\"\n"
                             "[[structure]]\nname = \"c\"\nlabel = 4\nclass = \"bowel\"\n"
                             "[[structure]]\nname = \"v\"\nlabel = 5\nclass = \"vessel\"\n");
  EXPECT_DOUBLE_EQ(t.structures[0].margin_mm, 7.0);
  EXPECT_DOUBLE_EQ(t.structures[1].margin_mm, 4.5);
  EXPECT_DOUBLE_EQ(t.structures[2].margin_mm, 3.0);
}

struct Refusal {
  const char* what;
  const char* from;  ///< text of kTable replaced …
  const char* to;    ///< … by this
  const char* where; ///< "case/t.toml:LINE:COL: KEY: " the message starts with
  const char* says;  ///< and a phrase it holds
};

const Refusal kRefusals[] = {
    {"duplicate name", "name = \"colon\"", "name = \"rib 11 right\"", "case/t.toml:20:8: structure[3].name: ", "unique"},
    {"class misspelt", "class = \"bowel\"", "class = \"bowl\"", "case/t.toml:22:9: structure[3].class: ", "\"collecting_system\""},
    {"role misspelt", "role = \"target\"", "role = \"tagret\"", "case/t.toml:28:8: structure[4].role: ", "\"traversed\""},
    {"two selectors", "label = 114", "label = 114\nsegment = \"rib\"", "case/t.toml:17:11: structure[2].segment: ",
     "exactly one of"},
    {"no selector in a label table", "file = \"masks/colon.nii.gz\"\n", "", "case/t.toml:19:1: structure[3]: ", "found none"},
    {"label too large", "label = 114", "label = 65536", "case/t.toml:16:9: structure[2].label: ", "[0, 65535]"},
    {"label negative", "label = 114", "label = -1", "case/t.toml:16:9: structure[2].label: ", "[0, 65535]"},
    {"layer with a segment", "segment = \"kidney_right\"", "segment = \"kidney_right\"\nlayer = 1",
     "case/t.toml:11:9: structure[1].layer: ", "only with label"},
    {"layer out of range", "label = 114", "label = 114\nlayer = 256", "case/t.toml:17:9: structure[2].layer: ", "[0, 255]"},
    {"labelmap missing with several", "labelmap = \"ts/total.nii.gz\"\n", "", "case/t.toml:15:9: structure[2].label: ",
     "labelmap = "},
    {"labelmap not listed", "labelmap = \"ts/total.nii.gz\"", "labelmap = \"ts/other.nii.gz\"",
     "case/t.toml:15:12: structure[2].labelmap: ", "one of [imaging] labelmaps"},
    {"labelmap with a file", "file = \"masks/colon.nii.gz\"", "file = \"masks/colon.nii.gz\"\nlabelmap = \"ts/total.nii.gz\"",
     "case/t.toml:22:12: structure[3].labelmap: ", "own labelmap"},
    {"mesh_space on a labelmap mask", "file = \"masks/colon.nii.gz\"", "file = \"masks/colon.nii.gz\"\nmesh_space = \"LPS\"",
     "case/t.toml:22:14: structure[3].mesh_space: ", "only STL/OBJ"},
    {"mesh_space misspelt", "file = \"masks/colon.nii.gz\"", "file = \"masks/colon.stl\"\nmesh_space = \"lps\"",
     "case/t.toml:22:14: structure[3].mesh_space: ", "\"LPS\" or \"RAS\""},
    {"margin out of range", "margin_mm = 6", "margin_mm = 51", "case/t.toml:18:13: structure[2].margin_mm: ", "[0, 50] mm"},
    {"name too long", "name = \"colon\"", "name = \"colon colon colon colon colon colon\"", "case/t.toml:20:8: structure[3].name: ",
     "31 bytes"},
    {"unknown structure key", "class = \"bowel\"", "class = \"bowel\"\ncolour = 1", "case/t.toml:23:1: structure[3].colour: ",
     "unknown key"},
    {"shape and a selector", "class = \"bowel\"", "class = \"bowel\"\nshape = \"sphere\"", "case/t.toml:23:9: structure[3].shape: ",
     "found both"},
    {"ignore not unique", "ignore = [17, 18]", "ignore = [17, 18, 17]", "case/t.toml:4:19: imaging.ignore[3]: ", "17 twice"},
    {"ignore out of range", "ignore = [17, 18]", "ignore = [17, 70000]", "case/t.toml:4:15: imaging.ignore[2]: ", "[0, 65535]"},
    {"ignored and mapped", "ignore = [17, 18]", "ignore = [17, 114]", "case/t.toml:16:9: structure[2].label: ", "both mapped and ignored"},
    {"nifti_xform misspelt", "sdf_file", "nifti_xform = \"best\"\nsdf_file", "case/t.toml:3:15: imaging.nifti_xform: ",
     "\"auto\", \"sform\" or \"qform\""},
    {"roi margin out of range", "sdf_file", "roi_margin_mm = 201\nsdf_file", "case/t.toml:3:17: imaging.roi_margin_mm: ",
     "[0, 200] mm"},
    {"clamp out of range", "sdf_file", "clamp_mm = 64\nsdf_file", "case/t.toml:3:12: imaging.clamp_mm: ", "[5, 63] mm"},
    {"coarse flag not a bool", "sdf_file", "allow_coarse_grid = 1\nsdf_file", "case/t.toml:3:21: imaging.allow_coarse_grid: ",
     "true or false"},
    {"unknown imaging key", "sdf_file", "sdf_files = \"x\"\nsdf_file", "case/t.toml:3:1: imaging.sdf_files: ", "unknown key"},
    {"labelmap twice", "\"ts/total.nii.gz\"]", "\"./ct/seg.seg.nrrd\"]", "case/t.toml:2:13: imaging.labelmaps: ", "twice"},
    {"labelmap not a string", "\"ts/total.nii.gz\"]", "3]", "case/t.toml:2:33: imaging.labelmaps[2]: ", "a string"},
    {"pin not hex", "\"9f0c2a1be83d4471\"", "\"9f0c2a1be83d447\"", "case/t.toml:6:21: imaging.fnv1a.ct/seg.seg.nrrd: ",
     "16 hex digits"},
    {"pin on a file not read", "\"masks/colon.nii.gz\" = ", "\"masks/colon2.nii.gz\" = ",
     "case/t.toml:7:25: imaging.fnv1a.masks/colon2.nii.gz: ", "a file the table reads"},
    {"unknown top-level table", "[imaging]\n", "[imagin]\nx = 1\n[imaging]\n", "case/t.toml:1:2: imagin: ", "unknown key"},
    {"convex structure in a label table", "segment = \"kidney_right\"\nlabelmap = \"ct/seg.seg.nrrd\"",
     "shape = \"sphere\"", "case/t.toml:10:9: structure[1].shape: ", "convex shapes belong in a scenario"},
};

class LabelTableRefusal : public ::testing::TestWithParam<Refusal> {};

TEST_P(LabelTableRefusal, GIVEN_one_bad_value_WHEN_parsed_THEN_the_error_names_file_line_key_and_what) {
  const Refusal& r = GetParam();
  const std::string e = error_of(replaced(kTable, r.from, r.to));
  EXPECT_EQ(e.rfind(r.where, 0), 0u) << e;
  EXPECT_NE(e.find(r.says), std::string::npos) << e;
}

INSTANTIATE_TEST_SUITE_P(EveryCheck, LabelTableRefusal, ::testing::ValuesIn(kRefusals), [](const auto& p) {
  std::string n = p.param.what;
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
});

TEST(LabelTable, GIVEN_an_imaged_structure_and_no_imaging_section_WHEN_parsed_THEN_the_selector_is_named) {
  const std::string e = error_of("[[structure]]\nname = \"s\"\nlabel = 3\nclass = \"stone\"\n");
  EXPECT_EQ(e.rfind("case/t.toml:3:9: structure[1].label: ", 0), 0u) << e;
  EXPECT_NE(e.find("[imaging]"), std::string::npos) << e;
}

TEST(LabelTable, GIVEN_a_scenario_file_WHEN_read_as_a_label_table_THEN_convex_structures_are_skipped) {
  const std::string scenario = "[scenario]\nname = \"x\"\n[tool]\nradius_mm = 1\n"
                               "[frame]\nname = \"image\"\nconvention = \"RAS\"\n"
                               "[margins_mm]\nbone = 6\norgan = 3\nvessel = 3\ntissue_surface = 1\n"
                               "[imaging]\nlabelmaps = [\"a.nrrd\"]\n"
                               "[[structure]]\nname = \"rib\"\nshape = \"sphere\"\ncenter_mm = [0, 0, 0]\nradius_mm = 5\nclass = \"bone\"\n"
                               "[[structure]]\nname = \"rib 12\"\nlabel = 21\nclass = \"bone\"\n"
                               "[entry_patch]\nfrom_structure = \"body\"\ncenter_mm = [-75, 100, -40]\nradius_mm = 50\n";
  const LabelTable t = parse(scenario);
  EXPECT_TRUE(t.from_scenario);
  ASSERT_EQ(t.structures.size(), 1u);
  EXPECT_EQ(t.structures[0].name, "rib 12");
  EXPECT_EQ(t.structures[0].key, "structure[2]");
  EXPECT_DOUBLE_EQ(t.structures[0].margin_mm, 6.0);
  ASSERT_TRUE(t.entry_patch.given);
  EXPECT_DOUBLE_EQ(t.entry_patch.center_lps_mm[0], 75.0);  // RAS → LPS
  EXPECT_DOUBLE_EQ(t.entry_patch.center_lps_mm[1], -100.0);
  EXPECT_DOUBLE_EQ(t.entry_patch.center_lps_mm[2], -40.0);
  EXPECT_DOUBLE_EQ(t.entry_patch.radius_mm, 50.0);
  // The scenario's rule: the four convex margins are required.
  const std::string e = error_of(replaced(scenario, "bone = 6\n", ""));
  EXPECT_NE(e.find("margins_mm.bone"), std::string::npos) << e;
  // Names are unique across convex and imaged structures.
  const std::string d = error_of(replaced(scenario, "name = \"rib 12\"", "name = \"rib\""));
  EXPECT_EQ(d.rfind("case/t.toml:22:8: structure[2].name: ", 0), 0u) << d;
}

// ------------------------------------------------------------------------- canonical text and hash

TEST(LabelTableCanonical, GIVEN_the_same_table_reordered_and_reformatted_WHEN_hashed_THEN_the_text_is_the_same) {
  const std::string shuffled = R"(# the same, keys in another order, other spacing and comments
[[structure]]
class="kidney"
labelmap   =   "ct/./seg.seg.nrrd"     # normalised path
segment="kidney_right"
name="right kidney"
[[structure]]
margin_mm = 6.0
class = "bone"
label = 114
name = "rib 11 right"
labelmap = "ts/total.nii.gz"
[[structure]]
class = "bowel"
file = "masks/colon.nii.gz"
name = "colon"
[[structure]]
role = "target"
class = "collecting_system"
labelmap = "ct/seg.seg.nrrd"
segment_id = "Segment_7"
name = "lower posterior calyx"
[imaging]
ignore = [18, 17]
sdf_file = "elsewhere.sdf"
labelmaps = [ "ct/seg.seg.nrrd",
              "ts/total.nii.gz" ]
)";
  EXPECT_EQ(canonical_text(parse(kTable)), canonical_text(parse(shuffled)));
  // Another folder, same relative layout: the same text (the hash moves with the case folder).
  EXPECT_EQ(canonical_text(parse(kTable)), canonical_text(parse(kTable, "/elsewhere/deep/t.toml")));
}

TEST(LabelTableCanonical, GIVEN_any_value_changed_WHEN_hashed_THEN_the_text_and_hash_change) {
  const std::string base = canonical_text(parse(kTable));
  const std::pair<const char*, const char*> edits[] = {
      {"ts/total.nii.gz", "ts/total2.nii.gz"},
      {"ignore = [17, 18]", "ignore = [17, 19]"},
      {"ignore = [17, 18]", "ignore = [17, 18, 20]"},
      {"sdf_file", "nifti_xform = \"sform\"\nsdf_file"},
      {"sdf_file", "roi_margin_mm = 21\nsdf_file"},
      {"sdf_file", "clamp_mm = 41\nsdf_file"},
      {"sdf_file", "allow_coarse_grid = true\nsdf_file"},
      {"name = \"right kidney\"", "name = \"right kidney2\""},
      {"segment = \"kidney_right\"", "segment = \"kidney_left\""},
      {"class = \"kidney\"", "class = \"organ\""},
      {"label = 114", "label = 115"},
      {"label = 114", "label = 114\nlayer = 0"},
      {"margin_mm = 6", "margin_mm = 6.5"},
      {"class = \"bowel\"", "class = \"bowel\"\nrole = \"traversed\""},
      {"class = \"bowel\"", "class = \"bowel\"\nmargin_mm = 3.5"},
      {"masks/colon.nii.gz", "masks/colon.nii"},
      {"segment_id = \"Segment_7\"", "segment = \"Segment_7\""},
      {"labelmap = \"ts/total.nii.gz\"\nlabel", "labelmap = \"ct/seg.seg.nrrd\"\nlabel"},
  };
  std::vector<std::string> seen{base};
  for (const auto& [from, to] : edits) {
    std::string text = kTable;  // every occurrence (a renamed file keeps its pin and references)
    for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + std::string(to).size()))
      text.replace(at, std::string(from).size(), to);
    const LabelTable t = parse(text);
    const std::string c = canonical_text(t);
    EXPECT_NE(c, base) << from << " → " << to;
    EXPECT_NE(input_hash(t, {1, 2, 3}), input_hash(parse(kTable), {1, 2, 3})) << from << " → " << to;
    for (const std::string& s : seen) EXPECT_NE(c, s) << from << " → " << to;
    seen.push_back(c);
  }
}

TEST(LabelTableCanonical, GIVEN_the_pins_or_the_output_changed_WHEN_hashed_THEN_the_hash_stays) {
  const LabelTable a = parse(kTable);
  const LabelTable b = parse(replaced(replaced(kTable, "\"9f0c2a1be83d4471\"", "\"0000000000000001\""), "ct/seg.sdf", "x.sdf"));
  EXPECT_EQ(input_hash(a, {7, 8, 9}), input_hash(b, {7, 8, 9}));
}

TEST(LabelTableCanonical, GIVEN_one_file_hash_changed_WHEN_hashed_THEN_the_input_hash_changes) {
  const LabelTable a = parse(kTable);
  EXPECT_NE(input_hash(a, {7, 8, 9}), input_hash(a, {7, 8, 10}));
  EXPECT_NE(input_hash(a, {7, 8, 9}), input_hash(a, {8, 7, 9}));
  EXPECT_EQ(hex16(0x9f0c2a1be83d4471ull), "9f0c2a1be83d4471");
}

TEST(LabelTable, GIVEN_a_command_line_labelmap_WHEN_set_THEN_it_replaces_the_only_one_and_refuses_with_several) {
  LabelTable one = parse("[imaging]\nlabelmaps = [\"a.nrrd\"]\n[imaging.fnv1a]\n\"a.nrrd\" = \"0000000000000001\"\n"
                         "[[structure]]\nname = \"s\"\nlabel = 3\nlabelmap = \"a.nrrd\"\nclass = \"stone\"\n");
  set_labelmap(one, "other/b.nrrd");
  EXPECT_EQ(one.imaging.labelmaps, (std::vector<std::string>{"other/b.nrrd"}));
  EXPECT_EQ(one.structures[0].sel.labelmap, "");
  EXPECT_TRUE(one.imaging.fnv1a.empty());
  LabelTable two = parse(kTable);
  EXPECT_THROW(set_labelmap(two, "b.nrrd"), ConfigError);
}

}  // namespace
