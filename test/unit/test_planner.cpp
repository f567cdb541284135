// The access-path planner: scenario files and their errors, the objectives against closed
// forms, the sanity property (nothing in the way: the straight segment is on the front),
// constraint handling around an obstacle, determinism, the surgeon's choice, and path files
// tied to their scenario by its hash.
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/plan/bspline.hpp"
#include "src/plan/planner.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::plan {
namespace {

using pcnl::testing::replaced;
using pcnl::testing::repo_path;
using pcnl::testing::repo_text;

std::string error_of(const std::string& text) {
  try {
    parse_scenario(text, "scn.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

/// A bare scenario: skin at z = 140 mm, one entry, one target 80 mm below, and `structures`.
std::string bare(const std::string& structures, const std::string& target = "[200, 0, 60]") {
  return R"([scenario]
name = "bare"
[tool]
name = "needle"
radius_mm = 0.5
min_bend_radius_mm = 150
[skin]
center_mm = [200, 0, 140]
normal = [0, 0, 1]
u_axis = [1, 0, 0]
half_size_mm = [30, 30]
stiffness_n_per_mm = 0.5
max_stretch_mm = 6
[margins_mm]
bone = 5
organ = 3
vessel = 3
tissue_surface = 1
[planner]
population = 60
generations = 60
[[entry]]
name = "E"
position_mm = [200, 0, 140]
[[target]]
name = "G"
kind = "stone"
position_mm = )" +
         target + "\n" + structures;
}

PlannerSettings quick(const Scenario& s, int pop = 60, int gens = 60) {
  PlannerSettings p = s.planner;
  p.population = pop, p.generations = gens;
  return p;
}

double max_deviation_from_segment(const std::vector<Vec3>& ctrl) {
  const Vec3 a = ctrl.front(), b = ctrl.back();
  double worst = 0;
  for (const Vec3& p : sample_path(ctrl, 200)) {
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    worst = std::max(worst, (p - (a + t * (b - a))).norm());
  }
  return worst;
}

// ------------------------------------------------------------------ scenario files

TEST(Scenario, LoadsBothShippedScenariosInSiUnits) {
  const Scenario ph = load_scenario(repo_path("config/scenarios/phantom.toml"));
  EXPECT_EQ(ph.name, "phantom");
  EXPECT_GE(ph.targets.size(), 3u);
  EXPECT_GE(ph.entries.size(), 2u);
  EXPECT_NEAR(ph.tool.radius, 0.64e-3, 1e-12);
  EXPECT_NEAR(ph.tool.max_curvature, 1 / 0.150, 1e-9);
  EXPECT_NEAR(ph.skin.stiffness, 400.0, 1e-9);  // N/m
  const Scenario pt = load_scenario(repo_path("config/scenarios/patient.toml"));
  bool classes[4] = {};  // the convex scenarios' classes: bone, organ, vessel, tissue_surface
  bool hull = false, ellipsoid = false, capsule = false, box = false;
  for (const Structure& s : pt.structures) {
    if (static_cast<int>(s.tissue) < 4) classes[static_cast<int>(s.tissue)] = true;
    hull |= s.region.shape == safety::Shape::hull;
    ellipsoid |= s.region.shape == safety::Shape::ellipsoid;
    capsule |= s.region.shape == safety::Shape::capsule;
    box |= s.region.shape == safety::Shape::box;
  }
  for (bool c : classes) EXPECT_TRUE(c) << "every tissue class appears in the patient scenario";
  EXPECT_TRUE(hull && ellipsoid && capsule && box);
  for (const char* n : {"rib 11", "rib 12", "pleura", "colon", "liver", "renal artery", "renal vein"}) {
    bool found = false;
    for (const Structure& s : pt.structures) found |= s.name == n;
    EXPECT_TRUE(found) << n;
  }
  EXPECT_NE(ph.hash, pt.hash);
}

TEST(Scenario, EveryEntryAndTargetIsWithinTheArmsReach) {
  const auto& rc = pcnl::testing::robot_config();
  const kin::RcmIk ik(rc.chain, *rc.find_limits("default"), rc.ik);
  for (const char* f : {"config/scenarios/phantom.toml", "config/scenarios/patient.toml"}) {
    const Scenario s = load_scenario(repo_path(f));
    for (const Entry& e : s.entries) {
      for (const Target& t : s.targets) {
        std::string why;
        EXPECT_EQ(first_unreachable(ik, e.position,
                                    sample_path({e.position, e.position + 0.25 * (t.position - e.position),
                                                 e.position + 0.5 * (t.position - e.position),
                                                 e.position + 0.75 * (t.position - e.position), t.position},
                                                10),
                                    &why),
                  -1)
            << f << ": " << e.name << " -> " << t.name << ": " << why;
      }
    }
  }
  // And a target 1 m away is not.
  const Scenario s = load_scenario(repo_path("config/scenarios/phantom.toml"));
  EXPECT_EQ(first_unreachable(ik, s.entries[0].position, {Vec3(1.2, 0, 0.06)}), 0);
}

TEST(Scenario, TheHashFollowsTheAnatomyNotTheComments) {
  const std::string t = repo_text("config/scenarios/phantom.toml");
  const std::uint64_t h = parse_scenario(t, "a.toml").hash;
  EXPECT_EQ(parse_scenario("# another comment\n" + t, "b.toml").hash, h);
  EXPECT_EQ(parse_scenario(replaced(t, "generations = 250", "generations = 10"), "c.toml").hash, h)
      << "planner settings do not change the anatomy";
  EXPECT_NE(parse_scenario(replaced(t, "radius_mm = 5\n", "radius_mm = 5.5\n"), "d.toml").hash, h);
  EXPECT_NE(parse_scenario(replaced(t, "position_mm = [196, -34, 58]", "position_mm = [196, -34, 59]"), "e.toml").hash, h);
  EXPECT_EQ(hash_hex(0x1234).size(), 16u);
}

TEST(Scenario, EveryBrokenFileGetsAMessageNamingFileKeyAndLine) {
  const std::string ok = bare(R"([[structure]]
name = "rib"
class = "bone"
shape = "capsule"
from_mm = [150, 30, 110]
to_mm = [250, 30, 110]
radius_mm = 5
)");
  ASSERT_EQ(error_of(ok), "(no error)");
  struct Broken {
    std::string text;
    const char* expect;
  };
  const Broken cases[] = {
      {replaced(ok, "shape = \"capsule\"", "shape = \"cone\""),
       "structure[1].shape: expected \"sphere\", \"box\", \"capsule\", \"cylinder\", \"ellipsoid\" or \"hull\", found \"cone\""},
      {replaced(ok, "class = \"bone\"", "class = \"cartilage\""),
       "structure[1].class: expected one of \"bone\", \"organ\", \"vessel\", \"tissue_surface\", \"bowel\", \"collecting_system\", \"stone\", \"kidney\", \"body\", \"soft_tissue\" (or \"lung_pleura\"), found \"cartilage\""},
      {replaced(ok, "position_mm = [200, 0, 140]", "position_mm = [200, 0, 150]"),
       "entry[1].position_mm: expected a point on the skin plane (within 1 mm), found it 10 mm off"},
      {replaced(ok, "position_mm = [200, 0, 140]", "position_mm = [240, 0, 140]"),
       "entry[1].position_mm: expected a point inside the skin patch (half_size_mm), found it at u = 40 mm"},
      {replaced(ok, "position_mm = [200, 0, 60]", "position_mm = [200, 30, 110]"),
       "target[1].position_mm: expected a point clear of every obstacle by its margin, found it inside \"rib\" (bone, margin 5 "
       "mm)"},
      {replaced(ok, "position_mm = [200, 0, 60]", "position_mm = [200, 22, 110]"),
       "found it 2.5 mm from \"rib\" (bone, margin 5 mm)"},
      {replaced(ok, "position_mm = [200, 0, 60]", "position_mm = [200, 0, 138]"),
       "target[1].position_mm: expected a point at least 5 mm under the skin, found it 2 mm under"},
      {replaced(ok, "kind = \"stone\"", "kind = \"pebble\""), "target[1].kind: expected \"stone\" or \"calyx\""},
      {replaced(ok, "min_bend_radius_mm = 150", "min_bend_radius_mm = 1"),
       "tool.min_bend_radius_mm: expected a value in [10, 1e+07] mm, found 1"},
      {replaced(ok, "population = 60", "population = 61"), "planner.population: expected an even number, found 61"},
      {replaced(ok, "[planner]", "[planner]\nsamples = 50"), "planner.samples: expected a multiple of 4"},
      {replaced(ok, "normal = [0, 0, 1]", "normal = [0, 0, 0]"), "skin.normal: expected a non-zero direction"},
      {replaced(ok, "u_axis = [1, 0, 0]", "u_axis = [0, 0, 1]"), "skin.u_axis: expected a direction in the skin plane"},
      {replaced(ok, "name = \"E\"", "name = \"E\"\ncolour = \"red\""), "entry[1].colour: unknown key"},
      {replaced(ok, "[[entry]]\nname = \"E\"\nposition_mm = [200, 0, 140]\n", ""), "entry: expected at least one [[entry]]"},
      {ok + "[[structure]]\nname = \"rib\"\nclass = \"bone\"\nshape = \"sphere\"\ncenter_mm = [100, 0, 0]\nradius_mm = 1\n",
       "structure[2].name: expected a unique structure name, found \"rib\" twice"},
      {ok + "[[structure]]\nname = \"flat\"\nclass = \"bone\"\nshape = \"hull\"\n"
            "points_mm = [[0, 0, 0], [10, 0, 0], [0, 10, 0], [10, 10, 0]]\n",
       "structure[2].points_mm: expected points spanning a volume, found them in one plane"},
      {ok +
           "[[structure]]\nname = \"few\"\nclass = \"bone\"\nshape = \"hull\"\npoints_mm = [[0, 0, 0], [10, 0, 0], [0, 10, 0]]\n",
       "structure[2].points_mm: expected an array of 4 to 32 rows of 3 numbers, found 3 rows"},
      {ok + "[[structure]]\nname = \"bad\"\nclass = \"bone\"\nshape = \"hull\"\n"
            "points_mm = [[0, 0, 0], [10, 0, 0], [0, 10], [0, 0, 10]]\n",
       "structure[2].points_mm: row 3: expected an array of 3 numbers, found an array of 2 elements"},
      {ok + "[[structure]]\nname = \"egg\"\nclass = \"organ\"\nshape = \"ellipsoid\"\ncenter_mm = [0, 0, 0]\nsemi_axes_mm = [1, "
            "-2, 3]\n",
       "structure[2].semi_axes_mm[2]: expected a value in [0.5, 800] mm, found -2"},
  };
  for (const Broken& b : cases) {
    const std::string msg = error_of(b.text);
    EXPECT_NE(msg.find(b.expect), std::string::npos) << "got: " << msg;
    EXPECT_EQ(msg.rfind("scn.toml:", 0), 0u) << "no file:line in: " << msg;
  }
}

// ------------------------------------------------------------------ objectives

TEST(PathObjectives, TheStraightSegmentHasZeroBendingZeroStretchAndLengthEG) {
  const Scenario s = parse_scenario(bare(""), "bare.toml");
  const PathProblem pp(s, 0, 0, s.planner);
  const std::vector<double> x = pp.straight();
  double f[kPathObjectives], g[kPathConstraints];
  pp.evaluate(x.data(), f, g);
  EXPECT_NEAR(f[0], 0.0, 1e-12);
  EXPECT_EQ(f[1], 0.0) << "no obstacle";
  EXPECT_NEAR(f[2], 0.0, 1e-15);
  EXPECT_NEAR(f[3], 0.080, 1e-9) << "length = |EG|";
  for (double v : g) EXPECT_LE(v, 0.0);
  const PathMetrics m = pp.metrics(x.data());
  EXPECT_TRUE(m.feasible);
  EXPECT_NEAR(m.length, 0.080, 1e-9);
  EXPECT_NEAR(m.entry_angle, 0.0, 1e-12) << "straight down the normal";
}

TEST(PathObjectives, ClosestApproachAndProximityMatchAClosedForm) {
  // A sphere of radius 10 mm centred 20 mm beside the straight path: the tool (0.5 mm) passes
  // 9.5 mm from its surface.
  const Scenario s = parse_scenario(bare("[[structure]]\nname = \"ball\"\nclass = \"organ\"\nshape = \"sphere\"\n"
                                         "center_mm = [220, 0, 100]\nradius_mm = 10\n"),
                                    "bare.toml");
  const PathProblem pp(s, 0, 0, s.planner);
  const std::vector<double> x = pp.straight();
  const PathMetrics m = pp.metrics(x.data(), 4000);
  EXPECT_NEAR(m.closest_approach, 0.0095, 1e-7);
  EXPECT_EQ(m.closest_structure, 0);
  // ∫ (d_i / c(s) − 1)² ds over the stretch where c < d_i = 15 mm, by quadrature here.
  double expect = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double z = 0.140 - 0.080 * (i + 0.5) / n;
    const double c = std::hypot(0.020, z - 0.100) - 0.010 - 0.0005;
    if (c < 0.015) expect += std::pow(0.015 / c - 1, 2) * 0.080 / n;
  }
  EXPECT_NEAR(m.proximity, expect, 1e-3 * expect);
  double f[kPathObjectives], g[kPathConstraints];
  pp.evaluate(x.data(), f, g);
  EXPECT_NEAR(f[1], expect, 0.02 * expect) << "100 Gauss–Legendre samples";
}

/// Every figure of two PathMetrics, bit for bit.
void expect_identical(const PathMetrics& a, const PathMetrics& b, const std::string& what) {
  EXPECT_EQ(a.bending_energy, b.bending_energy) << what;
  EXPECT_EQ(a.max_curvature, b.max_curvature) << what;
  EXPECT_EQ(a.proximity, b.proximity) << what;
  EXPECT_EQ(a.closest_approach, b.closest_approach) << what;
  EXPECT_EQ(a.closest_structure, b.closest_structure) << what;
  EXPECT_EQ(a.min_margin_slack, b.min_margin_slack) << what;
  EXPECT_EQ(a.entry_stretch, b.entry_stretch) << what;
  EXPECT_EQ(a.length, b.length) << what;
  EXPECT_EQ(a.violation, b.violation) << what;
  EXPECT_EQ(a.feasible, b.feasible) << what;
  for (int k = 0; k < kPathConstraints; ++k) EXPECT_EQ(a.constraints[k], b.constraints[k]) << what << " g" << k;
}

TEST(PathObjectives, TheCulledDenseCheckGivesExactlyTheFiguresOfEveryDistance) {
  // Random paths through the shipped anatomies, from every entry to every target, many of them
  // grazing or crossing structures: skipping a structure on its bound changes no bit.
  std::mt19937 rng(17);
  for (const char* file : {"config/scenarios/phantom.toml", "config/scenarios/patient.toml"}) {
    const Scenario s = load_scenario(repo_path(file));
    int infeasible = 0, near = 0;
    for (int e = 0; e < static_cast<int>(s.entries.size()); ++e) {
      for (int t = 0; t < static_cast<int>(s.targets.size()); ++t) {
        const PathProblem pp(s, e, t, s.planner);
        const opt::Problem prob = pp.problem();
        for (int trial = 0; trial < 12; ++trial) {
          std::vector<double> x(static_cast<std::size_t>(pp.variables()));
          for (std::size_t i = 0; i < x.size(); ++i) {
            x[i] = std::uniform_real_distribution<double>(prob.lower[i], prob.upper[i])(rng) * (trial % 3) / 2.0;
          }
          const std::vector<Vec3> ctrl = pp.control_points(x.data());
          const PathMetrics culled = pp.metrics_of(ctrl, 2000, PathProblem::Cull::bounded);
          const PathMetrics every = pp.metrics_of(ctrl, 2000, PathProblem::Cull::none);
          expect_identical(culled, every,
                           std::string(file) + " entry " + std::to_string(e) + " target " + std::to_string(t) + " trial " +
                               std::to_string(trial));
          infeasible += every.feasible ? 0 : 1;
          near += every.closest_approach < s.planner.influence ? 1 : 0;
        }
      }
    }
    EXPECT_GT(infeasible, 0) << file << ": some paths must cross a margin";
    EXPECT_GT(near, 0) << file << ": some paths must pass within the influence distance";
  }
}

TEST(PathObjectives, TheEntryStretchIsWhereTheTangentCrossesTheSkin) {
  // Bend the path sideways: the tangent at the tip no longer passes through E.
  const Scenario s = parse_scenario(bare(""), "bare.toml");
  const PathProblem pp(s, 0, 0, s.planner);
  std::vector<double> x = pp.straight();
  x[1] = 0.010;  // first interior point 10 mm sideways
  const PathMetrics m = pp.metrics(x.data(), 4000);
  // Independent check: the largest |X − E| over a fine sweep, X the tangent's skin crossing.
  const std::vector<Vec3> ctrl = pp.control_points(x.data());
  const BSpline c(ctrl);
  double worst = 0;
  for (int i = 1; i <= 4000; ++i) {
    const double u = i / 4000.0;
    const Vec3 p = c.point(u), d = c.d1(u);
    const Vec3 X = p - ((p.z() - 0.140) / d.z()) * d;
    worst = std::max(worst, (X - ctrl.front()).norm());
  }
  EXPECT_GT(worst, 1e-3);
  EXPECT_NEAR(m.entry_stretch, worst, 1e-5);
  EXPECT_NEAR(m.entry_strain, 0.5 * 500.0 * worst * worst, 1e-6);
  EXPECT_GT(m.bending_energy, 0.0);
  EXPECT_GT(m.length, 0.080);
}

TEST(PathObjectives, EvaluationPerformsNoHeapAllocationOnceWarm) {
  const Scenario s = load_scenario(repo_path("config/scenarios/patient.toml"));
  const PathProblem pp(s, 0, 0, s.planner);
  std::vector<double> x = pp.straight();
  double f[kPathObjectives], g[kPathConstraints];
  pp.evaluate(x.data(), f, g);
  pcnl::testing::AllocationScope scope;
  for (int k = 0; k < 100; ++k) {
    x[1] = 0.0002 * k;
    pp.evaluate(x.data(), f, g);
  }
  EXPECT_EQ(scope.count(), 0u);
}

// ------------------------------------------------------------------ planning

TEST(Planner, WithNothingInTheWayTheFrontContainsTheStraightSegment) {
  const Scenario s = parse_scenario(bare("", "[215, -20, 62]"), "bare.toml");
  const PlanResult r = plan(s, 0, 0, quick(s), 2);
  ASSERT_FALSE(r.front.empty());
  double best = 1e9;
  for (const Candidate& c : r.front) best = std::min(best, max_deviation_from_segment(c.control));
  EXPECT_LT(best, 1e-6) << "the straight segment EG dominates every bent path here";
  const int k = pick(r.front, PickMode::knee);
  EXPECT_LT(max_deviation_from_segment(r.front[static_cast<std::size_t>(k)].control), 1e-6);
}

TEST(Planner, AnObstacleOnTheStraightLineIsAvoidedByItsMargin) {
  const Scenario s = load_scenario(repo_path("config/scenarios/phantom.toml"));
  const PathProblem pp(s, 0, 0, s.planner);
  double f[kPathObjectives], g[kPathConstraints];
  pp.evaluate(pp.straight().data(), f, g);
  EXPECT_GT(g[0], 0.0) << "the straight line to the lower pole passes the rod too close";
  const PlanResult r = plan(s, 0, 0, quick(s, 100, 150), 2);
  ASSERT_GE(r.front.size(), 10u);
  for (const Candidate& c : r.front) {
    // Densely re-checked (2000 samples): every candidate keeps every margin, everywhere.
    EXPECT_TRUE(c.m.feasible) << "violation " << c.m.violation;
    EXPECT_GE(c.m.min_margin_slack, 0.0);
    EXPECT_GT(max_deviation_from_segment(c.control), 1e-4);
    EXPECT_EQ(c.control.front(), s.entries[0].position);
    EXPECT_EQ(c.control.back(), s.targets[0].position);
  }
  // The extremes are what they say.
  const int safest = pick(r.front, PickMode::safest), shortest = pick(r.front, PickMode::shortest);
  for (const Candidate& c : r.front) {
    EXPECT_LE(c.m.closest_approach, r.front[static_cast<std::size_t>(safest)].m.closest_approach);
    EXPECT_GE(c.m.length, r.front[static_cast<std::size_t>(shortest)].m.length);
  }
}

TEST(Planner, IsDeterministicForASeedWhateverTheThreadCount) {
  const Scenario s = load_scenario(repo_path("config/scenarios/patient.toml"));
  const PlanResult a = plan(s, 0, 0, quick(s, 40, 30), 1), b = plan(s, 0, 0, quick(s, 40, 30), 2);
  ASSERT_EQ(a.front.size(), b.front.size());
  for (std::size_t i = 0; i < a.front.size(); ++i) EXPECT_EQ(a.front[i].x, b.front[i].x);
  PlannerSettings other = quick(s, 40, 30);
  other.seed = 2;
  const PlanResult c = plan(s, 0, 0, other, 2);
  EXPECT_TRUE(c.front.size() != a.front.size() || c.front[0].x != a.front[0].x);
}

TEST(Planner, ReportsTheLeastViolationWhenNothingIsFeasible) {
  // A target walled in by a box that leaves 1 mm less than the margin: nothing can pass.
  const Scenario s = parse_scenario(bare("[[structure]]\nname = \"plate\"\nclass = \"bone\"\nshape = \"box\"\n"
                                         "center_mm = [200, 0, 100]\nhalf_extents_mm = [80, 80, 2]\n"),
                                    "bare.toml");
  const PlanResult r = plan(s, 0, 0, quick(s, 20, 10), 2);
  EXPECT_TRUE(r.front.empty());
  EXPECT_GT(r.least_violation[0], 0.0) << "clearance";
}

// ------------------------------------------------------------------ choice

std::vector<Candidate> toy_front() {
  // Four candidates on objectives (smoothness, proximity, strain, length); closest approach
  // and length also in the metrics.
  const double f[4][4] = {{0, 10, 5, 0.10}, {1, 0, 5, 0.12}, {0.4, 4, 0, 0.11}, {0.5, 5, 2.5, 0.105}};
  const double closest[4] = {0.004, 0.012, 0.006, 0.008};
  std::vector<Candidate> v(4);
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) v[static_cast<std::size_t>(i)].f[static_cast<std::size_t>(k)] = f[i][k];
    v[static_cast<std::size_t>(i)].m.closest_approach = closest[i];
    v[static_cast<std::size_t>(i)].m.length = f[i][3];
  }
  return v;
}

