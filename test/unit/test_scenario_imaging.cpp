// A scenario on imaged anatomy (specs/imaging-anatomy.md §3): the label table in [[structure]]
// tables, the SDF file it names (built here by the EDT from a synthetic labelmap, its header's
// input hash from the table and the pins, as `pcnl-anatomy import` writes it), targets from the
// voxels (a stone's centroid, a calyx's deepest point and its infundibulum toward the pelvis),
// the entry patch fitted on the body's skin, entries put on the skin, every point checked
// against ψ, RAS typed points, the hash, and each refusal at its key.
//
// The synthetic patient, LPS mm, 1 mm voxels: the body is y < 20 (the back, posterior up, its
// skin at y = 20 facing +y); a rib (bone) box above the access, a stone ball at (0, −5, 0), a
// calyx cup around (−8, −4, 0), the pelvis (collecting system, obstacle) at (−16, −14, 0), a
// kidney (traversed) ellipsoid holding them.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/label_table.hpp"
#include "src/anatomy/sdf_file.hpp"
#include "src/config/config_error.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/transform.hpp"

namespace pcnl::plan {
namespace {

namespace fs = std::filesystem;
using anatomy::Vec3;

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

constexpr const char* kScenario = R"([scenario]
name = "imaged"
[frame]
name = "image"
convention = "LPS"
[imaging]
labelmaps = ["seg.nrrd"]
sdf_file = "seg.sdf"
clamp_mm = 30
[imaging.fnv1a]
"seg.nrrd" = "0123456789abcdef"
[tool]
name = "18G needle"
radius_mm = 0.64
min_bend_radius_mm = 150
[skin]
stiffness_n_per_mm = 0.6
max_stretch_mm = 6
max_entry_angle_deg = 45
[margins_mm]
bone = 5
organ = 3
vessel = 4
tissue_surface = 2
[planner]
population = 8
generations = 2
[[structure]]
name = "body"
label = 1
class = "body"
[[structure]]
name = "rib 12"
label = 2
class = "bone"
[[structure]]
name = "stone"
label = 3
class = "stone"
[[structure]]
name = "calyx"
label = 4
class = "collecting_system"
role = "target"
[[structure]]
name = "pelvis"
label = 5
class = "collecting_system"
[[structure]]
name = "kidney"
label = 6
class = "kidney"
[[target]]
name = "the stone"
kind = "stone"
from_structure = "stone"
[[target]]
name = "lower calyx"
kind = "calyx"
from_structure = "calyx"
approach = "infundibulum"
max_approach_deg = 25
[entry_patch]
from_structure = "body"
center_mm = [0, 20, 0]
radius_mm = 15
[[entry]]
name = "posterior"
position_mm = [2, 22, 1]
)";

struct Fixture {
  fs::path dir;
  anatomy::Grid3 grid;
  Fixture() {
    char tmpl[] = "/tmp/pcnl-scenario-imaging-XXXXXX";
    dir = ::mkdtemp(tmpl);
    grid.dims = {56, 56, 40};
    grid.axes = anatomy::Mat3::Identity();
    grid.origin = Vec3(-30.0, -30.0, -20.0);
  }
  ~Fixture() { fs::remove_all(dir); }

  static bool in_rib(const Vec3& p) { return std::abs(p.x() - 12) <= 3 && std::abs(p.y() - 8) <= 2 && std::abs(p.z()) <= 15; }
  static bool in_stone(const Vec3& p) { return (p - Vec3(0, -5, 0)).norm() <= 3.2; }
  static bool in_calyx(const Vec3& p) { return (p - Vec3(-8, -4, 0)).norm() <= 3.0; }
  static bool in_pelvis(const Vec3& p) { return (p - Vec3(-16, -14, 0)).norm() <= 4.0; }
  static bool in_kidney(const Vec3& p) {
    const Vec3 d = p - Vec3(-6, -8, 0);
    return std::pow(d.x() / 20, 2) + std::pow(d.y() / 12, 2) + std::pow(d.z() / 12, 2) <= 1;
  }

