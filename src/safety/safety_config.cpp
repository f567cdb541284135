#include "src/safety/safety_config.hpp"

#include "src/config/toml_table.hpp"
#include "src/safety/region_config.hpp"

namespace pcnl::safety {

namespace {

using config::format_number;
using config::TomlTable;
constexpr double kMm = 1e-3;

using config::Range;

// The physical ranges (docs/config-ranges.md). Upper bounds keep every interlock meaningful: a
// heartbeat age beyond 100 ms, a divergence beyond 10°, a deviation beyond 10 mm or a budget
// beyond the 1 ms period would switch the check off in all but name.
constexpr Range kHapticAge{1, 100, "ms"};    // the Falcon reports at 1 kHz
constexpr Range kArmAge{1, 100, "ms"};       // Meca500 monitoring at 1 kHz, 60 Hz by default (16.7 ms)
constexpr Range kCanNodeAge{10, 100, "ms"};  // at least one 10 ms TPDO1 period
constexpr Range kDivergence{0.1, 10, "deg"};
constexpr Range kLimitMargin{0, 30, "deg"};
// The Meca500 R3's maximum joint speeds (specs/meca500-protocol.md §8.3) bound each joint's.
constexpr std::array<Range, kin::kJoints> kSpeed{
    {{1, 150, "deg/s"}, {1, 150, "deg/s"}, {1, 180, "deg/s"}, {1, 300, "deg/s"}, {1, 300, "deg/s"}, {1, 500, "deg/s"}}};
constexpr Range kRcmDeviation{0.1, 10, "mm"};
constexpr Range kIterations{4, 1000, "iterations"};
constexpr Range kTipRadius{0, 20, "mm"};
constexpr Range kGuidanceForce{0.1, 9, "N"};  // the Falcon peaks near 9 N
constexpr Range kTickBudget{50, 1000, "us"};  // at most the 1 ms period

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

kin::Vec3 reach_mm(TomlTable& t, std::string_view key) {
  const auto a = t.numbers_in<3>(key, kReachMm);
  return kin::Vec3(a[0], a[1], a[2]) * kMm;
}

SafetyLimits read(const config::TomlDocument& doc) {
  SafetyLimits s;
  s.file = doc.file();
  TomlTable root = TomlTable::root(doc);

  read_reactions(root.table("reactions"), s);

  TomlTable hb = root.table("heartbeat");
  s.haptic_max_age = hb.number_in("haptic_max_age_ms", kHapticAge) * 1e-3;
  s.arm_max_age = hb.number_in("arm_max_age_ms", kArmAge) * 1e-3;
  s.can_node_max_age = hb.number_in("can_node_max_age_ms", kCanNodeAge) * 1e-3;
  hb.finish();

  TomlTable j = root.table("joints");
  s.joint_divergence = kin::deg_to_rad(j.number_in("divergence_deg", kDivergence));
  s.joint_limit_margin = kin::deg_to_rad(j.number_in("limit_margin_deg", kLimitMargin));
  const auto speed = j.numbers_in<kin::kJoints>("speed_max_deg_s", kSpeed);
  for (int i = 0; i < kin::kJoints; ++i) s.joint_speed_max[i] = kin::deg_to_rad(speed[i]);
  j.finish();

  TomlTable rcm = root.table("rcm");
  s.rcm_max_deviation = rcm.number_in("max_deviation_mm", kRcmDeviation) * kMm;
  rcm.finish();

  TomlTable ws = root.table("workspace");
  s.workspace_min = reach_mm(ws, "min_mm");
  s.workspace_max = reach_mm(ws, "max_mm");
  for (int i = 0; i < 3; ++i) {
    if (!(s.workspace_min[i] < s.workspace_max[i])) {
      ws.fail("max_mm", "element " + std::to_string(i + 1) + ": expected max > min (" + format_number(s.workspace_min[i] / kMm) +
                            "), found " + format_number(s.workspace_max[i] / kMm));
    }
  }
  ws.finish();

  TomlTable fq = root.table("forbidden_query");
  s.region_query.max_iterations = static_cast<int>(fq.integer_in("max_iterations", kIterations));
  s.region_query.tip_radius = fq.number_in("tip_radius_mm", kTipRadius) * kMm;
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
  s.guidance_force_max = force.number_in("guidance_max_n", kGuidanceForce);
  force.finish();

  TomlTable tick = root.table("tick");
  s.tick_budget = tick.number_in("budget_us", kTickBudget) * 1e-6;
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
