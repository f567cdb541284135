// pcnl-register as a user runs it: a pivot calibration from flange poses (FRF) and from joint
// records (with the calibration file written and read back), its refusals and bad CSVs; a
// paired-point registration recovering a known transform, a swapped label named, unmatched names
// refused as bad input; the Monte Carlo agreeing with eq. 46 and deterministic for a seed; the
// plots; --help and bad options. Every data set is made here from a known truth.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "src/reg/calibration_file.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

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
  if (!std::regex_search(json, m, std::regex("\"" + key + "\":(null|\"([^\"]*)\")"))) return "<absent>";
  return m[1] == "null" ? "null" : std::string(m[2]);
}

/// The numbers of `"key":[…]` (nested brackets flattened), empty when absent or null.
std::vector<double> json_numbers(const std::string& json, const std::string& key) {
  std::vector<double> out;
  const auto at = json.find("\"" + key + "\":[");
  if (at == std::string::npos) return out;
  std::size_t i = at + key.size() + 3;
  int depth = 0;
  for (; i < json.size(); ++i) {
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

class PcnlRegister : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir() + "/pcnl-register-cli-" + std::to_string(::getpid());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static std::string file(const std::string& name, const std::string& text) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
  static std::string dir_;
};
std::string PcnlRegister::dir_;

// ------------------------------------------------------------------------------ pivot

/// Mobile XYZ Euler angles [deg] of R = Rx(α)·Ry(β)·Rz(γ) (|β| < 90°).
std::array<double, 3> mobile_xyz_deg(const Mat3& r) {
  const double rad = 180.0 / M_PI;
  return {std::atan2(-r(1, 2), r(2, 2)) * rad, std::asin(r(0, 2)) * rad, std::atan2(-r(0, 1), r(0, 0)) * rad};
}

/// A poses CSV of the tip `tip_mm` (the poses' frame) held in `divot_mm` (base) at each rotation.
std::string poses_csv(const std::vector<Mat3>& rotations, const Vec3& tip_mm, const Vec3& divot_mm) {
  std::string s = "x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n";
  char b[256];
  for (const Mat3& r : rotations) {
    const Vec3 p = divot_mm - r * tip_mm;
    const auto e = mobile_xyz_deg(r);
    std::snprintf(b, sizeof b, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", p.x(), p.y(), p.z(), e[0], e[1], e[2]);
    s += b;
  }
  return s;
}

/// The tool pointing down (FRF z toward the table), tilted ±30° about base x and about base y.
std::vector<Mat3> cross_tilts() {
  const Mat3 down = Eigen::AngleAxisd(M_PI, Vec3::UnitX()).toRotationMatrix();
  std::vector<Mat3> out;
  const Vec3 axes[2] = {Vec3::UnitX(), Vec3::UnitY()};
  for (const Vec3& axis : axes) {
    for (const double s : {1.0, -1.0}) out.push_back(Eigen::AngleAxisd(s * M_PI / 6, axis).toRotationMatrix() * down);
  }
  return out;
}

// The design tip of meca500.toml is [0, 150, 0] mm in the DH flange, [0, −150, 0] in the FRF
// (R_flange←FRF = Rz(180°)); this tip is 2.1 mm from it and 0.78 mm off its shaft line.
const Vec3 kTipFrf(0.6, -148.0, 0.5), kDivot(250.0, 30.0, 20.0);

TEST_F(PcnlRegister, GIVEN_noise_free_flange_poses_tilted_30deg_about_two_axes_WHEN_solved_THEN_tip_and_divot_within_1e6_mm) {
  const std::string poses = file("clean.csv", poses_csv(cross_tilts(), kTipFrf, kDivot));
  const ToolRun r = tool("pivot --poses " + poses + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "accepted");
  EXPECT_EQ(json_string(r.out, "tip_frame"), "FRF") << "the tip is in the poses' frame";
  const std::vector<double> tip = json_numbers(r.out, "tip_in_flange_mm"), divot = json_numbers(r.out, "divot_in_base_mm");
  ASSERT_EQ(tip.size(), 3u) << r.out;
  ASSERT_EQ(divot.size(), 3u) << r.out;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(tip[static_cast<std::size_t>(k)], kTipFrf[k], 1e-6) << k;
    EXPECT_NEAR(divot[static_cast<std::size_t>(k)], kDivot[k], 1e-6) << k;
  }
  // The DH flange frame is the FRF turned 180° about z.
  const std::vector<double> dh = json_numbers(r.out, "tip_in_dh_flange_mm");
  ASSERT_EQ(dh.size(), 3u);
  EXPECT_NEAR(dh[0], -kTipFrf.x(), 1e-6);
  EXPECT_NEAR(dh[1], -kTipFrf.y(), 1e-6);
  EXPECT_NEAR(dh[2], kTipFrf.z(), 1e-6);
  EXPECT_LT(json_number(r.out, "rms_residual_mm"), 1e-6);
  EXPECT_LT(json_number(r.out, "max_residual_mm"), 1e-6);
  EXPECT_NEAR(json_number(r.out, "conditioning"), 0.259, 0.001) << "the spec's check value (§2.1)";
  EXPECT_NEAR(json_number(r.out, "spread_deg"), 60.0, 1e-6);
  EXPECT_EQ(json_string(r.out, "outlier_pose"), "null");
  EXPECT_EQ(json_numbers(r.out, "residuals_mm").size(), 4u);
  // The text says the same in mm, frame named.
  const ToolRun t = tool("pivot --poses " + poses);
  ASSERT_EQ(t.status, 0) << t.out;
  EXPECT_TRUE(has(t.out, "(0.600, -148.000, 0.500) mm in the poses' frame (Mecademic's FRF)")) << t.out;
  EXPECT_TRUE(has(t.out, "(-0.600, 148.000, 0.500) mm in the DH flange frame")) << t.out;
}

TEST_F(PcnlRegister, GIVEN_three_poses_or_four_equal_ones_WHEN_solved_THEN_refused_with_exit_1_and_the_reason) {
  std::vector<Mat3> three = cross_tilts();
  three.pop_back();
  const ToolRun r = tool("pivot --json --poses " + file("three.csv", poses_csv(three, kTipFrf, kDivot)));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "refused");
  EXPECT_TRUE(has(json_string(r.out, "reason"), "need ≥ 4 poses (have 3)")) << r.out;
  EXPECT_EQ(json_string(r.out, "tip_in_flange_mm"), "null") << "nothing solved";
  const std::vector<Mat3> same(4, cross_tilts()[0]);
  const ToolRun e = tool("pivot --json --poses " + file("same.csv", poses_csv(same, kTipFrf, kDivot)));
  EXPECT_EQ(e.status, 1) << e.out;
  EXPECT_TRUE(has(json_string(e.out, "reason"), "poses too similar")) << e.out;
  const ToolRun text = tool("pivot --poses " + dir_ + "/same.csv");
  EXPECT_EQ(text.status, 1);
  EXPECT_TRUE(has(text.out, "REFUSED: poses too similar")) << text.out;
}

