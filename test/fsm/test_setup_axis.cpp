// The two-point shaft axis in Setup (specs/registration.md §2.2 B, §5.1, §7) on the simulated box:
// the tip calibrated in the divot (`sim touch divot K`), the needle slid 40 mm through its clamp
// (`sim touch divot 100+K`), `calibrate axis start 40 | add | solve`; the axis against the truth
// the world hides (the simulated tool's axis is 1° off its design), the guards' texts, and the
// calibration file with axis_method "two-point" written, reloaded and installed by `calibrate use`.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "fsm/states.hpp"
#include "src/reg/calibration_file.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

using control::CommandKind;

struct AxisOperator {
  testing::SimRig& rig;
  std::string say(CommandKind k, const std::string& text) {
    control::Command c;
    c.kind = k;
    std::snprintf(c.text.data(), c.text.size(), "%s", text.c_str());
    Reply r{};
    if (is_setup_job(c)) {
      SetupJob job;
      if (!rig.sys->begin_setup_job(c, job, r)) return r.data();
      rig.sys->run_setup_job(job);
      rig.sys->finish_setup_job(job, r);
      return r.data();
    }
    rig.ctrl->command(c, r);
    return r.data();
  }
  /// `sim touch divot K`, until still; "skip" when the oracle's pose K is beyond the joint limits.
  std::string seat(int k) {
    Reply r{};
    rig.ctrl->sim_touch(rig.sys->world(), ("touch divot " + std::to_string(k)).c_str(), r);
    const std::string said = r.data();
    if (said.find("no pose within the joint limits") != std::string::npos) return "skip";
    if (said.rfind("ok", 0) != 0) return said;
    for (int t = 0; t < 400000; ++t) {
      rig.tick();
      if (rig.ctrl->setup_still()) return "ok";
    }
    return "never still after " + said;
  }
  /// Seats and adds poses first, first+1, … until `want` are held; the count added.
  int add_poses(int first, int want) {
    int n = 0;
    for (int k = first; k < first + 16 && n < want; ++k) {
      const std::string m = seat(k);
      if (m == "skip") continue;
      if (m != "ok") break;
      if (say(CommandKind::calibrate, "add").rfind("ok", 0) == 0) ++n;
    }
    return n;
  }
  std::string truth() {
    Reply r{};
    rig.ctrl->sim_truth(rig.sys->world(), r);
    return r.data();
  }
};

double figure(const std::string& text, const std::string& key) {
  const std::size_t at = text.find(key + " ");
  return at == std::string::npos ? std::nan("") : std::strtod(text.c_str() + at + key.size() + 1, nullptr);
}

