// pcnl-register's offline setup subcommands as a user runs them, on data the simulated phantom's
// oracle makes (hal/sim/phantom.*: a seeded true T_base←image and true tool; joints that seat the
// true tip on a divot or fiducial): pivot with the two-point axis (--axis, --advance-mm) writing
// a calibration file the project's loader takes and hash-checks; solve from touches.csv against
// the truth and against the library's own register_points on the same points, its registration
// file; check of the chain (ok, a mismatched calibration named with both values, the TRE along the
// path over a limit); predict against eq. 46 computed here, --choose against the exhaustive best;
// each with its refusal (exit 1, JSON reason) and bad input (exit 2); the plots and --help.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "hal/sim/phantom.hpp"
#include "src/config/box_config.hpp"
#include "src/kinematics/chain.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/calibrated_tool.hpp"
#include "src/reg/calibration_file.hpp"
#include "src/reg/chain.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/registration_file.hpp"
#include "src/reg/registration_limits.hpp"
#include "src/reg/transform.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;
using Vec3 = Eigen::Vector3d;
namespace reg = pcnl::reg;
namespace kin = pcnl::kin;
namespace plan = pcnl::plan;
namespace sim = pcnl::hal::sim;

ToolRun tool(const std::string& args) { return pcnl::testing::run_tool("pcnl-register", args); }
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
bool plots_available() { return std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") == 0; }

double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return NAN;
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

std::string json_string(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\":(null|true|false|\"([^\"]*)\")"))) return "<absent>";
  return m[2].matched ? std::string(m[2]) : std::string(m[1]);
}

/// The numbers of `"key":[…]` (nested brackets flattened), empty when absent or null.
std::vector<double> json_numbers(const std::string& json, const std::string& key) {
  std::vector<double> out;
  const auto at = json.find("\"" + key + "\":[");
  if (at == std::string::npos) return out;
  int depth = 0;
  for (std::size_t i = at + key.size() + 3; i < json.size(); ++i) {
    const char c = json[i];
    if (c == '[') ++depth;
    else if (c == ']' && --depth == 0) break;
    else if (c == '-' || (c >= '0' && c <= '9')) {
      char* end = nullptr;
      out.push_back(std::strtod(json.c_str() + i, &end));
      i = static_cast<std::size_t>(end - json.c_str()) - 1;
    }
  }
  return out;
}

/// Each (arguments, text) runs with exit status 2 and says the text: bad input, named.
void expect_exit_2(const std::vector<std::pair<std::string, std::string>>& cases) {
  for (const auto& [args, want] : cases) {
    const ToolRun r = tool(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, want)) << args << "\n" << r.out;
  }
}

const std::string& phantom_file() {
  static const std::string f = pcnl::testing::repo_path("config/scenarios/phantom.toml");
  return f;
}
const plan::Scenario& phantom() {
  static const plan::Scenario s = plan::load_scenario(phantom_file());
  return s;
}
const reg::RegistrationLimits& limits() {
  static const reg::RegistrationLimits l = reg::load_registration_limits(pcnl::testing::repo_path("config/registration.toml"));
  return l;
}

/// The simulated world: the truth of a seed and the oracle's arm (sim.toml's [sim.phantom]).
struct World {
  sim::PhantomTruth truth;
  sim::OracleRobot robot;
  double touch_rms = 0.0;  ///< [m]
};

World world(std::uint64_t seed, double touch_rms) {
  static const pcnl::config::BoxConfig box = pcnl::config::load_box_config(pcnl::testing::repo_path("config/sim.toml"));
  pcnl::config::PhantomConfig p = box.phantom;
  p.seed = seed;
  Vec3 c = Vec3::Zero();
  for (const plan::Fiducial& f : phantom().fiducials) c += f.position / static_cast<double>(phantom().fiducials.size());
  const pcnl::config::RobotConfig& rc = pcnl::testing::robot_config();
  World w;
  w.truth = sim::draw_phantom(p, rc.chain.tool_frame(), c);
  w.robot = sim::OracleRobot{rc.chain, *rc.find_limits("default"), rc.ik, touch_rms > 0 ? p.repeatability : 0.0};
  w.touch_rms = touch_rms;
  return w;
}

std::string joints_text(const kin::Joints& q) {
  std::string s;
  char b[64];
  for (int k = 0; k < 6; ++k) {
    std::snprintf(b, sizeof b, ",%.17g", kin::rad_to_deg(q[k]));
    s += b;
  }
  return s;
}

/// The pivot records (time_s,q1_deg,…): 8 poses in the cone around the divot, `advance` [m] the
/// needle slid forward (the second point).
std::string pivot_csv(const World& w, std::uint64_t seed, double advance) {
  std::mt19937_64 rng(seed);
  std::string s = "time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n";
  for (int k = 0; k < 8; ++k) {
    kin::Joints q;
    EXPECT_TRUE(sim::pivot_joints(w.truth, w.robot, k, 8, rng, w.touch_rms, q, advance)) << k;
    s += std::to_string(k) + joints_text(q) + "\n";
  }
  return s;
}

