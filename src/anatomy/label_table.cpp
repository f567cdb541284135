#include "src/anatomy/label_table.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <set>

#include "src/config/fnv1a.hpp"

namespace pcnl::anatomy {

namespace {

using config::ConfigError;
using config::Range;
using config::TomlTable;
namespace fs = std::filesystem;

// docs/config-ranges.md, "Label tables".
constexpr Range kMarginMm{0, 50, "mm"};
constexpr Range kRoiMarginMm{0, 200, "mm"};
constexpr Range kClampMm{5, 63, "mm"};
constexpr Range kLabel{0, 65535, ""};
constexpr Range kLayer{0, 255, ""};
constexpr Range kRadiusMm{1, 200, "mm"};
constexpr Range kBodyMm{-1000, 1000, "mm"};
constexpr std::size_t kMaxName = 31;  // an SDF field name (sdf.hpp kMaxFieldName)

constexpr const char* kSelectors[] = {"label", "segment", "segment_id", "file"};

[[noreturn]] void fail_at(const std::string& file, const std::string& key, const toml::node& n, const std::string& msg) {
  throw ConfigError(file, key, static_cast<int>(n.source().begin.line), static_cast<int>(n.source().begin.column), msg);
}

std::string resolve(const std::string& folder, const std::string& p) {
  const fs::path path(p);
  if (path.is_absolute() || folder.empty()) return path.lexically_normal().string();
  return (fs::path(folder) / path).lexically_normal().string();
}

std::string relative_to(const std::string& folder, const std::string& p) {
  if (folder.empty()) return p;
  const fs::path r = fs::path(p).lexically_relative(folder);
  return r.empty() ? p : r.string();
}

std::string folder_of(const std::string& file) { return fs::path(file).parent_path().string(); }

std::string quoted_list(const char* const* names, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += std::string(i ? (i + 1 == n ? " or \"" : ", \"") : "\"") + names[i] + "\"";
  return s;
}

/// "expected one of \"a\", \"b\" …, found \"x\"" at `key`.
template <class T, int N>
[[noreturn]] void fail_choice(TomlTable& t, const char* key, const std::string& found, const char* extra = "") {
  std::string all;
  for (int i = 0; i < N; ++i) all += std::string(i ? ", \"" : "\"") + name(static_cast<T>(i)) + "\"";
  t.fail(key, "expected one of " + all + extra + ", found \"" + found + "\"");
}

}  // namespace

TissueClass read_tissue_class(TomlTable& t) {
  const std::string c = t.string("class");
  TissueClass k{};
  if (!parse_class(c, k)) fail_choice<TissueClass, kTissueClasses>(t, "class", c, " (or \"lung_pleura\")");
  return k;
}

Role read_role(TomlTable& t, TissueClass c) {
  if (!t.has("role")) return default_role(c);
  const std::string r = t.string("role");
  Role k{};
  if (!parse_role(r, k)) fail_choice<Role, kRoles>(t, "role", r);
  return k;
}

namespace {

bool is_mesh(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext == ".stl" || ext == ".obj";
}

bool parse_hex16(const std::string& s, std::uint64_t& out) {
  if (s.size() != 16) return false;
  std::uint64_t v = 0;
  for (const char ch : s) {
    int d = -1;
    if (ch >= '0' && ch <= '9') d = ch - '0';
    else if (ch >= 'a' && ch <= 'f') d = ch - 'a' + 10;
    else if (ch >= 'A' && ch <= 'F') d = ch - 'A' + 10;
    if (d < 0) return false;
    v = (v << 4) | static_cast<std::uint64_t>(d);
  }
  out = v;
  return true;
}

std::vector<std::string> read_strings(const toml::table& raw, const std::string& file, const std::string& key) {
  std::vector<std::string> out;
  const toml::node* n = raw.get(key);
  if (!n) return out;
  const std::string dotted = "imaging." + key;
  if (!n->is_array()) fail_at(file, dotted, *n, "expected an array of file names, found " + config::describe(*n));
  const toml::array& a = *n->as_array();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string k = dotted + "[" + std::to_string(i + 1) + "]";
    if (!a[i].is_string()) fail_at(file, k, a[i], "expected a file name (a string), found " + config::describe(a[i]));
    std::string s(a[i].as_string()->get());
    if (s.empty()) fail_at(file, k, a[i], "expected a file name, found an empty string");
    out.push_back(std::move(s));
  }
  return out;
}

void read_ignore(const toml::table& raw, const std::string& file, ImagingSection& s) {
  const toml::node* n = raw.get("ignore");
  if (!n) return;
  const std::string key = "imaging.ignore";
  if (!n->is_array()) fail_at(file, key, *n, "expected an array of label values, found " + config::describe(*n));
  const toml::array& a = *n->as_array();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string k = key + "[" + std::to_string(i + 1) + "]";
    const toml::node& e = a[i];
    if (!e.is_integer() || e.as_integer()->get() < 0 || e.as_integer()->get() > 65535) {
      const std::string found = e.is_integer()          ? std::to_string(e.as_integer()->get())
                                : e.is_floating_point() ? config::format_number(e.as_floating_point()->get())
                                                        : config::describe(e);
      fail_at(file, k, e, "expected a whole number in " + config::range_text(kLabel) + ", found " + found);
    }
    const int v = static_cast<int>(e.as_integer()->get());
    if (std::find(s.ignore.begin(), s.ignore.end(), v) != s.ignore.end())
      fail_at(file, k, e, "expected each ignored value once, found " + std::to_string(v) + " twice");
    s.ignore.push_back(v);
  }
}

