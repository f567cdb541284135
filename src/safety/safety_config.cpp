#include "src/safety/safety_config.hpp"

#include "src/config/toml_table.hpp"
#include "src/safety/region_config.hpp"

namespace pcnl::safety {

namespace {

using config::format_number;
using config::TomlTable;
constexpr double kMm = 1e-3;

double positive(TomlTable& t, std::string_view key, double scale) {
  const double v = t.number(key);
  t.require_positive(key, v);
  return v * scale;
}

void read_reactions(TomlTable t, SafetyLimits& s) {
  for (int k = 0; k < kInterlockCount; ++k) {
    const auto il = static_cast<Interlock>(k);
    const std::string key(name(il));
    const std::string value = t.string(key);
    if (!reaction_from_name(value, s.reaction[k])) {
      t.fail(key, "expected \"safe_hold\", \"controlled_stop\" or \"estop\", found \"" + value + "\"");
    }
  }
  // The e-stop chain cuts power in hardware; software must not claim a milder reaction.
  if (s.reaction[static_cast<int>(Interlock::estop_chain)] != Reaction::estop) {
    t.fail("estop_chain", "expected \"estop\" (the hardware chain removes power), found \"" +
                              std::string(name(s.reaction[static_cast<int>(Interlock::estop_chain)])) + "\"");
  }
  t.finish();
}

kin::Vec3 vec_mm(TomlTable& t, std::string_view key) {
  const auto a = t.numbers<3>(key);
  return kin::Vec3(a[0], a[1], a[2]) * kMm;
}

SafetyLimits read(const config::TomlDocument& doc) {
  SafetyLimits s;
  s.file = doc.file();
  TomlTable root = TomlTable::root(doc);

  read_reactions(root.table("reactions"), s);

  TomlTable hb = root.table("heartbeat");
  s.haptic_max_age = positive(hb, "haptic_max_age_ms", 1e-3);
  s.arm_max_age = positive(hb, "arm_max_age_ms", 1e-3);
  s.can_node_max_age = positive(hb, "can_node_max_age_ms", 1e-3);
  hb.finish();

  TomlTable j = root.table("joints");
  s.joint_divergence = positive(j, "divergence_deg", kin::deg_to_rad(1.0));
  s.joint_limit_margin = j.number("limit_margin_deg");
  j.require_range("limit_margin_deg", s.joint_limit_margin, 0.0, 30.0);
  s.joint_limit_margin = kin::deg_to_rad(s.joint_limit_margin);
  const auto speed = j.numbers<kin::kJoints>("speed_max_deg_s");
  for (int i = 0; i < kin::kJoints; ++i) {
    if (!(speed[i] > 0)) {
      j.fail("speed_max_deg_s",
             "joint " + std::to_string(i + 1) + ": expected a positive speed, found " + format_number(speed[i]));
    }
    s.joint_speed_max[i] = kin::deg_to_rad(speed[i]);
  }
  j.finish();

  TomlTable rcm = root.table("rcm");
  s.rcm_max_deviation = positive(rcm, "max_deviation_mm", kMm);
  rcm.finish();

  TomlTable ws = root.table("workspace");
  s.workspace_min = vec_mm(ws, "min_mm");
  s.workspace_max = vec_mm(ws, "max_mm");
  for (int i = 0; i < 3; ++i) {
    if (!(s.workspace_min[i] < s.workspace_max[i])) {
      ws.fail("max_mm", "element " + std::to_string(i + 1) + ": expected max > min (" + format_number(s.workspace_min[i] / kMm) +
                            "), found " + format_number(s.workspace_max[i] / kMm));
    }
  }
  ws.finish();

  TomlTable fq = root.table("forbidden_query");
  s.region_query.max_iterations = static_cast<int>(fq.integer("max_iterations", 4, 1000));
  s.region_query.tip_radius = fq.number("tip_radius_mm");
  fq.require_range("tip_radius_mm", s.region_query.tip_radius, 0.0, 20.0);
  s.region_query.tip_radius *= kMm;
  fq.finish();

  std::vector<TomlTable> regions = root.tables_or_empty("forbidden");
  if (regions.size() > static_cast<std::size_t>(kMaxRegions)) {
    root.fail("forbidden",
              "expected at most " + std::to_string(kMaxRegions) + " forbidden regions, found " + std::to_string(regions.size()));
  }
  for (TomlTable& r : regions) {
    s.regions[s.region_count++] = read_region(r);
    r.finish();
  }

  TomlTable force = root.table("force");
  s.guidance_force_max = positive(force, "guidance_max_n", 1.0);
  force.finish();

  TomlTable tick = root.table("tick");
  s.tick_budget = positive(tick, "budget_us", 1e-6);
  tick.finish();

  root.finish();
  return s;
}

}  // namespace

SafetyLimits load_safety_limits(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }

SafetyLimits parse_safety_limits(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::safety
