// The planner on distance fields (specs/imaging-anatomy.md §4.6, tests §7.12, §7.13): a
// synthetic labelmap built here at 1 mm — a "rib" tube (bone, margin 5 mm) across the straight
// line from the skin to a stone 90 mm deep, and a "colon" cylinder (bowel, margin 3 mm) beside
// it — through the EDT into class fields and ψ (int16, floor), in the image frame (the
// scenario's positions are metres of that frame). Truths are independent of the fields: the
// distance from a point to the union of a class's voxel cells (boxes), by brute force.
//   - the knee path of a plan is feasible and its brute-force clearance, 0.05 mm steps along the
//     spline, is ≥ tool radius + the class's margin for every class;
//   - with every obstacle removed (ψ = D_max everywhere) the front contains the straight EG;
//   - a mixed scenario (a convex sphere and the imaged classes) takes the minimum of both;
//   - a rigid transform of the whole problem leaves every clearance unchanged to 1e-9 mm;
//   - a path leaving the ROI is infeasible by more than any depth; a field that is not the
//     floor-rounded safety field, or a non-rigid frame, is refused; no heap once warm.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"
#include "src/plan/bspline.hpp"
#include "src/plan/path_bound.hpp"
#include "src/plan/planner.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::plan {
namespace {

constexpr double kMm = 1e-3;
constexpr int kNx = 81, kNy = 81, kNz = 111;  // 1 mm voxels, origin 0: x, y ∈ [0, 80], z ∈ [0, 110] mm
constexpr double kRibMargin = 5.0, kColonMargin = 3.0, kToolRadius = 0.5;  // [mm]

enum Label : std::uint8_t { kBackground = 0, kRib = 1, kColon = 2 };

/// The rib: a tube r 3 mm along x at y = 48, z = 60 (8 mm from the straight line x = y = 40);
/// the colon: a cylinder r 8 mm along z at x = 26, y = 40 (surface 6 mm from the line).
struct Anatomy {
  anatomy::Grid3 grid;
  std::vector<std::uint8_t> labels;
  Anatomy() {
    grid.dims = {kNx, kNy, kNz};
    labels.assign(grid.voxels(), kBackground);
    for (int k = 0; k < kNz; ++k)
      for (int j = 0; j < kNy; ++j)
        for (int i = 0; i < kNx; ++i) {
          if (std::hypot(j - 48.0, k - 60.0) <= 3.0) labels[grid.linear(i, j, k)] = kRib;
          if (std::hypot(i - 26.0, j - 40.0) <= 8.0) labels[grid.linear(i, j, k)] = kColon;
        }
  }
  std::vector<std::uint8_t> mask(Label l) const {
    std::vector<std::uint8_t> m(labels.size());
    for (std::size_t i = 0; i < m.size(); ++i) m[i] = labels[i] == l ? 1 : 0;
    return m;
  }
};

const Anatomy& anatomy_map() {
  static const Anatomy a;
  return a;
}

/// Fields 0 "bone", 1 "bowel" (class fields, role obstacle) and 2 "psi" (safety, margins folded).
std::shared_ptr<const anatomy::Sdf> imaged_sdf() {
  static const std::shared_ptr<const anatomy::Sdf> sdf = [] {
    const Anatomy& a = anatomy_map();
    anatomy::EdtOptions o;
    o.clamp_mm = 40.0;
    const anatomy::SignedDistance rib = anatomy::signed_distance(a.grid, a.mask(kRib), o);
    const anatomy::SignedDistance colon = anatomy::signed_distance(a.grid, a.mask(kColon), o);
    auto s = std::make_shared<anatomy::Sdf>();
    s->grid = a.grid;
    s->clamp_mm = o.clamp_mm;
    s->fields.push_back(anatomy::make_field("bone", rib.phi, anatomy::Encoding::int16));
    s->fields.back().tissue_class = static_cast<std::uint8_t>(TissueClass::bone);
    s->fields.push_back(anatomy::make_field("bowel", colon.phi, anatomy::Encoding::int16));
    s->fields.back().tissue_class = static_cast<std::uint8_t>(TissueClass::bowel);
    s->fields.push_back(
        anatomy::safety_field("psi", {&rib.phi, &colon.phi}, {kRibMargin, kColonMargin}, anatomy::Encoding::int16));
    return s;
  }();
  return sdf;
}

/// The skin at z = 105 mm over the line, the stone at z = 15 mm; `structures` are convex tables.
std::string scenario_text(const std::string& structures = "") {
  return R"([scenario]
name = "imaged"
[tool]
name = "needle"
radius_mm = 0.5
min_bend_radius_mm = 150
[skin]
center_mm = [40, 40, 105]
normal = [0, 0, 1]
u_axis = [1, 0, 0]
half_size_mm = [20, 20]
stiffness_n_per_mm = 0.5
max_stretch_mm = 6
[margins_mm]
bone = 5
organ = 3
vessel = 3
tissue_surface = 1
bowel = 3
[planner]
population = 60
generations = 60
[[entry]]
name = "E"
position_mm = [40, 40, 105]
[[target]]
name = "G"
kind = "stone"
position_mm = [40, 40, 15]
)" + structures;
}

