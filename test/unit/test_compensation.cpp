// Bending compensation: the fast solve reaches waypoints the rigid pose misses, within its bounds,
// without allocating; its result drives the constrained IK; the multi-objective variant honours
// its choice rule; the study shows the error drop and the mismatch; the config's errors.
#include <cmath>

#include <gtest/gtest.h>

#include "src/bend/bend_config.hpp"
#include "src/bend/study.hpp"
#include "src/config/config_error.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::bend {
namespace {

using pcnl::testing::replaced;
using pcnl::testing::repo_path;
using pcnl::testing::repo_text;

const BendConfig& config() {
  static const BendConfig c = load_bend_config(repo_path("config/bending.toml"));
  return c;
}

EntryFrame entry() {
  EntryFrame e;
  e.puncture = Vec3(0.200, 0.0, 0.140);
  return e;
}

BeamModel needle_model() { return BeamModel(*config().find_tool("needle"), config().tissue, config().elements); }

TEST(BendConfig, LoadsTheShippedToolsAndLayersInSi) {
  const BendConfig& c = config();
  ASSERT_NE(c.find_tool("needle"), nullptr);
  ASSERT_NE(c.find_tool("nephroscope"), nullptr);
  EXPECT_NEAR(c.find_tool("needle")->ei(), 0.0207, 0.0005);
  EXPECT_NEAR(c.find_tool("needle")->length, 0.150, 1e-12);
  EXPECT_EQ(c.tissue.layer_count, 4);
  EXPECT_EQ(c.tissue.layers[0].name, "skin");
  EXPECT_NEAR(c.tissue.stiffness_at(0.030), 2e4, 1e-9) << "30 mm deep is muscle";
  EXPECT_NEAR(c.tissue.entry_stiffness, 500, 1e-9);
  EXPECT_NEAR(c.compensation.max_offset, 0.003, 1e-12);
  EXPECT_EQ(c.find_tool("laser"), nullptr);
  // The beam and the robot's tool are the same length.
  EXPECT_NEAR(c.find_tool("needle")->length, pcnl::testing::robot_config().chain.tool.length, 1e-12);
}

TEST(BendConfig, EveryBrokenFileGetsAMessageNamingFileKeyAndLine) {
  const std::string t = repo_text("config/bending.toml");
  const std::pair<std::string, std::string> cases[] = {
      {replaced(t, "inner_diameter_mm = 0.84", "inner_diameter_mm = 1.5"),
       "tool[1].inner_diameter_mm: expected less than outer_diameter_mm (1.27)"},
      {replaced(t, "entry = \"spring\"", "entry = \"glue\""), "tissue.entry: expected \"spring\" or \"pivot\", found \"glue\""},
      {replaced(t, "stiffness_n_per_m2 = 5.0e4", "stiffness_n_per_m2 = -1"),
       "tissue.layer[1].stiffness_n_per_m2: expected a value in [0, 1e+07] N/m^2, found -1"},
      {replaced(t, "key = \"nephroscope\"", "key = \"needle\""),
       "tool[2].key: expected a unique tool key, found \"needle\" twice"},
      {replaced(t, "elements = 40", "elements = 400"), "model.elements: expected a whole number in [1, 160] elements, found 400"},
      {replaced(t, "degraded_tolerance_mm = 0.2", "degraded_tolerance_mm = 0.01"),
       "compensation.degraded_tolerance_mm: expected at least tolerance_mm"},
  };
  for (const auto& [text, expect] : cases) {
    try {
      parse_bend_config(text, "bending.toml");
      ADD_FAILURE() << "no error for " << expect;
    } catch (const config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("bending.toml:", 0), 0u);
    }
  }
}

TEST(Compensation, ReachesAWaypointTheRigidPoseMisses) {
  const BeamModel m = needle_model();
  const Compensator c(m, entry(), config().compensation);
  const Vec3 target = entry().puncture + Vec3(0.004, 0.002, -0.075);
  const BasePose rigid = c.rigid(target);
  const BeamResult raw = m.solve(c.make_case(rigid, nullptr, 0));
  EXPECT_NEAR((raw.nominal_tip - target).norm(), 0.0, 1e-12) << "the rigid pose aims the undeflected tip";
  EXPECT_GT((raw.tip - target).norm(), 5e-4) << "the bevel bends the needle off it";
  const Compensation comp = c.solve(target, BasePose{}, nullptr, 0);
  EXPECT_EQ(comp.status, CompStatus::converged) << to_string(comp.status) << " " << to_string(comp.reason);
  EXPECT_LE(comp.tip_error, config().compensation.tolerance);
  EXPECT_LE((m.solve(c.make_case(comp.pose, nullptr, 0)).tip - target).norm(), config().compensation.tolerance);
  EXPECT_LE(std::abs(comp.pose.o1), config().compensation.max_offset + 1e-12);
  EXPECT_LE(std::abs(comp.pose.o2), config().compensation.max_offset + 1e-12);
  EXPECT_LE(comp.iterations, config().compensation.max_iterations);
}

