// The simulated phantom (specs/registration.md §6, hal/sim/phantom.hpp): the seeded truth
// (T_base←image within max_deg and max_mm, the real tool off its design by exactly
// tool_error_mm and tool_axis_error_deg, the same for the same seed), the touch oracle (its
// joints seat the TRUE tip on the point along the approach, to 1e-9 m without noise; with noise
// the seating error has the configured RMS, the reported joints the arm's repeatability), the
// estimates it feeds (a pivot calibration recovers the true tip within 0.6 mm at 0.3 mm touch
// noise; a registration of the phantom's fiducials recovers T within 0.5° and 0.8 mm at the
// centroid), and the world's touch_pose / truth by name (a real box: not supported).
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "hal/box.hpp"
#include "hal/sim/phantom.hpp"
#include "hal/sim/sim_world.hpp"
#include "src/config/box_config.hpp"
#include "src/config/config_error.hpp"
#include "src/config/robot_config.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/pivot.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::hal::sim {
namespace {

using kin::Vec3;

const config::BoxConfig& sim_config() {
  static const config::BoxConfig c = config::load_box_config(testing::repo_path("config/sim.toml"));
  return c;
}

const plan::Scenario& phantom_scenario() {
  static const plan::Scenario s = plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml"));
  return s;
}

OracleRobot oracle(double repeatability = 0.0) {
  const config::RobotConfig& rc = testing::robot_config();
  return OracleRobot{rc.chain, *rc.find_limits("default"), rc.ik, repeatability};
}

Vec3 centroid(const std::vector<plan::Fiducial>& f) {
  Vec3 c = Vec3::Zero();
  for (const plan::Fiducial& d : f) c += d.position / static_cast<double>(f.size());
  return c;
}

PhantomTruth truth_for(std::uint64_t seed) {
  config::PhantomConfig p = sim_config().phantom;
  p.seed = seed;
  return draw_phantom(p, testing::robot_config().chain.tool_frame(), centroid(phantom_scenario().fiducials));
}

/// FK of q with the given tool: tip and the shaft direction (toward the tip), base frame.
void fk(const kin::ToolFrame& tool, const kin::Joints& q, Vec3& tip, Vec3& shaft_dir, reg::Rigid* flange = nullptr) {
  kin::ChainParams p = testing::robot_config().chain;
  p.has_frame = true, p.frame = tool;
  const kin::Chain chain(p);
  kin::ChainState s;
  chain.forward(q, 0.05, s);
  tip = s.tip, shaft_dir = s.shaft_direction;
  if (flange) *flange = reg::Rigid{s.flange_rotation, s.flange_position};
}

double angle(const kin::Mat3& r) { return Eigen::AngleAxisd(r).angle(); }

TEST(SimPhantom, GIVEN_the_shipped_sim_phantom_WHEN_loaded_THEN_it_holds_the_specs_defaults) {
  const config::PhantomConfig& p = sim_config().phantom;
  EXPECT_NEAR(p.max_rotation, kin::deg_to_rad(10), 1e-15);
  EXPECT_NEAR(p.max_translation, 0.020, 1e-15);
  EXPECT_NEAR(p.tool_error, 0.003, 1e-15);
  EXPECT_NEAR(p.tool_axis_error, kin::deg_to_rad(1), 1e-15);
  EXPECT_NEAR(p.touch_error_rms, 0.3e-3, 1e-15);
  EXPECT_NEAR(p.repeatability, 1.4e-6, 1e-15);
}

TEST(SimPhantom, GIVEN_a_bad_sim_phantom_key_WHEN_loaded_THEN_it_is_refused_at_the_key) {
  const std::string head = "[box]\nrobot = \"r\"\nsafety = \"s\"\nbending = \"b\"\n[arm]\n[haptic]\n[safety_node]\n";
  auto why = [&](const std::string& table) {
    try {
      config::parse_box_config(head + table, "box.toml");
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(why("[sim.phantom]\nmax_deg = 31\n").find("sim.phantom.max_deg: expected a value in [0, 30] deg, found 31"),
            std::string::npos);
  EXPECT_NE(why("[sim.phantom]\ndivot_mm = [200, 0]\n").find("sim.phantom.divot_mm"), std::string::npos);
  EXPECT_NE(why("[sim.phantom]\ntouch_error_mm = 0.3\n").find("unknown key"), std::string::npos);
  EXPECT_NE(why("[sim.other]\nx = 1\n").find("unknown key"), std::string::npos);
  const config::BoxConfig c = config::parse_box_config(head + "[sim.phantom]\nseed = 5\nrepeatability_um = 0\n", "box.toml");
  EXPECT_EQ(c.phantom.seed, 5u);
  EXPECT_EQ(c.phantom.repeatability, 0.0);
  EXPECT_NEAR(c.phantom.tool_error, 0.003, 1e-15) << "defaults for the keys not given";
}

TEST(SimPhantom, GIVEN_a_placement_WHEN_the_truth_is_drawn_THEN_the_image_is_placed_then_turned_about_its_placed_centre) {
  const std::string head = "[box]\nrobot = \"r\"\nsafety = \"s\"\nbending = \"b\"\n[arm]\n[haptic]\n[safety_node]\n";
  // A prone CT's LPS frame on the table: x lateral-to-medial → −x, posterior (+y) → up (+z), superior → +y.
  const config::BoxConfig c = config::parse_box_config(
      head + "[sim.phantom]\nimage_x_in_base = [-1, 0, 0]\nimage_y_in_base = [0, 0, 1]\nimage_origin_mm = [140, 25, 40]\n", "box.toml");
  const kin::Mat3& pr = c.phantom.placement_rotation;
  EXPECT_NEAR((pr.col(2) - Vec3(0, 1, 0)).norm(), 0, 1e-15) << "z = x × y";
  EXPECT_NEAR(pr.determinant(), 1.0, 1e-15);
  const Vec3 centre(-0.075, 0.100, -0.040);
  for (const double deg : {0.0, 10.0}) {
    config::PhantomConfig p = c.phantom;
    p.max_rotation = kin::deg_to_rad(deg);
    p.max_translation = deg > 0 ? 0.02 : 0.0;
    const PhantomTruth t = draw_phantom(p, testing::robot_config().chain.tool_frame(), centre);
    const Vec3 nominal = pr * centre + c.phantom.placement_translation;  // (0.215, -0.015, 0.140)
    EXPECT_NEAR((nominal - Vec3(0.215, -0.015, 0.140)).norm(), 0, 1e-15);
    EXPECT_LE((t.base_from_image(centre) - nominal).norm(), p.max_translation + 1e-12);
    EXPECT_LE(angle(t.base_from_image.rotation * pr.transpose()), p.max_rotation + 1e-12);
    if (deg == 0) {
      EXPECT_NEAR((t.base_from_image.rotation - pr).norm(), 0, 1e-15);
    }
  }
  auto why = [&](const std::string& table) {
    try {
      config::parse_box_config(head + table, "box.toml");
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(why("[sim.phantom]\nimage_x_in_base = [1, 0, 0]\nimage_y_in_base = [0.6, 0.8, 0]\n").find("orthogonal to image_x_in_base"),
            std::string::npos);
  EXPECT_NE(why("[sim.phantom]\nimage_x_in_base = [0.5, 0, 0]\nimage_y_in_base = [0, 1, 0]\n").find("image_x_in_base: expected a unit vector"),
            std::string::npos);
  EXPECT_NE(why("[sim.phantom]\nimage_x_in_base = [1, 0, 0]\n").find("image_y_in_base"), std::string::npos) << "both or neither";
}

TEST(SimPhantom, GIVEN_a_seed_WHEN_the_truth_is_drawn_THEN_it_is_inside_the_configured_bounds_and_repeats) {
  const config::PhantomConfig& p = sim_config().phantom;
  const kin::ToolFrame design = testing::robot_config().chain.tool_frame();
  const Vec3 c = centroid(phantom_scenario().fiducials);
  double largest_angle = 0, largest_shift = 0;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    const PhantomTruth t = truth_for(seed);
    const double a = angle(t.base_from_image.rotation);
    const double shift = (t.base_from_image(c) - c).norm();  // the centre stays put but for the translation
    EXPECT_LE(a, p.max_rotation + 1e-12);
    EXPECT_LE(shift, p.max_translation + 1e-12);
    largest_angle = std::max(largest_angle, a), largest_shift = std::max(largest_shift, shift);
    EXPECT_NEAR((t.tool.tip_in_flange - design.tip_in_flange).norm(), p.tool_error, 1e-12);
    EXPECT_NEAR(std::acos(std::clamp(t.tool.axis_in_flange.dot(design.axis_in_flange), -1.0, 1.0)), p.tool_axis_error, 1e-7);
    EXPECT_NEAR(t.tool.axis_in_flange.norm(), 1.0, 1e-12);
    EXPECT_NEAR(t.tool.x_in_flange.dot(t.tool.axis_in_flange), 0.0, 1e-12);
    EXPECT_EQ(t.divot, p.divot);
  }
  EXPECT_GT(largest_angle, 0.8 * p.max_rotation) << "the draw uses its range";
  EXPECT_GT(largest_shift, 0.8 * p.max_translation);
  const PhantomTruth a = truth_for(3), b = truth_for(3), d = truth_for(4);
  EXPECT_EQ(a.base_from_image.rotation, b.base_from_image.rotation);
  EXPECT_EQ(a.base_from_image.translation, b.base_from_image.translation);
  EXPECT_EQ(a.tool.tip_in_flange, b.tool.tip_in_flange);
  EXPECT_NE(a.base_from_image.translation, d.base_from_image.translation);
}

TEST(SimPhantom, GIVEN_no_noise_WHEN_the_oracle_touches_each_fiducial_and_the_divot_THEN_the_true_tip_is_there_along_the_approach) {
  const OracleRobot robot = oracle();
  std::mt19937_64 rng(1);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const PhantomTruth t = truth_for(seed);
    for (const plan::Fiducial& f : phantom_scenario().fiducials) {
      const Vec3 p = t.base_from_image(f.position), a = t.base_from_image.rotation * f.approach;
      kin::Joints q;
      ASSERT_TRUE(touch_joints(t, robot, p, a, 0.0, 0.0, rng, 0.0, q)) << f.name << " seed " << seed;
      Vec3 tip, dir;
      fk(t.tool, q, tip, dir);
      EXPECT_LT((tip - p).norm(), 1e-9) << f.name;
      EXPECT_LT((dir + a).norm(), 1e-7) << f.name << ": the shaft points along −approach";
      EXPECT_TRUE(robot.limits.contains(q));
    }
    for (int k = 0; k < SimWorld::kPivotPoses; ++k) {
      kin::Joints q;
      ASSERT_TRUE(pivot_joints(t, robot, k, SimWorld::kPivotPoses, rng, 0.0, q)) << "pose " << k;
      Vec3 tip, dir;
      fk(t.tool, q, tip, dir);
      EXPECT_LT((tip - t.divot).norm(), 1e-9) << k;
      EXPECT_NEAR(std::acos(-dir.z()), kin::deg_to_rad(30), kin::deg_to_rad(3)) << k << ": tilted about 30° from vertical";
    }
  }
}

/// The 3-D RMS of the true tip's distance from the first fiducial over n oracle touches [m]
/// (the tip by FK of the reported joints with the true tool).
double rms_touch_error(const OracleRobot& robot, std::uint64_t seed, double touch_rms, int n) {
  const PhantomTruth t = truth_for(2);
  std::mt19937_64 rng(seed);
  const plan::Fiducial& f = phantom_scenario().fiducials.front();
  const Vec3 p = t.base_from_image(f.position), a = t.base_from_image.rotation * f.approach;
  double sum2 = 0;
  for (int i = 0; i < n; ++i) {
    kin::Joints q;
    if (!touch_joints(t, robot, p, a, 0.0, 0.0, rng, touch_rms, q)) return -1.0;
    Vec3 tip, dir;
    fk(t.tool, q, tip, dir);
    sum2 += (tip - p).squaredNorm();
  }
  return std::sqrt(sum2 / n);
}

TEST(SimPhantom, GIVEN_touch_noise_WHEN_many_touches_are_made_THEN_the_tip_error_has_the_configured_rms) {
  EXPECT_NEAR(rms_touch_error(oracle(), 9, 0.3e-3, 400), 0.3e-3, 0.03e-3) << "3-D RMS within 10 % (standard error ≈ 2 %)";
}

TEST(SimPhantom, GIVEN_repeatability_noise_alone_WHEN_touching_THEN_the_reported_tip_is_off_by_the_arms_repeatability) {
  EXPECT_NEAR(rms_touch_error(oracle(1.4e-6), 11, 0.0, 300), std::sqrt(3.0) * 1.4e-6, 0.25e-6)
      << "per-axis 1.4 µm: 3-D RMS 2.4 µm";
}

TEST(SimPhantom, GIVEN_oracle_pivot_poses_at_0_3_mm_WHEN_calibrated_THEN_the_true_tip_is_recovered_within_0_6_mm) {
  const OracleRobot robot = oracle(1.4e-6);
  const kin::ToolMount& mount = testing::robot_config().chain.tool;
  reg::DesignTool design = reg::design_tool(mount);
  design.tip = testing::robot_config().chain.tool_frame().tip_in_flange;
  design.axis = testing::robot_config().chain.tool_frame().axis_in_flange;
  double worst = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const PhantomTruth t = truth_for(seed);
    std::mt19937_64 rng(seed + 100);
    reg::PivotPoses poses;
    for (int k = 0; k < SimWorld::kPivotPoses; ++k) {
      kin::Joints q;
      ASSERT_TRUE(pivot_joints(t, robot, k, SimWorld::kPivotPoses, rng, 0.3e-3, q));
      Vec3 tip, dir;
      reg::Rigid flange;
      fk(t.tool, q, tip, dir, &flange);  // the flange pose does not depend on the tool
      poses.add(flange);
    }
    const reg::PivotResult r = reg::calibrate_pivot(poses, reg::CalibrationLimits{}, design, reg::AxisMethod::two_point);
    EXPECT_TRUE(r.accepted()) << seed << ": " << r.reason;
    const double err = (r.tip - t.tool.tip_in_flange).norm();
    EXPECT_LT(err, 0.6e-3) << seed;
    EXPECT_LT((r.divot - t.divot).norm(), 0.6e-3) << seed;
    worst = std::max(worst, err);
  }
  std::printf("[ figures  ] pivot on the simulated phantom, 8 poses, 0.3 mm: worst tip error %.3f mm over 10 seeds\n", worst * 1e3);
}

TEST(SimPhantom, GIVEN_oracle_pivot_poses_before_and_after_sliding_the_needle_WHEN_the_axis_is_calibrated_THEN_the_true_axis_is_recovered) {
  const OracleRobot robot = oracle(1.4e-6);
  const reg::DesignTool design = reg::design_tool(testing::robot_config().chain.tool);
  const reg::CalibrationLimits limits;
  double worst = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const PhantomTruth t = truth_for(seed);
    std::mt19937_64 rng(seed + 300);
    reg::PivotPoses near, far;
    for (int k = 0; k < SimWorld::kPivotPoses; ++k) {
      kin::Joints q;
      Vec3 tip, dir;
      reg::Rigid flange;
      ASSERT_TRUE(pivot_joints(t, robot, k, SimWorld::kPivotPoses, rng, 0.3e-3, q));
      fk(t.tool, q, tip, dir, &flange);
      near.add(flange);
      ASSERT_TRUE(pivot_joints(t, robot, k, SimWorld::kPivotPoses, rng, 0.3e-3, q, kAxisAdvance)) << k;
      fk(t.tool, q, tip, dir, &flange);
      far.add(flange);
    }
    const reg::PivotResult a = reg::calibrate_pivot(near, limits, design, reg::AxisMethod::two_point);
    const reg::PivotResult b = reg::calibrate_pivot(far, limits, reg::advanced(design, kAxisAdvance), reg::AxisMethod::two_point);
    ASSERT_TRUE(a.accepted() && b.accepted()) << a.reason << b.reason;
    EXPECT_NEAR((b.tip - t.tool.tip_in_flange).dot(t.tool.axis_in_flange), kAxisAdvance, 0.6e-3) << "the slid tip";
    const reg::AxisResult axis = reg::calibrate_axis(a, b, kAxisAdvance, design, limits);
    EXPECT_TRUE(axis.accepted()) << seed << ": " << axis.reason;
    const double err = std::acos(std::clamp(axis.axis.dot(t.tool.axis_in_flange), -1.0, 1.0));
    EXPECT_LT(kin::rad_to_deg(err), 3 * kin::rad_to_deg(std::max(axis.sigma, 1e-4))) << seed << ": within 3σ";
    worst = std::max(worst, kin::rad_to_deg(err));
  }
  std::printf("[ figures  ] two-point axis on the simulated phantom (40 mm slide, 0.3 mm): worst axis error %.3f deg over 10 seeds\n",
              worst);
}

TEST(SimPhantom, GIVEN_oracle_touches_of_the_phantoms_fiducials_WHEN_registered_THEN_the_true_transform_is_recovered) {
  const OracleRobot robot = oracle(1.4e-6);
  const plan::Scenario& s = phantom_scenario();
  double worst_deg = 0, worst_mm = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const PhantomTruth t = truth_for(seed);
    std::mt19937_64 rng(seed + 200);
    reg::FiducialSet set;
    set.image.resize(3, s.fit_count());
    set.robot.resize(3, s.fit_count());
    int k = 0;
    for (const plan::Fiducial& f : s.fiducials) {
      if (f.role != plan::Fiducial::Role::fit) continue;
      kin::Joints q;
      ASSERT_TRUE(touch_joints(t, robot, t.base_from_image(f.position), t.base_from_image.rotation * f.approach, 0, 0, rng,
                               0.3e-3, q))
          << f.name;
      Vec3 tip, dir;
      fk(t.tool, q, tip, dir);  // the TRUE tool here: the registration alone is under test
      set.image.col(k) = f.position, set.robot.col(k) = tip, set.names[static_cast<std::size_t>(k)] = f.name;
      ++k;
    }
    reg::TargetSet targets;
    targets.points.resize(3, static_cast<Eigen::Index>(s.targets.size()));
    for (std::size_t i = 0; i < s.targets.size(); ++i) targets.points.col(static_cast<Eigen::Index>(i)) = s.targets[i].position;
    const reg::PairedPointResult r = reg::register_points(set, targets, reg::RegistrationLimits{});
    EXPECT_NE(r.status, reg::RegStatus::refused) << seed << ": " << r.reason.data();
    const double rot = angle(r.base_from_image.rotation.transpose() * t.base_from_image.rotation);
    const Vec3 c = r.geometry.centroid;
    const double at_centroid = (r.base_from_image(c) - t.base_from_image(c)).norm();
    EXPECT_LE(kin::rad_to_deg(rot), 0.5) << seed;
    EXPECT_LE(at_centroid, 0.8e-3) << seed;
    worst_deg = std::max(worst_deg, kin::rad_to_deg(rot)), worst_mm = std::max(worst_mm, at_centroid * 1e3);
  }
  std::printf("[ figures  ] registration of the phantom's fit fiducials, 0.3 mm: worst rotation %.3f deg, centroid %.3f mm\n",
              worst_deg, worst_mm);
}