bool starts(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

TEST(TwoPointAxisOnTheSimulatedBox,
     GivenATipCalibrationAndEightPosesWithTheNeedleSlid40mmWhenAxisSolveThenTheAxisIsWithinHalfADegreeOfTheTruthAndTheFileInstallsIt) {
  testing::SimRig rig("setup-axis");
  AxisOperator s{rig};
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_TRUE(starts(s.say(CommandKind::setup, ""), "ok"));

  // Guards before any tip calibration
  std::string r = s.say(CommandKind::calibrate, "axis start 40");
  EXPECT_TRUE(starts(r, "refused: calibrate axis start: no accepted tip calibration yet")) << r;
  r = s.say(CommandKind::calibrate, "axis solve");
  EXPECT_TRUE(starts(r, "refused: calibrate axis solve: no accepted tip calibration yet")) << r;

  ASSERT_GE(s.add_poses(0, 8), 6);
  r = s.say(CommandKind::calibrate, "solve");
  ASSERT_TRUE(starts(r, "ok calibrate solve")) << r;
  const double design_axis_error = figure(s.truth(), "tool_axis_error_deg");
  EXPECT_NEAR(design_axis_error, 1.0, 0.01) << "the simulated tool's axis is 1° off its design";

  // Guards after it: no second point yet, the advance out of range, too few axis poses
  r = s.say(CommandKind::calibrate, "axis solve");
  EXPECT_TRUE(starts(r, "refused: calibrate axis solve: no second point started")) << r;
  r = s.say(CommandKind::calibrate, "axis start 10");
  EXPECT_TRUE(starts(r, "refused: calibrate axis start: the advance 10 mm is outside 20 to 50 mm")) << r;
  r = s.say(CommandKind::calibrate, "axis start 55");
  EXPECT_TRUE(starts(r, "refused: calibrate axis start: the advance 55 mm is outside 20 to 50 mm")) << r;
  r = s.say(CommandKind::calibrate, "axis start forty");
  EXPECT_TRUE(starts(r, "error: calibrate axis start: expected the measured advance in mm")) << r;
  r = s.say(CommandKind::calibrate, "axis start 40");
  ASSERT_TRUE(starts(r, "ok calibrate axis start")) << r;
  EXPECT_EQ(rig.state(), "Setup/ToolCalibration/Solved") << "the tip's calibration holds while the second point is collected";
  r = s.say(CommandKind::calibrate, "axis solve");
  EXPECT_TRUE(starts(r, "refused: calibrate axis solve: need ≥ 4 axis poses (have 0)")) << r;

  // The second point: 8 poses with the needle slid 40 mm
  const int tip_poses = rig.ctrl->session().pose_count();
  ASSERT_GE(s.add_poses(100, 8), 6);
  EXPECT_EQ(rig.ctrl->session().pose_count(), tip_poses) << "axis poses go to the second set";
  EXPECT_EQ(rig.state(), "Setup/ToolCalibration/Solved");
  r = s.say(CommandKind::calibrate, "axis solve");
  std::printf("%s\n", r.c_str());
  ASSERT_TRUE(starts(r, "ok calibrate axis solve")) << r;
  EXPECT_EQ(rig.state(), "Setup/ToolCalibration/Solved");
  EXPECT_TRUE(rig.ctrl->session().axis_calibrated());

  const std::string t = s.truth();
  std::printf("%s\n", t.c_str());
  EXPECT_LE(figure(t, "tool_axis_error_deg"), 0.5) << t;
  EXPECT_LE(figure(t, "tool_tip_error_mm"), 0.6) << t;
  EXPECT_NE(t.find("two-point axis"), std::string::npos) << t;

  // The calibration file: two-point, both pose sets, the axis from the design
  const reg::CalibrationRecord* cal = rig.sys->calibration_record();
  ASSERT_TRUE(cal);
  EXPECT_EQ(cal->axis_method, "two-point");
  int tip = 0, axis = 0;
  for (const reg::CalibrationPoseRecord& p : cal->poses) (p.stage == "axis" ? axis : tip) += 1;
  EXPECT_EQ(tip, tip_poses);
  EXPECT_EQ(axis, rig.ctrl->session().axis_pose_count());
  EXPECT_NEAR(cal->quality.axis_vs_design_deg, 1.0, 0.5);
  const kin::Vec3 axis_used = rig.ctrl->chain_params().frame.axis_in_flange;
  std::string file;
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(rig.sys->log_file()).parent_path()))
    if (e.path().filename().string().rfind("calibration-", 0) == 0 && reg::load_calibration(e.path().string()).hash == cal->hash)
      file = e.path().string();
  ASSERT_FALSE(file.empty()) << "the two-point calibration written beside the log";
  const reg::CalibrationRecord back = reg::load_calibration(file);
  EXPECT_EQ(back.axis_method, "two-point");
  EXPECT_EQ(back.poses.size(), cal->poses.size());
  EXPECT_NEAR(back.quality.axis_vs_design_deg, cal->quality.axis_vs_design_deg, 1e-6);

  // calibrate use: after an invalidate (the design tool), the file brings the two-point axis back
  r = s.say(CommandKind::calibrate, "invalidate");
  ASSERT_TRUE(starts(r, "ok")) << r;
  EXPECT_NEAR(figure(s.truth(), "tool_axis_error_deg"), design_axis_error, 1e-6);
  r = s.say(CommandKind::calibrate, "use " + file);
  ASSERT_TRUE(starts(r, "ok calibrate use")) << r;
  EXPECT_LE((rig.ctrl->chain_params().frame.axis_in_flange - axis_used).norm(), 1e-5);
  EXPECT_LE(figure(s.truth(), "tool_axis_error_deg"), 0.5);
}

}  // namespace
}  // namespace pcnl::fsm
