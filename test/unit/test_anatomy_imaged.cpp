// The imaged anatomy guarded in the tick (src/safety/anatomy.hpp ImagedAnatomy, check_imaged;
// src/plan/anatomy_regions.hpp's registered overload; specs/imaging-anatomy.md §4.6): ψ in the
// base frame through a rigid registration trips forbidden_region for the tip and for the shaft
// on an imaged obstacle, names the class, leaves a clear route alone and does not depend on the
// registration; while withdrawing only contact trips (r − m_min), never along the insertion's
// track; no heap in the evaluation. The truth is test/support/imaged_world.hpp's brute force.
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/plan/anatomy_regions.hpp"
#include "src/safety/interlocks.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/imaged_world.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/procedure_env.hpp"

namespace pcnl::safety {
namespace {

using kin::Vec3;
using pcnl::testing::ImagedWorld;

constexpr double kToolRadius = 1e-3;  // [m]

const ImagedWorld& world() {
  static const ImagedWorld w(pcnl::testing::imaged_grid(Vec3(0.8, 0.8, 0.8), 0.3));
  return w;
}

/// T_base←image and the scenario as registered_scenario leaves it: skin and tool in the base
/// frame, the imaged structures with their fields, ψ shared.
struct Registered {
  kin::Mat3 r = kin::Mat3::Identity();
  Vec3 t = Vec3::Zero();  // [m]
  plan::Scenario s;
  Anatomy a;

