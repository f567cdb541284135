#include "src/field/field_config.hpp"

namespace pcnl::field {

namespace {

using config::Range;
using config::TomlTable;
constexpr double kMm = 1e-3;

// The ranges of config/field.toml (docs/config-ranges.md; the comment beside each key says the
// same). Those pcnl-field can override on its command line are in the header.
constexpr Range kWorkspaceMm{-2000, 2000, "mm"};  // a base-frame coordinate: twice the arm's reach
constexpr Range kDirection{-1, 1, ""};            // a direction's component (normalised at load)

kin::Vec3 vec_in(TomlTable& t, std::string_view key, const Range& r, double scale) {
  const auto a = t.numbers_in<3>(key, r);
  return kin::Vec3(a[0], a[1], a[2]) * scale;
}

// [demonstrations] (what pcnl-field build accepts) and [load] (what pcnld checks of a field).
void read_checks(TomlTable& root, FieldConfig& c) {
  TomlTable d = root.table("demonstrations");
  c.demo.box_min = vec_in(d, "workspace_min_mm", kWorkspaceMm, kMm);
  c.demo.box_max = vec_in(d, "workspace_max_mm", kWorkspaceMm, kMm);
  for (int a = 0; a < 3; ++a) {
    const double lo = c.demo.box_min[a] / kMm, hi = c.demo.box_max[a] / kMm;
    if (!(hi >= lo + 1.0)) {  // a box at least 1 mm deep on each axis
      d.fail("workspace_max_mm", "element " + std::to_string(a + 1) + ": expected at least workspace_min_mm + 1 mm (" +
                                     config::format_number(lo + 1.0) + "), found " + config::format_number(hi));
    }
  }
  c.demo.max_step = d.number_in("max_step_mm", {0.01, 100, "mm"}) * kMm;
  c.demo.max_points = static_cast<std::size_t>(d.integer_in("max_points", {1000, 1e7, "points"}));
  c.demo.spacing = c.params.resample_spacing;
  d.finish();

  TomlTable l = root.table("load");
  c.route_margin = l.number_in("route_margin_mm", {0, 100, "mm"}) * kMm;
  c.force_factor = l.number_in("force_factor", {1, 100, ""});
  l.finish();
}

void read_stiffness(TomlTable s, Stiffness& st) {
  const std::string kind = s.string("kind");
  if (kind == "constant") st.kind = Stiffness::Kind::constant;
  else if (kind == "tissue_sphere") st.kind = Stiffness::Kind::tissue_sphere;
  else if (kind == "tissue_plane") st.kind = Stiffness::Kind::tissue_plane;
  else s.fail("kind", "expected \"constant\", \"tissue_sphere\" or \"tissue_plane\", found \"" + kind + "\"");
  st.outside = s.number_in("outside_n_m", {0, 5000, "N/m"});
  st.inside = s.number_in("inside_n_m", {0, 5000, "N/m"});
  st.transition = s.number_in("transition_mm", {0.1, 100, "mm"}) * kMm;
  st.center = vec_in(s, "center_mm", kWorkspaceMm, kMm);
  st.radius = s.number_in("radius_mm", {1, 1000, "mm"}) * kMm;
  st.normal = vec_in(s, "normal", kDirection, 1.0);
  if (st.normal.norm() < 1e-9) s.fail("normal", "expected a non-zero direction, found [0, 0, 0]");
  st.normal.normalize();
  s.finish();
}

FieldConfig read(const config::TomlDocument& doc) {
  FieldConfig c;
  c.file = doc.file();
  TomlTable root = TomlTable::root(doc);

  TomlTable f = root.table("field");
  FieldParams& p = c.params;
  p.resample_spacing = f.number_in("resample_spacing_mm", kResampleSpacingMm) * kMm;
  p.sigma_factor = f.number_in("sigma_factor", kSigmaFactor);
  p.push = f.number_in("push_n", kPushN);
  p.damping = f.number_in("damping_n_s_m", {0, 200, "N s/m"});
  p.cutoff_weight = f.number_in("cutoff_weight", {0, 1e-3, ""});
  f.finish();

  read_stiffness(root.table("stiffness"), p.stiffness);

  TomlTable g = root.table("grid");
  c.margin = g.number_in("margin_mm", {0, 500, "mm"}) * kMm;
  c.resolution = static_cast<int>(g.integer_in("resolution", kResolution));
  g.finish();

  TomlTable r = root.table("render");
  c.max_force = r.number_in("max_force_n", {0, 9, "N"});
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
