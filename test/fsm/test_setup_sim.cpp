// Setup end to end on the simulated box (virtual time; specs/registration.md §6): the phantom in
// its image frame under the simulated true placement, the true tool off the design; the
// simulated operator seats the tip in the divot in 8 poses, touches every fit fiducial and the
// check; then the tip is commanded to each target through the registration and the calibrated
// tool, and the estimates are compared with the truth the world hides. The files written are
// reloaded and their hashes checked.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "fsm/states.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "src/reg/calibration_file.hpp"
#include "src/reg/path_tre.hpp"
#include "src/reg/registration_file.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

std::string g_image_scenario;  // the phantom copied into its image frame, for the rig's edit

void image_scenario(config::BoxConfig& cfg) { cfg.scenario = g_image_scenario; }

/// config/scenarios/phantom.toml with [frame] name = "image", convention = "LPS".
std::string write_image_phantom(const std::filesystem::path& dir) {
  std::ifstream in(std::string(std::getenv("PCNL_CONFIG_DIR") ? std::getenv("PCNL_CONFIG_DIR") : "config") +
                   "/scenarios/phantom.toml");
  std::stringstream ss;
  std::string line;
  bool in_frame = false, had_frame = false;
  while (std::getline(in, line)) {
    if (line.rfind("[", 0) == 0) in_frame = line == "[frame]";
    if (in_frame && (line.rfind("name", 0) == 0 || line.rfind("convention", 0) == 0)) continue;
    ss << line << "\n";
    if (line == "[frame]") ss << "name = \"image\"\nconvention = \"LPS\"\n", had_frame = true;
  }
  if (!had_frame) ss << "\n[frame]\nname = \"image\"\nconvention = \"LPS\"\n";
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "phantom-image.toml").string();
  std::ofstream(file) << ss.str();
  return file;
}

