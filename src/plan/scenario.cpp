#include "src/plan/scenario.hpp"

#include "src/plan/scenario_imaging.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "src/config/fnv1a.hpp"
#include "src/config/toml_table.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/transform.hpp"
#include "src/safety/region_config.hpp"

namespace pcnl::plan {

namespace {

using config::format_number;
using config::TomlTable;
constexpr double kMm = 1e-3;

using config::Range;

// The ranges of a scenario's numbers (docs/config-ranges.md; the shipped files' comments say the
// same). Structure shapes are read by the shared region reader, with its ranges.
constexpr Range kBodyMm{-kBodyBox / kMm, kBodyBox / kMm, "mm"};  // a position, each coordinate
constexpr Range kDirection{-1, 1, ""};                           // a direction's component
constexpr Range kMarginMm{0, 50, "mm"};                          // clearance beyond the tool's radius

/// A position [m] with each coordinate inside the body box (kBodyBox).
Vec3 vec_in_body(TomlTable& t, std::string_view key) {
  const auto a = t.numbers_in<3>(key, kBodyMm);
  return Vec3(a[0], a[1], a[2]) * kMm;
}

/// A direction, normalised: each component in [-1, 1], not all zero.
Vec3 unit(TomlTable& t, std::string_view key) {
  const auto a = t.numbers_in<3>(key, kDirection);
  const Vec3 v(a[0], a[1], a[2]);
  if (v.norm() < 1e-9) t.fail(key, "expected a non-zero direction, found [0, 0, 0]");
  return v.normalized();
}

double mm_in(TomlTable& t, std::string_view key, const Range& r) { return t.number_in(key, r) * kMm; }

double mm_or(TomlTable& t, std::string_view key, double fallback_m, const Range& r) {
  return t.number_in_or(key, fallback_m / kMm, r) * kMm;
}

int whole_or(TomlTable& t, std::string_view key, int fallback, const Range& r) {
  return static_cast<int>(t.integer_in_or(key, fallback, r));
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
  const auto half = t.numbers_in<2>("half_size_mm", Range{0.5, 200, "mm"});
  k.half_u = half[0] * kMm, k.half_v = half[1] * kMm;
  k.stiffness = t.number_in("stiffness_n_per_mm", {1e-6, 100, "N/mm"}) * 1e3;
  k.max_stretch = mm_in(t, "max_stretch_mm", {0.1, 50, "mm"});
  k.max_entry_angle = kin::deg_to_rad(t.number_in_or("max_entry_angle_deg", 60.0, {1, 89, "deg"}));
  t.finish();
}

// With [entry_patch] the skin's geometry comes from the body's distance field; [skin] then says
// only how it behaves.
void read_skin_mechanics(TomlTable t, Scenario& s) {
  SkinPatch& k = s.skin;
  k.stiffness = t.number_in("stiffness_n_per_mm", {1e-6, 100, "N/mm"}) * 1e3;
  k.max_stretch = mm_in(t, "max_stretch_mm", {0.1, 50, "mm"});
  k.max_entry_angle = kin::deg_to_rad(t.number_in_or("max_entry_angle_deg", 60.0, {1, 89, "deg"}));
  for (const char* geometry : {"center_mm", "normal", "u_axis", "half_size_mm"}) {
    if (t.has(geometry)) t.fail(geometry, "expected no skin geometry with [entry_patch] (the patch is fitted on the skin of the images)");
  }
  t.finish();
}

void read_tool(TomlTable t, Scenario& s) {
  s.tool.name = t.string("name");
  s.tool.radius = mm_in(t, "radius_mm", {0.05, 10, "mm"});
  const double bend = mm_in(t, "min_bend_radius_mm", {10, 1e7, "mm"});
  s.tool.max_curvature = 1.0 / bend;
  t.finish();
}

// The four convex classes' margins are required; `bowel` (new with imaging) defaults to the
// organ margin and `collecting_system` to 2 mm; the other classes are never obstacles by
// default and have no key (0 unless a structure gives margin_mm).
void read_margins(TomlTable t, Scenario& s) {
  for (int c = 0; c < kTissueClasses; ++c) {
    const auto k = static_cast<TissueClass>(c);
    if (!anatomy::has_margin_key(k)) continue;
    if (k == TissueClass::bowel) {
      s.margins[c] = mm_or(t, name(k), s.margins[static_cast<int>(TissueClass::organ)], kMarginMm);
    } else if (k == TissueClass::collecting_system) {
      s.margins[c] = mm_or(t, name(k), 2e-3, kMarginMm);
    } else {
      s.margins[c] = mm_in(t, name(k), kMarginMm);
    }
  }
  t.finish();
}

void read_planner(TomlTable t, Scenario& s) {
  PlannerSettings& p = s.planner;
  p.control_points = whole_or(t, "control_points", p.control_points, {3, 5, "points"});
  p.corridor_radius = mm_or(t, "corridor_radius_mm", p.corridor_radius, {1, 200, "mm"});
  p.samples = whole_or(t, "samples", p.samples, {20, 400, "samples"});
  if (p.samples % 4 != 0)
    t.fail("samples", "expected a multiple of 4 (Gauss–Legendre groups of 4), found " + std::to_string(p.samples));
  p.influence = mm_or(t, "influence_mm", p.influence, {1, 100, "mm"});
  p.population = whole_or(t, "population", p.population, {8, 10000, ""});
  if (p.population % 2 != 0) t.fail("population", "expected an even number, found " + std::to_string(p.population));
  p.generations = whole_or(t, "generations", p.generations, {0, 100000, ""});
  p.seed = static_cast<std::uint64_t>(t.integer_in_or("seed", 1, {0, 2147483647, ""}));
  t.finish();
}

TissueClass read_class(TomlTable& t) {
  const std::string c = t.string("class");
  TissueClass k{};
  if (anatomy::parse_class(c, k)) return k;
  std::string all;
  for (int i = 0; i < kTissueClasses; ++i) all += std::string(i ? ", \"" : "\"") + name(static_cast<TissueClass>(i)) + "\"";
  t.fail("class", "expected one of " + all + " (or \"lung_pleura\"), found \"" + c + "\"");
}

void unique(TomlTable& t, std::set<std::string>& seen, const std::string& name, const char* what) {
  if (!seen.insert(name).second) t.fail("name", std::string("expected a unique ") + what + " name, found \"" + name + "\" twice");
}

void read_structures(TomlTable& root, Scenario& s, detail::ImagingRead& im) {
  std::set<std::string> names;
  std::vector<TomlTable> structures = root.tables_or_empty("structure");
  for (TomlTable& t : structures) {
    if (anatomy::is_imaged(t)) {
      if (!im.present) t.fail("name", "expected [imaging] naming the labelmaps for an imaged structure, found none");
      Structure st = detail::next_imaged_structure(im);  // read, checked and finished by the label table
      unique(t, names, st.name, "structure");
      s.structures.push_back(st);
      continue;
    }
    Structure st;
    st.region = safety::read_region(t);
    st.name = st.region.name.data();
    unique(t, names, st.name, "structure");
    st.tissue = read_class(t);
    st.obstacle = t.boolean_or("obstacle", true);
    st.margin = s.margins[static_cast<int>(st.tissue)];
    if (t.has("margin_mm")) st.margin = mm_in(t, "margin_mm", kMarginMm);
    t.finish();
    s.structures.push_back(st);
  }
}

/// Fails `key` of t unless p is clear of every obstacle by its margin (the tool's radius
/// included).
void check_clear(const Scenario& s, TomlTable& t, const char* key, const Vec3& p) {
  for (const Structure& st : s.structures) {
    if (!st.obstacle || st.imaged) continue;  // imaged ones: ψ, once the fields are loaded
    const double d = safety::distance(st.region, p) - s.tool.radius;
    if (d < st.margin) {
      t.fail(key, "expected a point clear of every obstacle by its margin, found it " +
                      (d <= -s.tool.radius ? std::string("inside") : mm(std::max(d, 0.0)) + " from") + " \"" + st.name + "\" (" +
                      name(st.tissue) + ", margin " + mm(st.margin) + ")");
    }
  }
}

void read_entries(TomlTable& root, Scenario& s, detail::ImagingRead& im) {
  const SkinPatch& k = s.skin;
  std::set<std::string> entry_names;
  std::vector<TomlTable> entries = root.tables_or_empty("entry");
  if (entries.empty()) root.fail("entry", "expected at least one [[entry]]");
  for (TomlTable& t : entries) {
    Entry e;
    e.name = t.string("name");
    unique(t, entry_names, e.name, "entry");
    e.position = vec_in_body(t, "position_mm");
    if (im.present) im.entries.push_back({s.entries.size(), t});  // ψ, and with a fitted patch the skin, later
    if (im.patch) {  // the patch is not fitted yet: the entry is put on the skin and checked then
      t.finish();
      s.entries.push_back(e);
      continue;
    }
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

void read_targets(TomlTable& root, Scenario& s, detail::ImagingRead& im) {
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
    const bool derived = t.has("from_structure");
    if (derived && !im.present) t.fail("from_structure", "expected [imaging] for a target taken from a structure's voxels, found none");
    if (derived && t.has("position_mm")) t.fail("position_mm", "expected either position_mm or from_structure, found both");
    std::string point, approach;
    if (derived) {
      point = t.string_or("point", "");
      approach = t.string_or("approach", "");
      if (!approach.empty() && approach != "infundibulum") t.fail("approach", "expected \"infundibulum\", found \"" + approach + "\"");
      if (!approach.empty() && t.has("approach_axis")) t.fail("approach", "expected either approach or approach_axis, found both");
      if (!approach.empty()) g.max_approach_angle = kin::deg_to_rad(t.number_in("max_approach_deg", {1, 90, "deg"}));
    } else {
      g.position = vec_in_body(t, "position_mm");
    }
    if (im.present) {
      im.targets.push_back({s.targets.size(), t, derived ? t.string("from_structure") : std::string(), point, !approach.empty()});
    }
    if (!derived && !im.patch) {  // with a fitted patch the depth is checked once it is there
      const double depth = -(g.position - k.center).dot(k.normal);
      if (depth < 5e-3) t.fail("position_mm", "expected a point at least 5 mm under the skin, found it " + mm(depth) + " under");
    }
    if (!derived) check_clear(s, t, "position_mm", g.position);
    if (t.has("approach_axis")) {
      g.has_approach = true;
      g.approach_axis = unit(t, "approach_axis");
      g.max_approach_angle = kin::deg_to_rad(t.number_in("max_approach_deg", {1, 90, "deg"}));
    }
    t.finish();
    s.targets.push_back(g);
  }
}

void read_frame(TomlTable& root, Scenario& s) {
  if (!root.has("frame")) return;  // today's files: the robot's base frame
  TomlTable t = root.table("frame");
  const std::string f = t.string("name");
  if (f == "base") {
    s.frame = Frame::base;
  } else if (f == "image") {
    s.frame = Frame::image;
    s.convention = reg::read_convention(t);
  } else {
    t.fail("name", "expected \"base\" or \"image\", found \"" + f + "\"");
  }
  t.finish();
}

Fiducial::Role read_role(TomlTable& t) {
  const std::string r = t.string("role");
  if (r == "fit") return Fiducial::Role::fit;
  if (r == "check") return Fiducial::Role::check;
  t.fail("role", "expected \"fit\" or \"check\", found \"" + r + "\"");
}

void read_fiducials(TomlTable& root, Scenario& s) {
  std::set<std::string> names;
  std::vector<TomlTable> tables = root.tables_or_empty("fiducial");
  for (TomlTable& t : tables) {
    Fiducial f;
    f.name = t.string("name");
    if (f.name.empty()) t.fail("name", "expected a fiducial name, found \"\"");
    unique(t, names, f.name, "fiducial");
    f.position = vec_in_body(t, "position_mm");
    f.role = read_role(t);
    f.approach = unit(t, "approach");
    t.finish();
    s.fiducials.push_back(f);
  }
  if (s.fiducials.empty()) return;
  const int fit = s.fit_count(), check = static_cast<int>(s.fiducials.size()) - fit;
  if (fit < 4) {
    root.fail("fiducial", "expected at least 4 fiducials with role \"fit\" (3 fix the transform and leave no redundancy), found " +
                              std::to_string(fit));
  }
  if (fit > reg::kMaxFiducials) {
    root.fail("fiducial", "expected at most " + std::to_string(reg::kMaxFiducials) + " fiducials with role \"fit\", found " +
                              std::to_string(fit));
  }
  if (check < 1) {
    root.fail("fiducial", "expected at least 1 fiducial with role \"check\" (the verification touch, not in the fit), found 0");
  }
}

/// Every position and direction of a RAS scenario in LPS: p_LPS = F·p_RAS, F = diag(−1, −1, 1)
/// (a rotation, so every check made while reading still holds).
void ras_to_lps(Scenario& s) {
  const kin::Mat3 f = reg::lps_from_ras();
  SkinPatch& k = s.skin;
  k.center = f * k.center, k.normal = f * k.normal, k.u_axis = f * k.u_axis, k.v_axis = f * k.v_axis;
  for (Entry& e : s.entries) e.position = f * e.position;
  for (Target& t : s.targets) t.position = f * t.position, t.approach_axis = f * t.approach_axis;
  for (Fiducial& d : s.fiducials) d.position = f * d.position, d.approach = f * d.approach;
  for (Structure& st : s.structures) {
    safety::ConvexRegion& r = st.region;
    r.center = f * r.center, r.rotation = f * r.rotation, r.p0 = f * r.p0, r.p1 = f * r.p1;
    for (int i = 0; i < r.hull_count; ++i) {
      auto& h = r.hull[static_cast<std::size_t>(i)];
      const Vec3 p = f * Vec3(h[0], h[1], h[2]);
      h = {p.x(), p.y(), p.z()};
    }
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
  read_frame(root, s);
  read_tool(root.table("tool"), s);
  const bool patch = root.has("entry_patch");
  if (patch && !root.has("imaging")) root.fail("entry_patch", "expected [imaging] for an entry patch (it is fitted on the skin of the images), found none");
  if (patch) read_skin_mechanics(root.table("skin"), s);
  else read_skin(root.table("skin"), s);
  read_margins(root.table("margins_mm"), s);
  if (root.has("planner")) read_planner(root.table("planner"), s);
  if (s.planner.influence < *std::max_element(s.margins.begin(), s.margins.end()) + 1e-3) {
    TomlTable p = root.table("planner");
    p.fail("influence_mm", "expected at least the largest margin + 1 mm (" +
                               mm(*std::max_element(s.margins.begin(), s.margins.end()) + 1e-3) + ")");
  }
  detail::ImagingRead im;
  if (root.has("imaging")) detail::read_label_table(doc, root, s, im);
  read_structures(root, s, im);
  if (patch) detail::read_entry_patch(root.table("entry_patch"), im);
  read_entries(root, s, im);
  read_targets(root, s, im);
  read_fiducials(root, s);
  root.finish();
  if (s.frame == Frame::image && s.convention == reg::Convention::ras) {
    ras_to_lps(s);
    im.patch_center = reg::lps_from_ras() * im.patch_center;
  }
  if (im.present) detail::resolve_imaging(s, im);
  s.hash = scenario_hash(s);
  return s;
}

}  // namespace

const char* name(Fiducial::Role r) { return r == Fiducial::Role::fit ? "fit" : "check"; }
const char* name(Frame f) { return f == Frame::base ? "base" : "image"; }

int Scenario::fiducial_index(const std::string& n) const {
  for (std::size_t i = 0; i < fiducials.size(); ++i) {
    if (fiducials[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

int Scenario::fit_count() const {
  return static_cast<int>(std::count_if(fiducials.begin(), fiducials.end(), [](const Fiducial& f) { return f.role == Fiducial::Role::fit; }));
}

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
    if (st.imaged) continue;  // in imaging_hash_text
    const safety::ConvexRegion& r = st.region;
    c += "structure:" + st.name + ";" + name(st.tissue) + (st.obstacle ? ";o;" : ";-;");
    c += std::to_string(static_cast<int>(r.shape)) + ";";
    num(st.margin), vec(r.center), vec(r.half_extents), vec(r.p0), vec(r.p1), num(r.radius);
    for (int i = 0; i < 9; ++i) num(r.rotation(i / 3, i % 3));
    for (int i = 0; i < r.hull_count; ++i) num(r.hull[i][0]), num(r.hull[i][1]), num(r.hull[i][2]);
  }
  // Frame and fiducials only when there is something to say: a base-frame scenario without
  // fiducials hashes as it did before they existed (its path files keep loading).
  if (s.frame != Frame::base || !s.fiducials.empty()) {
    c += std::string("frame:") + name(s.frame) + ";" + reg::name(s.convention) + ";";
    for (const Fiducial& f : s.fiducials) c += "fiducial:" + f.name + ";" + name(f.role) + ";", vec(f.position), vec(f.approach);
  }
  // Imaging only when there is some: every scenario before it hashes as it did.
  if (s.sdf) c += detail::imaging_hash_text(s);
  // The offset basis is a digit short of FNV's 14695981039346656037 (kFnv1aOffset); kept, since
  // every path file carries a hash made with it.
  return config::fnv1a64(c, 1469598103934665603ull);
}

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace pcnl::plan