TEST(Compensation, FeedsTheConstrainedIkWhoseToolLineIsThePoseOfTheModel) {
  const BeamModel m = needle_model();
  const Compensator c(m, entry(), config().compensation);
  const Vec3 target = entry().puncture + Vec3(-0.003, 0.004, -0.070);
  const Compensation comp = c.solve(target, BasePose{}, nullptr, 0);
  ASSERT_TRUE(comp.usable());
  const auto& rc = pcnl::testing::robot_config();
  const kin::RcmIk ik(rc.chain, *rc.find_limits("default"), rc.ik);
  const kin::TwoPointTarget t = c.ik_target(comp.pose);
  EXPECT_NEAR((t.tip - t.shaft_point).norm(), t.depth, 1e-12);
  const kin::IkResult r = ik.solve_cold(t);
  ASSERT_TRUE(r.usable()) << kin::to_string(r.status);
  // The arm's undeflected tool line is the model's: the bent tip then lands on the waypoint.
  const kin::Chain chain(rc.chain);
  kin::ChainState fk;
  chain.forward(r.q, t.depth, fk);
  EXPECT_LT((fk.tip - t.tip).norm(), 1e-6);
  EXPECT_LT((fk.shaft_point - t.shaft_point).norm(), 1e-6);
  const BeamCase bc = c.make_case(comp.pose, nullptr, 0);
  EXPECT_LT((bc.base + m.tool().length * bc.axis - fk.tip).norm(), 1e-6);
  EXPECT_LT((m.solve(bc).tip - target).norm(), config().compensation.tolerance + 1e-6);
}

TEST(Compensation, IsBoundedStatusesAreHonestAndItNeverAllocates) {
  const BeamModel m = needle_model();
  CompParams p = config().compensation;
  const Compensator c(m, entry(), p);
  // Far outside what a 25° pivot and a 3 mm offset can reach.
  const Compensation far = c.solve(entry().puncture + Vec3(0.08, 0, -0.02), BasePose{}, nullptr, 0);
  EXPECT_FALSE(far.usable());
  EXPECT_EQ(far.reason, CompReason::out_of_range);
  EXPECT_LE(std::abs(far.pose.alpha), p.max_pivot_angle + 1e-12);
  const Compensation bad = c.solve(Vec3(NAN, 0, 0), BasePose{}, nullptr, 0);
  EXPECT_EQ(bad.status, CompStatus::failed);
  EXPECT_EQ(bad.reason, CompReason::non_finite_input);
  // Warm-started along a path: every solve is allocation-free.
  const std::vector<Vec3> path = study_path(entry(), 0.01, 0.08, 0.005, 0.25);
  BasePose pose;
  pcnl::testing::AllocationScope scope;
  int converged = 0;
  for (const Vec3& w : path) {
    const Compensation k = c.solve(w, pose, path.data(), 1);
    converged += k.status == CompStatus::converged;
    pose = k.pose;
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(converged, static_cast<int>(path.size()));
}

TEST(Compensation, TheMultiObjectiveChoiceIsTheLeastTipErrorUnderTheStrainLimit) {
  const BeamModel m = needle_model();
  const Compensator c(m, entry(), config().compensation);
  const Vec3 target = entry().puncture + Vec3(0.004, 0.0, -0.075);
  const Compensation fast = c.solve(target, BasePose{}, nullptr, 0);
  const Compensation mo = c.solve_pareto(target, BasePose{}, nullptr, 0, 40, 30, 2);
  EXPECT_TRUE(mo.usable()) << mo.tip_error;
  EXPECT_LE(mo.beam.entry_energy, config().compensation.max_entry_energy + 1e-15);
  EXPECT_LE(mo.beam.peak_stress, m.tool().yield_stress);
  EXPECT_LE(mo.tip_error, std::max(fast.tip_error, config().compensation.degraded_tolerance));
}

TEST(Study, CompensationCutsTheErrorAndAMismatchedPlantDegradesIt) {
  const BeamModel m = needle_model();
  const std::vector<Vec3> curved = study_path(entry(), 0.01, 0.08, 0.004, 0.25);
  StudyOptions raw;
  raw.compensate = false;
  const StudyRun u = simulate(m, entry(), config().compensation, curved, raw);
  const StudyRun k = simulate(m, entry(), config().compensation, curved, StudyOptions{});
  StudyOptions soft;
  soft.plant_scale = 0.5;
  const StudyRun s = simulate(m, entry(), config().compensation, curved, soft);
  EXPECT_GT(u.max, 2e-3) << "uncompensated: millimetres off";
  EXPECT_LT(k.max, 1e-4) << "compensated against the model itself: well below 1 mm";
  EXPECT_EQ(k.unusable, 0);
  EXPECT_GT(s.rms, 10 * k.rms) << "a plant 50 % softer than the model";
  EXPECT_LT(s.rms, u.rms);
  EXPECT_EQ(k.error.size(), curved.size());
  EXPECT_EQ(k.plant, "nominal");
  EXPECT_EQ(s.plant, "K -50 %");
  EXPECT_FALSE(k.shapes.empty());
}

}  // namespace
}  // namespace pcnl::bend