struct Operator {
  testing::SimRig& rig;
  std::string say(control::CommandKind k, const std::string& text) {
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
  bool still(int max_ticks = 400000) {  // 400 s of box time: a move from home takes ~80 s at setup speed
    for (int k = 0; k < max_ticks; ++k) {
      rig.tick();
      if (rig.ctrl->setup_still()) return true;
    }
    return false;
  }
  std::string touch(const std::string& what) {
    Reply r{};
    rig.ctrl->sim_touch(rig.sys->world(), ("touch " + what).c_str(), r);
    if (std::string(r.data()).rfind("ok", 0) != 0) return r.data();
    if (still()) return "ok";
    char t[1024];
    rig.ctrl->setup_text(t, sizeof t);
    return "never still after sim touch " + what + " (" + r.data() + "); in " + rig.state() + ": " + t + "; latched " +
           std::to_string(rig.ctrl->runner().machine().latch().latched());
  }
  std::string truth() {
    Reply r{};
    rig.ctrl->sim_truth(rig.sys->world(), r);
    return r.data();
  }
};

/// The number after `key ` in a `sim truth` reply, NaN when absent.
double figure(const std::string& text, const std::string& key) {
  const std::size_t at = text.find(key + " ");
  return at == std::string::npos ? std::nan("") : std::strtod(text.c_str() + at + key.size() + 1, nullptr);
}

TEST(SetupOnTheSimulatedBox, GivenTheImageFramePhantomWhenCalibratedRegisteredAndVerifiedThenTheTipReachesEachTrueTarget) {
  g_image_scenario = write_image_phantom(std::filesystem::temp_directory_path() / "pcnl-setup-e2e");
  testing::SimRig rig("setup-e2e", true, &image_scenario);
  Operator s{rig};
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  EXPECT_FALSE(rig.ctrl->runner().machine().registered()) << "an image-frame scenario waits for its registration";
  ASSERT_EQ(s.say(control::CommandKind::setup, "").rfind("ok", 0), 0u);
  // Tool calibration: 8 poses in the divot
  int poses = 0;
  for (int k = 0; k < 16 && poses < 8; ++k) {  // the oracle's pose k may lie beyond the joint limits: the next one
    const std::string moved = s.touch("divot " + std::to_string(k));
    if (moved.find("no pose within the joint limits") != std::string::npos) continue;
    if (moved.find("has no such divot or fiducial") != std::string::npos) break;  // the oracle's set ends
    ASSERT_EQ(moved, "ok") << k;
    const std::string r = s.say(control::CommandKind::calibrate, "add");
    ASSERT_EQ(r.rfind("ok", 0), 0u) << r;
    ++poses;
  }
  ASSERT_GE(poses, 6);
  std::string r = s.say(control::CommandKind::calibrate, "solve");
  ASSERT_EQ(r.rfind("ok calibrate solve", 0), 0u) << r;
  ASSERT_EQ(rig.state(), "Setup/ToolCalibration/Solved");
  ASSERT_EQ(s.say(control::CommandKind::step, "").rfind("ok", 0), 0u);
  // Registration: every fit fiducial
  const plan::Scenario& scen = *rig.sys->scenario();
  std::string check;
  for (const plan::Fiducial& f : scen.fiducials) {
    if (f.role == plan::Fiducial::Role::check) {
      if (check.empty()) check = f.name;
      continue;
    }
    ASSERT_EQ(s.touch(f.name), "ok") << f.name;
    r = s.say(control::CommandKind::reg, "touch " + f.name);
    ASSERT_EQ(r.rfind("ok", 0), 0u) << r;
  }
  r = s.say(control::CommandKind::reg, "solve");
  ASSERT_EQ(r.rfind("ok register solve", 0), 0u) << r;
  ASSERT_EQ(s.say(control::CommandKind::step, "").rfind("ok", 0), 0u);
  // Verification: the check fiducial
  ASSERT_EQ(s.touch(check), "ok");
  r = s.say(control::CommandKind::reg, "verify " + check);
  ASSERT_EQ(r.rfind("ok register verify", 0), 0u) << r;
  ASSERT_EQ(rig.state(), "Setup/Verification/Verified");
  const std::string t = s.truth();
  std::printf("%s\n", t.c_str());
  EXPECT_LE(figure(t, "tool_tip_error_mm"), 0.6) << t;
  EXPECT_LE(figure(t, "rotation_error_deg"), 0.5) << t;
  EXPECT_LE(figure(t, "centroid_error_mm"), 0.8) << t;

  // The files written beside the log: reloaded, hash-checked (the loader recomputes it)
  const reg::CalibrationRecord* cal = rig.sys->calibration_record();
  const reg::RegistrationRecord* reg = rig.sys->registration_record();
  ASSERT_TRUE(cal && reg);
  EXPECT_EQ(reg->calibration_hash, cal->hash);
  EXPECT_TRUE(reg->verified);
  int files = 0;
  std::string cal_file, reg_file;
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(rig.sys->log_file()).parent_path())) {
    const std::string name = e.path().filename().string();
    if (name.rfind("calibration-", 0) == 0) {
      EXPECT_EQ(reg::load_calibration(e.path().string()).hash, cal->hash);
      cal_file = e.path().string();
      ++files;
    }
    if (name.rfind("registration-", 0) == 0) {
      EXPECT_EQ(reg::load_registration(e.path().string()).hash, reg->hash);
      reg_file = e.path().string();
      ++files;
    }
  }
  EXPECT_EQ(files, 2);

  // The same box started again (same phantom): `calibrate use` and `register use` of those files
  // put back the same tool and registration, with the figures the solve had (the truth's errors
  // are the first run's, the centroid from the file's fit fiducials), and Verified.
  {
    testing::SimRig again("setup-e2e-use", true, &image_scenario);
    Operator o{again};
    ASSERT_TRUE(again.run_until("Standby", 3000)) << again.state();
    ASSERT_EQ(o.say(control::CommandKind::setup, "").rfind("ok", 0), 0u);
    std::string reply = o.say(control::CommandKind::calibrate, "use " + cal_file);
    ASSERT_EQ(reply.rfind("ok calibrate use", 0), 0u) << reply;
    reply = o.say(control::CommandKind::reg, "use " + reg_file);
    ASSERT_EQ(reply.rfind("ok register use", 0), 0u) << reply;
    EXPECT_EQ(again.state(), "Setup/Verification/Verified");
    const std::string used = o.truth();
    for (const char* key : {"tool_tip_error_mm", "rotation_error_deg", "centroid_error_mm"})
      EXPECT_NEAR(figure(used, key), figure(t, key), 2e-3) << key << "\n" << used << "\n" << t;
    ASSERT_EQ(o.say(control::CommandKind::step, "").rfind("ok", 0), 0u);
    EXPECT_EQ(again.state(), "Standby");
    EXPECT_TRUE(again.ctrl->runner().machine().registered());
    EXPECT_TRUE(again.ctrl->runner().machine().path_tre().evaluated) << "register use evaluates the path's TRE too";
    EXPECT_EQ(std::string(again.ctrl->runner().status().why_not.data()).find("predicted TRE"), std::string::npos)
        << again.ctrl->runner().status().why_not.data();
  }

  // The tip commanded to each target through the registration and the calibrated tool
  const kin::RcmIk ik(rig.ctrl->chain_params(), rig.sys->robot().find_limits(rig.cfg.limits) ? *rig.sys->robot().find_limits(rig.cfg.limits)
                                                                                            : kin::JointLimits{},
                      rig.sys->robot().ik);
  const reg::RigidTransform& T = rig.ctrl->session().registration().base_from_image;
  for (const plan::Target& g : scen.targets) {
    const kin::Vec3 tip = T(g.position);
    const kin::TwoPointTarget aim{tip, tip + 0.03 * kin::Vec3::UnitZ(), 0.03};  // the tool pointing down
    const kin::IkResult q = ik.solve_cold(aim);
    ASSERT_TRUE(q.usable()) << g.name;
    Reply out{};
    ASSERT_TRUE(rig.ctrl->setup_goto(q.q, out)) << out.data();
    ASSERT_TRUE(s.still()) << g.name;
    const std::string at = s.truth();
    const double e = figure(at, "true_tip_to_mm[" + g.name + "]");
    std::printf("target %s: true tip to target %.3f mm\n", g.name.c_str(), e);
    EXPECT_LE(e, 1.0) << at;
  }
  // step from Verified: back to Standby with the registration in force
  ASSERT_EQ(s.say(control::CommandKind::step, "").rfind("ok", 0), 0u);
  EXPECT_EQ(rig.state(), "Standby");
  EXPECT_TRUE(rig.ctrl->runner().machine().registered());
  // the predicted TRE along the loaded path (eq. 46, entry → stone), evaluated off the tick by the
  // verification, within the limit; the status shows it
  const reg::PathTre& tre = rig.ctrl->runner().machine().path_tre();
  ASSERT_TRUE(tre.evaluated);
  std::printf("predicted TRE along the path: max %.3f mm at %.1f mm of %.1f mm (entry %.3f, target %.3f; FLE %.3f mm %s)\n",
              tre.max * 1e3, tre.at_s * 1e3, tre.length * 1e3, tre.entry * 1e3, tre.target * 1e3, tre.fle * 1e3,
              tre.fle_estimated ? "estimated" : "assumed");
  EXPECT_LE(tre.max, tre.limit);
  EXPECT_GT(tre.samples, 10);
  EXPECT_NE(s.say(control::CommandKind::status, "").find("\"path_tre_max_mm\":"), std::string::npos);
}