Structure imaged(const std::string& name, TissueClass c, double margin_mm, int field) {
  Structure st;
  st.name = name, st.tissue = c, st.margin = margin_mm * kMm;
  st.imaged = true, st.role = anatomy::Role::obstacle, st.field = field;
  return st;
}

/// The scenario with the rib and colon imaged (plus `convex` structures from TOML).
Scenario imaged_scenario(const std::string& convex = "") {
  Scenario s = parse_scenario(scenario_text(convex), "imaged.toml");
  s.sdf = imaged_sdf();
  s.safety_field = 2;
  s.structures.push_back(imaged("rib", TissueClass::bone, kRibMargin, 0));
  s.structures.push_back(imaged("colon", TissueClass::bowel, kColonMargin, 1));
  return s;
}

const char* kSphere = "[[structure]]\nname = \"ball\"\nclass = \"organ\"\nshape = \"sphere\"\n"
                      "center_mm = [52, 40, 85]\nradius_mm = 4\n";

PlannerSettings quick(const Scenario& s) {
  PlannerSettings p = s.planner;
  p.population = 60, p.generations = 60;
  return p;
}

/// The boundary voxels of a label (a face neighbour is not the label): the nearest point of the
/// union of cells to an outside point lies on one of their cells.
std::vector<Vec3> boundary(Label l) {
  const Anatomy& a = anatomy_map();
  auto is = [&](int i, int j, int k) {
    return i >= 0 && j >= 0 && k >= 0 && i < kNx && j < kNy && k < kNz && a.labels[a.grid.linear(i, j, k)] == l;
  };
  std::vector<Vec3> out;
  for (int k = 0; k < kNz; ++k)
    for (int j = 0; j < kNy; ++j)
      for (int i = 0; i < kNx; ++i) {
        if (!is(i, j, k)) continue;
        if (!is(i - 1, j, k) || !is(i + 1, j, k) || !is(i, j - 1, k) || !is(i, j + 1, k) || !is(i, j, k - 1) ||
            !is(i, j, k + 1))
          out.push_back(Vec3(i, j, k));  // 1 mm voxels at origin 0: the centre in mm
      }
  return out;
}

/// [mm] the distance from p [mm] to the union of the cells (centre ± ½ mm boxes).
double cell_distance(const Vec3& p, const std::vector<Vec3>& centres) {
  double best = HUGE_VAL;
  for (const Vec3& c : centres) {
    const Vec3 d = ((p - c).cwiseAbs() - Vec3::Constant(0.5)).cwiseMax(0.0);
    best = std::min(best, d.squaredNorm());
  }
  return std::sqrt(best);
}