/// touches.csv of every fiducial of the phantom; `moved`: that fiducial is touched `offset` [m] off along x.
std::string touches_csv(const World& w, std::uint64_t seed, const std::string& moved = "", double offset = 0.0) {
  std::mt19937_64 rng(seed);
  std::string s = "fiducial,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n";
  for (const plan::Fiducial& f : phantom().fiducials) {
    Vec3 p = w.truth.base_from_image(f.position);
    if (f.name == moved) p += Vec3(offset, 0, 0);
    kin::Joints q;
    EXPECT_TRUE(sim::touch_joints(w.truth, w.robot, p, w.truth.base_from_image.rotation * f.approach, 0, 0, rng, w.touch_rms, q))
        << f.name;
    s += f.name + joints_text(q) + "\n";
  }
  return s;
}

class PcnlRegisterOffline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir() + "/pcnl-register-offline-" + std::to_string(::getpid());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static std::string file(const std::string& name, const std::string& text) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
  /// A two-point calibration of the seed-3 world at 0.3 mm touch noise, written once.
  static const World& noisy() {
    static const World w = world(3, 0.3e-3);
    return w;
  }
  static std::string calibration() {
    const std::string cal = dir_ + "/cal-noisy.toml";
    if (std::filesystem::exists(cal)) return cal;
    const std::string near = file("near-noisy.csv", pivot_csv(noisy(), 31, 0.0));
    const std::string far = file("far-noisy.csv", pivot_csv(noisy(), 32, sim::kAxisAdvance));
    const ToolRun r = tool("pivot --joints " + near + " --axis " + far + " --advance-mm 40 --out " + cal + " --json");
    EXPECT_EQ(r.status, 0) << r.out;
    return cal;
  }
  /// solve of the noisy world's touches with the calibration: the registration file.
  static std::string registration() {
    const std::string out = dir_ + "/reg-noisy.toml";
    if (std::filesystem::exists(out)) return out;
    const std::string touches = file("touches-noisy.csv", touches_csv(noisy(), 33));
    const ToolRun r = tool("solve --scenario " + phantom_file() + " --calibration " + calibration() + " --touches " + touches +
                           " --out " + out + " --json");
    EXPECT_EQ(r.status, 0) << r.out;
    return out;
  }
  static std::string path_file() {
    std::ifstream in(pcnl::testing::repo_path("test/cli/data/register-phantom-path.toml"));
    std::stringstream ss;
    ss << in.rdbuf();
    std::string s = ss.str();
    s.replace(s.find("@HASH@"), 6, plan::hash_hex(phantom().hash));
    return file("path.toml", s);
  }
  static std::string dir_;
};
std::string PcnlRegisterOffline::dir_;

// ------------------------------------------------------------------------------ pivot --axis

TEST_F(PcnlRegisterOffline, GIVEN_exact_oracle_poses_before_and_after_a_40mm_advance_WHEN_pivot_axis_out_THEN_tip_and_axis_are_the_truth_and_the_file_loads) {
  const World w = world(5, 0.0);
  const std::string near = file("near.csv", pivot_csv(w, 51, 0.0)), far = file("far.csv", pivot_csv(w, 52, sim::kAxisAdvance));
  const std::string cal = dir_ + "/cal-exact.toml";
  const ToolRun r = tool("pivot --joints " + near + " --axis " + far + " --advance-mm 40 --out " + cal + " --tool-id N18 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "accepted");
  EXPECT_EQ(json_string(r.out, "axis_method"), "two-point");
  const std::vector<double> tip = json_numbers(r.out, "tip_in_flange_mm");
  const std::vector<double> axis = json_numbers(r.out, "axis_in_dh_flange");
  ASSERT_EQ(tip.size(), 3u) << r.out;
  ASSERT_EQ(axis.size(), 3u) << r.out;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(tip[k], w.truth.tool.tip_in_flange[k] * 1e3, 1e-5) << k;
    EXPECT_NEAR(axis[k], w.truth.tool.axis_in_flange[k], 1e-7) << k;
  }
  EXPECT_NEAR(json_number(r.out, "baseline_mm"), 40.0, 1e-5);
  // The project's loader: format, every range, the hash recomputed.
  const reg::CalibrationRecord rec = reg::load_calibration(cal);
  EXPECT_EQ(rec.axis_method, "two-point");
  EXPECT_EQ(rec.tool_id, "N18");
  ASSERT_EQ(rec.poses.size(), 16u);
  EXPECT_EQ(rec.poses[0].stage, "tip");
  EXPECT_EQ(rec.poses[15].stage, "axis");
  EXPECT_EQ(rec.hash, reg::calibration_hash(rec));
  const kin::ToolFrame t = reg::calibrated_tool(rec);
  EXPECT_LT((t.tip_in_flange - w.truth.tool.tip_in_flange).norm(), 1e-8);
  EXPECT_LT(std::acos(std::min(1.0, t.axis_in_flange.dot(w.truth.tool.axis_in_flange))), 1e-7);
  EXPECT_NEAR(rec.quality.axis_vs_design_deg, kin::rad_to_deg(std::acos(t.axis_in_flange.dot(
                                                  pcnl::testing::robot_config().chain.tool_frame().axis_in_flange))),
              0.05);  // the design of meca500.toml: the sim turned the true axis 1° from it
  // What pcnld's `calibrate use FILE` checks of it beyond loading: tool, robot, its age.
  reg::ChainInputs in;
  in.cal = &rec;
  in.tool_id = "N18";
  in.now_s = static_cast<std::int64_t>(std::time(nullptr));
  const reg::ChainVerdict v = reg::check_chain(in);
  EXPECT_EQ(v.check, reg::ChainCheck::no_registration) << v.reason;
}

