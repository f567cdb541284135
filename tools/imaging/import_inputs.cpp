#include "tools/imaging/import_inputs.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>

#include "tools/imaging/mesh.hpp"
#include "tools/imaging/nifti.hpp"
#include "tools/imaging/nrrd.hpp"
#include "tools/imaging/rasterize.hpp"

namespace pcnl::imaging::detail {

namespace {

using anatomy::Grid3;
using anatomy::ImagedStructure;
using anatomy::LabelSelector;
using anatomy::LabelTable;
using anatomy::LabelVolume;
using anatomy::Role;
using anatomy::Vec3;

constexpr std::size_t kValues = 65536;
constexpr double kAxisTolMm = 1e-6, kOriginTolMm = 1e-4;  // §1.4

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}
bool ends_with(const std::string& s, const char* suffix) {
  const std::string t = suffix;
  return s.size() >= t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0;
}
bool is_mesh_file(const std::string& f) {
  const std::string l = lower(f);
  return ends_with(l, ".stl") || ends_with(l, ".obj");
}

std::string dims_text(const anatomy::Index3& d) {
  return std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]);
}

LabelVolume read_labelmap(const std::string& path, NiftiXform xform, std::vector<std::string>& warnings) {
  const std::string l = lower(path);
  if (ends_with(l, ".nrrd") || ends_with(l, ".nhdr")) {
    NrrdImage im = read_nrrd(path);
    warnings.insert(warnings.end(), im.warnings.begin(), im.warnings.end());
    return std::move(im.volume);
  }
  if (ends_with(l, ".nii") || ends_with(l, ".nii.gz") || ends_with(l, ".hdr") || ends_with(l, ".img")) {
    NiftiImage im = read_nifti(path, xform);
    warnings.insert(warnings.end(), im.warnings.begin(), im.warnings.end());
    return std::move(im.volume);
  }
  throw ImportError(path + ": file: expected a labelmap (.nrrd, .nhdr, .seg.nrrd, .nii, .nii.gz, .hdr) or, for a mask, "
                           ".stl or .obj, found another name");
}

/// §1.4: one grid for every file.
void check_grid(const Grid3& ref, const std::string& ref_name, const Grid3& g, const std::string& name) {
  const std::string hint = "; resample onto a common reference in Slicer";
  if (g.dims != ref.dims) {
    throw ImportError(name + ": grid: expected the dimensions of " + ref_name + " (" + dims_text(ref.dims) + "), found " +
                      dims_text(g.dims) + hint);
  }
  const double da = (g.axes - ref.axes).cwiseAbs().maxCoeff();
  if (!(da <= kAxisTolMm)) {
    char b[64];
    std::snprintf(b, sizeof b, "%.3g", da);
    throw ImportError(name + ": grid: expected the axis vectors of " + ref_name + " within 1e-6 mm, found them " + b +
                      " mm apart" + hint);
  }
  const double dor = (g.origin - ref.origin).norm();
  if (!(dor <= kOriginTolMm)) {
    char b[64];
    std::snprintf(b, sizeof b, "%.3g", dor);
    auto six = [](const Vec3& p) {
      char t[128];
      std::snprintf(t, sizeof t, "(%.6f, %.6f, %.6f) mm", p.x(), p.y(), p.z());
      return std::string(t);
    };
    throw ImportError(name + ": grid: expected the origin of " + ref_name + " " + six(ref.origin) + " within 1e-4 mm, found " +
                      six(g.origin) + ", " + b + " mm away" + hint);
  }
}

void check_pin(const LabelTable& t, const std::string& file, std::uint64_t found) {
  for (const auto& p : t.imaging.fnv1a) {
    if (p.path != file || p.hash == found) continue;
    throw ImportError(file + ": fnv1a: expected " + anatomy::hex16(p.hash) + " (pinned in " + t.file + " [imaging.fnv1a] \"" +
                      p.key + "\"), found " + anatomy::hex16(found) + ": the file changed");
  }
}

int volume_of(const LabelTable& t, const Inputs& in, const ImagedStructure& s) {
  if (s.sel.kind == LabelSelector::Kind::file) {
    const auto it = std::find(in.files.begin(), in.files.end(), s.sel.file);
    return static_cast<int>(it - in.files.begin());
  }
  const auto& maps = t.imaging.labelmaps;
  if (maps.empty()) table_fail(t, s, "", "expected a labelmap ([imaging] labelmaps or LABELMAP on the command line), found none");
  if (s.sel.labelmap.empty()) {
    if (maps.size() > 1) table_fail(t, s, "labelmap", "expected labelmap = naming one of the " + std::to_string(maps.size()) + " labelmaps");
    return 0;
  }
  const auto it = std::find(maps.begin(), maps.end(), s.sel.labelmap);
  if (it == maps.end()) table_fail(t, s, "labelmap", "expected one of [imaging] labelmaps, found \"" + s.sel.labelmap + "\"");
  return static_cast<int>(it - maps.begin());
}

