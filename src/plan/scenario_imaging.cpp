#include "src/plan/scenario_imaging.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "src/anatomy/sdf_file.hpp"
#include "src/anatomy/sdf_lookup.hpp"
#include "src/anatomy/targets.hpp"
#include "src/config/config_error.hpp"
#include "src/config/fnv1a.hpp"

namespace pcnl::plan::detail {

namespace {

using config::TomlTable;
constexpr double kMm = 1e-3;

std::string fmt(const char* f, double a, double b, double c) {
  char buf[96];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

std::string mm3(const anatomy::Vec3& p) { return fmt("(%.1f, %.1f, %.1f) mm LPS", p.x(), p.y(), p.z()); }

std::string mm1(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f mm", v);
  return buf;
}

/// A ConfigError at an imaged structure's [[structure]] table.
[[noreturn]] void fail_structure(const anatomy::LabelTable& t, const anatomy::ImagedStructure& st, const std::string& message) {
  throw config::ConfigError(t.file, st.key + ".name", st.line, 0, message);
}

[[noreturn]] void fail_imaging(const anatomy::LabelTable& t, const std::string& key, const std::string& message) {
  throw config::ConfigError(t.file, "imaging." + key, 0, 0, message);
}

anatomy::FieldRole field_role(anatomy::Role r) {
  switch (r) {
    case anatomy::Role::target: return anatomy::FieldRole::target;
    case anatomy::Role::entry: return anatomy::FieldRole::entry;
    case anatomy::Role::traversed: return anatomy::FieldRole::traversed;
    default: return anatomy::FieldRole::obstacle;
  }
}

/// The field of structure st: the one named like it with its role, else its class's of its role.
int find_field(const anatomy::Sdf& sdf, const Structure& st) {
  const anatomy::FieldRole want = field_role(st.role);
  const int named = sdf.find(st.name);
  if (named >= 0 && sdf.fields[static_cast<std::size_t>(named)].role == want) return named;
  for (std::size_t i = 0; i < sdf.fields.size(); ++i) {
    const anatomy::SdfField& f = sdf.fields[i];
    if (f.role == want && f.tissue_class == static_cast<std::uint8_t>(st.tissue) && f.name == anatomy::name(st.tissue))
      return static_cast<int>(i);
  }
  for (std::size_t i = 0; i < sdf.fields.size(); ++i) {
    const anatomy::SdfField& f = sdf.fields[i];
    if (f.role == want && f.tissue_class == static_cast<std::uint8_t>(st.tissue)) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::uint8_t> read_bytes(const std::string& path, bool& ok) {
  std::ifstream in(path, std::ios::binary);
  ok = static_cast<bool>(in);
  if (!ok) return {};
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// The structure named `name` (an imaged one with a field), or fails t at key.
const Structure& imaged_by_name(const Scenario& s, TomlTable& t, const char* key, const std::string& name) {
  for (const Structure& st : s.structures) {
    if (st.name != name) continue;
    if (!st.imaged) t.fail(key, "expected an imaged structure (label, segment or file), found \"" + name + "\", a convex one");
    if (st.field < 0) t.fail(key, "expected a structure with a distance field, found \"" + name + "\" without one (" + anatomy::name(st.tissue) + ")");
    return st;
  }
  std::string all;
  for (const Structure& st : s.structures)
    if (st.imaged) all += (all.empty() ? "\"" : ", \"") + st.name + "\"";
  t.fail(key, "expected the name of an imaged structure (" + all + "), found \"" + name + "\"");
}

/// ψ's verdict at p [m]: fails t at key unless c_lo ≥ the tool's radius.
void check_psi(const Scenario& s, TomlTable& t, const char* key, const Vec3& p) {
  const anatomy::SdfLookup psi(*s.sdf, s.safety_field, anatomy::Mat3::Identity(), Vec3::Zero());
  const anatomy::SdfSample v = psi.sample(p);
  const anatomy::Vec3 p_mm = p / kMm;
  if (!v.inside) {
    t.fail(key, "expected a point inside the distance fields' grid (the region of interest " + s.sdf_file + " covers), found " +
                    mm3(p_mm) + " outside it");
  }
  const double r = s.tool.radius / kMm;
  if (v.c_lo >= r) return;
  // The nearest obstacle field by its nominal distance, for the message.
  std::string nearest;
  double best = 1e300;
  for (std::size_t i = 0; i < s.sdf->fields.size(); ++i) {
    if (s.sdf->fields[i].role != anatomy::FieldRole::obstacle) continue;
    const anatomy::SdfSample f = anatomy::SdfLookup(*s.sdf, static_cast<int>(i)).sample(p_mm);
    if (f.inside && f.d_nom < best) best = f.d_nom, nearest = s.sdf->fields[i].name;
  }
  t.fail(key, "expected a point clear of every imaged obstacle by its margin (guaranteed clearance beyond the margins ≥ the tool's radius " +
                  mm1(r) + "), found " + mm1(v.c_lo) + " at " + mm3(p_mm) + (nearest.empty() ? "" : ", nearest \"" + nearest + "\" at " + mm1(best)));
}

}  // namespace

void read_label_table(const config::TomlDocument& doc, TomlTable& root, const Scenario& s, ImagingRead& im) {
  if (s.frame != Frame::image)
    root.fail("imaging", "expected [frame] name = \"image\" with a convention for a scenario with [imaging] (its coordinates are the image's), found the base frame");
  std::array<double, kTissueClasses> margins_mm{};
  for (int c = 0; c < kTissueClasses; ++c) margins_mm[static_cast<std::size_t>(c)] = s.margins[static_cast<std::size_t>(c)] / kMm;
  im.table = anatomy::read_label_table(doc, root, margins_mm);
  im.present = true;
}

Structure next_imaged_structure(ImagingRead& im) {
  const anatomy::ImagedStructure& is = im.table.structures.at(im.next_structure++);
  Structure st;
  st.name = is.name;
  st.tissue = is.tissue;
  st.role = is.role;
  st.obstacle = is.role == anatomy::Role::obstacle;
  st.margin = is.margin_mm * kMm;
  st.imaged = true;
  std::snprintf(st.region.name.data(), st.region.name.size(), "%s", is.name.c_str());
  return st;
}

void read_entry_patch(TomlTable t, ImagingRead& im) {
  im.patch_from = t.string("from_structure");
  const auto c = t.numbers_in<3>("center_mm", config::Range{-kBodyBox / kMm, kBodyBox / kMm, "mm"});
  im.patch_center = Vec3(c[0], c[1], c[2]) * kMm;
  im.patch_radius = t.number_in("radius_mm", {5, 200, "mm"}) * kMm;
  im.patch = t;
  t.finish();
}

void resolve_imaging(Scenario& s, ImagingRead& im) {
  const anatomy::LabelTable& lt = im.table;
  const anatomy::ImagingSection& sec = lt.imaging;
  if (sec.sdf_file.empty())
    fail_imaging(lt, "sdf_file", "expected the distance-field file that `pcnl-anatomy import` builds (the box reads no labelmap), found none");
  // Every file the table reads is pinned; the SDF header must carry their hash and the table's.
  std::vector<std::uint64_t> hashes;
  for (const std::string& f : anatomy::input_files(lt)) {
    const auto pin = std::find_if(sec.fnv1a.begin(), sec.fnv1a.end(), [&](const anatomy::ImagingSection::Pin& p) { return p.path == f; });
    if (pin == sec.fnv1a.end())
      fail_imaging(lt, "fnv1a", "expected a pin for every file the label table reads, found none for \"" + f +
                                    "\" (pcnl-anatomy import prints each file's FNV-1a)");
    hashes.push_back(pin->hash);
  }
  const std::uint64_t expected = anatomy::input_hash(lt, hashes);
  bool ok = false;
  const std::vector<std::uint8_t> bytes = read_bytes(sec.sdf_file, ok);
  if (!ok) fail_imaging(lt, "sdf_file", "expected a readable distance-field file, found none at \"" + sec.sdf_file + "\" (build it: pcnl-anatomy import)");
  anatomy::Sdf sdf;
  try {
    sdf = anatomy::parse_sdf(bytes.data(), bytes.size(), sec.sdf_file);
  } catch (const anatomy::SdfError& e) {
    fail_imaging(lt, "sdf_file", e.what());
  }
  if (sdf.input_hash != expected) {
    fail_imaging(lt, "sdf_file", "expected fields built from this label table and its pinned files (input hash " + anatomy::hex16(expected) +
                                     "), found " + anatomy::hex16(sdf.input_hash) + " in \"" + sec.sdf_file +
                                     "\": rebuild it with pcnl-anatomy import");
  }
  s.sdf_hash = config::fnv1a64(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  s.sdf_input_hash = sdf.input_hash;
  s.sdf_file = sec.sdf_file;

  // Fields.
  bool any_obstacle = false;
  std::size_t k = 0;
  for (Structure& st : s.structures) {
    if (!st.imaged) continue;
    const anatomy::ImagedStructure& is = lt.structures.at(k++);
    st.field = find_field(sdf, st);
    any_obstacle |= st.obstacle;
    if (st.field < 0 && (st.role == anatomy::Role::target || st.role == anatomy::Role::entry))
      fail_structure(lt, is, "expected a distance field for \"" + st.name + "\" (" + anatomy::name(st.role) + ") in \"" + sec.sdf_file +
                                 "\", found none: rebuild it with pcnl-anatomy import");
  }
  int psi = -1;
  for (std::size_t i = 0; i < sdf.fields.size(); ++i) {
    if (sdf.fields[i].role != anatomy::FieldRole::safety) continue;
    if (psi >= 0) fail_imaging(lt, "sdf_file", "expected one safety field in \"" + sec.sdf_file + "\", found two (" + sdf.fields[static_cast<std::size_t>(psi)].name + ", " + sdf.fields[i].name + ")");
    psi = static_cast<int>(i);
  }
  if (psi < 0 && any_obstacle) fail_imaging(lt, "sdf_file", "expected the safety field ψ of the obstacles in \"" + sec.sdf_file + "\", found none");
  s.safety_field = psi;
  s.sdf = std::make_shared<const anatomy::Sdf>(std::move(sdf));
  const anatomy::Sdf& f = *s.sdf;

  // The entry patch on the skin.
  int skin_field = -1;
  if (im.patch) {
    TomlTable& t = *im.patch;
    const Structure& body = imaged_by_name(s, t, "from_structure", im.patch_from);
    if (body.role != anatomy::Role::entry)
      t.fail("from_structure", "expected the entry structure (role \"entry\", class body), found \"" + body.name + "\" (" + anatomy::name(body.role) + ")");
    skin_field = body.field;
    anatomy::EntryPatchFit fit;
    try {
      fit = anatomy::fit_entry_patch(f, skin_field, im.patch_center / kMm, im.patch_radius / kMm);
    } catch (const anatomy::SdfError& e) {
      t.fail("center_mm", e.what());
    }
    SkinPatch& p = s.skin;
    p.center = fit.center * kMm, p.normal = fit.normal, p.u_axis = fit.u_axis, p.v_axis = fit.v_axis;
    p.half_u = fit.half_u * kMm, p.half_v = fit.half_v * kMm;
    if (!fit.warning.empty()) s.notes.push_back("entry patch: " + fit.warning);
    if (fit.half_u < 0.5 || fit.half_v < 0.5) t.fail("radius_mm", "expected an entry patch at least 1 mm across, found " + mm1(2 * std::min(fit.half_u, fit.half_v)));
  }
  for (PendingEntry& e : im.entries) {
    Entry& en = s.entries[e.index];
    if (skin_field >= 0) {
      bool on = false;
      const anatomy::Vec3 p = anatomy::project_to_surface(f, skin_field, en.position / kMm, on);
      if (!on) e.table.fail("position_mm", "expected a point near the skin (the zero set of \"" + im.patch_from + "\"), found " + mm3(en.position / kMm) + " too far from it");
      const Vec3 r = p * kMm - s.skin.center;
      if (std::abs(r.dot(s.skin.u_axis)) > s.skin.half_u + 1e-3 || std::abs(r.dot(s.skin.v_axis)) > s.skin.half_v + 1e-3)
        e.table.fail("position_mm", "expected a point inside the entry patch, found it at u = " + mm1(r.dot(s.skin.u_axis) / kMm) + ", v = " + mm1(r.dot(s.skin.v_axis) / kMm));
      en.position = p * kMm;
    }
    check_psi(s, e.table, "position_mm", en.position);
  }

  // Targets from the fields.
  for (PendingTarget& pt : im.targets) {
    Target& g = s.targets[pt.index];
    TomlTable& t = pt.table;
    if (!pt.from.empty()) {
      std::string name = pt.from;
      std::size_t comp = 1;
      if (const std::size_t hash = name.rfind('#'); hash != std::string::npos && hash + 1 < name.size()) {
        const std::string n = name.substr(hash + 1);
        if (n.find_first_not_of("0123456789") == std::string::npos && n.size() < 6) comp = std::stoul(n), name = name.substr(0, hash);
      }
      anatomy::TargetRule rule = g.kind == "stone" ? anatomy::TargetRule::centroid : anatomy::TargetRule::deepest;
      if (pt.point == "centroid") {
        rule = anatomy::TargetRule::centroid;
      } else if (pt.point == "deepest") {
        rule = anatomy::TargetRule::deepest;
      } else if (pt.point.rfind("component:", 0) == 0) {
        const std::string n = pt.point.substr(10);
        if (n.empty() || n.size() > 5 || n.find_first_not_of("0123456789") != std::string::npos || std::stoul(n) == 0)
          t.fail("point", "expected \"centroid\", \"deepest\" or \"component:N\" (N ≥ 1), found \"" + pt.point + "\"");
        comp = std::stoul(n), rule = anatomy::TargetRule::centroid;
      } else if (!pt.point.empty()) {
        t.fail("point", "expected \"centroid\", \"deepest\" or \"component:N\" (N ≥ 1), found \"" + pt.point + "\"");
      }
      const Structure& st = imaged_by_name(s, t, "from_structure", name);
      const std::vector<anatomy::Component> comps = anatomy::components(f, st.field);
      if (comps.empty()) t.fail("from_structure", "expected voxels in \"" + name + "\", found none in its field");
      if (comp == 0 || comp > comps.size())
        t.fail("from_structure", "expected a component 1 to " + std::to_string(comps.size()) + " of \"" + name + "\", found #" + std::to_string(comp));
      const anatomy::Component& c = comps[comp - 1];
      const anatomy::TargetPoint tp = anatomy::target_point(f, st.field, c, rule);
      if (!tp.warning.empty()) s.notes.push_back("target \"" + g.name + "\": " + tp.warning);
      g.position = tp.point * kMm;
      if (pt.infundibulum) {
        // From the point toward the collecting system's obstacle voxels (the pelvis).
        int pelvis = -1, kidney = -1;
        for (std::size_t i = 0; i < f.fields.size(); ++i) {
          const anatomy::SdfField& fi = f.fields[i];
          if (fi.tissue_class == static_cast<std::uint8_t>(anatomy::TissueClass::collecting_system) && fi.role == anatomy::FieldRole::obstacle && pelvis < 0)
            pelvis = static_cast<int>(i);
          if (fi.tissue_class == static_cast<std::uint8_t>(anatomy::TissueClass::kidney) && kidney < 0) kidney = static_cast<int>(i);
        }
        Vec3 axis;
        if (pelvis >= 0) {
          // The pelvis's deepest point (its largest inscribed ball), not the label's centroid: the
          // ureter shares the label and would pull a centroid caudally, off the infundibulum
          // (59° on the phantom; 0.2° this way).
          const std::vector<anatomy::Component> pc = anatomy::components(f, pelvis);
          if (pc.empty()) t.fail("approach", "expected voxels in the collecting system's obstacle field, found none");
          axis = pc.front().deepest - tp.point;
        } else if (kidney >= 0) {
          axis = anatomy::principal_axis(f, st.field, c);
          if (axis.dot(anatomy::inside_centroid(f, kidney) - tp.point) < 0) axis = -axis;
          s.notes.push_back("target \"" + g.name + "\": no collecting-system obstacle (pelvis): the approach is the calyx's principal axis turned toward the kidney");
        } else {
          t.fail("approach", "expected a collecting-system obstacle (the pelvis) or a kidney field to find the infundibulum, found neither");
        }
        if (axis.norm() < 1e-6) t.fail("approach", "expected the pelvis apart from the target, found them at one point");
        g.has_approach = true;
        g.approach_axis = axis.normalized();
      }
    }
    const double depth = -(g.position - s.skin.center).dot(s.skin.normal);
    const char* key = pt.from.empty() ? "position_mm" : "from_structure";
    if (depth < 5e-3) t.fail(key, "expected a point at least 5 mm under the skin, found it " + mm1(depth / kMm) + " under at " + mm3(g.position / kMm));
    if (s.safety_field >= 0) check_psi(s, t, key, g.position);
  }

  bool bowel = false;
  for (const Structure& st : s.structures) bowel |= st.tissue == anatomy::TissueClass::bowel;
  if (!bowel) s.notes.push_back("no bowel structure in the label table: a retrorenal colon cannot be excluded");
}

std::string imaging_hash_text(const Scenario& s) {
  std::string c = "imaging:" + anatomy::hex16(s.sdf_input_hash) + ";" + anatomy::hex16(s.sdf_hash) + ";";
  for (const Structure& st : s.structures) {
    if (!st.imaged) continue;
    char b[64];
    std::snprintf(b, sizeof b, ";%s;%.17g;%d;", anatomy::name(st.role), st.margin, st.field);
    c += "imaged:" + st.name + ";" + anatomy::name(st.tissue) + b;
  }
  return c;
}

}  // namespace pcnl::plan::detail