  Registered(const kin::Mat3& rotation, const Vec3& translation) : r(rotation), t(translation) {
    const ImagedWorld& w = world();
    s.tool.radius = kToolRadius;
    // The skin: the plane j = 2 of the grid, outward toward −j.
    s.skin.center = base(w.at(24, 2, 18));
    s.skin.normal = r * (w.at(24, 1, 18) - w.at(24, 2, 18)).normalized();
    s.sdf = std::make_shared<const anatomy::Sdf>(w.sdf);
    s.safety_field = pcnl::testing::kPsiField;
    add("rib 12", anatomy::TissueClass::bone, pcnl::testing::kBoneField, pcnl::testing::kBoneMarginMm);
    add("renal pelvis", anatomy::TissueClass::collecting_system, pcnl::testing::kCollectingField,
        pcnl::testing::kCollectingMarginMm);
    a = plan::anatomy_regions(s, 32, r, t);
  }
  void add(const char* name, anatomy::TissueClass c, int field, double margin_mm) {
    plan::Structure st;
    st.name = name, st.tissue = c, st.imaged = true, st.role = anatomy::Role::obstacle, st.field = field;
    st.margin = 1e-3 * margin_mm;
    s.structures.push_back(st);
  }
  /// The base-frame point [m] of an image point [mm].
  Vec3 base(const Vec3& lps_mm) const { return r * (1e-3 * lps_mm) + t; }
  Vec3 at(double i, double j, double k) const { return base(world().at(i, j, k)); }
};

const Registered& turned() {
  static const Registered reg(Eigen::AngleAxisd(1.3, Vec3(0.5, -0.2, 0.8).normalized()).toRotationMatrix(),
                              Vec3(0.18, -0.07, 0.11));
  return reg;
}

Snapshot at(const Vec3& tip, bool has_entry = false, const Vec3& entry = Vec3::Zero(), bool withdrawing = false) {
  Snapshot s;
  s.tip_measured = s.tip_target = tip;
  s.has_target = true;
  s.has_entry = has_entry;
  s.entry_point = entry;
  s.withdrawing = withdrawing;
  return s;
}

Evaluation eval(const Snapshot& s, const Anatomy& a) {
  return evaluate(s, pcnl::testing::safety_limits(), *pcnl::testing::robot_config().find_limits("default"),
                  bit(Interlock::forbidden_region), &a);
}

const TripInfo& info(const Evaluation& e) { return e.info[static_cast<int>(Interlock::forbidden_region)]; }

/// The smallest f [mm] along the shaft between the grid indices a and b, every 0.25 mm (brute force).
template <class F>
double min_along(const Vec3& a_index, const Vec3& b_index, F f) {
  const Vec3 a = world().at(a_index[0], a_index[1], a_index[2]), b = world().at(b_index[0], b_index[1], b_index[2]);
  const int steps = static_cast<int>((b - a).norm() / 0.25) + 1;
  double m = 1e300;
  for (int k = 0; k <= steps; ++k) m = std::fmin(m, f(Vec3(a + (static_cast<double>(k) / steps) * (b - a))));
  return m;
}

std::string text(const TripInfo& t) {
  char b[256];
  describe(Interlock::forbidden_region, t, b, sizeof b);
  return b;
}

TEST(AnatomyImaged, GivenAScenarioWithImagingWhenBuiltWithAndWithoutTheRegistrationThenOnlyTheRegisteredOneGuardsPsi) {
  const Registered& reg = turned();
  EXPECT_TRUE(reg.a.imaged.set());
  EXPECT_EQ(reg.a.count, 0) << "imaged structures are no convex zones";
  EXPECT_EQ(reg.a.imaged.class_count, 2);
  EXPECT_DOUBLE_EQ(reg.a.imaged.withdraw_relief_mm, pcnl::testing::kCollectingMarginMm) << "the smallest margin";
  EXPECT_DOUBLE_EQ(reg.a.imaged.step_min_mm, 0.4);
  const Anatomy unregistered = plan::anatomy_regions(reg.s, 32);
  EXPECT_FALSE(unregistered.imaged.set()) << "an image-frame ψ is not guarded before registration";
  EXPECT_EQ(check_anatomy(unregistered, reg.at(28.6, 20, 18), reg.at(28.6, 20, 18)).zone, -1);
}

TEST(AnatomyImaged, GivenATipWithinTheBonesMarginWhenEvaluatedThenForbiddenRegionTripsAndNamesTheBone) {
  const Registered& reg = turned();
  const Vec3 tip = reg.at(28.6, 20, 18);  // 0.9 mm from the box, margin 3 mm
  ASSERT_LT(world().truth(world().at(28.6, 20, 18)), 1.0);
  const Evaluation e = eval(at(tip), reg.a);
  ASSERT_TRUE(e.trips(Interlock::forbidden_region));
  const TripInfo& t = info(e);
  ASSERT_TRUE(is_imaged_trip(t.index)) << t.index;
  EXPECT_EQ(imaged_trip_class(t.index), static_cast<int>(anatomy::TissueClass::bone));
  EXPECT_EQ(imaged_trip_verdict(t.index), anatomy::ShaftVerdict::violated);
  EXPECT_LT(t.value, t.limit);
  EXPECT_DOUBLE_EQ(t.limit, kToolRadius);
  const std::string s = text(t);
  EXPECT_NE(s.find("imaged bone"), std::string::npos) << s;
  EXPECT_NE(s.find("violated"), std::string::npos) << s;
  std::printf("%s\n", s.c_str());
}

TEST(AnatomyImaged, GivenATipNearThePelvisWhenEvaluatedThenTheTripNamesTheCollectingSystem) {
  const Registered& reg = turned();
  const Vec3 tip = reg.at(11.3, 28.6, 23.9);  // 1.1 mm from the ball's voxels, margin 1.5 mm
  const Evaluation e = eval(at(tip), reg.a);
  ASSERT_TRUE(e.trips(Interlock::forbidden_region));
  EXPECT_EQ(imaged_trip_class(info(e).index), static_cast<int>(anatomy::TissueClass::collecting_system));
  EXPECT_NE(text(info(e)).find("imaged collecting_system"), std::string::npos) << text(info(e));
}

TEST(AnatomyImaged, GivenAShaftThroughTheBoneAndAClearTipWhenEvaluatedThenOnlyTheShaftGuardTrips) {
  Anatomy a = turned().a;  // a copy: it shares the Sdf
  const Vec3 entry = turned().at(23.5, 2, 18), tip = turned().at(23.5, 36, 18);  // through the box
  ASSERT_GT(world().truth(world().at(23.5, 36, 18)), 3.0);
  a.guard_shaft = true;
  const Evaluation with = eval(at(tip, true, entry), a);
  ASSERT_TRUE(with.trips(Interlock::forbidden_region));
  EXPECT_TRUE(is_imaged_trip(info(with).index));
  EXPECT_EQ(imaged_trip_class(info(with).index), static_cast<int>(anatomy::TissueClass::bone));
  const AnatomyHit h = check_anatomy(a, entry, tip);
  EXPECT_EQ(h.zone, kImagedZone);
  EXPECT_GT(h.trace.s_mm, 0.0) << "the tip passed; the trace stopped along the shaft";
  EXPECT_LE(h.trace.lookups, anatomy::kMaxShaftLookups);
  a.guard_shaft = false;
  EXPECT_FALSE(eval(at(tip, true, entry), a).trips(Interlock::forbidden_region)) << "the tip alone is clear";
}

TEST(AnatomyImaged, GivenAClearRouteWhenEveryTickAlongItIsEvaluatedThenNothingTrips) {
  const Registered& reg = turned();
  const Vec3 entry = reg.at(40, 2, 4), target = reg.at(40, 30, 30);
  for (int k = 0; k <= 400; ++k) {
    const Vec3 tip = entry + (k / 400.0) * (target - entry);
    const Evaluation e = eval(at(tip, true, entry), reg.a);
    ASSERT_FALSE(e.trips(Interlock::forbidden_region)) << k << ": " << text(info(e));
  }
  for (int k = 0; k <= 400; k += 8) {
    const Vec3 x = world().at(40, 2, 4) + (k / 400.0) * (world().at(40, 30, 30) - world().at(40, 2, 4));
    EXPECT_GE(world().truth(x), 1.0) << "the route is clear by brute force too";
  }
}

TEST(AnatomyImaged, GivenTheTipAboveTheSkinWhenEvaluatedThenPsiIsNotConsulted) {
  const Registered& reg = turned();
  EXPECT_FALSE(eval(at(reg.at(28.6, 1, 18)), reg.a).trips(Interlock::forbidden_region));
}

TEST(AnatomyImaged, GivenTwoRigidRegistrationsWhenTheSameShaftsAreCheckedThenTheVerdictsAreUnchanged) {
  const Registered identity(kin::Mat3::Identity(), Vec3::Zero());
  const Registered& reg = turned();
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int hits = 0;
  for (int n = 0; n < 400; ++n) {
    const Vec3 e(2 + 44 * u(rng), 2 + 36 * u(rng), 2 + 32 * u(rng)), g(2 + 44 * u(rng), 2 + 36 * u(rng), 2 + 32 * u(rng));
    const AnatomyHit a = check_anatomy(identity.a, identity.at(e[0], e[1], e[2]), identity.at(g[0], g[1], g[2]));
    const AnatomyHit b = check_anatomy(reg.a, reg.at(e[0], e[1], e[2]), reg.at(g[0], g[1], g[2]));
    EXPECT_EQ(a.trip_index(), b.trip_index()) << n;
    EXPECT_EQ(a.trace.lookups, b.trace.lookups) << n;
    EXPECT_NEAR(a.trace.s_mm, b.trace.s_mm, 1e-6) << n;
    hits += a.zone >= 0;
  }
  EXPECT_GT(hits, 0);
  EXPECT_LT(hits, 400);
}

// The insertion goes straight toward the pelvis until the guard trips; the withdrawal then
// retraces it (shaft from the entry) and never trips; a tool in contact trips even withdrawing.
TEST(AnatomyImaged, GivenAnInsertionThatTrippedWhenWithdrawingAlongItsTrackThenNothingTripsButContactDoes) {
  const Registered& reg = turned();
  const Vec3 entry = reg.at(11.3, 2, 18.2), toward = reg.at(11.3, 28.6, 18.2);  // the ball's centre
  const Vec3 dir = (toward - entry).normalized();
  double s = 0.0;
  for (; s < (toward - entry).norm(); s += 20e-6) {  // 20 µm per tick
    if (eval(at(entry + s * dir, true, entry), reg.a).trips(Interlock::forbidden_region)) break;
  }
  const Vec3 stop = entry + s * dir;
  ASSERT_TRUE(eval(at(stop, true, entry), reg.a).trips(Interlock::forbidden_region)) << "the insertion never tripped";
  const Vec3 stop_mm = 1e3 * (reg.r.transpose() * (stop - reg.t));
  EXPECT_GT(world().dist_collecting(stop_mm), 1e3 * kToolRadius) << "tripped before contact";
  for (double w = s; w >= 0.0; w -= 20e-6) {
    const Evaluation e = eval(at(entry + w * dir, true, entry, true), reg.a);
    ASSERT_FALSE(e.trips(Interlock::forbidden_region)) << "withdrawal tripped " << (s - w) * 1e3 << " mm back: " << text(info(e));
  }
  // Contact: the pelvis's voxels 0.72 mm from the tip, within the tool's radius.
  const Vec3 contact = reg.at(11.3, 28.6, 23.4);
  ASSERT_LT(world().dist_collecting(world().at(11.3, 28.6, 23.4)), 1e3 * kToolRadius);
  EXPECT_TRUE(eval(at(contact, true, entry, true), reg.a).trips(Interlock::forbidden_region));
  std::printf("insertion toward the pelvis tripped at %.2f mm, %.2f mm from its voxels; withdrawal clear\n", s * 1e3,
              world().dist_collecting(stop_mm));
}

TEST(AnatomyImaged, GivenRandomToolPositionsWhenAWithdrawalIsNotTrippedThenNoClassTouchesTheShaft) {
  const Registered& reg = turned();
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int passed = 0, tripped = 0;
  for (int n = 0; n < 3000; ++n) {
    // Tips about both structures, the shaft from the skin above.
    const bool near_bone = n % 2 == 0;
    const Vec3 c = near_bone ? Vec3(23.5, 19.5, 17.5) : Vec3(11.3, 28.6, 18.2);
    const Vec3 half = near_bone ? Vec3(8, 9, 12) : Vec3(7, 7, 7);
    const Vec3 g = c + Vec3((2 * u(rng) - 1) * half[0], (2 * u(rng) - 1) * half[1], (2 * u(rng) - 1) * half[2]);
    const Vec3 e(g[0], 2.0, g[2]);
    const Evaluation ev = eval(at(reg.at(g[0], g[1], g[2]), true, reg.at(e[0], e[1], e[2]), true), reg.a);
    if (ev.trips(Interlock::forbidden_region)) {
      ++tripped;
      continue;
    }
    ++passed;
    const auto contact = [](const Vec3& x) { return std::fmin(world().dist_bone(x), world().dist_collecting(x)); };
    ASSERT_GE(min_along(e, g, contact), 1e3 * kToolRadius) << n;
  }
  EXPECT_GT(passed, 100);
  EXPECT_GT(tripped, 100);
}

// One trace decides both tips of a tick when they are within kFusedTipGap: sound by brute force.
TEST(AnatomyImaged, GivenMeasuredAndTargetTipsCloseTogetherWhenNothingTripsThenBothShaftsAreClearByBruteForce) {
  const Registered& reg = turned();
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int passed = 0, tripped = 0;
  for (int n = 0; n < 1500; ++n) {
    const Vec3 g(18 + 14 * u(rng), 6 + 28 * u(rng), 6 + 24 * u(rng));           // tips about the bone box
    const Vec3 off = 0.2 / 0.8 * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);  // ≤ 0.17 mm in index units
    const Vec3 e(g[0], 2.0, g[2]);
    Snapshot s = at(reg.at(g[0], g[1], g[2]), true, reg.at(e[0], e[1], e[2]));
    s.tip_target = reg.at(g[0] + off[0], g[1] + off[1], g[2] + off[2]);
    ASSERT_LE((s.tip_target - s.tip_measured).norm(), kFusedTipGap);
    if (eval(s, reg.a).trips(Interlock::forbidden_region)) {
      ++tripped;
      continue;
    }
    ++passed;
    for (const Vec3& tip : {g, Vec3(g + off)})
      ASSERT_GE(min_along(e, tip, [](const Vec3& x) { return world().truth(x); }), 1e3 * kToolRadius) << n;
  }
  EXPECT_GT(passed, 100);
  EXPECT_GT(tripped, 100);
}

TEST(AnatomyImaged, GivenATargetTipFarFromTheMeasuredOneWhenOnlyTheMeasuredIsInTheMarginThenItTrips) {
  const Registered& reg = turned();
  Snapshot s = at(reg.at(28.6, 20, 18));   // within the bone's margin
  s.tip_target = reg.at(40, 20, 18);       // 9 mm away, clear: no fused trace
  EXPECT_TRUE(eval(s, reg.a).trips(Interlock::forbidden_region));
  s.tip_measured = reg.at(40, 20, 18), s.tip_target = reg.at(28.6, 20, 18);
  EXPECT_TRUE(eval(s, reg.a).trips(Interlock::forbidden_region));
}

TEST(AnatomyImaged, GivenACopyOfTheAnatomyWhenTheScenarioIsGoneThenTheCopyStillGuards) {
  Anatomy copy;
  {
    const Registered reg(kin::Mat3::Identity(), Vec3(0.1, 0.2, 0.3));
    copy = reg.a;
  }
  ASSERT_TRUE(copy.imaged.set());
  const Vec3 tip = 1e-3 * world().at(28.6, 20, 18) + Vec3(0.1, 0.2, 0.3);
  EXPECT_EQ(check_anatomy(copy, tip, tip).zone, kImagedZone);
}

TEST(AnatomyImaged, GivenTheImagedCheckOnWhenEvaluatedManyTimesThenNoHeapAllocation) {
  const Registered& reg = turned();
  std::vector<Snapshot> snaps;
  for (int k = 0; k < 200; ++k) {
    const Vec3 entry = reg.at(5 + 0.2 * k, 2, 18), tip = reg.at(5 + 0.2 * k, 10 + 0.1 * k, 18);
    snaps.push_back(at(tip, true, entry, k % 3 == 0));
  }
  int trips = 0;
  pcnl::testing::AllocationScope scope;
  for (const Snapshot& s : snaps) trips += eval(s, reg.a).trips(Interlock::forbidden_region) ? 1 : 0;
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(trips, 0);
}

}  // namespace
}  // namespace pcnl::safety