TEST_F(PcnlRegister, GIVEN_a_bad_poses_csv_WHEN_read_THEN_exit_2_naming_file_line_and_column) {
  const std::string header = "x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\n";
  const std::string bad = file("bad.csv", header + "1,2,3,0,0,0\n# a comment\n1, abc,3,0,0,0\n");
  const ToolRun r = tool("pivot --poses " + bad);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, bad + ":4:4: y_mm: expected a number, found \"abc\"")) << r.out;
  const std::pair<std::string, std::string> cases[] = {
      {"x,y,z\n", ":1:1: expected the header \"x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg\", found \"x,y,z\""},
      {header + "1,2,3,0,0\n", ":2:10: expected 6 fields"},
      {header + "1,2,3,0,0,0,7\n", ":2:13: expected 6 fields"},
      {header + "1,2,3,0,400,0\n", ":2:9: beta_deg: expected a value in [-360, 360], found 400"},
      {header + "1,2,nan,0,0,0\n", ":2:5: z_mm: expected a number, found \"nan\""},
      {"", ":1:1: expected the header"},
  };
  int k = 0;
  for (const auto& [text, want] : cases) {
    const std::string f = file("bad" + std::to_string(k++) + ".csv", text);
    const ToolRun c = tool("pivot --poses " + f);
    EXPECT_EQ(c.status, 2) << text;
    EXPECT_TRUE(has(c.out, f + want)) << text << "\n" << c.out;
  }
  const ToolRun missing = tool("pivot --poses " + dir_ + "/nowhere.csv");
  EXPECT_EQ(missing.status, 2);
  EXPECT_TRUE(has(missing.out, "nowhere.csv: cannot open the file")) << missing.out;
}

