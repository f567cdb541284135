// The anatomy guarded at run time on the whole simulated box (fsm/system.cpp wires the
// scenario's structures into the tick): with the load-time path check out of the way (the
// structure is moved onto the planned route after the route was prepared, as a tampered plan
// would put the route onto it), the autonomous insertion trips forbidden_region while the tip's
// clearance to the structure is still positive and within its margin; the normal procedure
// (test_controller, test_recovery) runs with the guard on and never trips it.
#include <gtest/gtest.h>

#include "src/plan/anatomy_regions.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

using kin::Vec3;

/// A 2 mm sphere 1 mm beside the route (surface to tool surface), at 60 % of its inside part.
safety::AnatomyZone beside_route(const plan::AccessRoute& route, double tool_radius, double margin) {
  std::size_t first = 0;
  while (first < route.route.size() && !route.route[first].inside) ++first;
  const std::size_t i = first + (route.route.size() - 1 - first) * 6 / 10;
  const Vec3 along = (route.route[i + 1].tip - route.route[i].tip).normalized();
  const Vec3 side = along.cross(Vec3::UnitX()).normalized();
  safety::AnatomyZone z;
  z.region.shape = safety::Shape::sphere;
  z.region.radius = 2e-3;
  z.region.center = route.route[i].tip + (2e-3 + tool_radius + 1e-3) * side;
  z.margin = z.withdraw_margin = margin;
  safety::bounding_sphere(z.region, z.bound_center, z.bound_radius);
  return z;
}

TEST(AnatomyGuard, GivenAStructureOnTheRouteWhenInsertingThenItTripsWithTheClearanceInsideTheMarginAndPositive) {
  const plan::Scenario sc = plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml"));
  safety::Anatomy a = plan::anatomy_regions(sc, 32);  // outlives the rig: the runner points at it
  testing::SimRig rig("anatomy_guard");
  constexpr double kMargin = 3e-3;  // a vessel's
  const int zone = a.count;
  a.zones[a.count++] = beside_route(rig.route, a.tool_radius, kMargin);
  a.guard_shaft = false;  // as System sets it along a planned route
  rig.ctrl->runner().set_anatomy(&a);

  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  ASSERT_EQ(rig.command(control::CommandKind::step), "ok step: Procedure/Incision/Approach");
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::step).rfind("ok", 0), 0u);
  ASSERT_TRUE(rig.run_until("Fault", 30000)) << "the insertion passed the structure: " << rig.state();

  const safety::InterlockLatch& l = rig.ctrl->runner().machine().latch();
  ASSERT_EQ(l.latched(), safety::bit(safety::Interlock::forbidden_region));
  const safety::TripInfo& t = l.info(safety::Interlock::forbidden_region);
  EXPECT_EQ(t.index, safety::kAnatomyIndexBase + zone);
  EXPECT_GT(t.value, 0.0) << "tripped before touching the structure";
  EXPECT_LE(t.value, kMargin) << "tripped inside the margin, not before it";
  const double measured = safety::distance(a.zones[zone].region, rig.ctrl->runner().snapshot().tip_measured) - a.tool_radius;
  EXPECT_GT(measured, 0.0) << "the measured tip never reached the structure";
  EXPECT_NE(rig.state().find("Fault/SafeHold"), std::string::npos) << rig.state();
}

}  // namespace
}  // namespace pcnl::fsm
