#include "src/config/robot_config.hpp"

#include <algorithm>
#include <cmath>

#include "src/config/toml_table.hpp"

namespace pcnl::config {

namespace {

using config::Range;
using kin::deg_to_rad;
using kin::rad_to_deg;

constexpr double kMm = 1e-3;

// The Meca500 R3's datasheet geometry (specs/kinematics.md, specs/meca500-protocol.md §8.1): a
// calibrated table may differ from it by a fraction of a millimetre or degree, never by more
// than these tolerances (a typo or a unit slip is refused). θ6 may carry the 180° of a public
// model (it only turns the flange frame about its own axis).
constexpr double kDhMm = 2, kDhDeg = 0.5, kOffsetDeg = 1;
constexpr std::array<double, kin::kJoints> kAlphaDeg{0, -90, 0, -90, 90, -90};
constexpr std::array<double, kin::kJoints> kAmm{0, 0, 135, 38, 0, 0};
constexpr std::array<double, kin::kJoints> kDmm{135, 0, 0, 120, 0, 70};
constexpr std::array<double, kin::kJoints> kOffset{0, -90, 0, 0, 0, 0};

std::array<Range, kin::kJoints> around(const std::array<double, kin::kJoints>& nominal, double tol, const char* unit) {
  std::array<Range, kin::kJoints> r{};
  for (int i = 0; i < kin::kJoints; ++i) r[i] = {nominal[i] - tol, nominal[i] + tol, unit};
  return r;
}

void read_dh(TomlTable t, kin::ChainParams& chain) {
  const auto alpha = t.numbers_in<kin::kJoints>("alpha_deg", around(kAlphaDeg, kDhDeg, "deg"));
  const auto a = t.numbers_in<kin::kJoints>("a_mm", around(kAmm, kDhMm, "mm"));
  const auto d = t.numbers_in<kin::kJoints>("d_mm", around(kDmm, kDhMm, "mm"));
  auto offsets = around(kOffset, kOffsetDeg, "deg");
  offsets[5] = {-180, 180, "deg"};
  const auto offset = t.numbers_in<kin::kJoints>("theta_offset_deg", offsets);
  t.finish();
  for (int i = 0; i < kin::kJoints; ++i) {
    chain.joints[i] = {deg_to_rad(alpha[i]), a[i] * kMm, d[i] * kMm, deg_to_rad(offset[i])};
  }
}

struct ToolColumn {
  double alpha_deg, a_mm;
};

ToolColumn read_tool_column(TomlTable t) {
  ToolColumn c{t.number_in("alpha_deg", {-180, 180, "deg"}), t.number_in("a_mm", {-50, 50, "mm"})};
  t.finish();
  return c;
}

// [tool.frame]: T_flange←tool as measured (a calibration), checked against the design mount: a
// frame far from it is a wrong tool or mount, or a length edited without the frame.
constexpr double kFrameTipTolerance = 10e-3;    // [m]   specs/registration.md §2.3 design_tolerance_mm
constexpr double kFrameAxisToleranceDeg = 3.0;  // [deg] design_axis_tolerance_deg
void read_tool_frame(TomlTable f, kin::ChainParams& chain) {
  const auto tip = f.numbers_in<3>("tip_in_flange_mm", Range{-500, 500, "mm"});
  const auto axis = f.numbers_in<3>("axis_in_flange", Range{-1, 1, ""});
  kin::ToolFrame frame;
  frame.tip_in_flange = kin::Vec3(tip[0], tip[1], tip[2]) * kMm;
  const kin::Vec3 u(axis[0], axis[1], axis[2]);
  if (u.norm() < 0.5)
    f.fail("axis_in_flange", "expected a unit vector (the shaft toward the tip), found length " + format_number(u.norm()));
  frame.axis_in_flange = u.normalized();
  const kin::ToolFrame design = kin::design_frame(chain.tool);
  kin::Vec3 x = design.x_in_flange;
  if (f.has("x_in_flange")) {
    const auto xr = f.numbers_in<3>("x_in_flange", Range{-1, 1, ""});
    x = kin::Vec3(xr[0], xr[1], xr[2]);
  }
  x -= x.dot(frame.axis_in_flange) * frame.axis_in_flange;  // the roll reference, ⟂ u
  if (x.norm() < 0.3) f.fail("x_in_flange", "expected a direction at least 20 deg from axis_in_flange, found one along it");
  frame.x_in_flange = x.normalized();
  const double off = (frame.tip_in_flange - design.tip_in_flange).norm();
  if (off > kFrameTipTolerance)
    f.fail("tip_in_flange_mm", "expected within " + format_number(kFrameTipTolerance / kMm) +
                                   " mm of the design tip of tool.length_mm, tool.tip.alpha_deg and a_mm (" +
                                   format_number(design.tip_in_flange.x() / kMm) + ", " +
                                   format_number(design.tip_in_flange.y() / kMm) + ", " +
                                   format_number(design.tip_in_flange.z() / kMm) + ") mm, found " + format_number(off / kMm) +
                                   " mm from it: another tool or mount, or a length changed without the frame?");
  const double tilt = rad_to_deg(std::acos(std::clamp(frame.axis_in_flange.dot(design.axis_in_flange), -1.0, 1.0)));
  if (tilt > kFrameAxisToleranceDeg)
    f.fail("axis_in_flange", "expected within " + format_number(kFrameAxisToleranceDeg) +
                                 " deg of the design axis of tool.tip.alpha_deg, found " + format_number(tilt) +
                                 " deg from it: a bent shaft or another mount?");
  f.finish();
  chain.has_frame = true;
  chain.frame = frame;
}

void read_tool(TomlTable t, kin::ChainParams& chain) {
  // A straight tool on the flange: from a short guide to the longest nephroscope the mount takes.
  const double length_mm = t.number_in("length_mm", {20, 400, "mm"});
  const ToolColumn tip = read_tool_column(t.table("tip"));
  TomlTable constrained = t.table("constrained");
  const ToolColumn c = read_tool_column(constrained);
  // The constrained point is a point of the shaft: its column must describe the same line.
  if (c.alpha_deg != tip.alpha_deg) {
    constrained.fail("alpha_deg", "expected " + format_number(tip.alpha_deg) +
                                      " (tool.tip.alpha_deg: the constrained point lies on the "
                                      "shaft), found " +
                                      format_number(c.alpha_deg));
  }
  if (c.a_mm != tip.a_mm) {
    constrained.fail("a_mm", "expected " + format_number(tip.a_mm) +
                                 " (tool.tip.a_mm: the constrained point lies on the shaft), "
                                 "found " +
                                 format_number(c.a_mm));
  }
  chain.tool = {deg_to_rad(tip.alpha_deg), tip.a_mm * kMm, length_mm * kMm};
  if (t.has("frame")) read_tool_frame(t.table("frame"), chain);
  t.finish();
}

// The manufacturer's joint limits (fw 9.2 manual, specs/meca500-protocol.md §8.2), deg; J6 turns
// ±100 times. A limit set lies inside them and spans at least 25° per joint (SetJointLimits's
// minimum range: J6 needs about 12° each way while homing).
constexpr std::array<double, kin::kJoints> kJointMinDeg{-175, -70, -135, -170, -115, -36000};
constexpr std::array<double, kin::kJoints> kJointMaxDeg{175, 90, 70, 170, 115, 36000};
constexpr double kMinSpanDeg = 25;

kin::JointLimits read_limit_set(TomlTable t) {
  const bool deg = t.has("lower_deg") || t.has("upper_deg");
  const bool rad = t.has("lower_rad") || t.has("upper_rad");
  if (deg && rad) t.fail("", "expected lower/upper in one unit, found both _deg and _rad keys");
  const double scale = rad ? 1.0 : deg_to_rad(1.0);
  const char* lower_key = rad ? "lower_rad" : "lower_deg";
  const char* upper_key = rad ? "upper_rad" : "upper_deg";
  std::array<Range, kin::kJoints> datasheet{};
  for (int i = 0; i < kin::kJoints; ++i) {
    datasheet[i] = rad ? Range{deg_to_rad(kJointMinDeg[i]), deg_to_rad(kJointMaxDeg[i]), "rad"}
                       : Range{kJointMinDeg[i], kJointMaxDeg[i], "deg"};
  }
  const auto lower = t.numbers_in<kin::kJoints>(lower_key, datasheet);
  const auto upper = t.numbers_in<kin::kJoints>(upper_key, datasheet);
  t.finish();
  kin::JointLimits lim;
  for (int i = 0; i < kin::kJoints; ++i) {
    const double span = rad ? deg_to_rad(kMinSpanDeg) : kMinSpanDeg;
    if (!(upper[i] - lower[i] >= span * (1 - 1e-12))) {
      t.fail(upper_key, "joint " + std::to_string(i + 1) + ": expected upper ≥ lower (" + format_number(lower[i]) + ") + " +
                            format_number(span) + " (the Meca500's smallest joint range), found " + format_number(upper[i]));
    }
    lim.lower[i] = lower[i] * scale;
    lim.upper[i] = upper[i] * scale;
  }
  return lim;
}

void read_ik(TomlTable t, kin::IkParams& p) {
  p.max_iterations = static_cast<int>(t.integer_in("max_iterations", {1, 10000, "iterations"}));
  p.polish_iterations = static_cast<int>(t.integer_in("polish_iterations", {0, 1000, "iterations"}));
  p.cold_attempts = static_cast<int>(t.integer_in("cold_attempts", {1, 256, "attempts"}));
  p.tolerance = t.number_in("tolerance_m", {1e-12, 1e-3, "m"});
  p.degraded_tolerance = t.number_in("degraded_tolerance_m", {p.tolerance, 0.1, "m"});
  p.gain = t.number_in("gain", {0.01, 1, ""});
  p.damping_min = t.number_in("damping_min_m2", {1e-15, 1, "m^2"});
  p.damping = t.number_in("damping_m2", {p.damping_min, 1, "m^2"});
  p.damping_max = t.number_in("damping_max_m2", {p.damping, 1e3, "m^2"});
  p.max_joint_step = deg_to_rad(t.number_in("max_joint_step_deg", {0.01, 90, "deg"}));
  p.depth_tolerance = t.number_in("depth_tolerance_m", {0, 1e-2, "m"});
  t.finish();
}

RobotConfig read(const TomlDocument& doc) {
  RobotConfig cfg;
  cfg.file = doc.file();
  TomlTable root = TomlTable::root(doc);

  TomlTable robot = root.table("robot");
  cfg.model = robot.string("model");
  robot.finish();

  read_dh(root.table("dh"), cfg.chain);
  read_tool(root.table("tool"), cfg.chain);

  TomlTable limits = root.table("limits");
  for (const std::string& name : limits.keys()) {
    cfg.limit_sets.push_back({name, read_limit_set(limits.table(name))});
  }
  if (!cfg.find_limits("default")) {
    limits.fail("", "expected a limit set named 'default' ([limits.default]), found: " +
                        (cfg.limit_sets.empty() ? std::string("none") : cfg.limit_names()));
  }
  read_ik(root.table("ik"), cfg.ik);
  root.finish();
  return cfg;
}

}  // namespace

const kin::JointLimits* RobotConfig::find_limits(const std::string& name) const {
  for (const NamedLimits& s : limit_sets) {
    if (s.name == name) return &s.limits;
  }
  return nullptr;
}

std::string RobotConfig::limit_names() const {
  std::string out;
  for (const NamedLimits& s : limit_sets) out += (out.empty() ? "" : ", ") + s.name;
  return out;
}

RobotConfig load_robot_config(const std::string& path) { return read(TomlDocument::parse_file(path)); }

RobotConfig parse_robot_config(const std::string& text, const std::string& name) {
  return read(TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::config
