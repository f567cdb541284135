// The tool as a frame of the flange (specs/registration.md §1): the mount's design frame is
// thesis eq. 2.4 exactly; a calibrated frame moves the tip and the shaft as R·t + p and R·u say,
// its Jacobian still matches finite differences, and the IK reaches targets with it; the
// shipped config's [tool.frame] is the design frame, and a frame far from the design (another
// tool, a bent shaft, a length edited without the frame) or malformed is refused at load.
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/config/robot_config.hpp"
#include "src/kinematics/chain.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::kin {
namespace {

using pcnl::testing::replaced;
using pcnl::testing::repo_text;
using pcnl::testing::robot_config;

/// The shipped chain with a calibrated frame: the tip `off` from the design, the axis tilted.
ChainParams calibrated(const Vec3& off, double tilt_deg) {
  ChainParams p = robot_config().chain;
  const ToolFrame d = design_frame(p.tool);
  p.has_frame = true;
  p.frame = d;
  p.frame.tip_in_flange += off;
  const Eigen::AngleAxisd tilt(deg_to_rad(tilt_deg), d.x_in_flange);
  p.frame.axis_in_flange = tilt * d.axis_in_flange;
  return p;
}

Joints some_joints() { return (Joints() << 0.2, 0.3, -0.4, 0.5, 0.6, -0.7).finished(); }

TEST(ToolFrame, TheDesignFrameIsEquation24AndAProperFrame) {
  const ToolMount m{deg_to_rad(-90), 0.004, 0.15};
  const ToolFrame f = design_frame(m);
  const Vec3 u(0.0, -std::sin(m.alpha), std::cos(m.alpha));
  EXPECT_LT((f.tip_in_flange - (Vec3(m.a, 0, 0) + m.length * u)).norm(), 1e-15);
  EXPECT_LT((f.axis_in_flange - u).norm(), 1e-15);
  const Mat3 r = f.rotation();
  EXPECT_LT((r.transpose() * r - Mat3::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
}

TEST(ToolFrame, WithoutACalibrationTheChainUsesTheDesignFrameBitForBit) {
  ChainParams with = robot_config().chain;
  with.has_frame = false;
  ChainParams design = with;
  design.has_frame = true;
  design.frame = design_frame(with.tool);
  ChainState a, b;
  Chain(with).forward(some_joints(), 0.03, a);
  Chain(design).forward(some_joints(), 0.03, b);
  EXPECT_EQ(a.tip, b.tip);
  EXPECT_EQ(a.shaft_point, b.shaft_point);
}

TEST(ToolFrame, ACalibratedFrameMovesTipAndShaftAsTheFrameSays) {
  // GIVEN a tool 3 mm off the design tip with its axis tilted 2°
  const ChainParams p = calibrated(Vec3(0.002, -0.001, 0.002), 2.0);
  const Chain chain(p);
  ChainState s;
  const double depth = 0.05;
  chain.forward(some_joints(), depth, s);
  // THEN the tip is R·t + p and the shaft point lies `depth` back along R·u
  EXPECT_LT((s.tip - (s.flange_rotation * p.frame.tip_in_flange + s.flange_position)).norm(), 1e-15);
  EXPECT_LT((s.shaft_direction - s.flange_rotation * p.frame.axis_in_flange).norm(), 1e-15);
  EXPECT_LT((s.shaft_point - (s.tip - depth * s.shaft_direction)).norm(), 1e-15);
  // AND differs from the design tip by the rotated offset
  ChainState d;
  Chain(robot_config().chain).forward(some_joints(), depth, d);
  EXPECT_NEAR((s.tip - d.tip).norm(), 0.003, 1e-12);
  // AND the analytic Jacobian matches central differences
  Jacobian j;
  Chain::jacobian(s, j);
  for (int i = 0; i < kJoints; ++i) {
    Joints qp = some_joints(), qm = some_joints();
    qp[i] += 1e-6, qm[i] -= 1e-6;
    ChainState sp, sm;
    chain.forward(qp, depth, sp), chain.forward(qm, depth, sm);
    TaskVec num;
    num << (sp.tip - sm.tip) / 2e-6, (sp.shaft_point - sm.shaft_point) / 2e-6;
    EXPECT_LT((j.col(i) - num).norm(), 1e-7) << "joint " << i;
  }
}

TEST(ToolFrame, TheIkReachesTargetsWithACalibratedFrame) {
  const ChainParams p = calibrated(Vec3(-0.003, 0.002, 0.001), 1.5);
  const RcmIk ik(p, *robot_config().find_limits("default"), robot_config().ik);
  const auto samples = pcnl::testing::random_samples(ik.chain(), ik.limits(), 500, 5);
  int converged = 0;
  for (const auto& s : samples) converged += ik.solve_cold(s.target).status == IkStatus::converged ? 1 : 0;
  EXPECT_GE(converged, 495) << "of 500 reachable targets";
}

std::string load_error(const std::string& text) {
  try {
    config::parse_robot_config(text, "meca500.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ToolFrame, TheShippedFrameIsTheDesignAndAFarOrMalformedOneIsRefused) {
  const config::RobotConfig& c = robot_config();
  ASSERT_TRUE(c.chain.has_frame) << "config/meca500.toml gives [tool.frame]";
  const ToolFrame d = design_frame(c.chain.tool);
  EXPECT_LT((c.chain.frame.tip_in_flange - d.tip_in_flange).norm(), 1e-12);
  EXPECT_LT((c.chain.frame.axis_in_flange - d.axis_in_flange).norm(), 1e-12);
  const std::string text = repo_text("config/meca500.toml");
  const struct {
    const char *from, *to, *expect;
  } bad[] = {
      {"tip_in_flange_mm = [0, 150, 0]", "tip_in_flange_mm = [0, 171, 0]",
       "tool.frame.tip_in_flange_mm: expected within 10 mm of the design tip"},
      {"length_mm = 150", "length_mm = 180", "found 30 mm from it: another tool or mount, or a length changed"},
      {"axis_in_flange   = [0, 1, 0]", "axis_in_flange   = [0, 1, 0.07]", "tool.frame.axis_in_flange: expected within 3 deg"},
      {"axis_in_flange   = [0, 1, 0]", "axis_in_flange   = [0, 0, 0]", "expected a unit vector"},
      {"axis_in_flange   = [0, 1, 0]", "axis_in_flange   = [0, 1, 0]\nx_in_flange = [0, 1, 0]",
       "x_in_flange: expected a direction"},
      {"tip_in_flange_mm = [0, 150, 0]", "tip_in_flange_mm = [0, 150, nan]", "tip_in_flange_mm[3]"},
  };
  for (const auto& b : bad) {
    const std::string why = load_error(replaced(text, b.from, b.to));
    EXPECT_NE(why.find(b.expect), std::string::npos) << b.to << ": " << why;
  }
}

}  // namespace
}  // namespace pcnl::kin