// A tool whose tip is the wrist centre (70 mm behind the flange, along −z6): turning only the
// wrist joints keeps it in one place, an exact pivot from joint records.
std::string wrist_robot_config(const std::string& dir) {
  std::ifstream in(pcnl::testing::repo_path("config/meca500.toml"));
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  const auto swap = [&](const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return at != std::string::npos;
  };
  EXPECT_TRUE(swap("length_mm = 150 ", "length_mm = 70 "));
  EXPECT_TRUE(swap("[tool.tip]          # column t: α(6) and a(6) of the tool step, d = L\nalpha_deg = -90",
                   "[tool.tip]\nalpha_deg = 180"));
  EXPECT_TRUE(swap("[tool.constrained]  # column c: the same shaft line, d = l_c\nalpha_deg = -90",
                   "[tool.constrained]\nalpha_deg = 180"));
  EXPECT_TRUE(swap("tip_in_flange_mm = [0, 150, 0]", "tip_in_flange_mm = [0, 0, -70]"));
  EXPECT_TRUE(swap("axis_in_flange   = [0, 1, 0]", "axis_in_flange   = [0, 0, -1]"));
  const std::string path = dir + "/wrist-meca500.toml";
  std::ofstream(path) << s;
  return path;
}

TEST_F(PcnlRegister, GIVEN_joint_records_turning_the_wrist_WHEN_solved_with_out_THEN_the_file_holds_the_tip_and_reads_back) {
  const std::string robot = wrist_robot_config(dir_);
  const std::string joints = file("joints.csv",
                                  "time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n"
                                  "0.0,10,-20,30,0,60,0\n"
                                  "1.5,10,-20,30,30,40,10\n"
                                  "3.0,10,-20,30,-30,40,-10\n"
                                  "4.5,10,-20,30,0,90,20\n"
                                  "6.0,10,-20,30,40,70,-30\n"
                                  "7.5,10,-20,30,-40,80,30\n");
  const std::string cal = dir_ + "/cal.toml";
  const ToolRun r = tool("pivot --joints " + joints + " --robot " + robot + " --out " + cal + " --tool-name needle --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(json_string(r.out, "tip_frame"), "flange");
  const std::vector<double> tip = json_numbers(r.out, "tip_in_flange_mm");
  ASSERT_EQ(tip.size(), 3u) << r.out;
  EXPECT_NEAR(tip[0], 0.0, 1e-6);
  EXPECT_NEAR(tip[1], 0.0, 1e-6);
  EXPECT_NEAR(tip[2], -70.0, 1e-6);
  EXPECT_TRUE(has(r.out, "wrote " + cal)) << r.out;
  const pcnl::reg::CalibrationRecord rec = pcnl::reg::load_calibration(cal);  // format, ranges, hash
  EXPECT_EQ(rec.tool, "needle");
  EXPECT_EQ(rec.robot, "Meca500 R3");
  EXPECT_EQ(rec.axis_method, "design");
  ASSERT_EQ(rec.poses.size(), 6u);
  EXPECT_EQ(rec.poses[4].joints_deg[3], 40.0);
  EXPECT_NEAR(rec.tip_in_flange_mm[2], -70.0, 1e-6);
  EXPECT_NEAR(rec.quality.residual_rms_mm, json_number(r.out, "rms_residual_mm"), 1e-12);
  EXPECT_TRUE(std::regex_match(rec.created, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)"))) << rec.created;
  // --poses with --out (joints by the pose IK): test_pcnl_register_offline.cpp.
}

// ------------------------------------------------------------------------------ points

const char* kNames[] = {"F1", "F2", "F3", "F4", "F5", "F6"};
const double kImage[6][3] = {{60, 50, 0}, {-60, 50, 0}, {-60, -50, 0}, {60, -50, 0}, {0, 70, -40}, {0, -70, -40}};

Mat3 true_rotation() {
  return (Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()) * Eigen::AngleAxisd(-0.2, Vec3::UnitX())).toRotationMatrix();
}
const Vec3 kT(210.0, -35.0, 120.0);

std::string points_csv(const std::vector<int>& order, bool robot, int skip = -1) {
  std::string s = "name,x_mm,y_mm,z_mm\n";
  char b[200];
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (static_cast<int>(i) == skip) continue;
    const int k = order[i];
    Vec3 p(kImage[k][0], kImage[k][1], kImage[k][2]);
    if (robot) p = true_rotation() * p + kT;
    std::snprintf(b, sizeof b, "%s,%.17g,%.17g,%.17g\n", kNames[i], p.x(), p.y(), p.z());
    s += b;
  }
  return s;
}
const std::vector<int> kInOrder = {0, 1, 2, 3, 4, 5};

