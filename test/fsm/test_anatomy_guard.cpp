// The anatomy guarded at run time on the whole simulated box (fsm/system.cpp wires the
// scenario's structures into the tick): with the load-time path check out of the way (the
// structure is moved onto the planned route after the route was prepared, as a tampered plan
// would put the route onto it), the autonomous insertion trips forbidden_region while the tip's
// clearance to the structure is still positive and within its margin; the normal procedure
// (test_controller, test_recovery) runs with the guard on and never trips it.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "src/plan/anatomy_regions.hpp"
#include "test/fsm/test_anatomy_guard_rig.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

using kin::Vec3;

/// A 2 mm sphere 1 mm beside the route (surface to tool surface), at 60 % of its inside part;
/// its withdraw_margin the margin unless given (a scenario's zone has 0: plan::anatomy_regions).
safety::AnatomyZone beside_route(const plan::AccessRoute& route, double tool_radius, double margin,
                                 double withdraw_margin = -1.0) {
  std::size_t first = 0;
  while (first < route.route.size() && !route.route[first].inside) ++first;
  const std::size_t i = first + (route.route.size() - 1 - first) * 6 / 10;
  const Vec3 along = (route.route[i + 1].tip - route.route[i].tip).normalized();
  const Vec3 side = along.cross(Vec3::UnitX()).normalized();
  safety::AnatomyZone z;
  z.region.shape = safety::Shape::sphere;
  z.region.radius = 2e-3;
  z.region.center = route.route[i].tip + (2e-3 + tool_radius + 1e-3) * side;
  z.margin = margin;
  z.withdraw_margin = withdraw_margin < 0 ? margin : withdraw_margin;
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
  // The measured tip's clearance, sample by sample (the simulated arm reports at 60 Hz: 0.17 mm
  // apart at 10 mm/s), the one before the trip kept.
  double before = 1e300, now = 1e300;
  for (int k = 0; k < 30000 && rig.state().find("Fault") == std::string::npos; ++k) {
    rig.tick();
    const double c = safety::distance(a.zones[zone].region, rig.ctrl->runner().snapshot().tip_measured) - a.tool_radius;
    if (c != now) before = now, now = c;
  }
  ASSERT_NE(rig.state().find("Fault"), std::string::npos) << "the insertion passed the structure: " << rig.state();

  const safety::InterlockLatch& l = rig.ctrl->runner().machine().latch();
  ASSERT_EQ(l.latched(), safety::bit(safety::Interlock::forbidden_region));
  const safety::TripInfo& t = l.info(safety::Interlock::forbidden_region);
  EXPECT_EQ(t.index, safety::kAnatomyIndexBase + zone);
  // The clearance falls as the tip closes in, from above the margin to 1 mm: the guard trips on
  // the first measured sample within the margin, not deeper.
  EXPECT_LE(t.value, kMargin) << "tripped before the margin was reached";
  EXPECT_DOUBLE_EQ(t.value, now) << "the trip records the sample it tripped on";
  EXPECT_GT(before, kMargin) << "the sample before the trip was already within the margin";
  const double measured = safety::distance(a.zones[zone].region, rig.ctrl->runner().snapshot().tip_measured) - a.tool_radius;
  EXPECT_GT(measured, 0.0) << "the measured tip never reached the structure";
  EXPECT_NE(rig.state().find("Fault/SafeHold"), std::string::npos) << rig.state();
}

using testing_guard::press_pedal_again;
using testing_guard::start_puncture;

/// The phantom's zones (withdraw_margin 0, as the scenario builds them) and a 3 mm-margin sphere
/// 1 mm beside the route, the autonomous insertion run into its trip (Fault/SafeHold).
struct TripWithinTheMargin {
  static constexpr double kMargin = 3e-3;  // a vessel's
  testing::SimRig& rig;
  safety::Anatomy a{};
  int zone = -1;

  /// Gone before the rig's shutdown ticks, which must not check it (a tool held in Fault would).
  ~TripWithinTheMargin() { rig.ctrl->runner().set_anatomy(nullptr); }