/// The key in an [[structure]] table that holds its selector (the first of them), or "".
std::string selector_key(const TomlTable& t) {
  for (const char* k : kSelectors)
    if (t.has(k)) return k;
  return "";
}

std::string mapped_files_hint(const ImagingSection& s) {
  std::string all;
  for (std::size_t i = 0; i < s.labelmaps.size(); ++i) all += (i ? ", \"" : "\"") + relative_to(s.folder, s.labelmaps[i]) + "\"";
  return all.empty() ? "none" : all;
}

}  // namespace

bool is_imaged(const TomlTable& t) { return !selector_key(t).empty(); }

std::array<double, kTissueClasses> read_margins_mm(TomlTable t, bool required) {
  std::array<double, kTissueClasses> m{};
  for (int c = 0; c < kTissueClasses; ++c) {
    const auto k = static_cast<TissueClass>(c);
    if (!has_margin_key(k)) continue;
    if (k == TissueClass::bowel) {
      m[static_cast<std::size_t>(c)] = t.number_in_or(name(k), m[static_cast<std::size_t>(TissueClass::organ)], kMarginMm);
    } else if (k == TissueClass::collecting_system || !required) {
      m[static_cast<std::size_t>(c)] = t.number_in_or(name(k), kDefaultMarginsMm[static_cast<std::size_t>(c)], kMarginMm);
    } else {
      m[static_cast<std::size_t>(c)] = t.number_in(name(k), kMarginMm);
    }
  }
  t.finish();
  return m;
}

ImagingSection read_imaging(const toml::table& raw, const std::string& file, const std::string& folder) {
  static constexpr const char* kKeys[] = {"labelmaps", "sdf_file", "nifti_xform", "roi_margin_mm", "clamp_mm",
                                         "allow_coarse_grid", "ignore", "fnv1a"};
  for (const auto& [k, v] : raw) {
    const std::string_view key = k.str();
    if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys)) {
      throw ConfigError(file, "imaging." + std::string(key), static_cast<int>(k.source().begin.line),
                        static_cast<int>(k.source().begin.column),
                        "unknown key; [imaging] accepts " + quoted_list(kKeys, 8));
    }
  }
  ImagingSection s;
  s.folder = folder;
  TomlTable t(raw, file, "imaging");
  for (const std::string& m : read_strings(raw, file, "labelmaps")) {
    const std::string r = resolve(folder, m);
    if (std::find(s.labelmaps.begin(), s.labelmaps.end(), r) != s.labelmaps.end())
      fail_at(file, "imaging.labelmaps", *raw.get("labelmaps"), "expected each labelmap once, found \"" + m + "\" twice");
    s.labelmaps.push_back(r);
  }
  if (t.has("sdf_file")) {
    const std::string f = t.string("sdf_file");
    if (f.empty()) t.fail("sdf_file", "expected a file name, found an empty string");
    s.sdf_file = resolve(folder, f);
  }
  s.nifti_xform = t.string_or("nifti_xform", "auto");
  if (s.nifti_xform != "auto" && s.nifti_xform != "sform" && s.nifti_xform != "qform")
    t.fail("nifti_xform", "expected \"auto\", \"sform\" or \"qform\", found \"" + s.nifti_xform + "\"");
  s.roi_margin_mm = t.number_in_or("roi_margin_mm", s.roi_margin_mm, kRoiMarginMm);
  s.clamp_mm = t.number_in_or("clamp_mm", s.clamp_mm, kClampMm);
  s.allow_coarse_grid = t.boolean_or("allow_coarse_grid", false);
  read_ignore(raw, file, s);
  if (t.has("fnv1a")) {
    TomlTable pins = t.table("fnv1a");
    for (const std::string& k : pins.keys()) {
      const std::string v = pins.string(k);
      ImagingSection::Pin p{k, resolve(folder, k), 0};
      if (!parse_hex16(v, p.hash)) pins.fail(k, "expected an FNV-1a 64 as 16 hex digits, found \"" + v + "\"");
      s.fnv1a.push_back(p);
    }
    pins.finish();
  }
  return s;
}