TEST_F(PcnlRegister, GIVEN_noise_free_touches_WHEN_registered_THEN_R_and_t_are_recovered) {
  const std::string image = file("image.csv", points_csv(kInOrder, false));
  // The robot file lists the same names in another order: matched by name, not by row.
  const std::string rows = points_csv(kInOrder, true);
  std::vector<std::string> lines;
  for (std::size_t at = rows.find('\n') + 1; at < rows.size();) {
    const auto nl = rows.find('\n', at);
    lines.push_back(rows.substr(at, nl - at + 1));
    at = nl + 1;
  }
  std::string reversed = "name,x_mm,y_mm,z_mm\n";
  for (auto it = lines.rbegin(); it != lines.rend(); ++it) reversed += *it;
  const std::string robot = file("robot.csv", reversed);
  const ToolRun r = tool("points --image " + image + " --robot " + robot + " --target 0,0,-80 --fle-mm 0.3 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "accepted");
  const std::vector<double> rot = json_numbers(r.out, "rotation"), t = json_numbers(r.out, "translation_mm");
  ASSERT_EQ(rot.size(), 9u) << r.out;
  ASSERT_EQ(t.size(), 3u);
  const Mat3 want = true_rotation();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(rot[static_cast<std::size_t>(3 * i + j)], want(i, j), 1e-12) << i << j;
    EXPECT_NEAR(t[static_cast<std::size_t>(i)], kT[i], 1e-9);
  }
  EXPECT_LT(json_number(r.out, "fre_rms_mm"), 1e-9);
  EXPECT_NEAR(json_number(r.out, "tre_expected_mm"), 0.1707, 5e-5) << "the spec's check value (§3.4) for FLE 0.3 mm";
  EXPECT_EQ(json_string(r.out, "outlier"), "null");
  EXPECT_TRUE(has(r.out, "\"fre_mm\":{\"F1\":")) << r.out;
  EXPECT_TRUE(has(r.out, "\"loo_mm\":{\"F1\":")) << r.out;
  const ToolRun text = tool("points --image " + image + " --robot " + robot + " --target 0,0,-80 --fle-mm 0.3");
  ASSERT_EQ(text.status, 0) << text.out;
  EXPECT_TRUE(has(text.out, "expected TRE  0.171 mm at the target (0.0, 0.0, -80.0)")) << text.out;
  EXPECT_TRUE(has(text.out, "leave-one-out")) << text.out;
}

TEST_F(PcnlRegister, GIVEN_two_swapped_labels_WHEN_registered_THEN_refused_naming_the_fiducial) {
  const std::string image = file("image-swap.csv", points_csv(kInOrder, false));
  const std::string robot = file("robot-swap.csv", points_csv({0, 3, 2, 1, 4, 5}, true));  // F2 and F4 touched swapped
  const ToolRun r = tool("points --image " + image + " --robot " + robot + " --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(json_string(r.out, "status"), "refused");
  const std::string outlier = json_string(r.out, "outlier"), reason = json_string(r.out, "reason");
  EXPECT_TRUE(outlier == "F2" || outlier == "F4") << r.out;
  EXPECT_TRUE(has(reason, outlier)) << reason;
  EXPECT_EQ(json_string(r.out, "check"), "distances") << r.out;
}

TEST_F(PcnlRegister, GIVEN_a_name_in_one_file_only_or_twice_WHEN_read_THEN_exit_2_naming_file_and_line) {
  const std::string image = file("image-6.csv", points_csv(kInOrder, false));
  const std::string robot = file("robot-5.csv", points_csv(kInOrder, true, 5));  // no F6
  const ToolRun r = tool("points --image " + image + " --robot " + robot);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, image + ":7:1: fiducial \"F6\" is not in " + robot)) << r.out;
  const ToolRun back = tool("points --image " + robot + " --robot " + image);
  EXPECT_EQ(back.status, 2);
  EXPECT_TRUE(has(back.out, image + ":7:1: fiducial \"F6\" is not in " + robot)) << back.out;
  const std::string twice = file("twice.csv", "name,x_mm,y_mm,z_mm\nA,1,2,3\nB,4,5,6\n A ,7,8,9\n");
  const ToolRun d = tool("points --image " + twice + " --robot " + image);
  EXPECT_EQ(d.status, 2);
  EXPECT_TRUE(has(d.out, twice + ":4:2: name: expected each name once, found \"A\" again (first on line 2)")) << d.out;
  const std::string bad = file("badnum.csv", "name,x_mm,y_mm,z_mm\nA,1,2,3mm\n");
  const ToolRun b = tool("points --image " + bad + " --robot " + image);
  EXPECT_EQ(b.status, 2);
  EXPECT_TRUE(has(b.out, bad + ":2:7: z_mm: expected a number, found \"3mm\"")) << b.out;
}