TEST(Pick, KneeWeightsAndExtremes) {
  const auto v = toy_front();
  EXPECT_EQ(pick(v, PickMode::knee), 2) << "normalised: (0.4, 0.4, 0, 0.5) is nearest the ideal point";
  EXPECT_EQ(pick(v, PickMode::safest), 1);
  EXPECT_EQ(pick(v, PickMode::shortest), 0);
  EXPECT_EQ(pick(v, PickMode::weights, {0, 1, 0, 0}), 1);
  EXPECT_EQ(pick(v, PickMode::weights, {0, 0, 1, 0}), 2);
  EXPECT_EQ(pick(v, PickMode::weights, {1, 0, 0, 1}), 0);
  EXPECT_EQ(pick(v, PickMode::index, {}, 2), 2);
  EXPECT_THROW(pick(v, PickMode::index, {}, 4), std::invalid_argument);
  EXPECT_THROW(pick(v, PickMode::weights, {0, 0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(pick(v, PickMode::weights, {1, -1, 0, 0}), std::invalid_argument);
  EXPECT_THROW(pick({}, PickMode::knee), std::invalid_argument);
}

// ------------------------------------------------------------------ path files

TEST(PathFile, RoundTripsAndIsRefusedForAnotherAnatomy) {
  const Scenario s = load_scenario(repo_path("config/scenarios/phantom.toml"));
  const PlanResult r = plan(s, 0, 0, quick(s, 40, 40), 2);
  ASSERT_FALSE(r.front.empty());
  const std::string dir = ::testing::TempDir();
  const std::string file = dir + "/path-roundtrip.toml";
  write_path_file(file, s, r, 0, "index 0");
  write_pareto_file(dir + "/pareto-roundtrip.toml", s, r, 0);
  const PlannedPath p = load_path_file(file, s);
  ASSERT_EQ(p.control.size(), r.front[0].control.size());
  for (std::size_t i = 0; i < p.control.size(); ++i) EXPECT_LT((p.control[i] - r.front[0].control[i]).norm(), 1e-12);
  EXPECT_EQ(p.scenario_hash, hash_hex(s.hash));
  EXPECT_EQ(p.target, s.targets[0].name);
  EXPECT_NEAR(p.m.closest_approach, r.front[0].m.closest_approach, 1e-12);

  // Another anatomy: the patient, and the phantom with its rod moved by a millimetre.
  const Scenario other = load_scenario(repo_path("config/scenarios/patient.toml"));
  const Scenario moved = parse_scenario(
      replaced(repo_text("config/scenarios/phantom.toml"), "from_mm = [150, -16, 126]", "from_mm = [150, -16, 127]"),
      "moved.toml");
  for (const Scenario* o : {&other, &moved}) {
    try {
      load_path_file(file, *o);
      ADD_FAILURE() << "a path for another anatomy was accepted";
    } catch (const config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("scenario_hash: this path was planned for scenario \"phantom\""), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("refusing"), std::string::npos);
    }
  }
  // A path whose last point was edited off its target is refused too.
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string t = ss.str();
  const auto row = t.find("]]", t.find("control_points_mm"));
  const auto at = t.rfind("[", row);
  ASSERT_NE(row, std::string::npos);
  t.replace(at, row - at, "[196, -34, 60");  // the target is at z = 58 mm
  std::ofstream(dir + "/path-edited.toml") << t;
  try {
    load_path_file(dir + "/path-edited.toml", s);
    ADD_FAILURE() << "an edited path was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("control_points_mm: expected the last point on target"), std::string::npos)
        << e.what() << "\n"
        << t;
  }
}

}  // namespace
}  // namespace pcnl::plan
