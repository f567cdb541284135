// Scenario frames and fiducials (specs/registration.md §1, §3.1, §5.4): `[frame]` (base by
// default; image with a required LPS/RAS convention, RAS turned into LPS at load), the
// `[[fiducial]]` list with its refusals at file:line:col, and the hash — changed by every
// fiducial field, unchanged for a scenario without frame or fiducials (old path files load).
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/transform.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::plan {
namespace {

using pcnl::testing::replaced;
using pcnl::testing::repo_text;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// The phantom without its fiducials: everything before the first [[fiducial]].
std::string phantom_without_fiducials() {
  const std::string text = repo_text("config/scenarios/phantom.toml");
  const auto at = text.find("[[fiducial]]");
  EXPECT_NE(at, std::string::npos);
  // The comment block that introduces them stays: comments do not matter.
  return text.substr(0, at);
}

std::string fiducial(const std::string& name, const std::string& pos, const std::string& role,
                     const std::string& approach = "[0, 0, 1]") {
  return "\n[[fiducial]]\nname = \"" + name + "\"\nposition_mm = " + pos + "\nrole = \"" + role + "\"\napproach = " + approach +
         "\n";
}

/// Five fit fiducials and one check, non-coplanar.
std::string five_and_one() {
  return fiducial("A", "[150, 60, 140]", "fit") + fiducial("B", "[150, -60, 140]", "fit") +
         fiducial("C", "[250, 78, 140]", "fit") + fiducial("D", "[250, -78, 140]", "fit") +
         fiducial("E", "[200, 92, 5]", "fit") + fiducial("K", "[190, -30, 50]", "check");
}

std::string refusal(const std::string& text) {
  try {
    parse_scenario(text, "edited.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ScenarioFiducials, GIVEN_the_shipped_scenarios_WHEN_loaded_THEN_each_has_at_least_six_fit_and_a_check_near_a_stone) {
  for (const char* file : {"config/scenarios/phantom.toml", "config/scenarios/patient.toml"}) {
    const Scenario s = load_scenario(pcnl::testing::repo_path(file));
    EXPECT_EQ(s.frame, Frame::base) << file;
    EXPECT_GE(s.fit_count(), 6) << file;
    const int checks = static_cast<int>(s.fiducials.size()) - s.fit_count();
    EXPECT_GE(checks, 1) << file;
    EXPECT_LE(checks, 2) << file;
    double nearest = 1e9, nearest_across = 1e9;
    for (const Fiducial& f : s.fiducials) {
      EXPECT_NEAR(f.approach.norm(), 1.0, 1e-12) << f.name;
      if (f.role != Fiducial::Role::check) continue;
      for (const Target& t : s.targets) {
        if (t.kind != "stone") continue;
        const Vec3 d = f.position - t.position;
        nearest = std::min(nearest, d.norm());
        nearest_across = std::min(nearest_across, (d - d.dot(s.skin.normal) * s.skin.normal).norm());
      }
    }
    // The phantom's check divot is inside the box by a stone; a patient's can only be over one.
    if (std::string(file).find("phantom") != std::string::npos) {
      EXPECT_LT(nearest, 0.030) << file << ": a check fiducial within 30 mm of a stone (spec §3.7)";
    } else {
      EXPECT_LT(nearest_across, 0.005) << file << ": a check marker on the skin over a stone";
    }
  }
}

TEST(ScenarioFiducials, GIVEN_the_shipped_fit_fiducials_WHEN_their_spread_is_computed_THEN_they_are_not_coplanar_and_surround_the_targets) {
  for (const char* file : {"config/scenarios/phantom.toml", "config/scenarios/patient.toml"}) {
    const Scenario s = load_scenario(pcnl::testing::repo_path(file));
    reg::Points x(3, s.fit_count());
    int k = 0;
    for (const Fiducial& f : s.fiducials) {
      if (f.role == Fiducial::Role::fit) x.col(k++) = f.position;
    }
    const reg::FiducialGeometry g = reg::fiducial_geometry(x);
    EXPECT_GT(g.lambda(2), 0.01 * g.lambda(0)) << file << ": not nearly coplanar (λ3 ≥ 0.01·λ1)";
    EXPECT_GT(std::sqrt(g.lambda(1)), 0.020) << file;
    for (const Target& t : s.targets) {
      // Predicted TRE at 0.5 mm FLE well inside the 2 mm limit at every target.
      EXPECT_LT(reg::predicted_tre(g, t.position, 0.5e-3), 0.5e-3) << file << ": " << t.name;
    }
  }
}

TEST(ScenarioFiducials, GIVEN_a_scenario_without_frame_or_fiducials_WHEN_hashed_THEN_the_hash_is_the_one_before_fiducials_existed) {
  // Golden: the shipped phantom's hash computed by main's scenario.cpp before fiducials existed
  // (main 9e30d27, the file without [[fiducial]] tables). A path file carries it.
  const Scenario s = parse_scenario(phantom_without_fiducials(), "phantom.toml");
  EXPECT_TRUE(s.fiducials.empty());
  EXPECT_EQ(hash_hex(s.hash), "5debd189e2e8315a");
  const Scenario framed = parse_scenario("[frame]\nname = \"base\"\n" + phantom_without_fiducials(), "phantom.toml");
  EXPECT_EQ(framed.hash, s.hash) << "an explicit base frame is the default";
}

TEST(ScenarioFiducials, GIVEN_a_fiducial_changed_WHEN_hashed_THEN_the_hash_changes) {
  const std::string base = phantom_without_fiducials();
  const std::uint64_t h0 = parse_scenario(base, "a.toml").hash;
  const std::uint64_t h1 = parse_scenario(base + five_and_one(), "a.toml").hash;
  EXPECT_NE(h0, h1);
  const std::string changed[] = {
      replaced(five_and_one(), "[200, 92, 5]", "[200, 92, 5.001]"),
      replaced(five_and_one(), "name = \"E\"", "name = \"E2\""),
      replaced(five_and_one(), "\"check\"", "\"fit\"") + fiducial("K2", "[190, -30, 60]", "check"),
      replaced(five_and_one(), "position_mm = [190, -30, 50]\nrole = \"check\"\napproach = [0, 0, 1]",
               "position_mm = [190, -30, 50]\nrole = \"check\"\napproach = [0, 0.1, 1]"),
  };
  for (const std::string& c : changed) EXPECT_NE(parse_scenario(base + c, "a.toml").hash, h1) << c;
  const std::string image = "[frame]\nname = \"image\"\nconvention = \"LPS\"\n" + base + five_and_one();
  EXPECT_NE(parse_scenario(image, "a.toml").hash, h1) << "the frame is hashed";
}

TEST(ScenarioFiducials, GIVEN_five_fit_and_one_check_WHEN_loaded_THEN_they_read_in_metres_with_unit_approaches) {
  const std::string text =
      phantom_without_fiducials() + replaced(five_and_one(), "approach = [0, 0, 1]", "approach = [0, 0.6, 0.8]");
  const Scenario s = parse_scenario(text, "a.toml");
  ASSERT_EQ(s.fiducials.size(), 6u);
  EXPECT_EQ(s.fit_count(), 5);
  EXPECT_EQ(s.fiducials[0].name, "A");
  EXPECT_NEAR((s.fiducials[0].position - Vec3(0.150, 0.060, 0.140)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((s.fiducials[0].approach - Vec3(0, 0.6, 0.8)).norm(), 0.0, 1e-15);
  EXPECT_EQ(s.fiducials[5].role, Fiducial::Role::check);
  EXPECT_EQ(s.fiducial_index("K"), 5);
  EXPECT_EQ(s.fiducial_index("nope"), -1);
  const Scenario scaled = parse_scenario(replaced(text, "approach = [0, 0.6, 0.8]", "approach = [0, 0.3, 0.4]"), "a.toml");
  EXPECT_NEAR((scaled.fiducials[0].approach - Vec3(0, 0.6, 0.8)).norm(), 0.0, 1e-15) << "normalised at load";
}

TEST(ScenarioFiducials, GIVEN_bad_fiducials_WHEN_loaded_THEN_each_is_refused_at_its_key_with_line_and_column) {
  const std::string base = phantom_without_fiducials();
  struct Case {
    std::string text, expect;
  };
  const Case cases[] = {
      {base + five_and_one() + fiducial("A", "[160, 0, 5]", "fit"), "fiducial[7].name: expected a unique fiducial name, found \"A\" twice"},
      {base + replaced(five_and_one(), "\"check\"", "\"verify\""), "fiducial[6].role: expected \"fit\" or \"check\", found \"verify\""},
      {base + replaced(five_and_one(), "\"check\"", "\"fit\""), "fiducial: expected at least 1 fiducial with role \"check\""},
      {base + fiducial("A", "[150, 60, 140]", "fit") + fiducial("B", "[150, -60, 140]", "fit") +
           fiducial("C", "[250, 78, 140]", "fit") + fiducial("K", "[190, -30, 50]", "check"),
       "fiducial: expected at least 4 fiducials with role \"fit\" (3 fix the transform and leave no redundancy), found 3"},
      {base + replaced(five_and_one(), "[200, 92, 5]", "[200, 92, nan]"), "fiducial[5].position_mm[3]: expected a value in [-1000, 1000] mm, found nan"},
      {base + replaced(five_and_one(), "[200, 92, 5]", "[200, 1200, 5]"), "fiducial[5].position_mm[2]: expected a value in [-1000, 1000] mm, found 1200"},
      {base + replaced(five_and_one(), "[200, 92, 5]", "[200, 92, inf]"), "fiducial[5].position_mm[3]: expected a value in [-1000, 1000] mm, found inf"},
      {base + fiducial("Z", "[150, 60, 140]", "fit", "[0, 0, 0]") + five_and_one(), "fiducial[1].approach: expected a non-zero direction, found [0, 0, 0]"},
      {base + fiducial("Z", "[150, 60, 140]", "fit", "[0, 0, 2]") + five_and_one(), "fiducial[1].approach[3]: expected a value in [-1, 1]"},
      {base + replaced(five_and_one(), "role = \"check\"\n", "role = \"check\"\ncolour = \"red\"\n"), "unknown key"},
      {base + replaced(five_and_one(), "role = \"check\"\n", ""), "fiducial[6].role"},
  };
  for (const Case& c : cases) {
    const std::string why = refusal(c.text);
    EXPECT_TRUE(has(why, c.expect)) << "expected: " << c.expect << "\nfound: " << why;
    EXPECT_TRUE(has(why, "edited.toml:")) << why;
    // file:line:col — a line and a column after the file name.
    EXPECT_TRUE(why.size() > 12 && why.find(':', 12) != std::string::npos) << why;
  }
}

TEST(ScenarioFiducials, GIVEN_an_image_frame_WHEN_the_convention_is_missing_or_unknown_THEN_it_is_refused) {
  const std::string body = phantom_without_fiducials() + five_and_one();
  EXPECT_TRUE(has(refusal("[frame]\nname = \"image\"\n" + body), "frame.convention: missing key; expected \"LPS\" or \"RAS\""));
  EXPECT_TRUE(has(refusal("[frame]\nname = \"image\"\nconvention = \"RAI\"\n" + body),
                  "frame.convention: expected \"LPS\" or \"RAS\", found \"RAI\""));
  EXPECT_TRUE(has(refusal("[frame]\nname = \"patient\"\n" + body), "frame.name: expected \"base\" or \"image\", found \"patient\""));
  EXPECT_TRUE(has(refusal("[frame]\nname = \"base\"\nconvention = \"LPS\"\n" + body), "unknown key"))
      << "a base frame declares no convention";
}

TEST(ScenarioFiducials, GIVEN_the_same_scenario_as_RAS_WHEN_loaded_THEN_every_point_and_direction_is_the_LPS_one) {
  const std::string body = phantom_without_fiducials() + five_and_one();
  const Scenario lps = parse_scenario("[frame]\nname = \"image\"\nconvention = \"LPS\"\n" + body, "a.toml");
  const Scenario ras = parse_scenario("[frame]\nname = \"image\"\nconvention = \"RAS\"\n" + body, "a.toml");
  EXPECT_EQ(lps.frame, Frame::image);
  EXPECT_EQ(ras.convention, reg::Convention::ras);
  const kin::Mat3 f = reg::lps_from_ras();
  for (std::size_t i = 0; i < lps.fiducials.size(); ++i) {
    EXPECT_EQ(ras.fiducials[i].position, f * lps.fiducials[i].position) << i;
    EXPECT_EQ(ras.fiducials[i].approach, f * lps.fiducials[i].approach) << i;
  }
  EXPECT_EQ(ras.targets[0].position, f * lps.targets[0].position);
  EXPECT_EQ(ras.targets[2].approach_axis, f * lps.targets[2].approach_axis);
  EXPECT_EQ(ras.entries[1].position, f * lps.entries[1].position);
  EXPECT_EQ(ras.skin.center, f * lps.skin.center);
  EXPECT_EQ(ras.skin.normal, f * lps.skin.normal);
  EXPECT_EQ(ras.skin.v_axis, f * lps.skin.v_axis);
  for (std::size_t i = 0; i < lps.structures.size(); ++i) {
    const safety::ConvexRegion &a = lps.structures[i].region, &b = ras.structures[i].region;
    EXPECT_EQ(b.center, f * a.center) << i;
    EXPECT_EQ(b.rotation, f * a.rotation) << i;
    EXPECT_EQ(b.p0, f * a.p0) << i;
    EXPECT_EQ(b.p1, f * a.p1) << i;
    // Distances are kept: the same point turned is as far from the turned structure.
    const Vec3 p(0.2, 0.01, 0.07);
    EXPECT_NEAR(safety::distance(b, f * p), safety::distance(a, p), 1e-9) << i;
  }
  EXPECT_NE(lps.hash, ras.hash) << "the declared convention is part of the hash";
}

}  // namespace
}  // namespace pcnl::plan
