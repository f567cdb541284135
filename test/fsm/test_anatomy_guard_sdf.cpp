// The imaged anatomy guarded on the whole simulated box (src/safety/anatomy.hpp's ψ guard, as
// plan::anatomy_regions attaches it through a registration): a voxel "vessel" beside the planned
// route, its distance field and ψ built here on a grid over the route (base frame in mm: the
// identity registration of a base-frame scenario), trips forbidden_region during the autonomous
// insertion while the tip is still clear of the vessel's voxels and within its margin, naming
// the class; placed a little farther, the insertion passes, an abort mid-puncture withdraws
// without a trip, and the ticks with the ψ check on allocate nothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "src/anatomy/edt.hpp"
#include "src/plan/anatomy_regions.hpp"
#include "test/fsm/test_anatomy_guard_rig.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

using kin::Vec3;

constexpr double kMarginMm = 3.0;  // a vessel's
constexpr double kH = 0.8;         // [mm] grid spacing

/// A ball of voxels (radius 2 mm) at `centre_m` [m] on a grid over the route's inside part and
/// the stone, ψ = φ − margin, and the exact distance [mm] to the ball's cells.
struct Vessel {
  anatomy::Grid3 g;
  std::vector<anatomy::Index3> cells;
  std::shared_ptr<anatomy::Sdf> sdf = std::make_shared<anatomy::Sdf>();

  Vessel(const plan::AccessRoute& route, const Vec3& centre_m) {
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const plan::RoutePoint& p : route.route) lo = lo.cwiseMin(1e3 * p.tip), hi = hi.cwiseMax(1e3 * p.tip);
    for (const Vec3& p : route.nav) lo = lo.cwiseMin(1e3 * p), hi = hi.cwiseMax(1e3 * p);
    lo -= Vec3::Constant(15), hi += Vec3::Constant(15);
    g.axes = kH * anatomy::Mat3::Identity();
    g.origin = lo;
    for (int a = 0; a < 3; ++a) g.dims[a] = static_cast<int>(std::ceil((hi[a] - lo[a]) / kH)) + 1;
    std::vector<std::uint8_t> mask(g.voxels(), 0);
    const Vec3 c = g.to_index(1e3 * centre_m);
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i)
          if (kH * (Vec3(i, j, k) - c).norm() <= 2.0) mask[g.linear(i, j, k)] = 1, cells.push_back({i, j, k});
    anatomy::EdtOptions o;
    o.clamp_mm = 40;
    const anatomy::SignedDistance phi = anatomy::signed_distance(g, mask, o);
    sdf->grid = g;
    sdf->clamp_mm = o.clamp_mm;
    sdf->fields.push_back(anatomy::safety_field("psi", {&phi.phi}, {kMarginMm}, anatomy::Encoding::int16));
    sdf->fields.push_back(anatomy::make_field("vessel", phi.phi, anatomy::Encoding::f32));
  }
  /// [mm] from a base-frame point [m] to the ball's cells.
  double dist(const Vec3& p_m) const {
    const Vec3 xi = g.to_index(1e3 * p_m);
    double best = std::numeric_limits<double>::infinity();
    for (const anatomy::Index3& c : cells) {
      const Vec3 lo(c[0] - 0.5, c[1] - 0.5, c[2] - 0.5);
      best = std::fmin(best, kH * (xi - xi.cwiseMax(lo).cwiseMin(lo + Vec3::Ones())).norm());
    }
    return best;
  }
  /// The phantom's anatomy with the vessel imaged: its convex zones and ψ (identity registration).
  safety::Anatomy anatomy(const plan::Scenario& phantom) const {
    plan::Scenario s = phantom;
    s.sdf = sdf;
    s.safety_field = 0;
    plan::Structure st;
    st.name = "renal artery";
    st.tissue = anatomy::TissueClass::vessel;
    st.imaged = true, st.role = anatomy::Role::obstacle, st.field = 1, st.margin = 1e-3 * kMarginMm;
    s.structures.push_back(st);
    safety::Anatomy a = plan::anatomy_regions(s, 32, kin::Mat3::Identity(), Vec3::Zero());
    a.guard_shaft = false;  // as System sets it along a planned route
    return a;
  }
};

/// A point `gap` [m] (surface to the tool's surface) beside the route at 60 % of its inside part.
Vec3 beside_route(const plan::AccessRoute& route, double tool_radius, double gap) {
  std::size_t first = 0;
  while (first < route.route.size() && !route.route[first].inside) ++first;
  const std::size_t i = first + (route.route.size() - 1 - first) * 6 / 10;
  const Vec3 along = (route.route[i + 1].tip - route.route[i].tip).normalized();
  const Vec3 side = along.cross(Vec3::UnitX()).normalized();
  return route.route[i].tip + (2e-3 + tool_radius + gap) * side;
}

