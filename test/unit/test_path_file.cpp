// Path files are re-checked, never trusted (issue 17 point 4): what the planner wrote loads, and a
// file whose control point was moved, whose figures were edited, or whose path violates a
// constraint of its scenario is refused, naming the key, the stored and the recomputed value.
// Pareto files likewise (point 6, web-console spec §3.2 "Plan"): every candidate comes back; a
// file for another scenario, a number out of its range, candidates out of order, or a candidate
// edited or moved is refused, naming the candidate, key, stored and recomputed values.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/plan/planner.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::plan {
namespace {

using pcnl::testing::repo_path;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string read(const std::string& file) {
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The phantom planned once (small), its path file (candidate 0) and its Pareto file (chosen:
/// the middle candidate) written by the planner's own writers.
struct Planned {
  Scenario s = load_scenario(repo_path("config/scenarios/phantom.toml"));
  PlanResult r;
  std::string dir = ::testing::TempDir(), file = dir + "/path-recheck.toml", text;
  std::string pareto_file = dir + "/pareto-recheck.toml", pareto_text;
  int chosen = 0;
  Planned() {
    PlannerSettings p = s.planner;
    p.population = 40, p.generations = 40;
    r = plan(s, 0, 0, p, 2);
    r.seconds = 1.25;
    write_path_file(file, s, r, 0, "index 0");
    text = read(file);
    chosen = static_cast<int>(r.front.size()) / 2;
    write_pareto_file(pareto_file, s, r, chosen);
    pareto_text = read(pareto_file);
  }
};
const Planned& planned() {
  static const Planned p;
  return p;
}

/// The message load_path_file refuses `text` with ("" if it loads).
std::string refusal(const std::string& text, const std::string& name) {
  const std::string f = planned().dir + "/" + name;
  std::ofstream(f) << text;
  try {
    load_path_file(f, planned().s);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

/// `text` with the value of `key = …` replaced.
std::string with_value(const std::string& text, const std::string& key, const std::string& value) {
  return std::regex_replace(text, std::regex("\n" + key + " = [^\n]*"), "\n" + key + " = " + value);
}

/// The 1-based line of `key = ` in `text`.
int line_of(const std::string& text, const std::string& key) {
  const auto at = text.find("\n" + key + " = ");
  return 2 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

/// `text` with the second control point (P1) replaced by `p_mm`.
std::string with_p1(const std::string& text, const std::string& p_mm) {
  const auto row = text.find("], [", text.find("control_points_mm")) + 4;
  return text.substr(0, row) + p_mm + text.substr(text.find(']', row));
}

TEST(PathRecheck, GivenThePlannersOutputWhenLoadedThenItLoadsWithTheRecomputedFigures) {
  const Planned& p = planned();
  ASSERT_FALSE(p.r.front.empty());
  const PlannedPath l = load_path_file(p.file, p.s);
  EXPECT_NEAR(l.m.closest_approach, p.r.front[0].m.closest_approach, 1e-12);
  EXPECT_NEAR(l.m.length, p.r.front[0].m.length, 1e-12);
  EXPECT_TRUE(l.m.feasible);
  EXPECT_EQ(l.m.closest_structure, p.r.front[0].m.closest_structure);
}

TEST(PathRecheck, GivenAnyCandidateOfTheFrontWhenWrittenAndLoadedThenItLoads) {
  // Whatever the pick, the planner's output passes the re-check (the calyx with its approach
  // constraint too): the dense check the planner reports is the one the load repeats.
  const Planned& p = planned();
  PlannerSettings set = p.s.planner;
  set.population = 40, set.generations = 30;
  const PlanResult calyx = plan(p.s, 0, 2, set, 2);
  for (const PlanResult* r : {&p.r, &calyx}) {
    ASSERT_FALSE(r->front.empty());
    for (std::size_t i = 0; i < r->front.size(); ++i) {
      const std::string f = p.dir + "/path-any.toml";
      write_path_file(f, p.s, *r, static_cast<int>(i), "index");
      EXPECT_NO_THROW(load_path_file(f, p.s)) << r->target_name << " candidate " << i;
    }
  }
}

TEST(PathRecheck, GivenAFreeEntryPlanWhenLoadedThenItLoads) {
  const Planned& p = planned();
  PlannerSettings set = p.s.planner;
  set.population = 40, set.generations = 30;
  const PlanResult r = plan(p.s, -1, 1, set, 2);
  ASSERT_FALSE(r.front.empty());
  const std::string f = p.dir + "/path-free.toml";
  write_path_file(f, p.s, r, 0, "index 0");
  EXPECT_EQ(load_path_file(f, p.s).entry, "free");
}

TEST(PathRecheck, GivenAControlPointMovedTowardTheRodWhenLoadedThenClosestApproachIsRefusedWithBothValues) {
  const Planned& p = planned();
  const std::string why = refusal(with_p1(p.text, "200.0, -16.0, 130.0"), "path-moved.toml");
  const std::string where = "path-moved.toml:" + std::to_string(line_of(p.text, "closest_approach_mm")) + ":";
  EXPECT_TRUE(has(why, where + "23: closest_approach_mm: stored ")) << why;
  EXPECT_TRUE(has(why, ", recomputed ")) << why;
  EXPECT_TRUE(has(why, "a control point was moved")) << why;
  EXPECT_TRUE(has(why, "as it stands the path violates \"clearance\"")) << why;
  EXPECT_TRUE(has(why, "\"rod\", margin 5 mm")) << why;
  std::printf("%s\n", why.c_str());  // the refusal as a user reads it
}

TEST(PathRecheck, GivenEachStoredFigureTamperedWhenLoadedThenItIsRefusedNamingIt) {
  const Planned& p = planned();
  for (const char* key : {"closest_approach_mm", "max_curvature_per_m", "entry_stretch_mm", "entry_angle_deg",
                          "approach_angle_deg", "length_mm", "smoothness_per_m", "proximity_mm", "entry_strain_mj"}) {
    const std::string why = refusal(with_value(p.text, key, "1.2345"), "path-figure.toml");
    EXPECT_TRUE(has(why, "path-figure.toml:" + std::to_string(line_of(p.text, key)) + ":")) << key << ": " << why;
    EXPECT_TRUE(has(why, std::string(key) + ": stored 1.2345, recomputed ")) << key << ": " << why;
  }
}

TEST(PathRecheck, GivenAFigureJustBeyondTheToleranceWhenLoadedThenItIsRefused) {
  // 3 ppm off: beyond the stated tolerance (1e-6 relative), a few tenths of a micrometre here.
  const Planned& p = planned();
  char v[64];
  std::snprintf(v, sizeof v, "%.17g", p.r.front[0].m.length / 1e-3 * (1 + 3e-6));
  const std::string why = refusal(with_value(p.text, "length_mm", v), "path-ppm.toml");
  EXPECT_TRUE(has(why, "length_mm: stored ")) << why;
  EXPECT_TRUE(has(why, ", recomputed ")) << why;
}

TEST(PathRecheck, GivenAFigureWithinTheToleranceWhenLoadedThenItLoads) {
  const Planned& p = planned();
  char v[64];
  std::snprintf(v, sizeof v, "%.17g", p.r.front[0].m.length / 1e-3 * (1 + 1e-7));
  EXPECT_EQ(refusal(with_value(p.text, "length_mm", v), "path-ppm.toml"), "");
}

TEST(PathRecheck, GivenAbsurdFiguresWhenLoadedThenTheyAreRefusedByTheirRange) {
  // Every stored number has a range any path inside the ±1 m body box can have (issue 17): a
  // value outside it is refused as such, at the value, before any comparison.
  const Planned& p = planned();
  EXPECT_TRUE(has(refusal(with_value(p.text, "closest_approach_mm", "1e308"), "path-huge.toml"),
                  "closest_approach_mm: expected a value in [-3500, 3500] mm, found 1e+308"));
  EXPECT_TRUE(has(refusal(with_value(p.text, "length_mm", "-1"), "path-neg.toml"),
                  "length_mm: expected a value in [0, 21000] mm, found -1"));
  EXPECT_TRUE(has(refusal(with_value(p.text, "length_mm", "nan"), "path-nan.toml"),
                  "length_mm: expected a value in [0, 21000] mm, found nan"));
  EXPECT_TRUE(has(refusal(with_value(p.text, "closest_approach_mm", "inf"), "path-inf.toml"),
                  "closest_approach_mm: expected a value in [-3500, 3500] mm, found inf"));
  EXPECT_TRUE(has(refusal(with_value(p.text, "entry_angle_deg", "-0.5"), "path-angle.toml"),
                  "entry_angle_deg: expected a value in [0, 180] deg, found -0.5"));
}

TEST(PathRecheck, GivenAFigureInsideItsRangeButEditedWhenLoadedThenItIsRefusedWithStoredAndRecomputed) {
  const Planned& p = planned();
  EXPECT_TRUE(has(refusal(with_value(p.text, "closest_approach_mm", "3000"), "path-far.toml"),
                  "closest_approach_mm: stored 3000, recomputed "));
}

TEST(PathRecheck, GivenTheClosestStructureRenamedWhenLoadedThenItIsRefused) {
  const Planned& p = planned();
  const std::string why = refusal(with_value(p.text, "closest_structure", "\"kidney\""), "path-name.toml");
  EXPECT_TRUE(has(why, "closest_structure: stored \"kidney\", recomputed \"")) << why;
}

TEST(PathRecheck, GivenConsistentFiguresOfAPathThatHitsTheRodWhenLoadedThenTheConstraintIsRefused) {
  // Someone moved P1 into the rod and wrote the figures that go with it: every figure agrees,
  // the constraint does not.
  const Planned& p = planned();
  PlanResult r = p.r;
  Candidate& c = r.front[0];
  c.control[1] = Vec3(0.200, -0.016, 0.130);
  PlannerSettings set = p.s.planner;
  set.control_points = static_cast<int>(c.control.size()) - 2;
  c.m = PathProblem(p.s, 0, 0, set).metrics_of(c.control);
  ASSERT_FALSE(c.m.feasible);
  const std::string f = p.dir + "/path-consistent.toml";
  write_path_file(f, p.s, r, 0, "index 0");
  try {
    load_path_file(f, p.s);
    ADD_FAILURE() << "a path through the rod's margin was accepted";
  } catch (const config::ConfigError& e) {
    const std::string why = e.what();
    EXPECT_TRUE(has(why, "control_points_mm: the path violates its constraint \"clearance\"")) << why;
    EXPECT_TRUE(has(why, "mm inside a structure's margin")) << why;
    EXPECT_TRUE(has(why, "refusing it")) << why;
  }
}

TEST(PathRecheck, GivenAFreeEntryOffTheSkinWhenLoadedThenItIsRefused) {
  const Planned& p = planned();
  std::string t = with_value(p.text, "entry", "\"free\"");
  const auto at = t.find("[[", t.find("control_points_mm")) + 2;
  t = t.substr(0, at) + "200.0, 0.0, 150.0" + t.substr(t.find(']', at));
  EXPECT_TRUE(has(refusal(t, "path-off-skin.toml"), "control_points_mm: expected the first point (a free entry) on the skin"));
}

// ------------------------------------------------------------------------------ Pareto files

/// The message load_pareto_file refuses `text` with ("" if it loads).
std::string pareto_refusal(const std::string& text, const std::string& name, const Scenario& s = planned().s) {
  const std::string f = planned().dir + "/" + name;
  std::ofstream(f) << text;
  try {
    load_pareto_file(f, s);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

/// Where candidate `i`'s table starts in `text` (its "[[candidate]]" line).
std::size_t candidate_at(const std::string& text, int i) { return text.find("\nindex = " + std::to_string(i) + "\n"); }

/// `text` with `key = …` of candidate `i` (or of the header, i < 0) set to `value`.
std::string with_candidate_value(const std::string& text, int i, const std::string& key, const std::string& value) {
  const std::size_t from = i < 0 ? 0 : candidate_at(text, i);
  const std::size_t at = text.find("\n" + key + " = ", from) + 1;
  const std::size_t end = text.find('\n', at);
  return text.substr(0, at) + key + " = " + value + text.substr(end);
}

/// The 1-based line of candidate i's `key = `.
int candidate_line_of(const std::string& text, int i, const std::string& key) {
  const std::size_t at = text.find("\n" + key + " = ", candidate_at(text, i));
  return 2 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

TEST(ParetoFile, GivenThePlannersOutputWhenLoadedThenEveryCandidateAndTheRunComeBack) {
  const Planned& p = planned();
  ASSERT_GT(p.r.front.size(), 2u);
  const ParetoSet set = load_pareto_file(p.pareto_file, p.s);
  EXPECT_EQ(set.scenario, "phantom");
  EXPECT_EQ(set.scenario_hash, hash_hex(p.s.hash));
  EXPECT_EQ(set.tool, p.s.tool.name);
  EXPECT_EQ(set.chosen, p.chosen);
  EXPECT_EQ(set.result.entry_name, p.r.entry_name);
  EXPECT_EQ(set.result.target_name, p.r.target_name);
  EXPECT_EQ(set.result.population, 40);
  EXPECT_EQ(set.result.generations, 40);
  EXPECT_EQ(set.result.evaluations, p.r.evaluations);
  EXPECT_DOUBLE_EQ(set.result.seconds, 1.25);
  EXPECT_NEAR(set.result.hypervolume, p.r.hypervolume, 1e-12);
  ASSERT_EQ(set.result.front.size(), p.r.front.size());
  for (std::size_t i = 0; i < p.r.front.size(); ++i) {
    const Candidate &a = set.result.front[i], &b = p.r.front[i];
    ASSERT_EQ(a.control.size(), b.control.size()) << i;
    for (std::size_t k = 0; k < a.control.size(); ++k) EXPECT_LT((a.control[k] - b.control[k]).norm(), 1e-12) << i;
    EXPECT_NEAR(a.m.closest_approach, b.m.closest_approach, 1e-12) << i;
    EXPECT_NEAR(a.m.length, b.m.length, 1e-12) << i;
    EXPECT_EQ(a.m.closest_structure, b.m.closest_structure) << i;
    EXPECT_TRUE(a.m.feasible) << i;
  }
}

TEST(ParetoFile, GivenALoadedCandidateWhenWrittenAsAPathFileThenItIsThePlannersPathFileAndLoads) {
  // pcnl-plan choose: candidate i of the file becomes the path file `plan --pick index i` writes.
  const Planned& p = planned();
  const ParetoSet set = load_pareto_file(p.pareto_file, p.s);
  const int i = static_cast<int>(p.r.front.size()) - 1;
  write_path_file(p.dir + "/pareto-chosen.toml", p.s, set.result, i, "index " + std::to_string(i));
  write_path_file(p.dir + "/pareto-planned.toml", p.s, p.r, i, "index " + std::to_string(i));
  EXPECT_EQ(read(p.dir + "/pareto-chosen.toml"), read(p.dir + "/pareto-planned.toml"));
  const PlannedPath l = load_path_file(p.dir + "/pareto-chosen.toml", p.s);
  EXPECT_EQ(l.candidate, i);
  EXPECT_NEAR(l.m.closest_approach, p.r.front[static_cast<std::size_t>(i)].m.closest_approach, 1e-12);
}

TEST(ParetoFile, GivenAnotherScenarioWhenLoadedThenTheHashIsRefused) {
  const Scenario patient = load_scenario(repo_path("config/scenarios/patient.toml"));
  const std::string why = pareto_refusal(planned().pareto_text, "pareto-other.toml", patient);
  EXPECT_TRUE(has(why, "pareto-other.toml:")) << why;
  EXPECT_TRUE(has(why, "scenario_hash: this Pareto set was planned for scenario \"phantom\"")) << why;
  EXPECT_TRUE(has(why, "refusing a path planned for another anatomy")) << why;
}

TEST(ParetoFile, GivenACandidatesStoredFigureTamperedWhenLoadedThenItIsRefusedNamingCandidateFigureAndBothValues) {
  const Planned& p = planned();
  const int i = 2;
  for (const char* key : {"closest_approach_mm", "length_mm", "entry_strain_mj", "max_curvature_per_m"}) {
    const std::string why = pareto_refusal(with_candidate_value(p.pareto_text, i, key, "1.2345"), "pareto-figure.toml");
    EXPECT_TRUE(has(why, "pareto-figure.toml:" + std::to_string(candidate_line_of(p.pareto_text, i, key)) + ":"))
        << key << ": " << why;
    EXPECT_TRUE(has(why, "candidate[3]." + std::string(key) + ": candidate 2: stored 1.2345, recomputed ")) << why;
    EXPECT_TRUE(has(why, "(a control point was moved, or the figure edited?)")) << why;
  }
}

TEST(ParetoFile, GivenACandidatesControlPointMovedTowardTheRodWhenLoadedThenItIsRefusedWithItsViolation) {
  const Planned& p = planned();
  const int i = 1;
  std::string t = p.pareto_text;
  const std::size_t row = t.find("], [", t.find("control_points_mm", candidate_at(t, i))) + 4;
  t = t.substr(0, row) + "200.0, -16.0, 130.0" + t.substr(t.find(']', row));
  const std::string why = pareto_refusal(t, "pareto-moved.toml");
  EXPECT_TRUE(has(why, "candidate 1: stored ")) << why;
  EXPECT_TRUE(has(why, "as it stands the path violates \"clearance\"")) << why;
}

TEST(ParetoFile, GivenNumbersOutOfTheirRangeWhenLoadedThenEachIsRefusedAtItsKeyWithTheRange) {
  const Planned& p = planned();
  const std::string n = std::to_string(p.r.front.size() - 1);
  struct Case {
    int candidate;
    const char *key, *value;
    std::string expect;
  };
  const Case cases[] = {
      {-1, "population", "7", "population: expected a whole number in [8, 1e+05], found 7"},
      {-1, "generations", "-1", "generations: expected a whole number in [0, 1e+06], found -1"},
      {-1, "evaluations", "1.5", "evaluations: expected a whole number in [0, 1e+11], found 1.5"},
      {-1, "seconds", "nan", "seconds: expected a value in [0, 1e+07] s, found nan"},
      {-1, "hypervolume_normalised", "2", "hypervolume_normalised: expected a value in [0, 1.5], found 2"},
      {-1, "chosen", "1000", "chosen: expected a value in [0, " + n + "] (a candidate's index), found 1000"},
      {0, "closest_approach_mm", "1e308", "candidate 0: expected a value in [-3500, 3500] mm, found 1e+308"},
      {3, "length_mm", "-1", "candidate[4].length_mm: candidate 3: expected a value in [0, 21000] mm, found -1"},
      {1, "entry_angle_deg", "181", "candidate 1: expected a value in [0, 180] deg, found 181"},
      {1, "index", "99999", "candidate[2].index: candidate 1: expected a whole number in [0, " + n + "], found 99999"},
  };
  for (const Case& c : cases) {
    const std::string why = pareto_refusal(with_candidate_value(p.pareto_text, c.candidate, c.key, c.value), "pareto-range.toml");
    EXPECT_TRUE(has(why, "pareto-range.toml:")) << c.key << ": " << why;
    EXPECT_TRUE(has(why, c.expect)) << c.key << ": " << why;
  }
}

TEST(ParetoFile, GivenACandidatePointOutsideTheBodyBoxWhenLoadedThenTheElementIsRefused) {
  const Planned& p = planned();
  std::string t = p.pareto_text;
  const std::size_t row = t.find("], [", t.find("control_points_mm", candidate_at(t, 0))) + 4;
  t = t.substr(0, row) + "5000.0, 0.0, 100.0" + t.substr(t.find(']', row));
  const std::string why = pareto_refusal(t, "pareto-box.toml");
  EXPECT_TRUE(has(why, "candidate[1].control_points_mm[2][1]: candidate 0: expected a value in [-1000, 1000] mm, found 5000"))
      << why;
}

TEST(ParetoFile, GivenCandidatesOutOfOrderOrNoneWhenLoadedThenTheFileIsRefused) {
  const Planned& p = planned();
  EXPECT_TRUE(has(pareto_refusal(with_candidate_value(p.pareto_text, 1, "index", "0"), "pareto-order.toml"),
                  "candidate[2].index: candidate 1: expected 1 (the candidates in order), found 0"));
  const std::string header = p.pareto_text.substr(0, p.pareto_text.find("\n[[candidate]]"));
  EXPECT_TRUE(has(pareto_refusal(header, "pareto-empty.toml"), "candidate: expected at least one [[candidate]] table"));
  EXPECT_TRUE(has(pareto_refusal(with_candidate_value(p.pareto_text, -1, "population", "8"), "pareto-pop.toml"),
                  "population: expected at least as many as the "));
}

TEST(ParetoFile, GivenAnUnknownKeyInACandidateWhenLoadedThenItIsRefused) {
  const Planned& p = planned();
  std::string t = p.pareto_text;
  t.insert(candidate_at(t, 2) + 1, "lenght_mm = 3\n");
  const std::string why = pareto_refusal(t, "pareto-typo.toml");
  EXPECT_TRUE(has(why, "candidate[3].lenght_mm: candidate 2: unknown key")) << why;
}

}  // namespace
}  // namespace pcnl::plan