ImagedStructure read_imaged_structure(TomlTable& t, const std::array<double, kTissueClasses>& margins_mm,
                                      const ImagingSection& imaging) {
  ImagedStructure st;
  if (t.has("shape")) {
    t.fail("shape", "expected either a convex shape or one of \"label\", \"segment\", \"segment_id\", \"file\", found both");
  }
  std::vector<std::string> given;
  for (const char* k : kSelectors)
    if (t.has(k)) given.emplace_back(k);
  if (given.size() != 1) {
    const std::string list = given.empty() ? "none" : given[0] + " and " + given[1];
    t.fail(given.empty() ? "" : given[1], "expected exactly one of \"label\", \"segment\", \"segment_id\", \"file\", found " + list);
  }
  st.name = t.string("name");
  if (st.name.empty()) t.fail("name", "expected a name, found an empty string");
  if (st.name.size() > kMaxName)
    t.fail("name", "expected at most " + std::to_string(kMaxName) + " bytes (it may name a distance field), found " +
                       std::to_string(st.name.size()));
  st.tissue = read_tissue_class(t);
  st.role = read_role(t, st.tissue);
  st.margin_given = t.has("margin_mm");
  st.margin_mm = st.margin_given ? t.number_in("margin_mm", kMarginMm) : margins_mm[static_cast<std::size_t>(st.tissue)];

  LabelSelector& sel = st.sel;
  const std::string& k = given[0];
  if (k == "label") {
    sel.kind = LabelSelector::Kind::label;
    sel.label = static_cast<int>(t.integer_in("label", kLabel));
    if (t.has("layer")) sel.layer = static_cast<int>(t.integer_in("layer", kLayer));
  } else if (k == "segment" || k == "segment_id") {
    sel.kind = k == "segment" ? LabelSelector::Kind::segment : LabelSelector::Kind::segment_id;
    sel.segment = t.string(k);
    if (sel.segment.empty()) t.fail(k, "expected a segment " + std::string(k == "segment" ? "name" : "ID") + ", found an empty string");
  } else {
    sel.kind = LabelSelector::Kind::file;
    const std::string f = t.string("file");
    if (f.empty()) t.fail("file", "expected a mask file name, found an empty string");
    sel.file = resolve(imaging.folder, f);
    if (t.has("mesh_space")) {
      sel.mesh_space = t.string("mesh_space");
      if (!is_mesh(sel.file)) t.fail("mesh_space", "expected no mesh_space for a labelmap mask (only STL/OBJ files have one)");
      if (sel.mesh_space != "LPS" && sel.mesh_space != "RAS")
        t.fail("mesh_space", "expected \"LPS\" or \"RAS\", found \"" + sel.mesh_space + "\"");
    }
    if (t.has("labelmap")) t.fail("labelmap", "expected no labelmap with file = (a mask file is its own labelmap)");
  }
  if (sel.kind != LabelSelector::Kind::label && t.has("layer"))
    t.fail("layer", "expected layer only with label = (a segment knows its layer)");
  if (sel.kind != LabelSelector::Kind::file) {
    if (t.has("labelmap")) {
      const std::string m = t.string("labelmap");
      sel.labelmap = resolve(imaging.folder, m);
      if (std::find(imaging.labelmaps.begin(), imaging.labelmaps.end(), sel.labelmap) == imaging.labelmaps.end())
        t.fail("labelmap", "expected one of [imaging] labelmaps (" + mapped_files_hint(imaging) + "), found \"" + m + "\"");
    } else if (imaging.labelmaps.size() > 1) {
      t.fail(k, "expected labelmap = \"…\" naming which of [imaging] labelmaps (" + mapped_files_hint(imaging) +
                    ") holds it, found none");
    }
  }
  t.finish();
  return st;
}

