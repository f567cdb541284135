#include "src/bend/bend_config.hpp"

#include <set>

#include "src/config/toml_table.hpp"

namespace pcnl::bend {

namespace {

using config::TomlTable;
constexpr double kMm = 1e-3;

/// A number in its physical range [lo, hi] `unit` (docs/config-ranges.md), scaled to SI.
double in(TomlTable& t, std::string_view key, double lo, double hi, const char* unit, double scale) {
  return t.number_in(key, {lo, hi, unit}) * scale;
}

ToolParams read_tool(TomlTable& t) {
  ToolParams p;
  p.name = t.string("name");
  p.length = in(t, "length_mm", 10, 1000, "mm", kMm);
  p.outer_diameter = in(t, "outer_diameter_mm", 0.1, 20, "mm", kMm);
  p.inner_diameter = in(t, "inner_diameter_mm", 0.0, 19.9, "mm", kMm);
  if (p.inner_diameter >= p.outer_diameter) {
    t.fail("inner_diameter_mm", "expected less than outer_diameter_mm (" + config::format_number(p.outer_diameter / kMm) + ")");
  }
  p.youngs_modulus = in(t, "youngs_modulus_gpa", 1, 1000, "GPa", 1e9);
  p.yield_stress = in(t, "yield_stress_mpa", 10, 10000, "MPa", 1e6);
  p.bevel_force = in(t, "bevel_force_n", 0, 5, "N", 1.0);
  return p;
}

BendConfig read(const config::TomlDocument& doc) {
  BendConfig c;
  c.file = doc.file();
  TomlTable root = TomlTable::root(doc);
  {
    TomlTable m = root.table("model");
    c.elements = static_cast<int>(m.integer_in("elements", {1, kMaxElements, "elements"}));
    m.finish();
  }
  std::set<std::string> keys;
  for (TomlTable& t : root.tables_or_empty("tool")) {
    NamedTool nt;
    nt.key = t.string("key");
    if (!keys.insert(nt.key).second) t.fail("key", "expected a unique tool key, found \"" + nt.key + "\" twice");
    nt.tool = read_tool(t);
    t.finish();
    c.tools.push_back(nt);
  }
  if (c.tools.empty()) root.fail("tool", "expected at least one [[tool]]");
  {
    TomlTable t = root.table("tissue");
    const std::string entry = t.string("entry");
    if (entry != "spring" && entry != "pivot") t.fail("entry", "expected \"spring\" or \"pivot\", found \"" + entry + "\"");
    c.tissue.pivot = entry == "pivot";
    c.tissue.entry_stiffness = in(t, "entry_stiffness_n_per_mm", 0, 1000, "N/mm", 1e3);
    std::vector<TomlTable> layers = t.tables_or_empty("layer");
    if (layers.empty() || layers.size() > static_cast<std::size_t>(kMaxLayers)) {
      t.fail("layer",
             "expected 1 to " + std::to_string(kMaxLayers) + " [[tissue.layer]], found " + std::to_string(layers.size()));
    }
    for (TomlTable& l : layers) {
      Layer& y = c.tissue.layers[static_cast<std::size_t>(c.tissue.layer_count++)];
      y.name = l.string("name");
      y.thickness = in(l, "thickness_mm", 0.1, 1000, "mm", kMm);
      y.stiffness = in(l, "stiffness_n_per_m2", 0, 1e7, "N/m^2", 1.0);
      l.finish();
    }
    t.finish();
  }
  {
    TomlTable t = root.table("compensation");
    CompParams& p = c.compensation;
    p.max_pivot_angle = in(t, "max_pivot_angle_deg", 1, 60, "deg", kin::deg_to_rad(1.0));
    p.max_depth = in(t, "max_depth_mm", 5, 1000, "mm", kMm);
    p.max_offset = in(t, "max_offset_mm", 0, 20, "mm", kMm);
    p.tolerance = in(t, "tolerance_mm", 1e-4, 10, "mm", kMm);
    p.degraded_tolerance = in(t, "degraded_tolerance_mm", 1e-4, 50, "mm", kMm);
    if (p.degraded_tolerance < p.tolerance) t.fail("degraded_tolerance_mm", "expected at least tolerance_mm");
    p.max_iterations = static_cast<int>(t.integer_in("max_iterations", {1, 1000, "iterations"}));
    p.offset_weight = in(t, "offset_weight", 0, 100, "mm/mm", 1.0);
    p.smoothness_weight = in(t, "smoothness_weight", 0, 100, "mm/mm", 1.0);
    p.max_entry_energy = in(t, "max_entry_energy_mj", 0, 1000, "mJ", 1e-3);
    t.finish();
  }
  root.finish();
  return c;
}

}  // namespace

const ToolParams* BendConfig::find_tool(const std::string& key) const {
  for (const NamedTool& t : tools) {
    if (t.key == key) return &t.tool;
  }
  return nullptr;
}

std::string BendConfig::tool_keys() const {
  std::string s;
  for (const NamedTool& t : tools) s += (s.empty() ? "" : ", ") + t.key;
  return s;
}

BendConfig load_bend_config(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }
BendConfig parse_bend_config(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::bend