  void run() {
    a = plan::anatomy_regions(plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml")), 32);
    zone = a.count;
    a.zones[a.count++] = beside_route(rig.route, a.tool_radius, kMargin, 0.0);
    a.guard_shaft = false;  // as System sets it along a planned route
    rig.ctrl->runner().set_anatomy(&a);
    ASSERT_NO_FATAL_FAILURE(start_puncture(rig));
    ASSERT_TRUE(rig.run_until("Fault/SafeHold", 30000)) << "the insertion passed the structure: " << rig.state();
    ASSERT_EQ(rig.ctrl->runner().machine().latch().latched(), safety::bit(safety::Interlock::forbidden_region));
    ASSERT_EQ(rig.ctrl->runner().machine().latch().info(safety::Interlock::forbidden_region).index,
              safety::kAnatomyIndexBase + zone);
    ASSERT_GT(clearance(), 0.0) << "the insertion reached the structure";
    ASSERT_NO_FATAL_FAILURE(press_pedal_again(rig));
  }
  /// [m] the measured tool surface to the sphere.
  double clearance() const {
    return safety::distance(a.zones[zone].region, rig.ctrl->runner().snapshot().tip_measured) - a.tool_radius;
  }
};

// The way out of an insertion trip within a zone's margin: reset is refused (resume would insert
// on into it) and says so; abort judges the zone as the withdrawal does (contact only) and
// withdraws along the insertion's track, never touching the structure nor tripping.
TEST(AnatomyGuard, GivenAnInsertionTripWithinTheMarginWhenAbortedThenTheToolIsWithdrawnWithoutATrip) {
  testing::SimRig rig("anatomy_guard_trip_abort");
  TripWithinTheMargin t{rig};
  ASSERT_NO_FATAL_FAILURE(t.run());
  const double at_trip = t.clearance();
  ASSERT_LE(at_trip, t.kMargin) << "held outside the margin: the abort would pass without the withdrawal's judgement";
  std::string r = rig.command(control::CommandKind::reset);
  EXPECT_EQ(r.rfind("refused: reset refused, the cause persists: forbidden_region: tool within the margin of anatomy", 0), 0u)
      << r;
  EXPECT_NE(r.find("abort withdraws the tool along its route"), std::string::npos) << r;
  for (int k = 0; k < 50; ++k) rig.tick();  // the reset's fault acknowledge settles
  r = rig.command(control::CommandKind::abort);
  ASSERT_EQ(r, "ok abort: Procedure/Retraction/Withdrawing");
  double closest = at_trip;
  std::uint32_t trips = rig.ctrl->runner().machine().latch().trip_count();
  for (int k = 0; k < 60000 && rig.state().find("Complete") == std::string::npos; ++k) {
    rig.tick();
    if (rig.state().find("Fault") != std::string::npos) break;
    closest = std::min(closest, t.clearance());
  }
  ASSERT_NE(rig.state().find("Procedure/Retraction/Complete"), std::string::npos) << rig.state();
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), 0u);
  EXPECT_EQ(rig.ctrl->runner().machine().latch().trip_count(), trips) << "the withdrawal tripped";
  EXPECT_FALSE(rig.ctrl->runner().machine().tool_inside());
  EXPECT_GT(closest, 0.0) << "the withdrawal touched the structure";
  EXPECT_GE(closest, at_trip - 0.2e-3) << "the withdrawal closed in on the structure beyond the insertion's track";
  std::printf("tool surface to the sphere: %.3f mm at the trip (margin %.1f mm), closest while withdrawing %.3f mm\n",
              at_trip * 1e3, t.kMargin * 1e3, closest * 1e3);
}

// Contact is not left by the controller: the structure moved onto the tool while it held (a
// tissue shift), the withdrawal's own check trips, so abort holds, says why and that no other
// way out exists, and changes nothing; reset gives no hint of an abort.
TEST(AnatomyGuard, GivenTheToolInContactWithAZoneWhenAbortedThenItHoldsAndSaysNoExitMovesIt) {
  testing::SimRig rig("anatomy_guard_contact_abort");
  TripWithinTheMargin t{rig};
  ASSERT_NO_FATAL_FAILURE(t.run());
  safety::AnatomyZone& z = t.a.zones[t.zone];
  z.region.center = rig.ctrl->runner().snapshot().tip_measured;  // the tip 2 mm deep in the sphere
  safety::bounding_sphere(z.region, z.bound_center, z.bound_radius);
  for (int k = 0; k < 5; ++k) rig.tick();
  ASSERT_LT(t.clearance(), 0.0);
  const std::string r = rig.command(control::CommandKind::abort);
  EXPECT_EQ(r.rfind("refused: abort: holding in Fault, the cause persists even as the withdrawal judges it (only contact "
                    "trips): forbidden_region: tool within the margin of anatomy structure",
                    0),
            0u)
      << r;
  EXPECT_NE(r.find("margin 0.00 mm"), std::string::npos) << "the withdrawal's margin named: " << r;
  EXPECT_NE(r.find("has no other way out (reset is refused too): the arm holds the tool where it is"), std::string::npos) << r;
  std::printf("%s\n", r.c_str());
  EXPECT_NE(rig.state().find("Fault/SafeHold"), std::string::npos) << rig.state();
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), safety::bit(safety::Interlock::forbidden_region));
  const std::string reset = rig.command(control::CommandKind::reset);
  EXPECT_EQ(reset.rfind("refused: reset refused, the cause persists: ", 0), 0u) << reset;
  EXPECT_EQ(reset.find("abort"), std::string::npos) << "a hint of an abort that would be refused: " << reset;
  for (int k = 0; k < 200; ++k) rig.tick();
  EXPECT_NE(rig.state().find("Fault/SafeHold"), std::string::npos) << rig.state();
  EXPECT_TRUE(rig.ctrl->runner().machine().tool_inside());
}