LabelTable read_label_table(const config::TomlDocument& doc, TomlTable& root, const std::array<double, kTissueClasses>& margins_mm) {
  LabelTable lt;
  lt.file = doc.file();
  lt.margins_mm = margins_mm;
  const std::string folder = folder_of(doc.file());
  const toml::node* raw_imaging = doc.root().get("imaging");
  if (raw_imaging) {
    (void)root.table("imaging");  // marks the key read (and refuses a non-table)
    lt.imaging = read_imaging(*raw_imaging->as_table(), doc.file(), folder);
  } else {
    lt.imaging.folder = folder;
  }
  std::vector<TomlTable> tables = root.tables_or_empty("structure");
  const toml::array* raw_structures = doc.root().get("structure") ? doc.root().get("structure")->as_array() : nullptr;
  std::set<std::string> names;
  for (std::size_t i = 0; i < tables.size(); ++i) {
    TomlTable& t = tables[i];
    const std::string nm = t.has("name") ? TomlTable(t).string("name") : "";
    if (!nm.empty() && !names.insert(nm).second) t.fail("name", "expected a unique structure name, found \"" + nm + "\" twice");
    if (!is_imaged(t)) continue;
    if (!raw_imaging) t.fail(selector_key(t), "expected an [imaging] section naming the labelmaps for an imaged structure, found none");
    ImagedStructure st = read_imaged_structure(t, margins_mm, lt.imaging);
    st.key = "structure[" + std::to_string(i + 1) + "]";
    if (raw_structures && i < raw_structures->size()) st.line = static_cast<int>((*raw_structures)[i].source().begin.line);
    if (st.sel.kind == LabelSelector::Kind::label &&
        std::find(lt.imaging.ignore.begin(), lt.imaging.ignore.end(), st.sel.label) != lt.imaging.ignore.end()) {
      TomlTable(t).fail("label", "expected a value not in [imaging] ignore, found " + std::to_string(st.sel.label) +
                                     " both mapped and ignored");
    }
    lt.structures.push_back(std::move(st));
  }
  // Pins name files the table reads.
  if (raw_imaging && !lt.imaging.fnv1a.empty()) {
    const std::vector<std::string> files = input_files(lt);
    TomlTable pins = root.table("imaging").table("fnv1a");
    for (const ImagingSection::Pin& p : lt.imaging.fnv1a) {
      if (std::find(files.begin(), files.end(), p.path) == files.end())
        pins.fail(p.key, "expected a file the table reads (a labelmap or a structure's mask file), found \"" + p.key + "\"");
    }
  }
  return lt;
}

namespace {

LabelTable read_file(const config::TomlDocument& doc) {
  TomlTable root = TomlTable::root(doc);
  const bool scenario = root.has("scenario");
  std::array<double, kTissueClasses> margins{};
  if (root.has("margins_mm")) margins = read_margins_mm(root.table("margins_mm"), scenario);
  else if (scenario) margins = read_margins_mm(root.table("margins_mm"), true);  // refused: the scenario's rule
  else margins = kDefaultMarginsMm;
  bool ras = false;
  if (root.has("frame")) {
    TomlTable f = root.table("frame");
    const std::string n = f.string("name");
    if (!scenario && n != "image") f.fail("name", "expected \"image\" (a label table lives in the image frame), found \"" + n + "\"");
    if (f.has("convention") || !scenario) {
      const std::string c = f.string("convention");
      if (c != "LPS" && c != "RAS") f.fail("convention", "expected \"LPS\" or \"RAS\", found \"" + c + "\"");
      ras = c == "RAS";
    }
    if (!scenario) f.finish();
  }
  // Convex structures: skipped in a scenario (its loader reads them), refused in a label table.
  if (!scenario) {
    for (TomlTable& t : root.tables_or_empty("structure")) {
      if (!is_imaged(t) && t.has("shape"))
        t.fail("shape", "expected an imaged structure (label, segment, segment_id or file) in a label table; convex shapes "
                        "belong in a scenario");
      if (!is_imaged(t)) t.fail("", "expected one of \"label\", \"segment\", \"segment_id\", \"file\", found none");
    }
  }
  LabelTable lt = read_label_table(doc, root, margins);
  lt.from_scenario = scenario;
  if (root.has("entry_patch")) {
    TomlTable e = root.table("entry_patch");
    if (e.has("center_mm") && e.has("radius_mm")) {
      lt.entry_patch.given = true;
      lt.entry_patch.center_lps_mm = e.numbers_in<3>("center_mm", kBodyMm);
      if (ras) lt.entry_patch.center_lps_mm[0] *= -1, lt.entry_patch.center_lps_mm[1] *= -1;
      lt.entry_patch.radius_mm = e.number_in("radius_mm", kRadiusMm);
    }
    lt.entry_patch.from_structure = e.string_or("from_structure", "");
    if (!scenario) e.finish();
  }
  if (!scenario) root.finish();
  return lt;
}

}  // namespace