TEST_F(PcnlRegister, GIVEN_an_FLE_out_of_range_or_a_missing_file_WHEN_run_THEN_exit_2) {
  const std::string image = file("image-fle.csv", points_csv(kInOrder, false));
  for (const char* fle : {"-0.1", "11", "abc"}) {
    const ToolRun r = tool("points --image " + image + " --robot " + image + " --fle-mm " + fle);
    EXPECT_EQ(r.status, 2) << fle;
    EXPECT_TRUE(has(r.out, "--fle-mm: '")) << r.out;
  }
  const ToolRun r = tool("points --image " + image + " --robot " + image + " --fle-mm 11");
  EXPECT_TRUE(has(r.out, "expected a value in [0, 10] mm, found 11 mm")) << r.out;
  const ToolRun m = tool("points --image " + image);
  EXPECT_EQ(m.status, 2);
  EXPECT_TRUE(has(m.out, "expected --image FILE and --robot FILE")) << m.out;
  const ToolRun t = tool("points --image " + image + " --robot " + image + " --target 1,2");
  EXPECT_EQ(t.status, 2);
  EXPECT_TRUE(has(t.out, "--target: expected 3 values")) << t.out;
}

// ------------------------------------------------------------------------------ montecarlo

TEST_F(PcnlRegister, GIVEN_200_trials_WHEN_simulated_THEN_every_figure_agrees_within_20_percent_and_a_seed_repeats) {
  const ToolRun a = tool("montecarlo --trials 200 --seed 7 --json");
  ASSERT_EQ(a.status, 0) << a.out;
  EXPECT_EQ(json_string(a.out, "status"), "agrees");
  EXPECT_FALSE(has(a.out, "\"agrees\":false")) << a.out;
  for (const char* l : {"check layout", "spread N=4", "spread N=6", "spread N=8"}) EXPECT_TRUE(has(a.out, l)) << l;
  const ToolRun b = tool("montecarlo --trials 200 --seed 7 --json");
  EXPECT_EQ(a.out, b.out) << "deterministic for a seed";
  const ToolRun c = tool("montecarlo --trials 200 --seed 8 --json");
  EXPECT_NE(a.out, c.out) << "another seed, other trials";
  const ToolRun one = tool("montecarlo --trials 200 --fiducials 5");
  ASSERT_EQ(one.status, 0) << one.out;
  EXPECT_TRUE(has(one.out, "spread N=5")) << one.out;
  EXPECT_FALSE(has(one.out, "check layout")) << one.out;
  EXPECT_TRUE(has(one.out, "every figure agrees with its prediction within 20 %")) << one.out;
  for (const char* bad : {"--trials 5", "--trials x", "--fiducials 3", "--fiducials 17", "--fle-mm 0"}) {
    const ToolRun r = tool(std::string("montecarlo ") + bad);
    EXPECT_EQ(r.status, 2) << bad << "\n" << r.out;
  }
}

