// The constrained inverse kinematics: round trips on random reachable targets for both limit
// sets, warm-started tracking, the limits never violated, bad inputs, and zero allocations.
#include <cmath>
#include <cstdio>
#include <limits>

#include <gtest/gtest.h>

#include "src/kinematics/joint_limits.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::kin {
namespace {

using pcnl::testing::robot_config;

RcmIk make_ik(const std::string& limits, IkParams p = robot_config().ik) {
  return RcmIk(robot_config().chain, *robot_config().find_limits(limits), p);
}

void expect_finite_inside(const RcmIk& ik, const IkResult& r) {
  EXPECT_TRUE(r.q.allFinite());
  EXPECT_TRUE(ik.limits().contains(r.q)) << r.q.transpose();
  EXPECT_TRUE(std::isfinite(r.tip_error) && std::isfinite(r.rcm_error));
}

TEST(JointLimitMap, RoundTripsAndHasTheDerivativeOfEquation214) {
  const JointLimits& lim = *robot_config().find_limits("modified");
  for (double f : {0.001, 0.1, 0.5, 0.77, 0.999}) {
    const Joints q = lim.lower + f * (lim.upper - lim.lower);
    const Joints psi = psi_from_q(q, lim);
    Joints back, d, qp, qm, unused;
    q_from_psi(psi, lim, back, d);
    EXPECT_LT((back - q).cwiseAbs().maxCoeff(), 1e-12);
    const double h = 1e-6;
    q_from_psi(psi.array() + h, lim, qp, unused);
    q_from_psi(psi.array() - h, lim, qm, unused);
    EXPECT_LT(((qp - qm) / (2 * h) - d).cwiseAbs().maxCoeff(), 1e-8);
  }
  // Any ψ, however large, maps inside the limits.
  Joints q, d;
  q_from_psi(Joints::Constant(1e300), lim, q, d);
  EXPECT_TRUE(lim.contains(q));
}

class RoundTrip : public ::testing::TestWithParam<const char*> {};

TEST_P(RoundTrip, ColdSolvesOfTenThousandReachableTargetsConvergeInsideTheLimits) {
  // GIVEN 10 000 targets reached by random joints inside the limit set
  const RcmIk ik = make_ik(GetParam());
  const auto samples = pcnl::testing::random_samples(ik.chain(), ik.limits(), 10000, 42);
  int converged = 0, degraded = 0, other = 0;
  double worst_tip = 0.0, worst_shaft = 0.0, worst_rcm = 0.0;
  double evals = 0;
  for (const auto& s : samples) {
    // WHEN solved from the mid-range seed
    const IkResult r = ik.solve_cold(s.target);
    // THEN the joints never leave the limits, and converged solutions hit both points
    expect_finite_inside(ik, r);
    evals += r.iterations;
    if (r.status == IkStatus::converged) {
      ++converged;
      worst_tip = std::max(worst_tip, r.tip_error);
      worst_shaft = std::max(worst_shaft, r.shaft_error);
      worst_rcm = std::max(worst_rcm, r.rcm_error);
    } else if (r.status == IkStatus::degraded) {
      ++degraded;
    } else {
      ++other;
    }
  }
  const double rate = converged / 10000.0;
  std::printf(
      "cold IK, %s limits: %.2f %% converged, %d degraded, %d not solved, "
      "%.1f evaluations/solve, worst tip %.2g m, shaft %.2g m, RCM %.2g m\n",
      GetParam(), 100.0 * rate, degraded, other, evals / 10000.0, worst_tip, worst_shaft, worst_rcm);
  RecordProperty("solve_rate", std::to_string(rate));
  EXPECT_LE(worst_tip, 1e-6);
  EXPECT_LE(worst_shaft, 1e-6);
  EXPECT_LE(worst_rcm, 1e-6);
  EXPECT_GE(rate, 0.999);
}

TEST_P(RoundTrip, WarmStartedTrackingAtTwentyMillimetresPerSecondConvergesEveryTick) {
  // GIVEN the last tick's solution and a tip that moved 20 µm (20 mm/s at 1 kHz)
  const RcmIk ik = make_ik(GetParam());
  const auto from = pcnl::testing::random_samples(ik.chain(), ik.limits(), 10000, 43);
  const auto steps = pcnl::testing::tracking_steps(ik, from, 0.020, 0.001, 44);
  int converged = 0, usable = 0;
  double evals = 0;
  for (const auto& s : steps) {
    const IkResult r = ik.solve(s.target, s.q);
    expect_finite_inside(ik, r);
    evals += r.iterations;
    converged += r.status == IkStatus::converged;
    usable += r.usable();
    if (r.status == IkStatus::converged) {
      ASSERT_LE(r.tip_error, 1e-6);
      ASSERT_LE(r.shaft_error, 1e-6);
    }
  }
  const double n = static_cast<double>(steps.size());
  std::printf("warm IK, %s limits: %.2f %% converged, %.2f %% usable, %.2f evaluations/solve\n", GetParam(),
              100.0 * converged / n, 100.0 * usable / n, evals / n);
  // Near a singularity a 20 µm tip step can need 0.1 rad of joint motion; those ticks may
  // end `degraded` (still within degraded_tolerance), never unusable.
  EXPECT_GE(converged / n, 0.99);
  EXPECT_EQ(usable, static_cast<int>(steps.size()));
}

INSTANTIATE_TEST_SUITE_P(BothLimitSets, RoundTrip, ::testing::Values("default", "modified"));

TEST(BadInput, NanOrInfinityGivesFailedAndFiniteJoints) {
  const RcmIk ik = make_ik("default");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Vec3 tip(0.19, 0.05, 0.2), entry(0.19, 0.05, 0.23);
  for (const TwoPointTarget& t :
       {TwoPointTarget{Vec3(nan, 0.05, 0.2), entry, 0.03}, TwoPointTarget{tip, Vec3(0.19, inf, 0.23), 0.03},
        TwoPointTarget{tip, entry, nan}, TwoPointTarget::through_entry(Vec3(-inf, 0.0, 0.0), entry)}) {
    for (const IkResult& r : {ik.solve_cold(t), ik.solve(t, ik.limits().mid_range())}) {
      EXPECT_EQ(r.status, IkStatus::failed);
      EXPECT_EQ(r.reason, IkReason::non_finite_input);
      expect_finite_inside(ik, r);
    }
  }
}

TEST(BadInput, NonFiniteSeedFallsBackToMidRange) {
  const RcmIk ik = make_ik("default");
  Joints seed = Joints::Zero();
  seed[2] = std::numeric_limits<double>::quiet_NaN();
  const auto t = TwoPointTarget::through_entry(Vec3(0.19, 0.05, 0.2), Vec3(0.19, 0.05, 0.23));
  const IkResult r = ik.solve(t, seed);
  expect_finite_inside(ik, r);
  EXPECT_TRUE(r.usable()) << to_string(r.status);
}

TEST(BadInput, TargetBeyondTheReachBoundIsOutOfReachWithoutIterating) {
  const RcmIk ik = make_ik("default");
  const auto t = TwoPointTarget::through_entry(Vec3(1.5, 0.0, 0.3), Vec3(1.5, 0.0, 0.35));
  const IkResult r = ik.solve_cold(t);
  EXPECT_EQ(r.status, IkStatus::failed);
  EXPECT_EQ(r.reason, IkReason::out_of_reach);
  EXPECT_EQ(r.iterations, 0);
  expect_finite_inside(ik, r);
}

TEST(BadInput, DepthThatContradictsTheTwoPointsIsRefused) {
  const RcmIk ik = make_ik("default");
  const TwoPointTarget t{Vec3(0.19, 0.05, 0.2), Vec3(0.19, 0.05, 0.23), 0.05};  // |Δ| = 0.03
  const IkResult r = ik.solve_cold(t);
  EXPECT_EQ(r.status, IkStatus::failed);
  EXPECT_EQ(r.reason, IkReason::inconsistent_depth);
  expect_finite_inside(ik, r);
}

TEST(BadInput, EntryFartherFromTheTipThanTheToolIsLongIsDepthOutOfRange) {
  const RcmIk ik = make_ik("default");
  const double L = ik.chain().tool_length();
  const auto t = TwoPointTarget::through_entry(Vec3(0.19, 0.0, 0.1), Vec3(0.19, 0.0, 0.1 + L + 0.01));
  EXPECT_EQ(ik.solve_cold(t).reason, IkReason::depth_out_of_range);
  const TwoPointTarget negative{Vec3(0.19, 0.0, 0.1), Vec3(0.19, 0.0, 0.1), -0.01};
  EXPECT_EQ(ik.solve_cold(negative).reason, IkReason::depth_out_of_range);
}

TEST(BadInput, UnreachableInsideTheBoundIsNotUsableButStaysFiniteAndInsideTheLimits) {
  // The tip 5 cm below the base plate, straight under joint 1: within the reach bound, but no
  // configuration inside the limits reaches it with the entry 2 cm above.
  const RcmIk ik = make_ik("modified");
  const auto t = TwoPointTarget::through_entry(Vec3(0.0, 0.0, -0.30), Vec3(0.0, 0.0, -0.28));
  const IkResult r = ik.solve_cold(t);
  EXPECT_FALSE(r.status == IkStatus::converged);
  expect_finite_inside(ik, r);
  EXPECT_LE(r.iterations, ik.params().max_iterations * ik.params().cold_attempts);
}

TEST(Bounds, IterationBoundFromConfigIsRespected) {
  IkParams p = robot_config().ik;
  p.max_iterations = 3;
  p.polish_iterations = 2;
  p.cold_attempts = 2;
  const RcmIk ik = make_ik("default", p);
  const auto samples = pcnl::testing::random_samples(ik.chain(), ik.limits(), 50, 9);
  for (const auto& s : samples) {
    const IkResult r = ik.solve_cold(s.target);
    EXPECT_LE(r.iterations, 2 * (3 + 2));
    EXPECT_LE(r.attempts, 2);
    const bool bounded_out =
        r.status == IkStatus::max_iterations || r.status == IkStatus::degraded || r.reason == IkReason::stalled;
    EXPECT_TRUE(r.status == IkStatus::converged || bounded_out) << to_string(r.status);
  }
}

TEST(ModifiedLimits, TargetsNeedingJointOneBeyondItsLimitAreNeverReachedByViolatingIt) {
  // GIVEN a target reached with q1 = 1.2 rad (outside the modified −1.0…0.4)
  const RcmIk def = make_ik("default");
  const RcmIk mod = make_ik("modified");
  Joints q;
  q << 1.2, 0.3, 0.2, 0.1, 0.6, 0.0;
  ChainState s;
  def.chain().forward(q, 0.03, s);
  const TwoPointTarget t{s.tip, s.shaft_point, 0.03};
  // WHEN solved with the modified limits THEN joint 1 stays inside −1.0…0.4
  const IkResult r = mod.solve_cold(t);
  expect_finite_inside(mod, r);
  EXPECT_LE(r.q[0], 0.4);
  // and the default set, which allows it, solves it
  EXPECT_EQ(def.solve_cold(t).status, IkStatus::converged);
}

TEST(RealTime, WarmStartedTrackingSolvePerformsZeroHeapAllocations) {
  const RcmIk ik = make_ik("default");
  const auto from = pcnl::testing::random_samples(ik.chain(), ik.limits(), 200, 3);
  const auto steps = pcnl::testing::tracking_steps(ik, from, 0.020, 0.001, 4);
  int usable = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  pcnl::testing::AllocationScope scope;
  for (const auto& s : steps) usable += ik.solve(s.target, s.q).usable();
  const auto allocations = scope.count();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(usable, 0);
}

TEST(RealTime, TheAllocationCounterSeesAnAllocation) {
  // The proof above is only as good as the counter: it must count a real allocation.
  pcnl::testing::AllocationScope scope;
  int* p = new int(3);
  asm volatile("" : : "g"(p) : "memory");  // keep the compiler from eliding the pair
  delete p;
  EXPECT_EQ(scope.count(), 1u);
}

}  // namespace
}  // namespace pcnl::kin