  std::vector<double> phi(const std::function<bool(const Vec3&)>& in) const {
    std::vector<std::uint8_t> mask(grid.voxels());
    for (std::int64_t k = 0; k < grid.dims[2]; ++k)
      for (std::int64_t j = 0; j < grid.dims[1]; ++j)
        for (std::int64_t i = 0; i < grid.dims[0]; ++i)
          mask[grid.linear(i, j, k)] = in(grid.to_lps(Vec3(double(i), double(j), double(k)))) ? 1 : 0;
    anatomy::EdtOptions o;
    o.clamp_mm = 30;
    return anatomy::signed_distance(grid, mask, o).phi;
  }

  /// The scenario `text` and its SDF file as the importer writes them (hash from the table).
  fs::path write(const std::string& text, anatomy::Encoding enc = anatomy::Encoding::int16, std::uint64_t pinned = 0x0123456789abcdefull) const {
    const fs::path scen = dir / "scenario.toml";
    std::ofstream(scen) << text;
    const anatomy::LabelTable lt = anatomy::load_label_table(scen.string());
    anatomy::Sdf sdf;
    sdf.grid = grid;
    sdf.clamp_mm = 30;
    sdf.input_hash = anatomy::input_hash(lt, {pinned});
    sdf.algorithm = anatomy::EdtAlgorithm::felzenszwalb_integer;
    auto field = [&](const char* name, anatomy::TissueClass c, anatomy::FieldRole r, const std::vector<double>& v) {
      anatomy::SdfField f = anatomy::make_field(name, v, enc);
      f.tissue_class = static_cast<std::uint8_t>(c), f.role = r;
      sdf.fields.push_back(std::move(f));
    };
    const auto body = phi([](const Vec3& p) { return p.y() < 20; });
    const auto rib = phi(in_rib), pelvis = phi(in_pelvis);
    field("body", anatomy::TissueClass::body, anatomy::FieldRole::entry, body);
    field("bone", anatomy::TissueClass::bone, anatomy::FieldRole::obstacle, rib);
    field("stone", anatomy::TissueClass::stone, anatomy::FieldRole::target, phi(in_stone));
    field("calyx", anatomy::TissueClass::collecting_system, anatomy::FieldRole::target, phi(in_calyx));
    field("collecting_system", anatomy::TissueClass::collecting_system, anatomy::FieldRole::obstacle, pelvis);
    field("kidney", anatomy::TissueClass::kidney, anatomy::FieldRole::traversed, phi(in_kidney));
    sdf.fields.push_back(anatomy::safety_field("psi", {&rib, &pelvis}, {5.0, 2.0}, enc));
    anatomy::save_sdf(sdf, (dir / "seg.sdf").string());
    return scen;
  }