LabelTable load_label_table(const std::string& path) { return read_file(config::TomlDocument::parse_file(path)); }

LabelTable parse_label_table(std::string_view text, const std::string& name) {
  return read_file(config::TomlDocument::parse_string(text, name));
}

void set_labelmap(LabelTable& table, const std::string& labelmap) {
  ImagingSection& s = table.imaging;
  if (s.labelmaps.size() > 1) {
    throw ConfigError(table.file, "imaging.labelmaps", 0, 0,
                      "expected at most one labelmap when LABELMAP is given on the command line, found " +
                          std::to_string(s.labelmaps.size()));
  }
  const std::string old = s.labelmaps.empty() ? "" : s.labelmaps[0];
  // Resolved against the working directory (a command-line name), not the table's folder.
  const std::string now = fs::path(labelmap).lexically_normal().string();
  s.labelmaps = {now};
  for (ImagedStructure& st : table.structures)
    if (st.sel.kind != LabelSelector::Kind::file && st.sel.labelmap == old) st.sel.labelmap = "";
  // A pin on the replaced file no longer applies.
  s.fnv1a.erase(std::remove_if(s.fnv1a.begin(), s.fnv1a.end(), [&](const ImagingSection::Pin& p) { return p.path == old; }),
                s.fnv1a.end());
}

std::vector<std::string> input_files(const LabelTable& table) {
  std::vector<std::string> out = table.imaging.labelmaps;
  for (const ImagedStructure& st : table.structures) {
    if (st.sel.kind == LabelSelector::Kind::file && std::find(out.begin(), out.end(), st.sel.file) == out.end())
      out.push_back(st.sel.file);
  }
  return out;
}

std::string canonical_text(const LabelTable& t) {
  const ImagingSection& s = t.imaging;
  std::string c = "pcnl-label-table-1;";
  char buf[64];
  auto num = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.17g;", v);
    c += buf;
  };
  auto str = [&](const std::string& v) { c += std::to_string(v.size()) + ":" + v + ";"; };  // length-prefixed
  c += "labelmaps:";
  for (const std::string& m : s.labelmaps) str(relative_to(s.folder, m));
  c += "xform:" + s.nifti_xform + ";roi:";
  num(s.roi_margin_mm);
  c += "clamp:";
  num(s.clamp_mm);
  c += s.allow_coarse_grid ? "coarse:1;" : "coarse:0;";
  std::vector<int> ignore = s.ignore;
  std::sort(ignore.begin(), ignore.end());
  c += "ignore:";
  for (const int v : ignore) c += std::to_string(v) + ",";
  c += ";";
  for (const ImagedStructure& st : t.structures) {
    c += "structure:";
    str(st.name);
    c += std::string(name(st.tissue)) + ";" + name(st.role) + ";";
    num(st.margin_mm);
    const LabelSelector& sel = st.sel;
    switch (sel.kind) {
      case LabelSelector::Kind::label: c += "label:" + std::to_string(sel.label) + ";" + std::to_string(sel.layer) + ";"; break;
      case LabelSelector::Kind::segment: c += "segment:", str(sel.segment); break;
      case LabelSelector::Kind::segment_id: c += "segment_id:", str(sel.segment); break;
      case LabelSelector::Kind::file: c += "file:", str(relative_to(s.folder, sel.file)), str(sel.mesh_space); break;
    }
    if (sel.kind != LabelSelector::Kind::file) str(sel.labelmap.empty() ? "" : relative_to(s.folder, sel.labelmap));
  }
  return c;
}

std::string hex16(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::uint64_t input_hash(const LabelTable& table, const std::vector<std::uint64_t>& file_hashes) {
  std::uint64_t h = config::fnv1a64(canonical_text(table));
  for (const std::uint64_t f : file_hashes) h = config::fnv1a64(hex16(f) + ";", h);
  return h;
}

}  // namespace pcnl::anatomy