/// [mm] min over the spline, in steps ≤ 0.05 mm (the hodograph bound over the step count), of
/// the brute-force distance to a label's cells.
double brute_clearance(const std::vector<Vec3>& ctrl, Label l) {
  const std::vector<Vec3> cells = boundary(l);
  const BSpline c(ctrl);
  const double speed = hodograph_bound(ctrl.data(), static_cast<int>(ctrl.size())) / kMm;
  const int n = static_cast<int>(std::ceil(speed / 0.05));
  double best = HUGE_VAL;
  for (int i = 0; i <= n; ++i) best = std::min(best, cell_distance(c.point(i / double(n)) / kMm, cells));
  return best;
}

TEST(PlanSdf, GivenTheStraightLineGrazesTheRibWhenCheckedThenItViolatesTheRibsMarginOnly) {
  const Scenario s = imaged_scenario();
  const PathProblem pp(s, 0, 0, s.planner);
  const PathMetrics m = pp.metrics(pp.straight().data());
  EXPECT_FALSE(m.feasible);
  EXPECT_GT(m.constraints[0], 0.0) << "the line passes ~5 mm from the rib's cells, margin 5 + tool + grid";
  EXPECT_EQ(m.closest_structure, static_cast<int>(s.structures.size()) - 2) << "the rib";
  const double rib = brute_clearance(pp.control_points(pp.straight().data()), kRib);
  EXPECT_NEAR(m.closest_approach / kMm, rib - kToolRadius, 1.0) << "d_nom vs the cells, within a voxel";
  EXPECT_EQ(m.outside_samples, 0);
}

TEST(PlanSdf, GivenARibAcrossTheLineWhenPlannedThenTheKneePathKeepsEveryMarginByBruteForce) {
  const Scenario s = imaged_scenario();
  const PlanResult r = plan(s, -1, 0, quick(s), 2);
  ASSERT_FALSE(r.front.empty());
  const Candidate& knee = r.front[static_cast<std::size_t>(pick(r.front, PickMode::knee))];
  EXPECT_TRUE(knee.m.feasible);
  EXPECT_GE(knee.m.min_margin_slack, 0.0);
  const double rib = brute_clearance(knee.control, kRib), colon = brute_clearance(knee.control, kColon);
  std::printf("  [knee] %zu Pareto paths; rib %.3f mm (>= %.1f), colon %.3f mm (>= %.1f); certified slack %.3f mm, "
              "closest %.3f mm\n",
              r.front.size(), rib, kToolRadius + kRibMargin, colon, kToolRadius + kColonMargin,
              knee.m.min_margin_slack / kMm, knee.m.closest_approach / kMm);
  EXPECT_GE(rib, kToolRadius + kRibMargin);
  EXPECT_GE(colon, kToolRadius + kColonMargin);
  EXPECT_GE(rib - kToolRadius - kRibMargin, knee.m.min_margin_slack / kMm) << "certified ≤ true";
  for (const Candidate& c : r.front) EXPECT_TRUE(c.m.feasible);
  // The optimiser's own check on its 100 samples (+ E and G) certified the knee too.
  const CertifiedMinimum cert = PathProblem(s, -1, 0, quick(s)).imaged_certificate(knee.x.data());
  std::printf("  [knee] sparse certificate %.3f mm: %d bisection evaluations, deepest level %d\n", cert.value,
              cert.evaluations, cert.levels_used);
  EXPECT_GE(cert.value, 0.0);
  EXPECT_LE(cert.value, rib - kToolRadius - kRibMargin);
  EXPECT_LE(cert.value, colon - kToolRadius - kColonMargin);
}