const plan::Scenario& phantom() {
  static const plan::Scenario s = plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml"));
  return s;
}

using testing_guard::DetachAnatomy;
using testing_guard::press_pedal_again;
using testing_guard::start_puncture;

TEST(AnatomyGuardSdf, GivenAnImagedVesselBesideTheRouteWhenInsertingThenItTripsWithinTheMarginBeforeContactAndNamesIt) {
  testing::SimRig rig("anatomy_guard_sdf");
  const double r = phantom().tool.radius;
  const Vessel v(rig.route, beside_route(rig.route, r, 1e-3));
  const safety::Anatomy a = v.anatomy(phantom());  // outlives the rig's use of it
  ASSERT_TRUE(a.imaged.set());
  rig.ctrl->runner().set_anatomy(&a);
  ASSERT_NO_FATAL_FAILURE(start_puncture(rig));
  double before = 1e300;
  for (int k = 0; k < 30000 && rig.state().find("Fault") == std::string::npos; ++k) {
    rig.tick();
    if (rig.state().find("Fault") == std::string::npos) before = v.dist(rig.ctrl->runner().snapshot().tip_measured);
  }
  ASSERT_NE(rig.state().find("Fault/SafeHold"), std::string::npos) << "the insertion passed the vessel: " << rig.state();
  const safety::InterlockLatch& l = rig.ctrl->runner().machine().latch();
  ASSERT_EQ(l.latched(), safety::bit(safety::Interlock::forbidden_region));
  const safety::TripInfo& t = l.info(safety::Interlock::forbidden_region);
  ASSERT_TRUE(safety::is_imaged_trip(t.index)) << t.index;
  EXPECT_EQ(safety::imaged_trip_class(t.index), static_cast<int>(anatomy::TissueClass::vessel));
  char text[256];
  safety::describe(safety::Interlock::forbidden_region, t, text, sizeof text);
  EXPECT_NE(std::string(text).find("imaged vessel"), std::string::npos) << text;
  const double at_trip = v.dist(rig.ctrl->runner().snapshot().tip_measured) - 1e3 * r;  // tool surface to voxels [mm]
  EXPECT_GT(at_trip, 0.0) << "the tool reached the vessel's voxels";
  EXPECT_LE(at_trip, kMarginMm + 2 * v.sdf->half_diagonal()) << "tripped farther out than margin + grid allowance";
  EXPECT_GE(before - 1e3 * r, at_trip) << "the tip was closing in (the arm reports at 60 Hz: equal when it tripped on a target)";
  std::printf("%s\n  tool surface %.2f mm from the vessel's voxels at the trip (margin %.1f, grid allowance %.2f)\n", text,
              at_trip, kMarginMm, 2 * v.sdf->half_diagonal());
}

// The way out of a trip within the margin: abort resets the latch against the Fault tick judged
// as the withdrawal judges it (r − m_min: only contact trips), and the withdrawal retraces the
// insertion's track without a trip.
TEST(AnatomyGuardSdf, GivenAnInsertionTripWithinTheMarginWhenAbortedThenTheToolIsWithdrawnWithoutATrip) {
  testing::SimRig rig("anatomy_guard_sdf_trip_abort");
  const DetachAnatomy detach{rig};
  const Vessel v(rig.route, beside_route(rig.route, phantom().tool.radius, 1e-3));
  const safety::Anatomy a = v.anatomy(phantom());
  rig.ctrl->runner().set_anatomy(&a);
  ASSERT_NO_FATAL_FAILURE(start_puncture(rig));
  ASSERT_TRUE(rig.run_until("Fault/SafeHold", 30000)) << rig.state();
  ASSERT_NO_FATAL_FAILURE(press_pedal_again(rig));
  const double r_mm = 1e3 * phantom().tool.radius;
  const double at_trip = v.dist(rig.ctrl->runner().snapshot().tip_measured) - r_mm;
  ASSERT_LE(at_trip, kMarginMm + 2 * v.sdf->half_diagonal()) << "held outside the margin: nothing to judge";
  const std::string r = rig.command(control::CommandKind::abort);
  ASSERT_EQ(r.rfind("ok abort", 0), 0u) << r;
  const std::uint32_t trips = rig.ctrl->runner().machine().latch().trip_count();
  double closest = at_trip;
  bool outside = false;
  for (int k = 0; k < 60000 && !outside; ++k) {
    rig.tick();
    closest = std::min(closest, v.dist(rig.ctrl->runner().snapshot().tip_measured) - r_mm);
    const std::string st = rig.state();
    outside = st.find("Withdrawing") == std::string::npos && st.find("Fault") == std::string::npos;
  }
  EXPECT_TRUE(outside) << rig.state();
  EXPECT_NE(rig.state().find("Complete"), std::string::npos) << rig.state();
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), 0u) << rig.state();
  EXPECT_EQ(rig.ctrl->runner().machine().latch().trip_count(), trips) << "the withdrawal tripped";
  EXPECT_GT(closest, 0.0) << "the withdrawal touched the vessel's voxels";
  std::printf("tool surface to the vessel's voxels: %.2f mm at the trip, closest while withdrawing %.2f mm\n", at_trip, closest);
}

