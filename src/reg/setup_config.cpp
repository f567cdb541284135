#include "src/reg/setup_config.hpp"

#include "src/config/toml_table.hpp"
#include "src/kinematics/types.hpp"

namespace pcnl::reg {

namespace {

using config::TomlTable;

SetupConfig read(const config::TomlDocument& doc) {
  TomlTable root = TomlTable::root(doc);
  SetupConfig c;
  if (!root.has("setup")) return c;
  TomlTable t = root.table("setup");
  c.teleop_scale = t.number_in("teleop_scale", {0.05, 1, ""});
  c.max_tip_speed = t.number_in("max_tip_speed_mm_s", {1, 20, "mm/s"}) * 1e-3;
  c.max_pivot_rate = kin::deg_to_rad(t.number_in("max_pivot_rate_deg_s", {1, 20, "deg/s"}));
  c.pivot_button = static_cast<int>(t.integer_in("pivot_button", {0, 7, ""}));
  if (!t.has("allow_base_frame_scenario")) t.fail("allow_base_frame_scenario", "expected true or false, found nothing (the key is required)");
  c.allow_base_frame_scenario = t.boolean_or("allow_base_frame_scenario", false);
  t.finish();
  return c;
}

}  // namespace

SetupConfig load_setup_config(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }
SetupConfig parse_setup_config(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::reg
