// Stages 3 and 4 of the importer (tools/imaging/import.hpp): the fields to build, the ROI, the
// distance transforms, ψ, the SDF in memory, the plausibility warnings.
#include "tools/imaging/import.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "src/anatomy/sdf_file.hpp"
#include "tools/imaging/import_inputs.hpp"

namespace pcnl::imaging {

namespace {

using anatomy::FieldRole;
using anatomy::Grid3;
using anatomy::ImagedStructure;
using anatomy::LabelTable;
using anatomy::Role;
using anatomy::TissueClass;
using anatomy::Vec3;
using detail::Inputs;

constexpr std::uint8_t kNoClass = 255;  ///< ψ's descriptor class: it folds several
constexpr const char* kSafetyName = "safety";

struct FieldPlan {
  std::string name;
  TissueClass tissue{};
  FieldRole role{};
  double margin_mm = 0;
  anatomy::Rounding rounding = anatomy::Rounding::floor;
  std::vector<int> members;
};

FieldRole field_role(Role r) {
  switch (r) {
    case Role::target: return FieldRole::target;
    case Role::entry: return FieldRole::entry;
    case Role::traversed: return FieldRole::traversed;
    default: return FieldRole::obstacle;
  }
}

/// Which fields, and which structures each holds (import.hpp stage 3).
std::vector<FieldPlan> plan_fields(const LabelTable& t, const std::vector<StructureReport>& rep) {
  std::vector<FieldPlan> plans;
  auto group = [&](const std::string& name, TissueClass c, FieldRole role, double margin) -> FieldPlan& {
    for (FieldPlan& p : plans)
      if (p.name == name && p.role == role) return p;
    plans.push_back(FieldPlan{name, c, role, margin, role == FieldRole::traversed ? anatomy::Rounding::nearest : anatomy::Rounding::floor, {}});
    return plans.back();
  };
  for (std::size_t i = 0; i < t.structures.size(); ++i) {
    const ImagedStructure& s = t.structures[i];
    if (rep[i].voxels == 0 || s.role == Role::ignore) continue;
    if (s.role == Role::traversed && !anatomy::has_field(s.tissue)) continue;
    const double class_margin = t.margins_mm[static_cast<std::size_t>(s.tissue)];
    const bool own = s.role == Role::target || s.role == Role::entry ||
                     (s.role == Role::obstacle && s.margin_given && s.margin_mm != class_margin);
    const std::string name = own ? s.name : std::string(anatomy::name(s.tissue));
    const double margin = s.role == Role::obstacle ? (own ? s.margin_mm : class_margin) : 0.0;
    group(name, s.tissue, field_role(s.role), margin).members.push_back(static_cast<int>(i));
  }
  // Names are unique (a traversed class field beside an obstacle one of the class gets a suffix).
  for (std::size_t i = 0; i < plans.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (plans[i].name != plans[j].name) continue;
      if (plans[i].role == FieldRole::traversed && plans[i].members.size() >= 1) {
        plans[i].name += "_traversed";
        j = static_cast<std::size_t>(-1);  // check again
        continue;
      }
      const ImagedStructure& s = t.structures[static_cast<std::size_t>(plans[i].members[0])];
      detail::table_fail(t, s, "name", "expected a name no other field has (\"" + plans[i].name + "\" is also a class field): rename it");
    }
  }
  for (const FieldPlan& p : plans) {
    if (p.name == kSafetyName) {
      detail::table_fail(t, t.structures[static_cast<std::size_t>(p.members[0])], "name", "\"safety\" is the name of ψ: rename it");
    }
  }
  if (plans.size() + 1 > static_cast<std::size_t>(anatomy::kMaxFields)) {
    throw ImportError(t.file + ": structure: expected at most " + std::to_string(anatomy::kMaxFields - 1) +
                      " fields besides ψ, found " + std::to_string(plans.size()) + " (merge structures into classes)");
  }
  return plans;
}

bool has_word(const std::string& text, const char* word) {
  std::string l = text;
  std::transform(l.begin(), l.end(), l.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const std::string w = word;
  for (auto at = l.find(w); at != std::string::npos; at = l.find(w, at + 1)) {
    const bool left = at == 0 || !std::isalpha(static_cast<unsigned char>(l[at - 1]));
    const bool right = at + w.size() >= l.size() || !std::isalpha(static_cast<unsigned char>(l[at + w.size()]));
    if (left && right) return true;
  }
  return false;
}

bool mentions(const StructureReport& r, const char* stem) {
  std::string l = r.name + " " + r.selector;
  std::transform(l.begin(), l.end(), l.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return l.find(stem) != std::string::npos;
}

/// §3's plausibility warnings: flipped axes and the missing colon.
void plausibility(const std::vector<StructureReport>& rep, std::vector<std::string>& warnings) {
  auto centroid_of = [&](const char* stem, bool& found) {
    Vec3 sum = Vec3::Zero();
    double n = 0;
    for (const StructureReport& r : rep)
      if (r.voxels && mentions(r, stem)) sum += r.centroid_mm * double(r.voxels), n += double(r.voxels);
    found = n > 0;
    return found ? Vec3(sum / n) : Vec3(Vec3::Zero());
  };
  bool have_spine = false, have_aorta = false;
  const Vec3 spine = centroid_of("vertebra", have_spine), aorta = centroid_of("aorta", have_aorta);
  char b[256];
  if (have_spine) {
    for (const StructureReport& r : rep) {
      if (!r.voxels) continue;
      const bool right = has_word(r.name + " " + r.selector, "right");
      const bool liver = mentions(r, "liver");
      if ((right || liver) && r.centroid_mm.x() > spine.x()) {
        std::snprintf(b, sizeof b, "\"%s\" lies at x_LPS %.1f mm, on the patient's left of the vertebrae (x_LPS %.1f mm): "
                      "a flipped left-right axis in the header?", r.name.c_str(), r.centroid_mm.x(), spine.x());
        warnings.emplace_back(b);
      }
    }
    if (have_aorta && spine.y() < aorta.y()) {
      std::snprintf(b, sizeof b, "the vertebrae (y_LPS %.1f mm) lie in front of the aorta (y_LPS %.1f mm): a flipped "
                    "anterior-posterior axis in the header?", spine.y(), aorta.y());
      warnings.emplace_back(b);
    }
  }
  const bool bowel = std::any_of(rep.begin(), rep.end(), [](const StructureReport& r) { return r.voxels && r.tissue == TissueClass::bowel; });
  if (!bowel) warnings.emplace_back("no bowel structure: a retrorenal colon cannot be excluded");
}

/// A set filled: its voxels and every voxel not reachable from the grid's faces through voxels
/// outside it (6-connected) — the organs a plain labelmap cuts out of the body label
/// are inside the patient, so the entry field's zero set is the outer skin only.
std::vector<std::uint8_t> filled(const Inputs& in, const detail::Planes& planes) {
  const Grid3& g = in.grid;
  std::vector<std::uint8_t> m(g.voxels());
  for (std::size_t k = 0; k < m.size(); ++k) m[k] = detail::contains(in, planes, k) ? 1 : 0;
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  std::vector<std::size_t> stack;
  auto visit = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return;
    std::uint8_t& x = m[g.linear(i, j, k)];
    if (x != 0) return;
    x = 2;  // outside
    stack.push_back(g.linear(i, j, k));
  };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1) visit(i, j, k);
  const auto sx = static_cast<std::size_t>(nx), sy = static_cast<std::size_t>(ny);
  while (!stack.empty()) {
    const std::size_t q = stack.back();
    stack.pop_back();
    const int i = static_cast<int>(q % sx), j = static_cast<int>((q / sx) % sy), k = static_cast<int>(q / (sx * sy));
    visit(i - 1, j, k), visit(i + 1, j, k), visit(i, j - 1, k), visit(i, j + 1, k), visit(i, j, k - 1), visit(i, j, k + 1);
  }
  for (std::uint8_t& x : m) x = x == 2 ? 0 : 1;
  return m;
}

/// The ROI (import.hpp): targets and the entry patch, ⊕ roi_margin_mm, cut at the grid.
anatomy::Roi choose_roi(const LabelTable& t, const Inputs& in, const std::vector<StructureReport>& rep, const ImportOptions& o,
                        bool& whole, std::vector<std::string>& warnings) {
  const Grid3& g = in.grid;
  anatomy::Roi all{{0, 0, 0}, g.dims};
  whole = true;
  if (o.whole || g.voxels() <= kWholeGridNodes) return all;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  std::vector<int> targets, entries;
  for (std::size_t i = 0; i < rep.size(); ++i) {
    if (!rep[i].voxels) continue;
    if (rep[i].role == Role::target) {
      targets.push_back(static_cast<int>(i));
      lo = lo.cwiseMin(Vec3(rep[i].lo[0], rep[i].lo[1], rep[i].lo[2]));
      hi = hi.cwiseMax(Vec3(rep[i].hi[0], rep[i].hi[1], rep[i].hi[2]));
    }
    if (rep[i].role == Role::entry) entries.push_back(static_cast<int>(i));
  }
  if (targets.empty()) {
    warnings.emplace_back("no target structure: the ROI is the whole grid");
    return all;
  }
  if (t.entry_patch.given) {
    const Vec3 c(t.entry_patch.center_lps_mm[0], t.entry_patch.center_lps_mm[1], t.entry_patch.center_lps_mm[2]);
    const double r = t.entry_patch.radius_mm;
    for (int k = 0; k < 8; ++k) {
      const Vec3 n = g.to_index(c + Vec3(k & 1 ? r : -r, k & 2 ? r : -r, k & 4 ? r : -r));
      lo = lo.cwiseMin(n), hi = hi.cwiseMax(n);
    }
  } else if (!entries.empty()) {
    // The entry structure's outer surface (voxels beside one in no structure: air, not a cavity
    // another label fills) nearest the targets' centre stands for the patch.
    const Vec3 centre = g.to_lps(0.5 * (lo + hi));
    const detail::Planes p = detail::planes_for(in, entries);
    std::vector<int> every(rep.size());
    for (std::size_t i = 0; i < every.size(); ++i) every[i] = static_cast<int>(i);
    const detail::Planes any = detail::planes_for(in, every);
    auto air = [&](int i, int j, int k) { return !detail::contains(in, any, g.linear(i, j, k)); };
    double best = std::numeric_limits<double>::infinity();
    Vec3 at = Vec3::Zero();
    const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
    for (int k = 1; k + 1 < nz; ++k)
      for (int j = 1; j + 1 < ny; ++j)
        for (int i = 1; i + 1 < nx; ++i) {
          if (!detail::contains(in, p, g.linear(i, j, k))) continue;
          const bool surface = air(i - 1, j, k) || air(i + 1, j, k) || air(i, j - 1, k) || air(i, j + 1, k) || air(i, j, k - 1) ||
                               air(i, j, k + 1);
          if (!surface) continue;
          const double d = (g.to_lps(Vec3(i, j, k)) - centre).squaredNorm();
          if (d < best) best = d, at = Vec3(i, j, k);
        }
    if (std::isfinite(best)) lo = lo.cwiseMin(at), hi = hi.cwiseMax(at);
  }
  const Vec3 h = g.spacing();
  anatomy::Roi roi;
  for (int a = 0; a < 3; ++a) {
    const double grow = std::ceil(t.imaging.roi_margin_mm / h[a]);
    const double l = std::max(0.0, std::floor(lo[a]) - grow), u = std::min(double(g.dims[a] - 1), std::ceil(hi[a]) + grow);
    roi.lo[a] = static_cast<int>(std::min(l, double(g.dims[a] - 1)));
    roi.size[a] = std::max(1, static_cast<int>(u) - roi.lo[a] + 1);
    if (roi.size[a] < 2 && g.dims[a] >= 2) {  // the SDF file needs 2 nodes per axis
      if (roi.lo[a] + 2 > g.dims[a]) roi.lo[a] = g.dims[a] - 2;
      roi.size[a] = 2;
    }
  }
  whole = roi.lo == all.lo && roi.size == all.size;
  return roi;
}

}  // namespace

