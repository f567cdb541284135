// The anatomy guarded at run time (src/safety/anatomy.hpp, src/plan/anatomy_regions.hpp): the
// scenario's obstacle structures grown by their margins trip the forbidden_region interlock
// while the tool's clearance is still in (0, margin], for the tip and for the shaft chord from
// the entry; the kidney the path enters is not a zone, no target lies in one, and above the
// skin the anatomy is not consulted. The check allocates nothing.
#include <gtest/gtest.h>

#include "src/plan/anatomy_regions.hpp"
#include "src/safety/interlocks.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/procedure_env.hpp"

namespace pcnl::safety {
namespace {

using kin::Vec3;

const kin::JointLimits& joints() { return *pcnl::testing::robot_config().find_limits("default"); }

struct Phantom {
  plan::Scenario s = plan::load_scenario(pcnl::testing::repo_path("config/scenarios/phantom.toml"));
  Anatomy a = plan::anatomy_regions(s, 32);
  int zone(const std::string& name) const {  // index among the obstacles, as anatomy_regions counts
    int k = 0;
    for (const plan::Structure& st : s.structures) {
      if (!st.obstacle) continue;
      if (st.name == name) return k;
      ++k;
    }
    return -1;
  }
};

/// A snapshot where only the tip (and the entry) matter: forbidden_region alone is armed.
Snapshot at(const Vec3& tip, bool has_entry = false, const Vec3& entry = Vec3::Zero()) {
  Snapshot s;
  s.tip_measured = s.tip_target = tip;
  s.has_target = true;
  s.has_entry = has_entry;
  s.entry_point = entry;
  return s;
}

Evaluation eval(const Snapshot& s, const Anatomy* a) {
  return evaluate(s, pcnl::testing::safety_limits(), joints(), bit(Interlock::forbidden_region), a);
}

TEST(Anatomy, GivenThePhantomWhenBuiltThenEveryObstacleIsAZoneAndTheKidneyIsNot) {
  const Phantom p;
  int obstacles = 0;
  for (const plan::Structure& st : p.s.structures) obstacles += st.obstacle ? 1 : 0;
  EXPECT_EQ(p.a.count, obstacles);
  EXPECT_EQ(p.zone("kidney"), -1);
  EXPECT_DOUBLE_EQ(p.a.zones[p.zone("rod")].margin, 5e-3) << "bone: its full 5 mm";
  EXPECT_DOUBLE_EQ(p.a.tool_radius, p.s.tool.radius);
}

TEST(Anatomy, GivenEveryTargetOfBothScenariosWhenCheckedThenNoZoneHoldsIt) {
  for (const char* f : {"config/scenarios/phantom.toml", "config/scenarios/patient.toml"}) {
    const plan::Scenario s = plan::load_scenario(pcnl::testing::repo_path(f));
    const Anatomy a = plan::anatomy_regions(s, 32);
    for (const plan::Target& t : s.targets) EXPECT_EQ(check_anatomy(a, t.position, t.position).zone, -1) << f << ": " << t.name;
  }
}

TEST(Anatomy, GivenTheTipApproachingTheRodWhenItTripsThenItsClearanceIsPositiveAndWithinTheMargin) {
  const Phantom p;
  const int rod = p.zone("rod");
  const ConvexRegion& r = p.a.zones[rod].region;
  // Straight up toward the rod's axis from 30 mm below it, in 0.05 mm steps (50 mm/s at 1 kHz).
  const Vec3 axis_point(0.2, -0.016, 0.126);
  bool tripped = false;
  for (double below = 0.030; below > 0.0 && !tripped; below -= 50e-6) {
    const Vec3 tip = axis_point - Vec3(0, 0, below);
    const Evaluation e = eval(at(tip), &p.a);
    if (!e.trips(Interlock::forbidden_region)) continue;
    tripped = true;
    const TripInfo& t = e.info[static_cast<int>(Interlock::forbidden_region)];
    const double clearance = distance(r, tip) - p.a.tool_radius;
    EXPECT_EQ(t.index, kAnatomyIndexBase + rod);
    EXPECT_GT(clearance, 0.0);
    EXPECT_LE(clearance, p.a.zones[rod].margin);
    EXPECT_LE(clearance, p.s.structures[6].margin) << "within the scenario's margin";
    EXPECT_GT(clearance, p.a.zones[rod].margin - 100e-6) << "trips within one step of the margin";
    EXPECT_NEAR(t.value, clearance, 1e-9);
    EXPECT_DOUBLE_EQ(t.limit, p.a.zones[rod].margin);
  }
  EXPECT_TRUE(tripped);
}

TEST(Anatomy, GivenAShaftChordPassingTheRodWhenTheShaftIsGuardedThenItTripsAndTipOnlyItDoesNot) {
  Phantom p;
  const Vec3 entry(0.2, -0.03, 0.14), tip(0.2, -0.002, 0.112);  // the chord crosses the rod
  const ConvexRegion& r = p.a.zones[p.zone("rod")].region;
  ASSERT_GT(distance(r, tip) - p.a.tool_radius, 5e-3) << "the tip alone is clear";
  ASSERT_GT(distance(r, entry) - p.a.tool_radius, 5e-3) << "the entry alone is clear";
  EXPECT_TRUE(eval(at(tip, true, entry), &p.a).trips(Interlock::forbidden_region));
  p.a.guard_shaft = false;
  EXPECT_FALSE(eval(at(tip, true, entry), &p.a).trips(Interlock::forbidden_region));
}

TEST(Anatomy, GivenTheWithdrawalWhenTheTipIsInsideTheMarginThenOnlyContactTrips) {
  const Phantom p;
  const int rod = p.zone("rod");
  const Vec3 tip(0.2, -0.016, 0.126 - 0.005 - p.a.tool_radius - 0.0035);  // 3.5 mm under the rod's surface
  Snapshot s = at(tip);
  EXPECT_TRUE(eval(s, &p.a).trips(Interlock::forbidden_region)) << "inserting: guard at 4 mm";
  s.withdrawing = true;
  EXPECT_FALSE(eval(s, &p.a).trips(Interlock::forbidden_region)) << "withdrawing: only contact trips";
  s.tip_measured = s.tip_target = tip + Vec3(0, 0, 0.0036);  // the tool's surface 0.1 mm into the rod
  const Evaluation e = eval(s, &p.a);
  ASSERT_TRUE(e.trips(Interlock::forbidden_region));
  EXPECT_EQ(e.info[static_cast<int>(Interlock::forbidden_region)].index, kAnatomyIndexBase + rod);
  EXPECT_DOUBLE_EQ(e.info[static_cast<int>(Interlock::forbidden_region)].limit, 0.0);
}

TEST(Anatomy, GivenTheTipAboveTheSkinWhenNearTheLidThenTheAnatomyIsNotConsulted) {
  const Phantom p;
  const Vec3 over_lid(0.29, 0.0, 0.1415);  // 1.5 mm above the lid, outside the body
  EXPECT_FALSE(eval(at(over_lid), &p.a).trips(Interlock::forbidden_region));
  EXPECT_TRUE(eval(at(Vec3(0.29, 0.0, 0.1395)), &p.a).trips(Interlock::forbidden_region)) << "just under the skin it is";
}

TEST(Anatomy, GivenNoAnatomyWhenTheTipIsInsideTheRodThenOnlySafetyTomlRegionsCount) {
  EXPECT_FALSE(eval(at(Vec3(0.2, -0.016, 0.126)), nullptr).trips(Interlock::forbidden_region));
}

TEST(Anatomy, GivenATripWhenDescribedThenItNamesTheStructureClearanceAndMargin) {
  TripInfo t{3.2e-3, 5e-3, kAnatomyIndexBase + 6};
  char b[160];
  describe(Interlock::forbidden_region, t, b, sizeof b);
  EXPECT_STREQ(b, "forbidden_region: tool within the margin of anatomy structure 7 (tip clearance 3.20 mm, margin 5.00 mm)");
}

// The cull by the box's face slabs and the closed-form tip check decide as the plain MPR query
// of the shaft against every grown structure does, for tips and chords all over both bodies
// (points within 1 µm of a grown surface, where rounding may decide either way, left out).
TEST(Anatomy, GivenTipsAndChordsAllOverWhenCheckedThenTheFastPathsDecideAsTheMprQuery) {
  for (const char* name : {"phantom", "patient"}) {
    const plan::Scenario sc = plan::load_scenario(pcnl::testing::repo_path(std::string("config/scenarios/") + name + ".toml"));
    const Anatomy a = plan::anatomy_regions(sc, 64);
    std::uint32_t seed = 12345;
    auto uniform = [&seed](double lo, double hi) {
      seed = seed * 1664525u + 1013904223u;
      return lo + (hi - lo) * (seed >> 8) / double(1u << 24);
    };
    const Vec3 e = sc.entries.front().position;
    int decided = 0, hits = 0;
    for (int n = 0; n < 4000; ++n) {
      const Vec3 tip = e + Vec3(uniform(-0.12, 0.12), uniform(-0.12, 0.12), uniform(-0.15, 0.0));
      const Vec3 from = n % 2 ? tip : e;  // the tip alone, or the chord from the entry
      ConvexRegion shaft;
      shaft.shape = Shape::capsule, shaft.p0 = from, shaft.p1 = tip, shaft.radius = a.tool_radius;
      int expected = -1;
      bool near_surface = false;
      for (int k = 0; k < a.count && expected < 0; ++k) {
        const double d = distance(a.zones[k].region, tip, 64) - a.tool_radius - a.zones[k].margin;
        if (from == tip && std::abs(d) < 1e-6) near_surface = true;
        if (intersect(a.zones[k].region, shaft, a.zones[k].margin, 64) != RegionHit::outside) expected = k;
      }
      if (near_surface) continue;
      ++decided;
      hits += expected >= 0 ? 1 : 0;
      EXPECT_EQ(check_anatomy(a, from, tip).zone, expected)
          << name << " tip " << tip.transpose() << (from == tip ? " alone" : " chord");
    }
    EXPECT_GT(decided, 3900) << name;
    EXPECT_GT(hits, 100) << name << ": the sample never reached a structure";
    EXPECT_LT(hits, decided - 100) << name << ": the sample never missed one";
  }
}

TEST(Anatomy, GivenTheCheckWhenRunManyTimesThenItAllocatesNothing) {
  const Phantom p;
  int trips = 0;
  const pcnl::testing::AllocationScope scope;
  for (int k = 0; k < 1000; ++k) {  // up through the rod and out of it
    const Vec3 tip(0.2, -0.016, 0.100 + 3e-5 * k);
    trips += eval(at(tip, true, Vec3(0.2, 0, 0.14)), &p.a).trips(Interlock::forbidden_region) ? 1 : 0;
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(trips, 0);
}

}  // namespace
}  // namespace pcnl::safety
