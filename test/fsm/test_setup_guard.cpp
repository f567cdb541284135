// Standby's step guard on the predicted TRE along the selected path (specs/registration.md §3.4,
// §3.6, §5.2 last row) on the scripted fake HAL: eq. 46 along the path (reg::predicted_tre_along)
// installed between ticks as the System does after a verification or a load-plan, the refusal's
// text (worst value, where along the path, the limit, which FLE), a new plan clearing it, and the
// step allowed once the path's TRE is within the limit. Golden values: eq. 46 itself
// (reg::predicted_tre, checked against the §3.4 check values in test/unit/test_paired_point.cpp).
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fsm/states.hpp"
#include "src/reg/path_tre.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/procedure_env.hpp"

namespace pcnl::fsm {
namespace {

using pcnl::testing::Place;
using pcnl::testing::ProcedureEnv;
using reg::Vec3;

constexpr double kMm = 1e-3;
Vec3 mm3(double x, double y, double z) { return Vec3(x, y, z) * kMm; }

/// Fit fiducials around `c` [m] (the §3.4 check layout: (±60, ±50, 0) and (0, ±70, −40) mm).
reg::FiducialGeometry layout_around(const Vec3& c, double scale = 1.0) {
  const Vec3 f[] = {mm3(60, 50, 0), mm3(-60, 50, 0), mm3(60, -50, 0), mm3(-60, -50, 0), mm3(0, 70, -40), mm3(0, -70, -40)};
  reg::Points x(3, 6);
  for (int k = 0; k < 6; ++k) x.col(k) = c + scale * f[k];
  return reg::fiducial_geometry(x);
}

/// A straight path from the entry 100 mm down to the target, every mm, in the base frame.
std::vector<Vec3> path_below(const Vec3& entry) {
  std::vector<Vec3> p;
  for (int k = 0; k <= 100; ++k) p.push_back(entry - k * mm3(0, 0, 1));
  return p;
}

reg::PathTre along(const reg::FiducialGeometry& g, const std::vector<Vec3>& path, double limit_mm = 2.0, double fle_est_mm = 0.3) {
  return reg::predicted_tre_along(g, 0.5 * kMm, fle_est_mm * kMm, limit_mm * kMm, path.data(), static_cast<int>(path.size()));
}

/// Standby with a verified registration (Setup's three steps) and candidate 1 selected.
void verified_standby(ProcedureEnv& env) {
  ASSERT_TRUE(env.walk_to(Place::standby));
  ASSERT_TRUE(env.runner.command_signal(kSetup).accepted);
  for (const Signal passed : {kCalibrated, kRegSolved, kVerified}) {  // each check passed, then step on
    ASSERT_TRUE(env.runner.command_signal(passed).accepted) << passed;
    ASSERT_TRUE(env.runner.step().accepted) << passed;
  }
  ASSERT_TRUE(env.runner.machine().is_in(&ProcedureMachine::standby));
  ASSERT_TRUE(env.runner.select_plan(1).accepted);
}

TEST(PathTreGuard, GivenAVerifiedRegistrationWhoseFiducialsAreClusteredFarFromThePathWhenSteppedThenRefusedNamingTheWorstValueWhereAndTheLimit) {
  ProcedureEnv env;
  verified_standby(env);
  // fiducials spread 1/4 of the check layout, 150 mm beside the path: eq. 46 grows with the distance
  const reg::PathTre far = along(layout_around(env.entry + mm3(150, 0, 0), 0.25), path_below(env.entry));
  ASSERT_TRUE(far.exceeds()) << far.max / kMm;
  env.runner.set_path_tre(far);
  const CommandResult r = env.runner.step();
  EXPECT_FALSE(r.accepted);
  const std::string why = r.message();
  char worst[96];
  std::snprintf(worst, sizeof worst, "predicted TRE %.2f mm at %.1f mm along the selected path", far.max / kMm, far.at_s / kMm);
  EXPECT_NE(why.find(worst), std::string::npos) << why;
  EXPECT_NE(why.find("> max_predicted_tre_mm 2.00"), std::string::npos) << why;
  EXPECT_NE(why.find("FLE 0.50 mm assumed"), std::string::npos) << why;
  EXPECT_NE(why.find("6 fit fiducials"), std::string::npos) << why;
  EXPECT_EQ(std::string(env.runner.status().why_not.data()), why) << "status says the same";
  EXPECT_TRUE(env.runner.machine().is_in(&ProcedureMachine::standby));
}

TEST(PathTreGuard, GivenFiducialsAroundThePathWhenSteppedThenTheProcedureStarts) {
  ProcedureEnv env;
  verified_standby(env);
  const reg::PathTre good = along(layout_around(env.entry - mm3(0, 0, 50)), path_below(env.entry));
  ASSERT_TRUE(good.evaluated);
  ASSERT_FALSE(good.exceeds()) << good.max / kMm;
  env.runner.set_path_tre(good);
  EXPECT_TRUE(env.runner.step().accepted) << env.runner.status().why_not.data();
  EXPECT_TRUE(env.runner.machine().is_in(&ProcedureMachine::procedure));
}

TEST(PathTreGuard, GivenATinyLimitWhenSteppedThenRefusedAndTheEstimatedFleIsNamedWhenItIsTheLarger) {
  ProcedureEnv env;
  verified_standby(env);
  const reg::PathTre tiny = along(layout_around(env.entry - mm3(0, 0, 50)), path_below(env.entry), 0.1, 0.8);
  ASSERT_TRUE(tiny.exceeds());
  EXPECT_TRUE(tiny.fle_estimated);
  env.runner.set_path_tre(tiny);
  const CommandResult r = env.runner.step();
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(std::string(r.message()).find("> max_predicted_tre_mm 0.10 (FLE 0.80 mm estimated from the FRE, above the assumed"),
            std::string::npos)
      << r.message();
}

TEST(PathTreGuard, GivenAVerifiedRegistrationWhenThePathsTreIsNotEvaluatedThenTheStepIsRefused) {
  ProcedureEnv env;
  verified_standby(env);
  const CommandResult r = env.runner.step();
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(std::string(r.message()).find("predicted TRE along the selected path is not known"), std::string::npos) << r.message();
}

TEST(PathTreGuard, GivenAGoodPathWhenAnotherPlanIsLoadedThenItsOwnTreDecides) {
  ProcedureEnv env;
  verified_standby(env);
  const reg::FiducialGeometry g = layout_around(env.entry - mm3(0, 0, 50), 0.25);  // small, around the first path
  env.runner.set_path_tre(along(g, path_below(env.entry)));
  ASSERT_EQ(std::string(env.runner.status().why_not.data()), "");
  // WHEN another plan is loaded THEN the old path's figure no longer counts
  ASSERT_TRUE(env.runner.load_plan(3, 2).accepted);
  EXPECT_FALSE(env.runner.machine().path_tre().evaluated);
  ASSERT_TRUE(env.runner.select_plan(2).accepted);
  EXPECT_NE(std::string(env.runner.status().why_not.data()).find("not known"), std::string::npos);
  // AND its path, 300 mm off to the side of the fiducials, is evaluated for it: refused
  const reg::PathTre other = along(g, path_below(env.entry + mm3(0, 300, 0)));
  ASSERT_TRUE(other.exceeds());
  env.runner.set_path_tre(other);
  EXPECT_NE(std::string(env.runner.status().why_not.data()).find("predicted TRE"), std::string::npos);
  EXPECT_FALSE(env.runner.step().accepted);
}

TEST(PathTreGuard, GivenABaseFrameScenarioSkipWhenSteppedThenNoPathTreIsNeeded) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::standby));
  ASSERT_TRUE(env.runner.machine().registration_skipped());
  EXPECT_TRUE(env.runner.step().accepted) << env.runner.status().why_not.data();
}

TEST(PathTreGuard, GivenAnInstalledPathTreWhenTheStatusIsReadAndTheMachineTicksThenNothingIsAllocatedOrRecomputed) {
  ProcedureEnv env;
  verified_standby(env);
  const reg::PathTre far = along(layout_around(env.entry + mm3(150, 0, 0), 0.25), path_below(env.entry));
  env.runner.set_path_tre(far);
  const pcnl::testing::ThreadAllocationScope scope;
  for (int k = 0; k < 100; ++k) env.tick();
  const RunnerStatus st = env.runner.status();
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_NE(std::string(st.why_not.data()).find("predicted TRE"), std::string::npos);
  EXPECT_EQ(env.runner.machine().path_tre().max, far.max) << "the tick reads the stored figure";
}

}  // namespace
}  // namespace pcnl::fsm