// ---------------------------------------------------------------------------- the two-point axis
// specs/registration.md §2.2 B, §5.1, §7: the tip calibrated in the divot (`sim touch divot K`),
// the needle slid 40 mm through its clamp (`sim touch divot 100+K`), `calibrate axis start 40 |
// add | solve`; the axis against the truth (the simulated tool's axis is 1° off its design), the
// guards' texts, and the file with axis_method "two-point" reloaded and installed by `calibrate use`.

/// Seats the tip at the oracle's divot poses first, first+1, … and adds each until `want` are
/// held (a pose beyond the joint limits is skipped); the count added.
int add_poses(Operator& s, int first, int want) {
  int n = 0;
  for (int k = first; k < first + 16 && n < want; ++k) {
    const std::string m = s.touch("divot " + std::to_string(k));
    if (m.find("no pose within the joint limits") != std::string::npos) continue;
    if (m != "ok") break;
    if (s.say(control::CommandKind::calibrate, "add").rfind("ok", 0) == 0) ++n;
  }
  return n;
}

bool starts(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

TEST(TwoPointAxisOnTheSimulatedBox, GivenATipCalibrationAndEightPosesWithTheNeedleSlid40mmWhenAxisSolveThenTheAxisIsWithinHalfADegreeOfTheTruthAndTheFileInstallsIt) {
  testing::SimRig rig("setup-axis");
  Operator s{rig};
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_TRUE(starts(s.say(control::CommandKind::setup, ""), "ok"));

  // Guards before any tip calibration
  std::string r = s.say(control::CommandKind::calibrate, "axis start 40");
  EXPECT_TRUE(starts(r, "refused: calibrate axis start: no accepted tip calibration yet")) << r;
  r = s.say(control::CommandKind::calibrate, "axis solve");
  EXPECT_TRUE(starts(r, "refused: calibrate axis solve: no accepted tip calibration yet")) << r;

  ASSERT_GE(add_poses(s, 0, 8), 6);
  r = s.say(control::CommandKind::calibrate, "solve");
  ASSERT_TRUE(starts(r, "ok calibrate solve")) << r;
  const double design_axis_error = figure(s.truth(), "tool_axis_error_deg");
  EXPECT_NEAR(design_axis_error, 1.0, 0.01) << "the simulated tool's axis is 1° off its design";

  // Guards after it: no second point yet, the advance out of range, too few axis poses
  r = s.say(control::CommandKind::calibrate, "axis solve");
  EXPECT_TRUE(starts(r, "refused: calibrate axis solve: no second point started")) << r;
  r = s.say(control::CommandKind::calibrate, "axis start 10");
  EXPECT_TRUE(starts(r, "refused: calibrate axis start: the advance 10 mm is outside 20 to 50 mm")) << r;
  r = s.say(control::CommandKind::calibrate, "axis start 55");
  EXPECT_TRUE(starts(r, "refused: calibrate axis start: the advance 55 mm is outside 20 to 50 mm")) << r;
  r = s.say(control::CommandKind::calibrate, "axis start forty");
  EXPECT_TRUE(starts(r, "error: calibrate axis start: expected the measured advance in mm")) << r;
  r = s.say(control::CommandKind::calibrate, "axis start 40");
  ASSERT_TRUE(starts(r, "ok calibrate axis start")) << r;
  EXPECT_EQ(rig.state(), "Setup/ToolCalibration/Solved") << "the tip's calibration holds while the second point is collected";
  r = s.say(control::CommandKind::calibrate, "axis solve");
  EXPECT_TRUE(starts(r, "refused: calibrate axis solve: need ≥ 4 axis poses (have 0)")) << r;

  // The second point: 8 poses with the needle slid 40 mm
  const int tip_poses = rig.ctrl->session().pose_count();
  ASSERT_GE(add_poses(s, 100, 8), 6);
  EXPECT_EQ(rig.ctrl->session().pose_count(), tip_poses) << "axis poses go to the second set";
  EXPECT_EQ(rig.state(), "Setup/ToolCalibration/Solved");
  r = s.say(control::CommandKind::calibrate, "axis solve");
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
  r = s.say(control::CommandKind::calibrate, "invalidate");
  ASSERT_TRUE(starts(r, "ok")) << r;
  EXPECT_NEAR(figure(s.truth(), "tool_axis_error_deg"), design_axis_error, 1e-6);
  r = s.say(control::CommandKind::calibrate, "use " + file);
  ASSERT_TRUE(starts(r, "ok calibrate use")) << r;
  EXPECT_LE((rig.ctrl->chain_params().frame.axis_in_flange - axis_used).norm(), 1e-5);
  const std::string used = s.truth();
  EXPECT_LE(figure(used, "tool_axis_error_deg"), 0.5) << used;
  EXPECT_NE(used.find("two-point axis"), std::string::npos) << used;
}

}  // namespace
}  // namespace pcnl::fsm