Binding bind(const LabelTable& t, const Inputs& in, const ImagedStructure& s) {
  Binding b;
  b.volume = volume_of(t, in, s);
  const LabelVolume& v = in.volumes[static_cast<std::size_t>(b.volume)];
  const LabelSelector& sel = s.sel;
  switch (sel.kind) {
    case LabelSelector::Kind::file: b.nonzero = true; break;
    case LabelSelector::Kind::label:
      b.value = static_cast<std::uint16_t>(sel.label);
      b.layer = sel.layer;
      if (sel.layer >= v.layers)
        table_fail(t, s, "layer", "expected a layer of " + v.source + " (0 to " + std::to_string(v.layers - 1) + "), found " +
                                      std::to_string(sel.layer));
      break;
    case LabelSelector::Kind::segment:
    case LabelSelector::Kind::segment_id: {
      const bool by_name = sel.kind == LabelSelector::Kind::segment;
      const char* key = by_name ? "segment" : "segment_id";
      if (v.segments.empty())
        table_fail(t, s, key, "expected a .seg.nrrd with segments, found " + v.source + " without Segment keys (use label =)");
      std::vector<const anatomy::Segment*> hits;
      std::string all;
      for (const anatomy::Segment& g : v.segments) {
        if ((by_name ? g.name : g.id) == sel.segment) hits.push_back(&g);
        all += (all.empty() ? "\"" : ", \"") + (by_name ? g.name : g.id) + "\"";
      }
      if (hits.empty())
        table_fail(t, s, key, "expected a segment " + std::string(by_name ? "named" : "with ID") + " \"" + sel.segment + "\" in " +
                                  v.source + " (it has " + all + "), found none");
      if (hits.size() > 1)
        table_fail(t, s, key, "expected one segment named \"" + sel.segment + "\" in " + v.source + ", found " +
                                  std::to_string(hits.size()) + " (use segment_id =)");
      b.value = hits[0]->label_value;
      b.layer = hits[0]->layer;
      break;
    }
  }
  return b;
}

}  // namespace

void table_fail(const LabelTable& table, const ImagedStructure& s, const std::string& key, const std::string& message) {
  throw ImportError(table.file + ":" + std::to_string(s.line) + ": " + s.key + (key.empty() ? "" : "." + key) + " (\"" + s.name +
                    "\"): " + message);
}

std::string lps_text(const Vec3& p) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.2f, %.2f, %.2f) mm", p.x(), p.y(), p.z());
  return b;
}

Inputs read_inputs(const LabelTable& t, const ImportProgress& progress) {
  Inputs in;
  const NiftiXform xform = parse_nifti_xform(t.imaging.nifti_xform);
  in.files = anatomy::input_files(t);
  std::vector<std::string> mesh_space(in.files.size());
  in.mask_file.assign(in.files.size(), false);
  for (const ImagedStructure& s : t.structures) {
    if (s.sel.kind != LabelSelector::Kind::file) continue;
    const auto i = static_cast<std::size_t>(std::find(in.files.begin(), in.files.end(), s.sel.file) - in.files.begin());
    if (i >= t.imaging.labelmaps.size()) in.mask_file[i] = true;
    mesh_space[i] = s.sel.mesh_space;
  }
  if (in.files.empty()) throw ImportError(t.file + ": imaging.labelmaps: expected a labelmap or a mask file, found none");
  // The reference grid: the first labelmap-format file.
  std::size_t ref = in.files.size();
  for (std::size_t i = 0; i < in.files.size() && ref == in.files.size(); ++i)
    if (!is_mesh_file(in.files[i])) ref = i;
  if (ref == in.files.size())
    throw ImportError(in.files[0] + ": file: expected a labelmap to give the grid, found only surface meshes");
  in.volumes.resize(in.files.size());
  in.hashes.resize(in.files.size());
  std::vector<std::size_t> order{ref};
  for (std::size_t i = 0; i < in.files.size(); ++i)
    if (i != ref) order.push_back(i);
  for (std::size_t n = 0; n < order.size(); ++n) {
    const std::size_t i = order[n];
    const std::string& f = in.files[i];
    if (progress) progress("read " + f, 0.25 * double(n) / double(order.size()));
    if (is_mesh_file(f)) {
      const Mesh m = read_mesh(f, mesh_space[i]);
      check_pin(t, f, m.fnv1a);
      in.volumes[i] = rasterize(m, in.grid, 1);
      in.hashes[i] = m.fnv1a;
      continue;
    }
    LabelVolume v = read_labelmap(f, xform, in.warnings);
    check_pin(t, f, v.fnv1a);
    if (n == 0) in.grid = v.grid;
    else check_grid(in.grid, in.files[ref], v.grid, f);
    in.hashes[i] = v.fnv1a;
    in.volumes[i] = std::move(v);
  }
  for (const ImagedStructure& s : t.structures) in.bindings.push_back(bind(t, in, s));
  return in;
}

Planes planes_for(const Inputs& in, const std::vector<int>& structures) {
  Planes out;
  auto plane = [&](int vol, int layer) -> Plane& {
    for (Plane& p : out)
      if (p.volume == vol && p.layer == layer) return p;
    out.push_back(Plane{vol, layer, std::vector<std::uint8_t>(kValues, 0)});
    return out.back();
  };
  for (const int s : structures) {
    const Binding& b = in.bindings[static_cast<std::size_t>(s)];
    const int layers = in.volumes[static_cast<std::size_t>(b.volume)].layers;
    for (int l = 0; l < layers; ++l) {
      if (b.layer >= 0 && l != b.layer) continue;
      Plane& p = plane(b.volume, l);
      if (b.nonzero) std::fill(p.lut.begin() + 1, p.lut.end(), std::uint8_t{1});
      else p.lut[b.value] = 1;
    }
  }
  return out;
}

}  // namespace pcnl::imaging::detail