TEST_F(PcnlRegister, GIVEN_a_scenario_WHEN_simulated_THEN_its_fit_fiducials_are_compared_at_its_targets_and_entries) {
  const std::string scenario = pcnl::testing::repo_path("config/scenarios/patient.toml");
  const ToolRun a = tool("montecarlo --scenario " + scenario + " --trials 400 --seed 3 --json");
  ASSERT_EQ(a.status, 0) << a.out;
  EXPECT_EQ(json_string(a.out, "status"), "agrees");
  EXPECT_TRUE(has(a.out, "\"layout\":\"scenario\"")) << a.out;
  EXPECT_TRUE(has(a.out, "\"point\":\"target ")) << a.out;
  EXPECT_TRUE(has(a.out, "\"point\":\"entry ")) << a.out;
  EXPECT_FALSE(has(a.out, "check layout")) << "the scenario's layout alone";
  EXPECT_FALSE(has(a.out, "\"agrees\":false")) << a.out;
  // The patient's seven fit fiducials.
  EXPECT_TRUE(has(a.out, "\"n\":7")) << a.out;
  for (const std::string& bad : {"--scenario " + scenario + " --fiducials 5", std::string("--scenario /nonexistent.toml")}) {
    const ToolRun r = tool("montecarlo " + bad);
    EXPECT_EQ(r.status, 2) << bad << "\n" << r.out;
  }
}

// ------------------------------------------------------------------------------ plots, usage

TEST_F(PcnlRegister, GIVEN_plot_WHEN_each_subcommand_runs_THEN_its_pngs_are_written) {
  if (!plots_available()) GTEST_SKIP() << "python3 with matplotlib is not installed";
  const std::string out = dir_ + "/plots";
  const std::string poses = file("plot-poses.csv", poses_csv(cross_tilts(), kTipFrf, kDivot));
  EXPECT_EQ(tool("pivot --poses " + poses + " --plot " + out).status, 0);
  const std::string image = file("plot-image.csv", points_csv(kInOrder, false));
  const std::string robot = file("plot-robot.csv", points_csv(kInOrder, true));
  EXPECT_EQ(tool("points --image " + image + " --robot " + robot + " --target 0,0,-80 --plot " + out).status, 0);
  EXPECT_EQ(tool("montecarlo --trials 50 --plot " + out).status, 0);
  for (const char* png : {"pivot_residuals.png", "fiducials.png", "tre_map.png", "mc_tre_histogram.png", "mc_fre_tre.png"}) {
    EXPECT_GT(std::filesystem::file_size(out + "/" + png), 10000u) << png;
  }
}

TEST_F(PcnlRegister, GIVEN_help_or_bad_usage_WHEN_run_THEN_exit_0_or_2_with_what_was_wrong) {
  const ToolRun h = tool("--help");
  EXPECT_EQ(h.status, 0);
  for (const char* w :
       {"pcnl-register pivot --poses FILE", "pcnl-register pivot --joints FILE", "pcnl-register points --image",
        "pcnl-register montecarlo", "exit status", "examples:", "looks for the file by name in $PCNL_CONFIG_DIR"}) {
    EXPECT_TRUE(has(h.out, w)) << w;
  }
  const std::pair<std::string, std::string> cases[] = {
      {"pivot --poses x.csv --frobnicate", "unknown option --frobnicate"},
      {"register", "unknown subcommand 'register'; expected pivot, points, solve, check, predict or montecarlo"},
      {"pivot", "expected exactly one of --poses FILE or --joints FILE"},
      {"pivot --poses a.csv --joints b.csv", "expected exactly one of --poses FILE or --joints FILE"},
      {"pivot --poses a.csv --pose-frame tcp", "--pose-frame: expected frf or flange, found 'tcp'"},
      {"pivot --poses a.csv --config nowhere.toml", "--config nowhere.toml: cannot open the file"},
      {"pivot --joints a.csv --pose-frame frf", "--pose-frame: only with --poses"},
  };
  for (const auto& [args, want] : cases) {
    const ToolRun r = tool(args);
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_TRUE(has(r.out, want)) << args << "\n" << r.out;
  }
  // From / with no config in reach, a bad argument is still what is named.
  const std::string bin = pcnl::testing::bin_dir() + "/pcnl-register";
  const ToolRun root = pcnl::testing::run_shell("cd / && env -u PCNL_CONFIG_DIR '" + std::filesystem::absolute(bin).string() +
                                                "' points --image x.csv --robot y.csv --fle-mm -3");
  EXPECT_EQ(root.status, 2);
  EXPECT_TRUE(has(root.out, "--fle-mm: '-3': expected a value in [0, 10] mm")) << root.out;
}

}  // namespace