ImportResult import_anatomy(const LabelTable& t, const ImportOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  ImportResult res;
  Inputs in = detail::read_inputs(t, o.progress);
  res.grid = in.grid;
  const double diag = in.grid.spacing().norm();
  char b[256];
  if (diag > kCoarseRefuseMm && !t.imaging.allow_coarse_grid) {
    std::snprintf(b, sizeof b, ": grid: expected a voxel diagonal ‖h‖ ≤ 4 mm, found %.2f mm (spacing %.3g x %.3g x %.3g mm); "
                  "set [imaging] allow_coarse_grid = true to accept it", diag, in.grid.spacing()[0], in.grid.spacing()[1],
                  in.grid.spacing()[2]);
    throw ImportError(in.files[0] + b);
  }
  if (diag > kCoarseWarnMm) {
    std::snprintf(b, sizeof b, ": grid: voxel diagonal ‖h‖ = %.2f mm > 2 mm: a grid allowance of %.2f mm on every clearance",
                  diag, diag);
    res.warnings.push_back(in.files[0] + b);
  }
  if (o.progress) o.progress("map", 0.25);
  res.structures = detail::map_structures(t, in);
  const std::vector<FieldPlan> plans = plan_fields(t, res.structures);
  res.roi = choose_roi(t, in, res.structures, o, res.whole, res.warnings);

  anatomy::Sdf& sdf = res.sdf;
  sdf.grid = in.grid.crop(res.roi.lo, res.roi.size);
  sdf.clamp_mm = t.imaging.clamp_mm;
  sdf.algorithm = anatomy::edt_algorithm_for(in.grid);
  sdf.input_hash = anatomy::input_hash(t, in.hashes);
  const anatomy::EdtOptions eo{o.threads, t.imaging.clamp_mm};
  std::vector<double> psi;
  double psi_margin = 0;
  std::vector<std::string> psi_members;
  // The EDT's region: the ROI grown by ⌈clamp_mm / h_a⌉ voxels, cut at the grid — the region
  // signed_distance_roi takes; masks are built on it alone.
  const Vec3 h = in.grid.spacing();
  anatomy::Index3 glo{}, gsize{};
  for (int a = 0; a < 3; ++a) {
    const int g = static_cast<int>(std::min(double(in.grid.dims[a]), std::ceil(t.imaging.clamp_mm / h[a])));
    glo[a] = std::max(0, res.roi.lo[a] - g);
    gsize[a] = std::min(in.grid.dims[a], res.roi.lo[a] + res.roi.size[a] + g) - glo[a];
  }
  const Grid3 grown = in.grid.crop(glo, gsize);
  const anatomy::Roi inner{{res.roi.lo[0] - glo[0], res.roi.lo[1] - glo[1], res.roi.lo[2] - glo[2]}, res.roi.size};
  std::vector<std::uint8_t> mask(grown.voxels());
  for (std::size_t f = 0; f < plans.size(); ++f) {
    const FieldPlan& p = plans[f];
    if (o.progress) o.progress("field " + p.name, 0.4 + 0.55 * double(f) / double(plans.size()));
    // A field whose voxels all lie farther than D_max from the ROI along some axis is +clamp_mm
    // at every ROI node: no transform needed.
    bool far = false;
    for (int a = 0; a < 3 && !res.whole; ++a) {
      int lo = in.grid.dims[a], hi = -1;
      for (const int m : p.members) {
        lo = std::min(lo, res.structures[static_cast<std::size_t>(m)].lo[a]);
        hi = std::max(hi, res.structures[static_cast<std::size_t>(m)].hi[a]);
      }
      const int gap = std::max({0, res.roi.lo[a] - hi, lo - (res.roi.lo[a] + res.roi.size[a] - 1)});
      far = far || double(gap) * h[a] > t.imaging.clamp_mm;
    }
    anatomy::SignedDistance d;
    if (far) {
      d.phi.assign(sdf.grid.voxels(), t.imaging.clamp_mm);
    } else {
      const detail::Planes planes = detail::planes_for(in, p.members);
      // The entry field: every labelled voxel (a skin label is often a shell open at the grid's
      // top and bottom faces, the trunk running through them), its holes filled.
      std::vector<int> every(t.structures.size());
      for (std::size_t i = 0; i < every.size(); ++i) every[i] = static_cast<int>(i);
      const std::vector<std::uint8_t> full =
          p.role == FieldRole::entry ? filled(in, detail::planes_for(in, every)) : std::vector<std::uint8_t>();
      for (int k = 0; k < gsize[2]; ++k)
        for (int j = 0; j < gsize[1]; ++j)
          for (int i = 0; i < gsize[0]; ++i) {
            const std::size_t n = in.grid.linear(glo[0] + i, glo[1] + j, glo[2] + k);
            mask[grown.linear(i, j, k)] = full.empty() ? (detail::contains(in, planes, n) ? 1 : 0) : full[n];
          }
      d = res.whole ? anatomy::signed_distance(grown, mask, eo) : anatomy::signed_distance_roi(grown, mask, inner, eo);
    }
    anatomy::SdfField field = anatomy::make_field(p.name, d.phi, anatomy::Encoding::int16, p.rounding);
    field.tissue_class = static_cast<std::uint8_t>(p.tissue);
    field.role = p.role;
    sdf.fields.push_back(std::move(field));
    FieldReport fr{p.name, anatomy::name(p.tissue), p.role, p.margin_mm, {}};
    for (const int m : p.members) {
      fr.members.push_back(t.structures[static_cast<std::size_t>(m)].name);
      res.structures[static_cast<std::size_t>(m)].field = p.name;
    }
    res.fields.push_back(fr);
    if (p.role != FieldRole::obstacle) continue;
    // ψ = min over the obstacle fields of (φ − m), in double, folded as each field is built.
    if (psi.empty()) psi.assign(d.phi.size(), std::numeric_limits<double>::infinity());
    for (std::size_t k = 0; k < psi.size(); ++k) psi[k] = std::min(psi[k], d.phi[k] - p.margin_mm);
    psi_margin = std::max(psi_margin, p.margin_mm);
    psi_members.push_back(p.name);
  }
  if (psi.empty()) {
    res.warnings.emplace_back("no obstacle structure: ψ holds clamp_mm everywhere (nothing to avoid within D_max)");
    psi.assign(sdf.grid.voxels(), t.imaging.clamp_mm);
  }
  anatomy::SdfField s = anatomy::make_field(kSafetyName, psi, anatomy::Encoding::int16, anatomy::Rounding::floor);
  s.role = FieldRole::safety;
  s.tissue_class = kNoClass;
  s.margin_mm = psi_margin;
  sdf.fields.push_back(std::move(s));
  res.fields.push_back(FieldReport{kSafetyName, "", FieldRole::safety, psi_margin, psi_members});

  plausibility(res.structures, res.warnings);
  res.files = in.files;
  res.file_hashes = in.hashes;
  res.warnings.insert(res.warnings.begin(), in.warnings.begin(), in.warnings.end());
  res.file_bytes = 160 + 64 * sdf.fields.size() + 4;
  for (const anatomy::SdfField& f : sdf.fields) res.file_bytes += f.nodes() * (f.encoding == anatomy::Encoding::f32 ? 4 : 2);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

ImportResult import_to_file(const LabelTable& t, const std::string& path, const ImportOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  ImportResult r = import_anatomy(t, o);
  if (o.progress) o.progress("write " + path, 0.95);
  anatomy::save_sdf(r.sdf, path);
  r.file_bytes = static_cast<std::size_t>(std::filesystem::file_size(path));
  if (o.progress) o.progress("done", 1.0);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace pcnl::imaging