TEST(SimPhantom, GIVEN_the_simulated_box_WHEN_touch_poses_are_asked_by_name_THEN_the_world_answers_and_tells_its_truth) {
  config::BoxConfig cfg = sim_config();
  cfg.loop.virtual_time = true;
  Box b = make_box(cfg);
  auto& w = dynamic_cast<SimWorld&>(*b.world);
  EXPECT_EQ(w.phantom_error(), "");
  PhantomTruth t;
  ASSERT_TRUE(b.world->truth(t));
  EXPECT_EQ(w.fiducials().size(), phantom_scenario().fiducials.size());
  kin::Joints q;
  for (int k = 0; k < SimWorld::kPivotPoses; ++k) {
    EXPECT_EQ(b.world->touch_pose("divot", k, q), WorldStatus::ok) << k;
    EXPECT_EQ(b.world->touch_pose("divot", SimWorld::kAxisVariant + k, q), WorldStatus::ok) << k;
  }
  EXPECT_EQ(b.world->touch_pose("divot", SimWorld::kAxisVariant + SimWorld::kPivotPoses, q), WorldStatus::unknown);
  EXPECT_EQ(b.world->touch_pose("divot", SimWorld::kPivotPoses, q), WorldStatus::unknown);
  EXPECT_EQ(b.world->touch_pose("divot", -1, q), WorldStatus::unknown);
  for (const plan::Fiducial& f : phantom_scenario().fiducials) {
    ASSERT_EQ(b.world->touch_pose(f.name, 0, q), WorldStatus::ok) << f.name;
    Vec3 tip, dir;
    fk(t.tool, q, tip, dir);
    EXPECT_LT((tip - t.base_from_image(f.position)).norm(), 2e-3) << f.name << ": within the touch noise";
  }
  EXPECT_EQ(b.world->touch_pose(phantom_scenario().fiducials.front().name, 1, q), WorldStatus::unknown);
  EXPECT_EQ(b.world->touch_pose("no such fiducial", 0, q), WorldStatus::unknown);
  // The same config draws the same truth.
  Box b2 = make_box(cfg);
  PhantomTruth t2;
  ASSERT_TRUE(b2.world->truth(t2));
  EXPECT_EQ(t2.base_from_image.translation, t.base_from_image.translation);
}

TEST(SimPhantom, GIVEN_a_real_box_world_WHEN_asked_for_touches_or_truth_THEN_not_supported) {
  NullWorld w;
  kin::Joints q = kin::Joints::Constant(0.5);
  EXPECT_EQ(w.touch_pose("divot", 0, q), WorldStatus::not_supported);
  EXPECT_EQ(q, kin::Joints::Constant(0.5)) << "untouched";
  PhantomTruth t;
  EXPECT_FALSE(w.truth(t));
}

}  // namespace
}  // namespace pcnl::hal::sim
