// Forward kinematics and the two-point Jacobian, checked against independent computations:
// the spec's check value, Orocos KDL on random joints, and central finite differences.
#include <random>

#include <Eigen/SVD>

#include <gtest/gtest.h>
#include <kdl/chainfksolverpos_recursive.hpp>

#include "src/kinematics/chain.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::kin {
namespace {

using pcnl::testing::robot_config;

Joints random_joints(std::mt19937_64& rng, const JointLimits& lim) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Joints q;
  for (int i = 0; i < kJoints; ++i) q[i] = lim.lower[i] + u(rng) * (lim.upper[i] - lim.lower[i]);
  return q;
}

KDL::Frame kdl_fk(const KDL::Chain& chain, const Joints& q) {
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::JntArray jq(kJoints);
  for (int i = 0; i < kJoints; ++i) jq(i) = q[i];
  KDL::Frame f;
  EXPECT_GE(fk.JntToCart(jq, f), 0);
  return f;
}

TEST(ForwardKinematics, AllJointsZeroPutsTheFlangeAtTheSpecCheckValue) {
  // GIVEN the thesis's Table 2.1  WHEN all joints are zero
  const Chain chain(robot_config().chain);
  ChainState s;
  chain.forward(Joints::Zero(), 0.0, s);
  // THEN the flange origin is at (190, 0, 308) mm (specs/kinematics.md)
  EXPECT_NEAR(s.flange_position.x(), 0.190, 1e-12);
  EXPECT_NEAR(s.flange_position.y(), 0.0, 1e-12);
  EXPECT_NEAR(s.flange_position.z(), 0.308, 1e-12);
}

TEST(ForwardKinematics, ToolPointsFollowEquations24And25) {
  // p_tip(6) = [a_t, −sin α_t·L, cos α_t·L]; p_c(6) = p_tip(6) − l·[0, −sin α_t, cos α_t]
  const ChainParams& p = robot_config().chain;
  const Chain chain(p);
  std::mt19937_64 rng(7);
  const double depth = 0.04;
  ChainState s;
  chain.forward(random_joints(rng, *robot_config().find_limits("default")), depth, s);
  const Vec3 u(0.0, -std::sin(p.tool.alpha), std::cos(p.tool.alpha));
  const Vec3 tip6 = Vec3(p.tool.a, 0.0, 0.0) + p.tool.length * u;
  EXPECT_LT((s.tip - (s.flange_rotation * tip6 + s.flange_position)).norm(), 1e-15);
  EXPECT_LT((s.shaft_point - (s.flange_rotation * (tip6 - depth * u) + s.flange_position)).norm(), 1e-15);
  EXPECT_NEAR((s.tip - s.shaft_point).norm(), depth, 1e-15);
}

TEST(ForwardKinematics, AgreesWithOrocosKdlOnTenThousandRandomJointSets) {
  const ChainParams& p = robot_config().chain;
  const Chain chain(p);
  const JointLimits& lim = *robot_config().find_limits("default");
  const KDL::Chain flange = pcnl::testing::kdl_chain(p, -1.0);
  const KDL::Chain tip = pcnl::testing::kdl_chain(p, p.tool.length);
  KDL::ChainFkSolverPos_recursive fk_flange(flange), fk_tip(tip);
  std::mt19937_64 rng(2021);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst_pos = 0.0, worst_rot = 0.0;
  for (int k = 0; k < 10000; ++k) {
    const Joints q = random_joints(rng, lim);
    const double depth = u(rng) * p.tool.length;
    ChainState s;
    chain.forward(q, depth, s);

    KDL::JntArray jq(kJoints);
    for (int i = 0; i < kJoints; ++i) jq(i) = q[i];
    KDL::Frame f, t;
    ASSERT_GE(fk_flange.JntToCart(jq, f), 0);
    ASSERT_GE(fk_tip.JntToCart(jq, t), 0);
    const KDL::Frame c = kdl_fk(pcnl::testing::kdl_chain(p, p.tool.length - depth), q);

    for (int i = 0; i < 3; ++i) {
      worst_pos = std::max(worst_pos, std::abs(s.flange_position[i] - f.p(i)));
      worst_pos = std::max(worst_pos, std::abs(s.tip[i] - t.p(i)));
      worst_pos = std::max(worst_pos, std::abs(s.shaft_point[i] - c.p(i)));
      for (int j = 0; j < 3; ++j) {
        worst_rot = std::max(worst_rot, std::abs(s.flange_rotation(i, j) - f.M(i, j)));
      }
    }
  }
  RecordProperty("worst_position_difference_m", std::to_string(worst_pos));
  std::printf("FK vs KDL over 10000 joint sets: worst position difference %.3g m, rotation %.3g\n", worst_pos, worst_rot);
  EXPECT_LT(worst_pos, 1e-9);
  EXPECT_LT(worst_rot, 1e-9);
}

TEST(Jacobian, MatchesCentralDifferencesOfBothPoints) {
  const Chain chain(robot_config().chain);
  const JointLimits& lim = *robot_config().find_limits("default");
  std::mt19937_64 rng(11);
  constexpr double h = 1e-6;
  double worst = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const Joints q = random_joints(rng, lim);
    const double depth = 0.01 + 0.1 * (k % 10) / 10.0;
    ChainState s, sp, sm;
    chain.forward(q, depth, s);
    Jacobian j;
    Chain::jacobian(s, j);
    for (int i = 0; i < kJoints; ++i) {
      Joints qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      chain.forward(qp, depth, sp);
      chain.forward(qm, depth, sm);
      TaskVec d;
      d << (sp.tip - sm.tip) / (2 * h), (sp.shaft_point - sm.shaft_point) / (2 * h);
      worst = std::max(worst, (j.col(i) - d).cwiseAbs().maxCoeff());
    }
  }
  // Central differences are O(h²) ≈ 1e-12 plus rounding ≈ 1e-16/h = 1e-10 [m/rad].
  EXPECT_LT(worst, 1e-8);
}

TEST(Jacobian, HasRankFiveBecauseTheRollAboutTheShaftMovesNeitherPoint) {
  const Chain chain(robot_config().chain);
  std::mt19937_64 rng(5);
  const JointLimits& lim = *robot_config().find_limits("default");
  for (int k = 0; k < 100; ++k) {
    ChainState s;
    chain.forward(random_joints(rng, lim), 0.05, s);
    Jacobian j;
    Chain::jacobian(s, j);
    Eigen::JacobiSVD<Jacobian> svd(j);
    const auto sv = svd.singularValues();
    EXPECT_LT(sv[5], 1e-12 * sv[0]) << "smallest singular value " << sv[5];
  }
}

}  // namespace
}  // namespace pcnl::kin
