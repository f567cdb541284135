#include "src/plan/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "src/config/toml_table.hpp"
#include "src/safety/region_config.hpp"

namespace pcnl::plan {

namespace {

using config::format_number;
using config::TomlTable;
constexpr double kMm = 1e-3;

const char* kClassNames[kTissueClasses] = {"bone", "organ", "vessel", "tissue_surface"};

Vec3 vec_mm(TomlTable& t, std::string_view key) {
  const auto a = t.numbers<3>(key);
  return Vec3(a[0], a[1], a[2]) * kMm;
}

std::string vec_text(const Vec3& v, double scale) {
  return "[" + format_number(v.x() / scale) + ", " + format_number(v.y() / scale) + ", " + format_number(v.z() / scale) + "]";
}

/// Fails `key` unless every coordinate of p [m] is inside the body box (kBodyBox).
void require_in_body(const TomlTable& t, std::string_view key, const Vec3& p, const std::string& what = "") {
  if (!(p.cwiseAbs().maxCoeff() <= kBodyBox)) {
    t.fail(key, what + "expected each coordinate in [-" + format_number(kBodyBox / kMm) + ", " + format_number(kBodyBox / kMm) +
                    "] mm (the body box around the robot base), found " + vec_text(p, kMm) + " mm");
  }
}

/// Fails `key` unless the size v [m] is in (0, kMaxStructureSize].
void require_size(const TomlTable& t, std::string_view key, double v, const std::string& what = "") {
  if (!(v > 0 && v <= kMaxStructureSize)) {
    t.fail(key,
           what + "expected a value in (0, " + format_number(kMaxStructureSize / kMm) + "] mm, found " + format_number(v / kMm));
  }
}

Vec3 vec_in_body(TomlTable& t, std::string_view key) {
  const Vec3 p = vec_mm(t, key);
  require_in_body(t, key, p);
  return p;
}

Vec3 unit(TomlTable& t, std::string_view key) {
  const auto a = t.numbers<3>(key);
  const Vec3 v(a[0], a[1], a[2]);
  if (v.norm() < 1e-9) t.fail(key, "expected a non-zero direction, found [0, 0, 0]");
  if (!(v.norm() <= 1e6)) t.fail(key, "expected a direction of length in [1e-9, 1e6], found " + vec_text(v, 1.0));
  return v.normalized();
}

/// A structure's sizes and positions, within physical ranges (the shape reader checks only that
/// sizes are positive): a 1e308 radius or a metre-for-millimetre slip is refused at its key.
void check_region_ranges(TomlTable& t, const safety::ConvexRegion& r) {
  using safety::Shape;
  switch (r.shape) {
    case Shape::sphere: require_size(t, "radius_mm", r.radius); break;
    case Shape::box:
    case Shape::ellipsoid: {
      const char* key = r.shape == Shape::box ? "half_extents_mm" : "semi_axes_mm";
      for (int i = 0; i < 3; ++i) require_size(t, key, r.half_extents[i], "element " + std::to_string(i + 1) + ": ");
      break;
    }
    case Shape::capsule:
    case Shape::cylinder:
      require_in_body(t, "from_mm", r.p0);
      require_in_body(t, "to_mm", r.p1);
      require_size(t, "radius_mm", r.radius);
      break;
    case Shape::hull:
      for (int i = 0; i < r.hull_count; ++i) {
        require_in_body(t, "points_mm", Vec3(r.hull[i][0], r.hull[i][1], r.hull[i][2]), "point " + std::to_string(i + 1) + ": ");
      }
      break;
  }
  if (r.shape != Shape::capsule && r.shape != Shape::cylinder && r.shape != Shape::hull)
    require_in_body(t, "center_mm", r.center);
  if (t.has("rpy_deg")) {
    const auto rpy = t.numbers<3>("rpy_deg");
    for (int i = 0; i < 3; ++i) {
      if (!(std::abs(rpy[i]) <= 360)) {
        t.fail("rpy_deg",
               "element " + std::to_string(i + 1) + ": expected a value in [-360, 360] deg, found " + format_number(rpy[i]));
      }
    }
  }
}

double mm_in(TomlTable& t, std::string_view key, double lo, double hi) {
  const double v = t.number(key);
  t.require_range(key, v, lo, hi);
  return v * kMm;
}

double mm_or(TomlTable& t, std::string_view key, double fallback, double lo, double hi) {
  if (!t.has(key)) return fallback * kMm;
  return mm_in(t, key, lo, hi);
}

std::string mm(double metres) { return format_number(std::round(metres / kMm * 100) / 100) + " mm"; }

void read_skin(TomlTable t, Scenario& s) {
  SkinPatch& k = s.skin;
  k.center = vec_in_body(t, "center_mm");
  k.normal = unit(t, "normal");
  const Vec3 u = unit(t, "u_axis");
  const Vec3 in_plane = u - u.dot(k.normal) * k.normal;
  if (in_plane.norm() < 0.5) t.fail("u_axis", "expected a direction in the skin plane (at least 30° from the normal)");
  k.u_axis = in_plane.normalized();
  k.v_axis = k.normal.cross(k.u_axis);
  const auto half = t.numbers<2>("half_size_mm");
  for (int i = 0; i < 2; ++i) {
    if (!(half[i] > 0 && half[i] <= 200)) {
      t.fail("half_size_mm", "element " + std::to_string(i + 1) + ": expected 0 to 200 mm, found " + format_number(half[i]));
    }
  }
  k.half_u = half[0] * kMm, k.half_v = half[1] * kMm;
  k.stiffness = t.number("stiffness_n_per_mm");
  t.require_range("stiffness_n_per_mm", k.stiffness, 1e-6, 100.0);
  k.stiffness *= 1e3;
  k.max_stretch = mm_in(t, "max_stretch_mm", 0.1, 50.0);
  const double a = t.number_or("max_entry_angle_deg", 60.0);
  t.require_range("max_entry_angle_deg", a, 1.0, 89.0);
  k.max_entry_angle = kin::deg_to_rad(a);
  t.finish();
}

void read_tool(TomlTable t, Scenario& s) {
  s.tool.name = t.string("name");
  s.tool.radius = mm_in(t, "radius_mm", 0.05, 10.0);
  const double bend = mm_in(t, "min_bend_radius_mm", 10.0, 1e7);
  s.tool.max_curvature = 1.0 / bend;
  t.finish();
}

void read_margins(TomlTable t, Scenario& s) {
  for (int c = 0; c < kTissueClasses; ++c) s.margins[c] = mm_in(t, kClassNames[c], 0.0, 50.0);
  t.finish();
}

void read_planner(TomlTable t, Scenario& s) {
  PlannerSettings& p = s.planner;
  p.control_points = static_cast<int>(t.integer_or("control_points", p.control_points, 3, 5));
  p.corridor_radius = mm_or(t, "corridor_radius_mm", p.corridor_radius / kMm, 1.0, 200.0);
  p.samples = static_cast<int>(t.integer_or("samples", p.samples, 20, 400));
  if (p.samples % 4 != 0)
    t.fail("samples", "expected a multiple of 4 (Gauss–Legendre groups of 4), found " + std::to_string(p.samples));
  p.influence = mm_or(t, "influence_mm", p.influence / kMm, 1.0, 100.0);
  p.population = static_cast<int>(t.integer_or("population", p.population, 8, 10000));
  if (p.population % 2 != 0) t.fail("population", "expected an even number, found " + std::to_string(p.population));
  p.generations = static_cast<int>(t.integer_or("generations", p.generations, 0, 100000));
  p.seed = static_cast<std::uint64_t>(t.integer_or("seed", 1, 0, INT64_MAX));
  t.finish();
}

TissueClass read_class(TomlTable& t) {
  const std::string c = t.string("class");
  for (int k = 0; k < kTissueClasses; ++k) {
    if (c == kClassNames[k]) return static_cast<TissueClass>(k);
  }
  t.fail("class", "expected \"bone\", \"organ\", \"vessel\" or \"tissue_surface\", found \"" + c + "\"");
}

void unique(TomlTable& t, std::set<std::string>& seen, const std::string& name, const char* what) {
  if (!seen.insert(name).second) t.fail("name", std::string("expected a unique ") + what + " name, found \"" + name + "\" twice");
}

void read_structures(TomlTable& root, Scenario& s) {
  std::set<std::string> names;
  std::vector<TomlTable> structures = root.tables_or_empty("structure");
  for (TomlTable& t : structures) {
    Structure st;
    st.region = safety::read_region(t);
    check_region_ranges(t, st.region);
    st.name = st.region.name.data();
    unique(t, names, st.name, "structure");
    st.tissue = read_class(t);
    st.obstacle = t.boolean_or("obstacle", true);
    st.margin = s.margins[static_cast<int>(st.tissue)];
    if (t.has("margin_mm")) st.margin = mm_in(t, "margin_mm", 0.0, 50.0);
    t.finish();
    s.structures.push_back(st);
  }
}

/// Fails `key` of t unless p is clear of every obstacle by its margin (the tool's radius
/// included).
void check_clear(const Scenario& s, TomlTable& t, const char* key, const Vec3& p) {
  for (const Structure& st : s.structures) {
    if (!st.obstacle) continue;
    const double d = safety::distance(st.region, p) - s.tool.radius;
    if (d < st.margin) {
      t.fail(key, "expected a point clear of every obstacle by its margin, found it " +
                      (d <= -s.tool.radius ? std::string("inside") : mm(std::max(d, 0.0)) + " from") + " \"" + st.name + "\" (" +
                      name(st.tissue) + ", margin " + mm(st.margin) + ")");
    }
  }
}

void read_entries(TomlTable& root, Scenario& s) {
  const SkinPatch& k = s.skin;
  std::set<std::string> entry_names;
  std::vector<TomlTable> entries = root.tables_or_empty("entry");
  if (entries.empty()) root.fail("entry", "expected at least one [[entry]]");
  for (TomlTable& t : entries) {
    Entry e;
    e.name = t.string("name");
    unique(t, entry_names, e.name, "entry");
    e.position = vec_in_body(t, "position_mm");
    const Vec3 r = e.position - k.center;
    const double off = r.dot(k.normal);
    if (std::abs(off) > 1e-3)
      t.fail("position_mm", "expected a point on the skin plane (within 1 mm), found it " + mm(off) + " off");
    if (std::abs(r.dot(k.u_axis)) > k.half_u + 1e-9 || std::abs(r.dot(k.v_axis)) > k.half_v + 1e-9) {
      t.fail("position_mm", "expected a point inside the skin patch (half_size_mm), found it at u = " + mm(r.dot(k.u_axis)) +
                                ", v = " + mm(r.dot(k.v_axis)));
    }
    e.position -= off * k.normal;  // exactly on the plane
    check_clear(s, t, "position_mm", e.position);
    t.finish();
    s.entries.push_back(e);
  }
}

void read_targets(TomlTable& root, Scenario& s) {
  const SkinPatch& k = s.skin;
  std::set<std::string> target_names;
  std::vector<TomlTable> targets = root.tables_or_empty("target");
  if (targets.empty()) root.fail("target", "expected at least one [[target]]");
  for (TomlTable& t : targets) {
    Target g;
    g.name = t.string("name");
    unique(t, target_names, g.name, "target");
    g.kind = t.string("kind");
    if (g.kind != "stone" && g.kind != "calyx") t.fail("kind", "expected \"stone\" or \"calyx\", found \"" + g.kind + "\"");
    g.position = vec_in_body(t, "position_mm");
    const double depth = -(g.position - k.center).dot(k.normal);
    if (depth < 5e-3) t.fail("position_mm", "expected a point at least 5 mm under the skin, found it " + mm(depth) + " under");
    check_clear(s, t, "position_mm", g.position);
    if (t.has("approach_axis")) {
      g.has_approach = true;
      g.approach_axis = unit(t, "approach_axis");
      const double a = t.number("max_approach_deg");
      t.require_range("max_approach_deg", a, 1.0, 90.0);
      g.max_approach_angle = kin::deg_to_rad(a);
    }
    t.finish();
    s.targets.push_back(g);
  }
}

Scenario read(const config::TomlDocument& doc) {
  Scenario s;
  s.file = doc.file();
  TomlTable root = TomlTable::root(doc);
  {
    TomlTable sc = root.table("scenario");
    s.name = sc.string("name");
    s.description = sc.string_or("description", "");
    sc.finish();
  }
  read_tool(root.table("tool"), s);
  read_skin(root.table("skin"), s);
  read_margins(root.table("margins_mm"), s);
  if (root.has("planner")) read_planner(root.table("planner"), s);
  if (s.planner.influence < *std::max_element(s.margins.begin(), s.margins.end()) + 1e-3) {
    TomlTable p = root.table("planner");
    p.fail("influence_mm", "expected at least the largest margin + 1 mm (" +
                               mm(*std::max_element(s.margins.begin(), s.margins.end()) + 1e-3) + ")");
  }
  read_structures(root, s);
  read_entries(root, s);
  read_targets(root, s);
  root.finish();
  s.hash = scenario_hash(s);
  return s;
}

}  // namespace

const char* name(TissueClass c) { return kClassNames[static_cast<int>(c)]; }

int Scenario::entry_index(const std::string& n) const {
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

int Scenario::target_index(const std::string& n) const {
  for (std::size_t i = 0; i < targets.size(); ++i) {
    if (targets[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

Scenario load_scenario(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }

Scenario parse_scenario(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

std::uint64_t scenario_hash(const Scenario& s) {
  std::string c;
  char buf[64];
  auto num = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.17g,", v);
    c += buf;
  };
  auto vec = [&](const Vec3& v) { num(v.x()), num(v.y()), num(v.z()); };
  c += "tool:" + s.tool.name + ";", num(s.tool.radius), num(s.tool.max_curvature);
  c += "skin:", vec(s.skin.center), vec(s.skin.normal), vec(s.skin.u_axis), num(s.skin.half_u), num(s.skin.half_v);
  num(s.skin.stiffness), num(s.skin.max_stretch), num(s.skin.max_entry_angle);
  for (const Entry& e : s.entries) c += "entry:" + e.name + ";", vec(e.position);
  for (const Target& t : s.targets) {
    c += "target:" + t.name + ";" + t.kind + ";", vec(t.position), vec(t.approach_axis), num(t.max_approach_angle);
  }
  for (const Structure& st : s.structures) {
    const safety::ConvexRegion& r = st.region;
    c += "structure:" + st.name + ";" + name(st.tissue) + (st.obstacle ? ";o;" : ";-;");
    c += std::to_string(static_cast<int>(r.shape)) + ";";
    num(st.margin), vec(r.center), vec(r.half_extents), vec(r.p0), vec(r.p1), num(r.radius);
    for (int i = 0; i < 9; ++i) num(r.rotation(i / 3, i % 3));
    for (int i = 0; i < r.hull_count; ++i) num(r.hull[i][0]), num(r.hull[i][1]), num(r.hull[i][2]);
  }
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : c) h = (h ^ ch) * 1099511628211ull;
  return h;
}

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace pcnl::plan