TEST(PlanSdf, GivenEveryObstacleRemovedWhenPlannedThenTheFrontContainsTheStraightSegment) {
  Scenario s = parse_scenario(scenario_text(), "imaged.toml");
  auto sdf = std::make_shared<anatomy::Sdf>();
  sdf->grid = anatomy_map().grid;
  sdf->clamp_mm = 40.0;
  // What the importer writes with no obstacle voxel within D_max of the ROI.
  sdf->fields.push_back(anatomy::make_field("psi", std::vector<double>(sdf->grid.voxels(), 40.0), anatomy::Encoding::int16));
  sdf->fields.back().role = anatomy::FieldRole::safety;
  s.sdf = sdf, s.safety_field = 0;
  const PlanResult r = plan(s, 0, 0, quick(s), 2);
  ASSERT_FALSE(r.front.empty());
  double best = HUGE_VAL;
  for (const Candidate& c : r.front) {
    const Vec3 a = c.control.front(), b = c.control.back();
    double worst = 0;
    for (const Vec3& p : sample_path(c.control, 200)) {
      const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      worst = std::max(worst, (p - (a + t * (b - a))).norm());
    }
    best = std::min(best, worst);
  }
  EXPECT_LT(best, 1e-6);
  EXPECT_EQ(r.front[static_cast<std::size_t>(pick(r.front, PickMode::shortest))].m.proximity, 0.0);
}

TEST(PlanSdf, GivenAConvexSphereAndImagedClassesWhenCheckedThenEveryClearanceIsTheMinimumOfBoth) {
  const Scenario both = imaged_scenario(kSphere);
  const Scenario image = imaged_scenario();
  const Scenario convex = parse_scenario(scenario_text(kSphere), "imaged.toml");
  const PathProblem pb(both, -1, 0, both.planner), pi(image, -1, 0, image.planner), pc(convex, -1, 0, convex.planner);
  int sphere_closest = 0, imaged_closest = 0;
  for (int trial = 0; trial < 8; ++trial) {
    std::vector<double> x = pb.straight();
    x[0] = 0.004 * (trial % 4), x[1] = -0.002 * trial;  // the entry on the patch
    x[3] = 0.003 * (trial % 3);                         // the first free point sideways
    double f[kPathObjectives], gb[kPathConstraints], gi[kPathConstraints], gc[kPathConstraints];
    pb.evaluate(x.data(), f, gb), pi.evaluate(x.data(), f, gi), pc.evaluate(x.data(), f, gc);
    EXPECT_NEAR(gb[0], std::max(gi[0], gc[0]), 1e-9) << "trial " << trial;
    const PathMetrics mb = pb.metrics(x.data()), mi = pi.metrics(x.data()), mc = pc.metrics(x.data());
    EXPECT_NEAR(mb.min_margin_slack, std::min(mi.min_margin_slack, mc.min_margin_slack), 1e-15) << "trial " << trial;
    EXPECT_EQ(mb.closest_approach, std::min(mi.closest_approach, mc.closest_approach)) << "trial " << trial;
    const bool sphere = mc.closest_approach <= mi.closest_approach;
    const std::string expect = sphere ? "ball" : image.structures[static_cast<std::size_t>(mi.closest_structure)].name;
    EXPECT_EQ(both.structures[static_cast<std::size_t>(mb.closest_structure)].name, expect) << "trial " << trial;
    EXPECT_LE(mb.proximity, mi.proximity + mc.proximity + 1e-12) << "the integrand is the nearer one's";
    EXPECT_GE(mb.proximity, std::max(mi.proximity, mc.proximity) - 1e-12);
    (sphere ? sphere_closest : imaged_closest) += 1;
  }
  EXPECT_GT(sphere_closest + imaged_closest, 0);
  std::printf("  [mixed] closest: sphere in %d trials, imaged in %d\n", sphere_closest, imaged_closest);
}

/// Every position and direction of s moved by T (SI), as registration would place a copy.
Scenario moved(const Scenario& s, const reg::Rigid& t) {
  Scenario out = s;
  for (Entry& e : out.entries) e.position = t(e.position);
  for (Target& g : out.targets) g.position = t(g.position), g.approach_axis = t.rotation * g.approach_axis;
  out.skin.center = t(out.skin.center);
  out.skin.normal = t.rotation * out.skin.normal;
  out.skin.u_axis = t.rotation * out.skin.u_axis;
  out.skin.v_axis = t.rotation * out.skin.v_axis;
  return out;
}