// Contact is not left by the controller: the imaged vessel moved onto the tool while it held (its
// voxels now around the tip), the withdrawal's own check (r − m_min) trips, so abort holds,
// names the vessel, says no other way out exists, and changes nothing.
TEST(AnatomyGuardSdf, GivenTheToolInsideAnImagedVesselWhenAbortedThenItHoldsAndSaysNoExitMovesIt) {
  testing::SimRig rig("anatomy_guard_sdf_contact_abort");
  const DetachAnatomy detach{rig};
  const Vessel v(rig.route, beside_route(rig.route, phantom().tool.radius, 1e-3));
  safety::Anatomy a = v.anatomy(phantom());
  rig.ctrl->runner().set_anatomy(&a);
  ASSERT_NO_FATAL_FAILURE(start_puncture(rig));
  ASSERT_TRUE(rig.run_until("Fault/SafeHold", 30000)) << rig.state();
  const Vessel onto(rig.route, rig.ctrl->runner().snapshot().tip_measured);  // a tissue shift, between ticks
  a = onto.anatomy(phantom());
  ASSERT_NO_FATAL_FAILURE(press_pedal_again(rig));
  ASSERT_EQ(onto.dist(rig.ctrl->runner().snapshot().tip_measured), 0.0) << "the tip is not in the vessel's voxels";
  const std::string r = rig.command(control::CommandKind::abort);
  EXPECT_EQ(r.rfind("refused: abort: holding in Fault, the cause persists even as the withdrawal judges it (only contact "
                    "trips): forbidden_region: tool within the margin of the imaged vessel (violated",
                    0),
            0u)
      << r;
  EXPECT_NE(r.find("has no other way out (reset is refused too): the arm holds the tool where it is"), std::string::npos) << r;
  std::printf("%s\n", r.c_str());
  EXPECT_NE(rig.state().find("Fault/SafeHold"), std::string::npos) << rig.state();
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), safety::bit(safety::Interlock::forbidden_region));
  for (int k = 0; k < 200; ++k) rig.tick();
  EXPECT_NE(rig.state().find("Fault/SafeHold"), std::string::npos) << rig.state();
}

TEST(AnatomyGuardSdf, GivenAnImagedVesselClearOfTheRouteWhenAbortedMidPunctureThenNeitherInsertionNorWithdrawalTrips) {
  testing::SimRig rig("anatomy_guard_sdf_abort");
  const double r = phantom().tool.radius;
  const Vessel v(rig.route, beside_route(rig.route, r, 1e-3 * (kMarginMm + 3.0)));
  const safety::Anatomy a = v.anatomy(phantom());
  rig.ctrl->runner().set_anatomy(&a);
  ASSERT_NO_FATAL_FAILURE(start_puncture(rig));
  const double part = 0.7 * rig.route.route.back().s;
  double closest = 1e300;
  for (int k = 0; k < 60000 && rig.state().find("Inserting") == std::string::npos; ++k) rig.tick();
  std::uint64_t allocations = 0;
  for (int k = 0; k < 60000; ++k) {
    const std::int64_t now = rig.sys->advance();
    {
      testing::ThreadAllocationScope scope;
      rig.sys->tick(now);
      allocations += scope.count();
    }
    const Vec3 tip = rig.ctrl->runner().snapshot().tip_measured;
    closest = std::min(closest, v.dist(tip));
    if ((tip - rig.route.route.front().tip).norm() > part) break;
  }
  EXPECT_EQ(allocations, 0u) << "ticks with the ψ check on";
  ASSERT_NE(rig.state().find("Puncture"), std::string::npos) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::abort).rfind("ok abort", 0), 0u) << rig.state();
  bool outside = false;
  for (int k = 0; k < 60000 && !outside; ++k) {
    rig.tick();
    closest = std::min(closest, v.dist(rig.ctrl->runner().snapshot().tip_measured));
    const std::string st = rig.state();
    outside = st.find("Withdrawing") == std::string::npos && st.find("Fault") == std::string::npos;
  }
  ASSERT_TRUE(outside) << rig.state();
  EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), 0u) << rig.state();
  std::printf("abort at 70 %%: closest approach of the tip to the vessel's voxels %.2f mm\n", closest);
}

}  // namespace
}  // namespace pcnl::fsm