/// The smallest (clearance − margin) [m] of the tip the guard sees to the scenario's zones.
double slack(const safety::Anatomy& a, const kin::Vec3& tip) {
  double m = 1e300;
  for (int k = 0; k < a.count; ++k)
    m = std::min(m, safety::distance(a.zones[k].region, tip, a.max_iterations) - a.tool_radius - a.zones[k].margin);
  return m;
}

// An abort mid-puncture (at 30 to 90 % of the route's length) withdraws along the track the tool came in on: it keeps the clearance
// the insertion had (an earlier withdrawal went straight to the calyx end first and passed
// 2.4 mm from the phantom's rod, margin 5 mm).
class AbortMidPuncture : public ::testing::TestWithParam<double> {};

TEST_P(AbortMidPuncture, GivenAnAbortWhenWithdrawingThenTheToolKeepsTheInsertionsClearance) {
  const plan::Scenario sc = plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml"));
  const safety::Anatomy a = plan::anatomy_regions(sc, 32);
  testing::SimRig rig("anatomy_abort_mid_puncture");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  ASSERT_EQ(rig.command(control::CommandKind::step).rfind("ok", 0), 0u);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::step).rfind("ok", 0), 0u);
  const plan::AccessRoute& route = rig.route;
  const double part = GetParam() * route.route.back().s;
  double inserting = 1e300;
  for (int k = 0; k < 60000 && rig.state().find("Inserting") == std::string::npos; ++k) rig.tick();
  for (int k = 0; k < 60000; ++k) {  // to half the route's length past its start
    rig.tick();
    const kin::Vec3 tip = rig.ctrl->runner().snapshot().tip_measured;
    if (safety::under_skin(a, tip)) inserting = std::min(inserting, slack(a, tip));
    if ((tip - route.route.front().tip).norm() > part) break;
  }
  ASSERT_NE(rig.state().find("Puncture"), std::string::npos) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::abort).rfind("ok abort", 0), 0u) << rig.state();
  double withdrawing = 1e300;
  bool outside = false;
  for (int k = 0; k < 60000 && !outside; ++k) {
    rig.tick();
    const kin::Vec3 tip = rig.ctrl->runner().snapshot().tip_measured;
    if (safety::under_skin(a, tip)) withdrawing = std::min(withdrawing, slack(a, tip));
    const std::string st = rig.state();
    outside = st.find("Withdrawing") == std::string::npos && st.find("Fault") == std::string::npos;
  }
  ASSERT_TRUE(outside) << rig.state();
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), 0u) << rig.state();
  ASSERT_LT(inserting, 1e300) << "the tip never went under the skin";
  EXPECT_GT(withdrawing, 0.0) << "the withdrawal came within a margin (insertion's slack " << inserting * 1e3 << " mm)";
  EXPECT_GT(withdrawing, inserting - 0.2e-3) << "the withdrawal left the insertion's track: slack " << withdrawing * 1e3
                                             << " mm, insertion " << inserting * 1e3 << " mm";
  std::printf("abort at %.0f %% of the route: slack to the margins inserting %.3f mm, withdrawing %.3f mm\n", GetParam() * 100,
              inserting * 1e3, withdrawing * 1e3);
}

INSTANTIATE_TEST_SUITE_P(AlongTheRoute, AbortMidPuncture, ::testing::Values(0.3, 0.5, 0.7, 0.9));

}  // namespace
}  // namespace pcnl::fsm