TEST(PlanSdf, GivenARigidTransformOfTheWholeProblemWhenCheckedThenClearancesAreUnchangedTo1e9) {
  const Scenario s = imaged_scenario();
  reg::Rigid t;
  t.rotation = Eigen::AngleAxisd(0.83, Vec3(0.3, -0.7, 0.4).normalized()).toRotationMatrix();
  t.translation = Vec3(0.21, -0.13, 0.35);
  const Scenario b = moved(s, t);
  const PathProblem pi(s, -1, 0, s.planner), pb(b, -1, 0, b.planner, t);
  // Entries off the patch centre: the straight EG is then not along the skin normal, where
  // decode's lateral axes fall back to a fixed axis (not turned with the problem).
  for (int trial = 1; trial <= 6; ++trial) {
    std::vector<double> x = pi.straight();
    x[0] = 0.003 * trial, x[1] = -0.0015 * trial, x[4] = 0.002 * (trial % 3);
    double fi[kPathObjectives], fb[kPathObjectives], gi[kPathConstraints], gb[kPathConstraints];
    pi.evaluate(x.data(), fi, gi), pb.evaluate(x.data(), fb, gb);
    EXPECT_NEAR(gb[0], gi[0], 1e-9) << "clearance constraint [mm], trial " << trial;
    EXPECT_NEAR(fb[1], fi[1], 1e-9 * (1 + fi[1])) << "proximity, trial " << trial;
    const PathMetrics mi = pi.metrics(x.data()), mb = pb.metrics(x.data());
    EXPECT_NEAR(mb.min_margin_slack / kMm, mi.min_margin_slack / kMm, 1e-9) << "trial " << trial;
    EXPECT_NEAR(mb.closest_approach / kMm, mi.closest_approach / kMm, 1e-9) << "trial " << trial;
    EXPECT_EQ(mb.closest_structure, mi.closest_structure);
    EXPECT_EQ(mb.feasible, mi.feasible);
  }
}

TEST(PlanSdf, GivenAPathLeavingTheRoiWhenCheckedThenItIsInfeasibleByMoreThanAnyDepth) {
  const Scenario s = imaged_scenario();
  const PathProblem pp(s, 0, 0, s.planner);
  std::vector<Vec3> ctrl = pp.control_points(pp.straight().data());
  ctrl[2] += Vec3(0.120, 0, 0);  // the middle control point 120 mm to the side: beyond x = 80 mm
  const PathMetrics m = pp.metrics_of(ctrl);
  EXPECT_GT(m.outside_samples, 0);
  EXPECT_FALSE(m.feasible);
  EXPECT_GE(m.constraints[0], kOutsideMm) << "worse than the deepest point inside any obstacle";
}

TEST(PlanSdf, GivenAFieldThatIsNotTheSafetyFieldWhenTheProblemIsBuiltThenItIsRefused) {
  Scenario s = imaged_scenario();
  s.safety_field = 0;  // the bone class field: no margins folded in
  EXPECT_THROW(PathProblem(s, 0, 0, s.planner), std::invalid_argument);
  s.safety_field = 3;  // past the last field
  EXPECT_THROW(PathProblem(s, 0, 0, s.planner), anatomy::SdfError);
  s.safety_field = 2;
  reg::Rigid scaled;
  scaled.rotation *= 1.001;  // not a rotation: distances would change
  EXPECT_THROW(PathProblem(s, 0, 0, s.planner, scaled), anatomy::SdfError);
}

TEST(PlanSdf, GivenImagedAnatomyWhenEvaluatedThenNoHeapAllocationOnceWarm) {
  const Scenario s = imaged_scenario(kSphere);
  const PathProblem pp(s, -1, 0, s.planner);
  std::vector<double> x = pp.straight();
  double f[kPathObjectives], g[kPathConstraints];
  pp.evaluate(x.data(), f, g);
  pcnl::testing::AllocationScope scope;
  for (int k = 0; k < 100; ++k) {
    x[3] = 0.0002 * k;  // through the rib's margin and out: bisection runs on some
    pp.evaluate(x.data(), f, g);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace pcnl::plan