TEST_F(PcnlRegisterOffline, GIVEN_a_second_point_that_moved_40mm_but_an_advance_of_41mm_stated_WHEN_pivot_axis_THEN_refused_exit_1_nothing_written) {
  const World w = world(5, 0.0);
  const std::string near = file("near-b.csv", pivot_csv(w, 51, 0.0)), far = file("far-b.csv", pivot_csv(w, 52, sim::kAxisAdvance));
  const std::string cal = dir_ + "/cal-refused.toml";
  const ToolRun r = tool("pivot --joints " + near + " --axis " + far + " --advance-mm 41 --out " + cal + " --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "refused");
  EXPECT_EQ(json_string(r.out, "check"), "axis");
  EXPECT_TRUE(has(json_string(r.out, "reason"), "did not move along the axis")) << r.out;
  EXPECT_FALSE(std::filesystem::exists(cal));
}

TEST_F(PcnlRegisterOffline, GIVEN_axis_options_with_bad_values_WHEN_pivot_THEN_exit_2_naming_the_option) {
  const std::string poses = file("axis-bad.csv", "time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n0,0,0,0,0,0,0\n");
  expect_exit_2({
      {"pivot --joints " + poses + " --axis " + poses, "--axis FILE2 and --advance-mm D go together"},
      {"pivot --joints " + poses + " --advance-mm 40", "--axis FILE2 and --advance-mm D go together"},
      {"pivot --joints " + poses + " --axis " + poses + " --advance-mm 60", "--advance-mm: '60': expected a value in [20, 50] mm"},
      {"pivot --joints " + poses + " --axis " + poses + " --advance-mm x", "--advance-mm: 'x'"},
      {"pivot --joints " + poses + " --axis " + dir_ + "/nowhere.csv --advance-mm 40", "nowhere.csv: cannot open the file"},
  });
}

// ------------------------------------------------------------------------------ solve

TEST_F(PcnlRegisterOffline, GIVEN_touches_of_the_phantom_at_0_3mm_WHEN_solved_THEN_the_library_figures_the_truth_within_the_spec_and_a_verified_file) {
  const World& w = noisy();
  const std::string cal = calibration();
  const std::string touches = file("touches-solve.csv", touches_csv(w, 33));
  const std::string out = dir_ + "/reg-solve.toml";
  const ToolRun r = tool("solve --scenario " + phantom_file() + " --calibration " + cal + " --touches " + touches + " --out " + out +
                         " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "accepted");
  EXPECT_EQ(json_string(r.out, "verified"), "true");

  // The library on the same points: FK of the file's joints with the calibrated tool.
  const reg::CalibrationRecord crec = reg::load_calibration(cal);
  const kin::Chain chain(reg::with_tool(pcnl::testing::robot_config().chain, reg::calibrated_tool(crec)));
  std::vector<std::string> names;
  std::vector<Vec3> image, robot;
  Vec3 check_image, check_robot;
  std::istringstream lines(touches_csv(w, 33));
  std::string line;
  std::getline(lines, line);
  while (std::getline(lines, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    kin::Joints q;
    for (int k = 0; k < 6; ++k) q[k] = kin::deg_to_rad(std::stod(f[static_cast<std::size_t>(k) + 1]));
    kin::ChainState s;
    chain.forward(q, 0.0, s);
    const plan::Fiducial& fid = phantom().fiducials[static_cast<std::size_t>(phantom().fiducial_index(f[0]))];
    if (fid.name == "lower pole post") check_image = fid.position, check_robot = s.tip;
    if (fid.role != plan::Fiducial::Role::fit) continue;
    names.push_back(fid.name), image.push_back(fid.position), robot.push_back(s.tip);
  }
  reg::FiducialSet set;
  set.image.resize(3, static_cast<Eigen::Index>(image.size()));
  set.robot.resize(3, static_cast<Eigen::Index>(image.size()));
  for (std::size_t k = 0; k < image.size(); ++k) {
    set.image.col(static_cast<Eigen::Index>(k)) = image[k], set.robot.col(static_cast<Eigen::Index>(k)) = robot[k];
    set.names[k] = names[k];
  }
  reg::TargetSet targets;
  targets.points.resize(3, static_cast<Eigen::Index>(phantom().targets.size()));
  for (std::size_t k = 0; k < phantom().targets.size(); ++k) targets.points.col(static_cast<Eigen::Index>(k)) = phantom().targets[k].position;
  const reg::PairedPointResult lib = reg::register_points(set, targets, limits());
  ASSERT_NE(lib.status, reg::RegStatus::refused) << lib.reason.data();
  EXPECT_NEAR(json_number(r.out, "fre_rms_mm"), lib.fre_rms * 1e3, 1e-9);
  EXPECT_NEAR(json_number(r.out, "fle_estimated_mm"), lib.fle_estimated * 1e3, 1e-9);
  const std::vector<double> rot = json_numbers(r.out, "rotation"), tr = json_numbers(r.out, "translation_mm");
  ASSERT_EQ(rot.size(), 9u);
  ASSERT_EQ(tr.size(), 3u);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(rot[i], lib.base_from_image.rotation(i / 3, i % 3), 1e-12) << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(tr[i], lib.base_from_image.translation[i] * 1e3, 1e-9) << i;
  const reg::CheckResult chk = reg::verify_check(lib, check_image, check_robot, "lower pole post", limits());
  EXPECT_GT(json_number(r.out, "check_error_mm"), 0.0);
  EXPECT_GE(json_number(r.out, "check_error_mm") + 1e-12, chk.error * 1e3);  // the largest of the two checks

  // Against the truth (specs/registration.md §6 end to end: rotation ≤ 0.5°, centroid ≤ 0.8 mm).
  Eigen::Matrix3d R;
  for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = rot[i];
  const double angle = Eigen::AngleAxisd(R.transpose() * w.truth.base_from_image.rotation).angle();
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& x : image) centroid += x / static_cast<double>(image.size());
  const Vec3 t(tr[0] * 1e-3, tr[1] * 1e-3, tr[2] * 1e-3);
  const double at_centroid = (R * centroid + t - w.truth.base_from_image(centroid)).norm();
  const double at_target = (R * phantom().targets[0].position + t - w.truth.base_from_image(phantom().targets[0].position)).norm();
  EXPECT_LT(kin::rad_to_deg(angle), 0.5);
  EXPECT_LT(at_centroid, 0.8e-3);
  std::printf("[ figures  ] solve on the simulated phantom (seed 3, 0.3 mm): FRE %.3f mm, rotation %.3f deg, centroid %.3f mm, "
              "lower pole stone %.3f mm from the truth, check %.3f mm\n",
              json_number(r.out, "fre_rms_mm"), kin::rad_to_deg(angle), at_centroid * 1e3, at_target * 1e3,
              json_number(r.out, "check_error_mm"));

  // The registration file: loads (hash), carries the chain's hashes, verified.
  const reg::RegistrationRecord rec = reg::load_registration(out);
  EXPECT_EQ(rec.scenario_hash, phantom().hash);
  EXPECT_EQ(rec.calibration_hash, crec.hash);
  EXPECT_TRUE(rec.verified);
  EXPECT_NEAR(rec.quality.fre_rms_mm, lib.fre_rms * 1e3, 1e-9);
  EXPECT_EQ(rec.fiducials.size(), phantom().fiducials.size());
}

TEST_F(PcnlRegisterOffline, GIVEN_a_check_fiducial_touched_5mm_off_WHEN_solved_THEN_refused_exit_1_not_verified_not_written) {
  const std::string touches = file("touches-off.csv", touches_csv(noisy(), 34, "lower pole post", 5e-3));
  const std::string out = dir_ + "/reg-off.toml";
  const ToolRun r = tool("solve --scenario " + phantom_file() + " --calibration " + calibration() + " --touches " + touches +
                         " --out " + out + " --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "refused");
  EXPECT_EQ(json_string(r.out, "verified"), "false");
  EXPECT_TRUE(has(json_string(r.out, "reason"), "lower pole post")) << r.out;
  EXPECT_GT(json_number(r.out, "check_error_mm"), 4.0) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(PcnlRegisterOffline, GIVEN_bad_touches_or_options_WHEN_solved_THEN_exit_2_naming_file_line_column_or_option) {
  const std::string cal = calibration();
  const std::string base = "solve --scenario " + phantom_file() + " --calibration " + cal + " --touches ";
  const std::string unknown = file("t-unknown.csv", "fiducial,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\nF9,0,0,0,0,0,0\n");
  const std::string header = file("t-header.csv", "name,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n");
  const std::string number = file("t-number.csv", "fiducial,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\nleft rim,0,abc,0,0,0,0\n");
  const std::string twice =
      file("t-twice.csv", "fiducial,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\nleft rim,0,0,0,0,0,0\nleft rim,1,0,0,0,0,0\n");
  expect_exit_2({
      {base + unknown, "t-unknown.csv:2:1: fiducial: expected one of"},
      {base + header, "t-header.csv:1:1: expected the header \"fiducial,q1_deg"},
      {base + number, "t-number.csv:2:12: q2_deg: expected a number, found \"abc\""},
      {base + twice, "t-twice.csv:3:1: fiducial: expected each name once"},
      {"solve --scenario " + phantom_file() + " --touches " + unknown, "solve: expected --scenario S.toml, --calibration"},
      {base + unknown + " --out ''", "--out: expected a file name"},
      {"solve --scenario " + phantom_file() + " --calibration " + dir_ + "/nowhere.toml --touches " + unknown, "nowhere.toml"},
  });
}

// ------------------------------------------------------------------------------ check

TEST_F(PcnlRegisterOffline, GIVEN_the_files_of_one_chain_WHEN_checked_THEN_chain_ok_with_the_hashes_and_the_tre_along_the_path) {
  const std::string reg_file = registration(), cal = calibration(), path = path_file();
  const std::string args = "check " + reg_file + " --scenario " + phantom_file() + " --calibration " + cal + " --path " + path;
  const ToolRun text = tool(args);
  ASSERT_EQ(text.status, 0) << text.out;
  EXPECT_TRUE(has(text.out, "chain ok: scenario phantom (" + plan::hash_hex(phantom().hash) + ")")) << text.out;
  const ToolRun r = tool(args + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const reg::RegistrationRecord rec = reg::load_registration(reg_file);
  EXPECT_EQ(json_string(r.out, "registration"), plan::hash_hex(rec.hash));
  EXPECT_EQ(json_string(r.out, "calibration"), plan::hash_hex(reg::load_calibration(cal).hash));
  // Eq. 46 along the path here: the file's fit fiducials, FLE = max(assumed, estimated).
  reg::Points fit(3, 0);
  for (const auto& f : rec.fiducials) {
    if (f.role != "fit") continue;
    fit.conservativeResize(3, fit.cols() + 1);
    fit.col(fit.cols() - 1) = Vec3(f.image_mm[0], f.image_mm[1], f.image_mm[2]) * 1e-3;
  }
  const reg::FiducialGeometry g = reg::fiducial_geometry(fit);
  const double fle = std::max(rec.quality.fle_assumed_mm, rec.quality.fle_estimated_mm) * 1e-3;
  double worst = 0;
  for (const Vec3& p : plan::sample_path(plan::load_path_file(path, phantom()).control, 200))
    worst = std::max(worst, reg::predicted_tre(g, p, fle));
  const auto at = r.out.find("\"path\":");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_NEAR(json_number(r.out.substr(at), "max_predicted_tre_mm"), worst * 1e3, 1e-9);
  std::printf("[ figures  ] check: predicted TRE along the phantom path at most %.3f mm (FLE %.3f mm)\n", worst * 1e3, fle * 1e3);
}

TEST_F(PcnlRegisterOffline, GIVEN_another_calibration_or_a_tight_tre_limit_WHEN_checked_THEN_exit_1_naming_both_values) {
  const std::string reg_file = registration(), path = path_file();
  // Another calibration (the exact world's): its hash is not the one the registration carries.
  const World w = world(5, 0.0);
  const std::string other = dir_ + "/cal-other.toml";
  ASSERT_EQ(tool("pivot --joints " + file("near-o.csv", pivot_csv(w, 51, 0.0)) + " --axis " +
                 file("far-o.csv", pivot_csv(w, 52, sim::kAxisAdvance)) + " --advance-mm 40 --out " + other)
                .status,
            0);
  const ToolRun r = tool("check " + reg_file + " --scenario " + phantom_file() + " --calibration " + other + " --path " + path +
                         " --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(json_string(r.out, "check"), "calibration_hash");
  const std::string reason = json_string(r.out, "reason");
  EXPECT_TRUE(has(reason, plan::hash_hex(reg::load_calibration(other).hash))) << reason;
  EXPECT_TRUE(has(reason, plan::hash_hex(reg::load_registration(reg_file).calibration_hash))) << reason;
  // The chain holds, but max_predicted_tre_mm = 0.1 mm: the TRE along the path exceeds it.
  std::ifstream in(pcnl::testing::repo_path("config/registration.toml"));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string cfg = std::regex_replace(ss.str(), std::regex("max_predicted_tre_mm *= *[0-9.]+"), "max_predicted_tre_mm = 0.1");
  const ToolRun t = tool("check " + reg_file + " --scenario " + phantom_file() + " --calibration " + calibration() + " --path " +
                         path + " --config " + file("tight.toml", cfg) + " --json");
  EXPECT_EQ(t.status, 1) << t.out;
  EXPECT_EQ(json_string(t.out, "check"), "predicted_tre");
  EXPECT_EQ(json_string(t.out, "chain_ok"), "true");
  EXPECT_TRUE(has(json_string(t.out, "reason"), "above max_predicted_tre_mm 0.10")) << t.out;
}

TEST_F(PcnlRegisterOffline, GIVEN_an_edited_registration_or_missing_options_WHEN_checked_THEN_exit_2) {
  const std::string reg_file = registration(), cal = calibration(), path = path_file();
  std::ifstream in(reg_file);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string edited =
      file("reg-edited.toml", std::regex_replace(ss.str(), std::regex("fre_rms_mm = [0-9.e-]+"), "fre_rms_mm = 0.01"));
  const std::string tail = " --scenario " + phantom_file() + " --calibration " + cal + " --path " + path;
  expect_exit_2({
      {"check " + edited + tail, "registration.hash: expected"},
      {"check --scenario " + phantom_file(), "check: expected the registration file first"},
      {"check " + reg_file + " --scenario " + phantom_file() + " --calibration " + cal, "check: expected reg.toml, --scenario"},
      {"check " + reg_file + tail + " --frobnicate", "unknown option --frobnicate"},
  });
}

// ------------------------------------------------------------------------------ predict

double worst_target_tre(const std::vector<Vec3>& fid, double fle) {
  reg::Points x(3, static_cast<Eigen::Index>(fid.size()));
  for (std::size_t k = 0; k < fid.size(); ++k) x.col(static_cast<Eigen::Index>(k)) = fid[k];
  const reg::FiducialGeometry g = reg::fiducial_geometry(x);
  double w = 0;
  for (const plan::Target& t : phantom().targets) w = std::max(w, reg::predicted_tre(g, t.position, fle));
  return w;
}

TEST_F(PcnlRegisterOffline, GIVEN_the_phantom_WHEN_predicted_THEN_eq_46_at_each_target_and_entry_and_choose_4_is_the_exhaustive_best) {
  const ToolRun r = tool("predict --scenario " + phantom_file() + " --fle-mm 0.5 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  std::vector<Vec3> fit;
  for (const plan::Fiducial& f : phantom().fiducials)
    if (f.role == plan::Fiducial::Role::fit) fit.push_back(f.position);
  reg::Points x(3, static_cast<Eigen::Index>(fit.size()));
  for (std::size_t k = 0; k < fit.size(); ++k) x.col(static_cast<Eigen::Index>(k)) = fit[k];
  const reg::FiducialGeometry g = reg::fiducial_geometry(x);
  for (const plan::Target& t : phantom().targets) EXPECT_NEAR(json_number(r.out, t.name), reg::predicted_tre(g, t.position, 0.5e-3) * 1e3, 1e-9) << t.name;
  for (const plan::Entry& e : phantom().entries) EXPECT_NEAR(json_number(r.out, e.name), reg::predicted_tre(g, e.position, 0.5e-3) * 1e3, 1e-9) << e.name;
  EXPECT_NEAR(json_number(r.out, "tre_centroid_mm"), 0.5 / std::sqrt(6.0), 1e-9);  // FLE/√N

  const ToolRun c = tool("predict --scenario " + phantom_file() + " --fle-mm 0.5 --choose 4 --json");
  ASSERT_EQ(c.status, 0) << c.out;
  double best = INFINITY;
  const int n = static_cast<int>(fit.size());
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      for (int d = b + 1; d < n; ++d)
        for (int e = d + 1; e < n; ++e) best = std::min(best, worst_target_tre({fit[a], fit[b], fit[d], fit[e]}, 0.5e-3));
  const double chosen = json_number(c.out, "worst_target_tre_mm");
  EXPECT_LE(chosen, best * 1e3 * 1.05) << "greedy within 5 % of the best of the 15 subsets";
  EXPECT_GE(chosen, best * 1e3 - 1e-9);
  EXPECT_GT(chosen, json_number(c.out, "all_fit_worst_target_tre_mm")) << "fewer fiducials, larger TRE";
  std::smatch m;
  ASSERT_TRUE(std::regex_search(c.out, m, std::regex("\"fiducials\":\\[([^\\]]*)\\]"))) << c.out;
  const std::string picked = m[1];
  EXPECT_EQ(std::count(picked.begin(), picked.end(), '"'), 8) << picked << ": four names";
  std::printf("[ figures  ] predict: worst target TRE %.3f mm with 6 fit fiducials, %.3f mm with the 4 chosen (best 4: %.3f)\n",
              json_number(c.out, "all_fit_worst_target_tre_mm"), chosen, best * 1e3);
}

TEST_F(PcnlRegisterOffline, GIVEN_an_fle_of_5mm_WHEN_predicted_THEN_refused_exit_1_naming_the_limit) {
  const ToolRun r = tool("predict --scenario " + phantom_file() + " --fle-mm 5 --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "refused");
  EXPECT_TRUE(has(json_string(r.out, "reason"), "predicted TRE")) << r.out;
  EXPECT_GT(json_number(r.out, "worst_tre_mm"), 2.0);
}

TEST_F(PcnlRegisterOffline, GIVEN_bad_predict_options_WHEN_run_THEN_exit_2_naming_the_option_and_what_was_expected) {
  const std::string s = " --scenario " + phantom_file();
  expect_exit_2({
      {"predict" + s + " --choose 9", "--choose: expected a value in [4, 6]"},
      {"predict" + s + " --choose 3", "--choose: expected a value in [4, 6]"},
      {"predict" + s + " --choose four", "--choose: expected a whole number, found 'four'"},
      {"predict" + s + " --fle-mm -1", "--fle-mm: '-1': expected a value in [0, 10] mm"},
      {"predict --fle-mm 0.5", "predict: expected --scenario S.toml"},
      {"predict" + s + " --path " + dir_ + "/nowhere.toml", "nowhere.toml"},
  });
}

TEST_F(PcnlRegisterOffline, GIVEN_plot_and_a_path_WHEN_predicted_THEN_a_map_per_target_and_the_tre_along_the_path_are_drawn) {
  if (!plots_available()) GTEST_SKIP() << "python3 with matplotlib is not installed";
  const std::string out = dir_ + "/predict-plots";
  const ToolRun r = tool("predict --scenario " + phantom_file() + " --choose 5 --path " + path_file() + " --plot " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  for (std::size_t k = 1; k <= phantom().targets.size(); ++k) {
    const std::string png = out + "/predict_tre_target" + std::to_string(k) + ".png";
    ASSERT_TRUE(std::filesystem::exists(png)) << png;
    EXPECT_GT(std::filesystem::file_size(png), 20000u) << png;
  }
  EXPECT_GT(std::filesystem::file_size(out + "/predict_tre_path.png"), 10000u);
}

TEST_F(PcnlRegisterOffline, GIVEN_help_WHEN_run_THEN_every_subcommand_is_listed_with_an_example) {
  const ToolRun h = tool("--help");
  EXPECT_EQ(h.status, 0);
  for (const char* w : {"pcnl-register solve --scenario", "pcnl-register check reg.toml", "pcnl-register predict --scenario",
                        "--axis FILE2", "--advance-mm", "--choose K", "touches.csv"}) {
    EXPECT_TRUE(has(h.out, w)) << w;
  }
  const std::size_t ex = h.out.find("examples:");
  ASSERT_NE(ex, std::string::npos);
  for (const char* w : {"pcnl-register pivot --joints", "--axis", "pcnl-register solve", "pcnl-register check", "pcnl-register predict"}) {
    EXPECT_TRUE(has(h.out.substr(ex), w)) << w;
  }
  const ToolRun bad = tool("frobnicate");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(has(bad.out, "expected pivot, points, solve, check, predict or montecarlo")) << bad.out;
}

// ------------------------------------------------------------------------------ pivot --poses --out

/// R_flange←FRF as pivot derives it: FK at zero against the zero check pose (0, 90, 0) deg.
Eigen::Matrix3d flange_from_frf(const kin::Chain& chain) {
  kin::ChainState zero;
  chain.forward(kin::Joints::Zero(), 0.0, zero);
  return zero.flange_rotation.transpose() * reg::mobile_xyz(0.0, M_PI / 2, 0.0);
}

/// The Meca500's report of a DH flange pose (R, p): the FRF pose {x, y, z [mm], α, β, γ [deg]},
/// R_base←FRF = R·R_flange←FRF.
std::array<double, 6> meca_report(const kin::Chain& chain, const Eigen::Matrix3d& r, const Vec3& p) {
  const Vec3 e = (r * flange_from_frf(chain)).eulerAngles(0, 1, 2);  // R = Rx(α)·Ry(β)·Rz(γ)
  return {p.x() * 1e3, p.y() * 1e3, p.z() * 1e3, kin::rad_to_deg(e[0]), kin::rad_to_deg(e[1]), kin::rad_to_deg(e[2])};
}

/// One pivot set of the world's oracle (`advance` [m]: the second point) as joint records and as
/// the FRF poses FK gives them, with the true flange states.
struct PivotSet {
  std::string joints = "time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n";
  std::string poses = "x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n";
  std::vector<kin::ChainState> truth;
};

PivotSet pivot_set(const World& w, const kin::Chain& chain, std::uint64_t seed, double advance) {
  std::mt19937_64 rng(seed);
  PivotSet p;
  for (int k = 0; k < 8; ++k) {
    kin::Joints q;
    EXPECT_TRUE(sim::pivot_joints(w.truth, w.robot, k, 8, rng, 0.0, q, advance)) << k;
    kin::ChainState s;
    chain.forward(q, 0.0, s);
    p.truth.push_back(s);
    p.joints += std::to_string(k) + joints_text(q) + "\n";
    const std::array<double, 6> m = meca_report(chain, s.flange_rotation, s.flange_position);
    const reg::Rigid back = reg::meca_pose(m);  // the report reads back as the pose
    EXPECT_LT((back.rotation - s.flange_rotation * flange_from_frf(chain)).norm(), 1e-12) << k;
    EXPECT_LT((back.translation - s.flange_position).norm(), 1e-15) << k;
    char b[256];
    std::snprintf(b, sizeof b, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", m[0], m[1], m[2], m[3], m[4], m[5]);
    p.poses += b;
  }
  return p;
}

TEST_F(PcnlRegisterOffline, GIVEN_FRF_poses_made_by_FK_of_known_joints_WHEN_pivot_poses_axis_out_THEN_the_file_loads_its_tool_is_the_joints_ones_and_its_joints_give_the_poses_and_an_unreachable_row_is_exit_2_named) {
  const World w = world(7, 0.0);
  const kin::Chain chain(pcnl::testing::robot_config().chain);
  const PivotSet near = pivot_set(w, chain, 71, 0.0), far = pivot_set(w, chain, 72, sim::kAxisAdvance);
  const std::string jcal = dir_ + "/cal-ik-joints.toml", pcal = dir_ + "/cal-ik-poses.toml";
  const ToolRun rj = tool("pivot --joints " + file("ik-near-j.csv", near.joints) + " --axis " + file("ik-far-j.csv", far.joints) +
                          " --advance-mm 40 --out " + jcal + " --json");
  ASSERT_EQ(rj.status, 0) << rj.out;
  const std::string pnear = file("ik-near-p.csv", near.poses), pfar = file("ik-far-p.csv", far.poses);
  const ToolRun rp = tool("pivot --poses " + pnear + " --axis " + pfar + " --advance-mm 40 --out " + pcal + " --tool-id N7 --json");
  ASSERT_EQ(rp.status, 0) << rp.out;
  EXPECT_EQ(json_string(rp.out, "tip_frame"), "FRF");

  const reg::CalibrationRecord jrec = reg::load_calibration(jcal), prec = reg::load_calibration(pcal);
  EXPECT_EQ(prec.hash, reg::calibration_hash(prec));
  EXPECT_EQ(prec.tool_id, "N7");
  EXPECT_EQ(prec.axis_method, "two-point");
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(prec.tip_in_flange_mm[k], jrec.tip_in_flange_mm[k], 1e-6) << k;  // the DH flange frame, not the FRF
    EXPECT_NEAR(prec.divot_in_base_mm[k], jrec.divot_in_base_mm[k], 1e-6) << k;
    EXPECT_NEAR(prec.axis_in_flange[k], jrec.axis_in_flange[k], 1e-9) << k;  // turned from the FRF too
    EXPECT_NEAR(prec.x_in_flange[k], jrec.x_in_flange[k], 1e-9) << k;
  }
  EXPECT_NEAR(prec.quality.residual_rms_mm, jrec.quality.residual_rms_mm, 1e-6);
  std::vector<kin::ChainState> truth = near.truth;
  truth.insert(truth.end(), far.truth.begin(), far.truth.end());
  ASSERT_EQ(prec.poses.size(), truth.size());
  const pcnl::config::RobotConfig& rc = pcnl::testing::robot_config();
  for (std::size_t i = 0; i < truth.size(); ++i) {
    kin::Joints q;
    for (int k = 0; k < 6; ++k) q[k] = kin::deg_to_rad(prec.poses[i].joints_deg[static_cast<std::size_t>(k)]);
    EXPECT_TRUE(rc.find_limits("default")->contains(q)) << i;
    EXPECT_EQ(prec.poses[i].stage, i < near.truth.size() ? "tip" : "axis");
    kin::ChainState s;
    chain.forward(q, 0.0, s);
    // The IK's tolerance (1e-9 m, 1e-9 rad) and the file's 17 digits.
    EXPECT_LT((s.flange_position - truth[i].flange_position).norm(), 2e-9) << i;
    EXPECT_LT(Eigen::AngleAxisd(s.flange_rotation.transpose() * truth[i].flange_rotation).angle(), 2e-9) << i;
  }

  // Row 3 (line 4 of the file) moved to x = 2000 mm: beyond the arm's reach.
  std::vector<std::string> lines;
  std::stringstream ss(near.poses);
  for (std::string l; std::getline(ss, l);) lines.push_back(l);
  lines[3] = "2000" + lines[3].substr(lines[3].find(','));
  std::string moved;
  for (const std::string& l : lines) moved += l + "\n";
  const std::string ffile = file("ik-poses-moved.csv", moved), fcal = dir_ + "/cal-ik-moved.toml";
  const ToolRun rf = tool("pivot --poses " + ffile + " --axis " + pfar + " --advance-mm 40 --out " + fcal + " --json");
  EXPECT_EQ(rf.status, 2) << rf.out;
  EXPECT_TRUE(has(rf.out, ffile + ":4:1:")) << rf.out;
  EXPECT_TRUE(has(rf.out, "out of reach")) << rf.out;
  EXPECT_FALSE(std::filesystem::exists(fcal));
  // Without --out no IK runs: the same file solves (and is refused by its residuals, exit 1).
  EXPECT_EQ(tool("pivot --poses " + ffile + " --json").status, 1);
}

}  // namespace
