#include "src/field/field_config.hpp"

#include "src/config/toml_table.hpp"

namespace pcnl::field {

namespace {

using config::TomlTable;
constexpr double kMm = 1e-3;

kin::Vec3 vec(TomlTable& t, std::string_view key, double scale) {
  const auto a = t.numbers<3>(key);
  return kin::Vec3(a[0], a[1], a[2]) * scale;
}

// [demonstrations] (what pcnl-field build accepts) and [load] (what pcnld checks of a field).
void read_checks(TomlTable& root, FieldConfig& c) {
  TomlTable d = root.table("demonstrations");
  c.demo.box_min = vec(d, "workspace_min_mm", kMm);
  c.demo.box_max = vec(d, "workspace_max_mm", kMm);
  for (int a = 0; a < 3; ++a) {
    d.require_range("workspace_min_mm", c.demo.box_min[a] / kMm, -2000.0, 2000.0);
    d.require_range("workspace_max_mm", c.demo.box_max[a] / kMm, c.demo.box_min[a] / kMm + 1.0, 2000.0);
  }
  c.demo.max_step = d.number("max_step_mm");
  d.require_range("max_step_mm", c.demo.max_step, 0.01, 100.0);
  c.demo.max_step *= kMm;
  c.demo.max_points = static_cast<std::size_t>(d.integer("max_points", 1000, 10'000'000));
  c.demo.spacing = c.params.resample_spacing;
  d.finish();

  TomlTable l = root.table("load");
  c.route_margin = l.number("route_margin_mm");
  l.require_range("route_margin_mm", c.route_margin, 0.0, 100.0);
  c.route_margin *= kMm;
  c.force_factor = l.number("force_factor");
  l.require_range("force_factor", c.force_factor, 1.0, 100.0);
  l.finish();
}

FieldConfig read(const config::TomlDocument& doc) {
  FieldConfig c;
  c.file = doc.file();
  TomlTable root = TomlTable::root(doc);

  TomlTable f = root.table("field");
  FieldParams& p = c.params;
  p.resample_spacing = f.number("resample_spacing_mm");
  f.require_range("resample_spacing_mm", p.resample_spacing, 0.05, 20.0);
  p.resample_spacing *= kMm;
  p.sigma_factor = f.number("sigma_factor");
  f.require_range("sigma_factor", p.sigma_factor, 0.25, 5.0);
  p.push = f.number("push_n");
  f.require_range("push_n", p.push, 0.0, 10.0);
  p.damping = f.number("damping_n_s_m");
  f.require_range("damping_n_s_m", p.damping, 0.0, 200.0);
  p.cutoff_weight = f.number("cutoff_weight");
  f.require_range("cutoff_weight", p.cutoff_weight, 0.0, 1e-3);
  f.finish();

  TomlTable s = root.table("stiffness");
  Stiffness& st = p.stiffness;
  const std::string kind = s.string("kind");
  if (kind == "constant") st.kind = Stiffness::Kind::constant;
  else if (kind == "tissue_sphere") st.kind = Stiffness::Kind::tissue_sphere;
  else if (kind == "tissue_plane") st.kind = Stiffness::Kind::tissue_plane;
  else s.fail("kind", "expected \"constant\", \"tissue_sphere\" or \"tissue_plane\", found \"" + kind + "\"");
  st.outside = s.number("outside_n_m");
  s.require_range("outside_n_m", st.outside, 0.0, 5000.0);
  st.inside = s.number("inside_n_m");
  s.require_range("inside_n_m", st.inside, 0.0, 5000.0);
  st.transition = s.number("transition_mm");
  s.require_positive("transition_mm", st.transition);
  st.transition *= kMm;
  st.center = vec(s, "center_mm", kMm);
  st.radius = s.number("radius_mm");
  s.require_positive("radius_mm", st.radius);
  st.radius *= kMm;
  st.normal = vec(s, "normal", 1.0);
  if (st.normal.norm() < 1e-9) s.fail("normal", "expected a non-zero vector");
  st.normal.normalize();
  s.finish();

  TomlTable g = root.table("grid");
  c.margin = g.number("margin_mm");
  g.require_range("margin_mm", c.margin, 0.0, 500.0);
  c.margin *= kMm;
  c.resolution = static_cast<int>(g.integer("resolution", 2, 1024));
  g.finish();

  TomlTable r = root.table("render");
  c.max_force = r.number("max_force_n");
  r.require_range("max_force_n", c.max_force, 0.0, 50.0);
  const std::string outside = r.string("outside");
  if (outside == "zero_force") c.outside = OutsidePolicy::zero_force;
  else if (outside == "clamp_to_border") c.outside = OutsidePolicy::clamp_to_border;
  else r.fail("outside", "expected \"zero_force\" or \"clamp_to_border\", found \"" + outside + "\"");
  r.finish();

  read_checks(root, c);
  root.finish();
  return c;
}

}  // namespace

FieldConfig load_field_config(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }
FieldConfig parse_field_config(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::field
