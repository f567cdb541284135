#include "src/config/robot_config.hpp"

#include <cmath>

#include "src/config/toml_table.hpp"

namespace pcnl::config {

namespace {

using kin::deg_to_rad;

constexpr double kMm = 1e-3;

void read_dh(TomlTable t, kin::ChainParams& chain) {
  const auto alpha = t.numbers<kin::kJoints>("alpha_deg");
  const auto a = t.numbers<kin::kJoints>("a_mm");
  const auto d = t.numbers<kin::kJoints>("d_mm");
  const auto offset = t.numbers<kin::kJoints>("theta_offset_deg");
  t.finish();
  for (int i = 0; i < kin::kJoints; ++i) {
    chain.joints[i] = {deg_to_rad(alpha[i]), a[i] * kMm, d[i] * kMm, deg_to_rad(offset[i])};
  }
}

struct ToolColumn {
  double alpha_deg, a_mm;
};

ToolColumn read_tool_column(TomlTable t) {
  ToolColumn c{t.number("alpha_deg"), t.number("a_mm")};
  t.finish();
  return c;
}

void read_tool(TomlTable t, kin::ChainParams& chain) {
  const double length_mm = t.number("length_mm");
  t.require_positive("length_mm", length_mm);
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
  t.finish();
  chain.tool = {deg_to_rad(tip.alpha_deg), tip.a_mm * kMm, length_mm * kMm};
}

kin::JointLimits read_limit_set(TomlTable t) {
  const bool deg = t.has("lower_deg") || t.has("upper_deg");
  const bool rad = t.has("lower_rad") || t.has("upper_rad");
  if (deg && rad) t.fail("", "expected lower/upper in one unit, found both _deg and _rad keys");
  const double scale = rad ? 1.0 : deg_to_rad(1.0);
  const char* lower_key = rad ? "lower_rad" : "lower_deg";
  const char* upper_key = rad ? "upper_rad" : "upper_deg";
  const auto lower = t.numbers<kin::kJoints>(lower_key);
  const auto upper = t.numbers<kin::kJoints>(upper_key);
  t.finish();
  kin::JointLimits lim;
  for (int i = 0; i < kin::kJoints; ++i) {
    if (!(lower[i] < upper[i])) {
      t.fail(upper_key, "joint " + std::to_string(i + 1) + ": expected upper > lower (" + format_number(lower[i]) + "), found " +
                            format_number(upper[i]));
    }
    lim.lower[i] = lower[i] * scale;
    lim.upper[i] = upper[i] * scale;
  }
  return lim;
}

void read_ik(TomlTable t, kin::IkParams& p) {
  p.max_iterations = static_cast<int>(t.integer("max_iterations", 1, 10000));
  p.polish_iterations = static_cast<int>(t.integer("polish_iterations", 0, 1000));
  p.cold_attempts = static_cast<int>(t.integer("cold_attempts", 1, 256));
  p.tolerance = t.number("tolerance_m");
  t.require_range("tolerance_m", p.tolerance, 1e-12, 1e-3);
  p.degraded_tolerance = t.number("degraded_tolerance_m");
  t.require_range("degraded_tolerance_m", p.degraded_tolerance, p.tolerance, 0.1);
  p.gain = t.number("gain");
  if (!(p.gain > 0.0 && p.gain <= 1.0)) {
    t.fail("gain", "expected a number in (0, 1], found " + format_number(p.gain));
  }
  p.damping = t.number("damping_m2");
  p.damping_min = t.number("damping_min_m2");
  p.damping_max = t.number("damping_max_m2");
  t.require_range("damping_min_m2", p.damping_min, 1e-300, 1.0);
  t.require_range("damping_m2", p.damping, p.damping_min, 1.0);
  t.require_range("damping_max_m2", p.damping_max, p.damping, 1e6);
  p.max_joint_step = deg_to_rad(t.number("max_joint_step_deg"));
  t.require_range("max_joint_step_deg", kin::rad_to_deg(p.max_joint_step), 1e-3, 180.0);
  p.depth_tolerance = t.number("depth_tolerance_m");
  t.require_range("depth_tolerance_m", p.depth_tolerance, 0.0, 1e-2);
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