  std::string refusal(const std::string& text) const {
    const fs::path scen = dir / "scenario.toml";
    std::ofstream(scen) << text;
    try {
      load_scenario(scen.string());
    } catch (const config::ConfigError& e) {
      return e.what();
    }
    return "";
  }
};

TEST(ScenarioImaging, GIVEN_an_imaged_scenario_and_its_fields_WHEN_loaded_THEN_targets_patch_and_entries_come_from_the_voxels) {
  const Fixture fx;
  const Scenario s = load_scenario(fx.write(kScenario).string());
  ASSERT_TRUE(s.sdf);
  EXPECT_EQ(s.frame, Frame::image);
  EXPECT_GE(s.safety_field, 0);
  EXPECT_EQ(s.sdf->fields[static_cast<std::size_t>(s.safety_field)].name, "psi");
  ASSERT_EQ(s.structures.size(), 6u);
  for (const Structure& st : s.structures) {
    EXPECT_TRUE(st.imaged) << st.name;
    EXPECT_GE(st.field, 0) << st.name;
  }
  EXPECT_TRUE(s.structures[1].obstacle);
  EXPECT_NEAR(s.structures[1].margin, 5e-3, 1e-15);
  EXPECT_EQ(s.structures[3].role, anatomy::Role::target);
  EXPECT_FALSE(s.structures[5].obstacle) << "the kidney is traversed";
  EXPECT_NEAR(s.structures[4].margin, 2e-3, 1e-15) << "collecting_system's default margin";

  ASSERT_EQ(s.targets.size(), 2u);
  EXPECT_LT((s.targets[0].position - Vec3(0, -5, 0) * 1e-3).norm(), 0.5e-3) << "the stone's centroid";
  EXPECT_FALSE(s.targets[0].has_approach);
  EXPECT_LT((s.targets[1].position - Vec3(-8, -4, 0) * 1e-3).norm(), 0.9e-3) << "the calyx's deepest node";
  ASSERT_TRUE(s.targets[1].has_approach);
  const Vec3 infundibulum = (Vec3(-16, -14, 0) - s.targets[1].position * 1e3).normalized();
  EXPECT_GT(s.targets[1].approach_axis.dot(infundibulum), std::cos(2.0 * M_PI / 180));
  EXPECT_NEAR(s.targets[1].max_approach_angle, 25 * M_PI / 180, 1e-12);

  EXPECT_NEAR(s.skin.center.y(), 19.5e-3, 0.51e-3) << "on the skin, within half a voxel of y = 20";
  EXPECT_GT(s.skin.normal.dot(Vec3::UnitY()), std::cos(1.0 * M_PI / 180));
  EXPECT_GT(s.skin.u_axis.dot(Vec3::UnitZ()), std::cos(1.0 * M_PI / 180)) << "u cranial";
  EXPECT_GT(s.skin.half_u, 10e-3);
  EXPECT_NEAR(s.skin.stiffness, 600, 1e-9);
  ASSERT_EQ(s.entries.size(), 1u);
  EXPECT_NEAR(s.entries[0].position.y(), 19.5e-3, 0.51e-3) << "the typed entry moved onto the skin";
  EXPECT_NEAR(s.entries[0].position.x(), 2e-3, 0.2e-3);
  EXPECT_NE(s.hash, 0u);
  bool bowel_note = false;
  for (const std::string& n : s.notes) bowel_note |= n.find("retrorenal colon cannot be excluded") != std::string::npos;
  EXPECT_TRUE(bowel_note);
}

TEST(ScenarioImaging, GIVEN_the_same_scenario_typed_in_RAS_WHEN_loaded_THEN_every_point_is_the_LPS_one) {
  const Fixture fx;
  const Scenario lps = load_scenario(fx.write(kScenario).string());
  std::string ras = replaced(kScenario, "convention = \"LPS\"", "convention = \"RAS\"");
  ras = replaced(ras, "center_mm = [0, 20, 0]", "center_mm = [0, -20, 0]");
  ras = replaced(ras, "position_mm = [2, 22, 1]", "position_mm = [-2, -22, 1]");
  const Scenario r = load_scenario(fx.write(ras).string());
  EXPECT_LT((r.entries[0].position - lps.entries[0].position).norm(), 1e-12);
  EXPECT_LT((r.skin.center - lps.skin.center).norm(), 1e-12);
  for (std::size_t i = 0; i < 2; ++i) EXPECT_LT((r.targets[i].position - lps.targets[i].position).norm(), 1e-12);
}

TEST(ScenarioImaging, GIVEN_other_fields_or_files_WHEN_hashed_or_loaded_THEN_the_hash_changes_or_the_file_is_refused) {
  const Fixture fx;
  const std::uint64_t h = load_scenario(fx.write(kScenario).string()).hash;
  EXPECT_NE(load_scenario(fx.write(kScenario, anatomy::Encoding::f32).string()).hash, h) << "other field bytes";
  // Fields built for another table (a margin changed after the import): refused, rebuild.
  fx.write(kScenario);
  std::string e = fx.refusal(replaced(kScenario, "bone = 5", "bone = 6"));
  EXPECT_NE(e.find("imaging.sdf_file: expected fields built from this label table"), std::string::npos) << e;
  EXPECT_NE(e.find("rebuild it with pcnl-anatomy import"), std::string::npos) << e;
  // … or from another labelmap (the pin differs).
  e = fx.refusal(replaced(kScenario, "\"0123456789abcdef\"", "\"0123456789abcde0\""));
  EXPECT_NE(e.find("expected fields built from this label table and its pinned files"), std::string::npos) << e;
  e = fx.refusal(replaced(kScenario, "[imaging.fnv1a]\n\"seg.nrrd\" = \"0123456789abcdef\"\n", ""));
  EXPECT_NE(e.find("imaging.fnv1a: expected a pin for every file the label table reads, found none for"), std::string::npos) << e;
  fs::remove(fx.dir / "seg.sdf");
  e = fx.refusal(kScenario);
  EXPECT_NE(e.find("expected a readable distance-field file"), std::string::npos) << e;
}

TEST(ScenarioImaging, GIVEN_bad_imaged_targets_entries_or_patch_WHEN_loaded_THEN_each_is_refused_at_its_key) {
  const Fixture fx;
  fx.write(kScenario);
  struct Case {
    std::string from, to, expect;
  };
  const std::vector<Case> cases = {
      {"from_structure = \"stone\"", "from_structure = \"stones\"", "target[1].from_structure: expected the name of an imaged structure"},
      {"from_structure = \"stone\"", "from_structure = \"stone#2\"", "expected a component 1 to 1 of \"stone\", found #2"},
      {"from_structure = \"stone\"", "from_structure = \"rib 12\"", "target[1].from_structure: expected a point clear of every imaged obstacle"},
      {"from_structure = \"stone\"\n", "from_structure = \"stone\"\npoint = \"middle\"\n", "target[1].point: expected \"centroid\", \"deepest\" or \"component:N\""},
      {"from_structure = \"stone\"\n", "from_structure = \"stone\"\nposition_mm = [0, 0, 0]\n", "expected either position_mm or from_structure"},
      {"approach = \"infundibulum\"", "approach = \"papilla\"", "target[2].approach: expected \"infundibulum\""},
      {"position_mm = [2, 22, 1]", "position_mm = [19, 22, 1]", "entry[1].position_mm: expected a point inside the entry patch"},
      {"[entry_patch]\nfrom_structure = \"body\"", "[entry_patch]\nfrom_structure = \"kidney\"", "entry_patch.from_structure: expected the entry structure"},
      {"center_mm = [0, 20, 0]\nradius_mm = 15", "center_mm = [0, 25, 0]\nradius_mm = 5", "entry_patch.center_mm: field body: no skin within 5.0 mm"},
      {"center_mm = [0, 20, 0]", "center_mm = [0, 20, -14]", "entry_patch.center_mm: field body: the entry patch reaches the edge of the grid"},
      {"max_entry_angle_deg = 45", "max_entry_angle_deg = 45\nnormal = [0, 1, 0]", "skin.normal: expected no skin geometry with [entry_patch]"},
      {"[frame]\nname = \"image\"\nconvention = \"LPS\"\n", "", "expected [frame] name = \"image\""},
      {"label = 2\n", "label = 2\nshape = \"sphere\"\n", "structure[2]"},
  };
  for (const Case& c : cases) {
    const std::string e = fx.refusal(replaced(kScenario, c.from, c.to));
    EXPECT_NE(e.find(c.expect), std::string::npos) << "expected: " << c.expect << "\n     got: " << e;
    EXPECT_NE(e.find("scenario.toml:"), std::string::npos) << e;
  }
}

TEST(ScenarioImaging, GIVEN_an_entry_patch_without_imaging_WHEN_loaded_THEN_it_is_refused) {
  const std::string text = R"([scenario]
name = "x"
[tool]
name = "t"
radius_mm = 0.64
min_bend_radius_mm = 150
[skin]
stiffness_n_per_mm = 0.6
max_stretch_mm = 6
[margins_mm]
bone = 5
organ = 3
vessel = 4
tissue_surface = 2
[entry_patch]
from_structure = "body"
center_mm = [0, 0, 0]
radius_mm = 10
)";
  try {
    parse_scenario(text, "x.toml");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("entry_patch: expected [imaging] for an entry patch"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pcnl::plan
