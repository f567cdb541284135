// Setup end to end on the simulated box (virtual time; specs/registration.md §6): the phantom in
// its image frame under the simulated true placement, the true tool off the design; the
// simulated operator seats the tip in the divot in 8 poses, touches every fit fiducial and the
// check; then the tip is commanded to each target through the registration and the calibrated
// tool, and the estimates are compared with the truth the world hides. The files written are
// reloaded and their hashes checked.
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "fsm/states.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "src/reg/calibration_file.hpp"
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
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(rig.sys->log_file()).parent_path())) {
    const std::string name = e.path().filename().string();
    if (name.rfind("calibration-", 0) == 0) {
      EXPECT_EQ(reg::load_calibration(e.path().string()).hash, cal->hash);
      ++files;
    }
    if (name.rfind("registration-", 0) == 0) {
      EXPECT_EQ(reg::load_registration(e.path().string()).hash, reg->hash);
      ++files;
    }
  }
  EXPECT_EQ(files, 2);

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
}

}  // namespace
}  // namespace pcnl::fsm
