// Planning on the synthetic patient's images (specs/imaging-anatomy.md §7.11, §7.12): the phantom at
// 2 mm (default and retrorenal colon), imported into distance fields, loaded as its scenario,
// planned; the knee path's clearance checked by brute force — every 0.05 mm along the spline,
// the exact distance from the point to every voxel cell of every obstacle label — against the
// tool's radius plus the structure's margin; and the targets and the entry patch the loader took
// from the voxels against truth.json (the stone's centroid within half a voxel, the branched
// stone's point inside it, the calyx's approach within 10° of the infundibulum, the patch normal
// within 5° of the skin's). The check never reads the distance fields: a
// wrong field, a wrong bound or a wrong label table would show here.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/anatomy/label_table.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "tools/imaging/import.hpp"
#include "tools/pcnl-phantom/phantom.hpp"

namespace pcnl {
namespace {

using anatomy::Vec3;

struct Obstacle {
  std::string name;
  std::uint16_t label = 0;
  double margin_mm = 0;
};

/// The smallest distance [mm] from p to a cell of `label` (cells are the boxes centre ± ½h of an
/// axis-aligned grid: the phantom's default variants).
double cell_distance(const anatomy::LabelVolume& v, std::uint16_t label, const Vec3& p) {
  const anatomy::Grid3& g = v.grid;
  const Vec3 h = g.spacing();
  double best = std::numeric_limits<double>::infinity();
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        if (v.values[g.linear(i, j, k)] != label) continue;
        const Vec3 c = g.to_lps(Vec3(double(i), double(j), double(k)));
        const Vec3 d = ((p - c).cwiseAbs() - h / 2).cwiseMax(0.0);
        best = std::min(best, d.norm());
      }
  return best;
}

/// The three numbers after `"key": [` in truth.json's text, after the first occurrence of `after`.
Vec3 truth_vec(const std::string& text, const std::string& after, const std::string& key) {
  const std::size_t from = text.find(after);
  const std::string tail = text.substr(from == std::string::npos ? 0 : from);
  std::smatch m;
  const std::regex re("\"" + key + "\": \\[([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+)\\]");
  if (!std::regex_search(tail, m, re)) ADD_FAILURE() << "truth.json: no " << key << " after " << after;
  return m.size() == 4 ? Vec3(std::stod(m[1]), std::stod(m[2]), std::stod(m[3])) : Vec3::Zero();
}

double degrees_between(const Vec3& a, const Vec3& b) { return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI; }

/// §7.11: the scenario's targets and patch, taken from the voxels at load, against the analytic truth.
void check_targets(const plan::Scenario& s, const phantom::Result& ph, const std::string& dir) {
  std::stringstream t;
  t << std::ifstream(dir + "/truth.json").rdbuf();
  const std::string truth = t.str();
  const double h = ph.labels.grid.spacing().maxCoeff();
  const int stone = s.target_index("lower posterior calyx stone"), calyx = s.target_index("lower posterior calyx"),
            branched = s.target_index("branched stone");
  ASSERT_TRUE(stone >= 0 && calyx >= 0 && branched >= 0);
  const Vec3 cup = truth_vec(truth, "\"lower_posterior_calyx\"", "cup_center_mm");
  const double off = (s.targets[static_cast<std::size_t>(stone)].position * 1e3 - cup).norm();
  std::printf("stone centroid %.3f mm from the analytic centre (voxel %.1f mm)\n", off, h);
  EXPECT_LE(off, h / 2);
  // The branched stone's point lies inside it: its voxel is a stone voxel.
  const Vec3 xi = ph.labels.grid.to_index(s.targets[static_cast<std::size_t>(branched)].position * 1e3);
  const std::uint16_t v = ph.labels.values[ph.labels.grid.linear(std::lround(xi.x()), std::lround(xi.y()), std::lround(xi.z()))];
  EXPECT_EQ(v, 14) << "the branched stone's target point is in a stone voxel";
  // The calyx's approach runs down the infundibulum: opposite the truth's pelvis → cup axis.
  const Vec3 axis = truth_vec(truth, "\"lower_posterior_calyx\"", "axis");
  const double a = degrees_between(s.targets[static_cast<std::size_t>(calyx)].approach_axis, -axis);
  std::printf("calyx approach %.2f° from the analytic infundibulum\n", a);
  EXPECT_LE(a, 10.0);
  const Vec3 normal = truth_vec(truth, "\"entry_patch\"", "normal");
  const double n = degrees_between(s.skin.normal, normal);
  std::printf("entry patch normal %.2f° from the analytic skin normal\n", n);
  EXPECT_LE(n, 5.0);
}

void plan_and_check(bool retrorenal) {
  const std::string dir = ::testing::TempDir() + (retrorenal ? "/pcnl-phantom-plan-rr" : "/pcnl-phantom-plan");
  std::filesystem::remove_all(dir);
  phantom::Options o;
  o.out = dir;
  o.nrrd = false, o.nifti = true;  // the scenario then maps labels by value
  o.variant = phantom::Variant::custom;
  o.voxel_mm = 2.0;
  o.retrorenal = retrorenal;
  const phantom::Result ph = phantom::generate(o);
  const std::string scen = dir + "/phantom.toml";
  const anatomy::LabelTable table = anatomy::load_label_table(scen);
  imaging::import_to_file(table, dir + "/phantom.sdf");
  const plan::Scenario s = plan::load_scenario(scen);
  if (!retrorenal) check_targets(s, ph, dir);
  plan::PlannerSettings set = s.planner;
  set.population = 60, set.generations = 40;
  // The retrorenal colon lies behind the lower pole where the subcostal entry (on the calyx's
  // axis) would pass: no path from it, and the planner chooses the entry on the skin patch.
  plan::PlanResult r = plan::plan(s, 0, 0, set, 2);
  if (retrorenal) {
    std::printf("retrorenal: from the subcostal entry: %zu feasible paths\n", r.front.size());
    r = plan::plan(s, -1, 0, set, 2);
  }
  ASSERT_FALSE(r.front.empty()) << "a feasible path to " << s.targets[0].name;
  const int knee = plan::pick(r.front, plan::PickMode::knee);
  const plan::Candidate& c = r.front[static_cast<std::size_t>(knee)];
  std::vector<Obstacle> obstacles;
  for (const anatomy::ImagedStructure& st : table.structures)
    if (st.role == anatomy::Role::obstacle && st.sel.kind == anatomy::LabelSelector::Kind::label)
      obstacles.push_back({st.name, static_cast<std::uint16_t>(st.sel.label), st.margin_mm});
  ASSERT_GE(obstacles.size(), 8u) << "ribs, vertebrae, liver, colon, vessels, lung, pleura, pelvis";
  const int n = static_cast<int>(c.m.length * 1e3 / 0.05) + 1;
  const std::vector<Vec3> pts = plan::sample_path(c.control, n);
  const double r_mm = s.tool.radius * 1e3;
  double worst = std::numeric_limits<double>::infinity();
  std::string worst_name;
  for (const Obstacle& ob : obstacles) {
    // Coarse first (every 20th point), then densely near the closest stretch: exact either way,
    // the coarse pass only says where the dense one must look (1-Lipschitz: points 1 mm apart).
    double least = std::numeric_limits<double>::infinity();
    std::vector<double> coarse(pts.size(), std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < pts.size(); i += 20) coarse[i] = cell_distance(ph.labels, ob.label, pts[i] * 1e3);
    for (std::size_t i = 0; i < pts.size(); i += 20) least = std::min(least, coarse[i]);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const std::size_t a = i - i % 20;
      if (coarse[a] - 1.0 > least + ob.margin_mm + r_mm) continue;  // cannot come within the margin there
      least = std::min(least, cell_distance(ph.labels, ob.label, pts[i] * 1e3));
    }
    const double slack = least - r_mm - ob.margin_mm;
    std::printf("%s: %-24s clearance %.3f mm, margin %.1f + tool %.2f: slack %.3f mm\n", retrorenal ? "retrorenal" : "default",
                ob.name.c_str(), least, ob.margin_mm, r_mm, slack);
    if (slack < worst) worst = slack, worst_name = ob.name;
  }
  EXPECT_GE(worst, 0.0) << worst_name << " is closer than its margin";
  EXPECT_TRUE(c.m.feasible);
  std::filesystem::remove_all(dir);
}

TEST(PhantomPlan, GivenTheSyntheticPatientWhenPlannedThenTheKneePathKeepsEveryMarginByBruteForceOverTheVoxels) { plan_and_check(false); }

TEST(PhantomPlan, GivenTheRetrorenalColonWhenPlannedThenTheKneePathKeepsEveryMarginByBruteForceOverTheVoxels) { plan_and_check(true); }

}  // namespace
}  // namespace pcnl
