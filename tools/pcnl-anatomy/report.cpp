#include "tools/pcnl-anatomy/report.hpp"

#include <cmath>
#include <cstdio>

#include "src/anatomy/sdf_lookup.hpp"
#include "tools/common/cli.hpp"

namespace pcnl::anatomy_tool {

namespace {

using anatomy::Vec3;

const char* role_name(anatomy::FieldRole r) {
  static const char* const k[] = {"obstacle", "target", "entry", "traversed", "safety"};
  return k[static_cast<int>(r)];
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string v3(const Vec3& v, const char* f = "%.2f") { return "(" + fmt(f, v.x()) + ", " + fmt(f, v.y()) + ", " + fmt(f, v.z()) + ")"; }

std::string q(const std::string& s) { return "\"" + cli::json_escape(s) + "\""; }
std::string jv(const Vec3& v) { return "[" + cli::num(v.x()) + "," + cli::num(v.y()) + "," + cli::num(v.z()) + "]"; }
std::string ji(const anatomy::Index3& v) {
  return "[" + std::to_string(v[0]) + "," + std::to_string(v[1]) + "," + std::to_string(v[2]) + "]";
}

Vec3 roi_corner(const imaging::ImportResult& r, bool hi) {
  const anatomy::Index3& lo = r.roi.lo;
  const anatomy::Index3& s = r.roi.size;
  Vec3 m = Vec3::Constant(1e300), M = -m;
  for (int c = 0; c < 8; ++c) {
    const Vec3 p = r.grid.to_lps(Vec3(lo[0] + (c & 1 ? s[0] - 1 : 0), lo[1] + (c & 2 ? s[1] - 1 : 0), lo[2] + (c & 4 ? s[2] - 1 : 0)));
    m = m.cwiseMin(p), M = M.cwiseMax(p);
  }
  return hi ? M : m;
}

}  // namespace

std::string import_text(const anatomy::LabelTable& t, const imaging::ImportResult& r, const std::string& out) {
  std::string s;
  const anatomy::Grid3& g = r.grid;
  const Vec3 h = g.spacing();
  s += "label table  " + t.file + "\n";
  s += "grid         " + std::to_string(g.dims[0]) + " x " + std::to_string(g.dims[1]) + " x " + std::to_string(g.dims[2]) +
       " voxels, spacing " + fmt("%.3f", h[0]) + " x " + fmt("%.3f", h[1]) + " x " + fmt("%.3f", h[2]) + " mm (diagonal " +
       fmt("%.2f", h.norm()) + " mm), first voxel centre " + v3(g.origin) + " mm LPS\n";
  const anatomy::Index3& lo = r.roi.lo;
  const anatomy::Index3& n = r.roi.size;
  s += "ROI          " + std::string(r.whole ? "the whole grid, " : "") + "voxels i " + std::to_string(lo[0]) + "-" +
       std::to_string(lo[0] + n[0] - 1) + ", j " + std::to_string(lo[1]) + "-" + std::to_string(lo[1] + n[1] - 1) + ", k " +
       std::to_string(lo[2]) + "-" + std::to_string(lo[2] + n[2] - 1) + " (" + std::to_string(n[0]) + " x " +
       std::to_string(n[1]) + " x " + std::to_string(n[2]) + " nodes), LPS " + v3(roi_corner(r, false), "%.1f") + " to " +
       v3(roi_corner(r, true), "%.1f") + " mm\n";
  s += "structures\n";
  for (const imaging::StructureReport& x : r.structures) {
    s += "  " + x.name + ": " + x.selector + ", " + anatomy::name(x.tissue) + ", " + anatomy::name(x.role);
    if (x.role == anatomy::Role::obstacle) s += ", margin " + fmt("%.2f", x.margin_mm) + " mm";
    s += ", " + std::to_string(x.voxels) + " voxels";
    if (x.voxels) {
      s += ", " + std::to_string(x.components) + (x.components == 1 ? " component" : " components") + ", LPS " +
           v3(x.lo_mm, "%.1f") + " to " + v3(x.hi_mm, "%.1f") + " mm";
    }
    s += x.field.empty() ? ", no field\n" : ", field \"" + x.field + "\"\n";
  }
  s += "fields\n";
  for (const imaging::FieldReport& f : r.fields) {
    s += "  " + f.name + ": " + (f.tissue.empty() ? std::string("min over obstacles of (phi - margin)") : f.tissue) + ", " +
         role_name(f.role);
    if (f.role == anatomy::FieldRole::obstacle || f.role == anatomy::FieldRole::safety)
      s += ", margin " + fmt("%.2f", f.margin_mm) + " mm" + (f.role == anatomy::FieldRole::safety ? " (largest)" : "");
    s += ", int16 " + std::string(f.role == anatomy::FieldRole::traversed ? "nearest" : "floor");
    std::string m;
    for (const std::string& x : f.members) m += (m.empty() ? "" : ", ") + x;
    s += " [" + m + "]\n";
  }
  s += "file         " + out + ", " + std::to_string(r.file_bytes) + " bytes (" + fmt("%.1f", double(r.file_bytes) / 1048576.0) +
       " MiB), input hash " + anatomy::hex16(r.sdf.input_hash) + ", clamp " + fmt("%.0f", r.sdf.clamp_mm) + " mm\n";
  s += "time         " + fmt("%.2f", r.seconds) + " s\n";
  for (const std::string& w : r.warnings) s += "warning: " + w + "\n";
  return s;
}

std::string import_json(const anatomy::LabelTable& t, const imaging::ImportResult& r, const std::string& out) {
  const anatomy::Grid3& g = r.grid;
  std::string s = "{\"table\":" + q(t.file) + ",\"out\":" + q(out);
  s += ",\"grid\":{\"dims\":" + ji(g.dims) + ",\"spacing_mm\":" + jv(g.spacing()) + ",\"origin_lps_mm\":" + jv(g.origin) +
       ",\"axes_mm\":[" + jv(g.axes.col(0)) + "," + jv(g.axes.col(1)) + "," + jv(g.axes.col(2)) + "]}";
  s += ",\"roi\":{\"whole\":" + std::string(r.whole ? "true" : "false") + ",\"lo_index\":" + ji(r.roi.lo) + ",\"size\":" + ji(r.roi.size) +
       ",\"lo_lps_mm\":" + jv(roi_corner(r, false)) + ",\"hi_lps_mm\":" + jv(roi_corner(r, true)) + "}";
  s += ",\"structures\":[";
  for (std::size_t i = 0; i < r.structures.size(); ++i) {
    const imaging::StructureReport& x = r.structures[i];
    s += std::string(i ? "," : "") + "{\"name\":" + q(x.name) + ",\"selector\":" + q(x.selector) + ",\"file\":" + q(x.file) +
         ",\"class\":" + q(anatomy::name(x.tissue)) + ",\"role\":" + q(anatomy::name(x.role)) + ",\"margin_mm\":" + cli::num(x.margin_mm) +
         ",\"voxels\":" + std::to_string(x.voxels) + ",\"components\":" + std::to_string(x.components);
    if (x.voxels) {
      s += ",\"lo_index\":" + ji(x.lo) + ",\"hi_index\":" + ji(x.hi) + ",\"lo_lps_mm\":" + jv(x.lo_mm) + ",\"hi_lps_mm\":" + jv(x.hi_mm) +
           ",\"centroid_lps_mm\":" + jv(x.centroid_mm);
    }
    s += ",\"field\":" + (x.field.empty() ? std::string("null") : q(x.field)) + "}";
  }
  s += "],\"fields\":[";
  for (std::size_t i = 0; i < r.fields.size(); ++i) {
    const imaging::FieldReport& f = r.fields[i];
    s += std::string(i ? "," : "") + "{\"name\":" + q(f.name) + ",\"class\":" + (f.tissue.empty() ? std::string("null") : q(f.tissue)) +
         ",\"role\":" + q(role_name(f.role)) + ",\"margin_mm\":" + cli::num(f.margin_mm) + ",\"members\":[";
    for (std::size_t k = 0; k < f.members.size(); ++k) s += (k ? "," : "") + q(f.members[k]);
    s += "]}";
  }
  s += "],\"files\":[";
  for (std::size_t i = 0; i < r.files.size(); ++i)
    s += std::string(i ? "," : "") + "{\"file\":" + q(r.files[i]) + ",\"fnv1a\":" + q(anatomy::hex16(r.file_hashes[i])) + "}";
  s += "],\"input_hash\":" + q(anatomy::hex16(r.sdf.input_hash)) + ",\"clamp_mm\":" + cli::num(r.sdf.clamp_mm) +
       ",\"file_bytes\":" + std::to_string(r.file_bytes) + ",\"seconds\":" + cli::num(r.seconds) + ",\"warnings\":[";
  for (std::size_t i = 0; i < r.warnings.size(); ++i) s += (i ? "," : "") + q(r.warnings[i]);
  return s + "]}\n";
}

std::string probe_text(const anatomy::Sdf& sdf, const Vec3& p, const Vec3& typed, bool ras) {
  std::string s;
  if (ras) s += "typed        RAS " + v3(typed, "%.3f") + " mm\n";
  s += "point        LPS " + v3(p, "%.3f") + " mm\n";
  s += "index        " + v3(sdf.grid.to_index(p), "%.3f") + " (continuous, voxel centres at integers)\n";
  const anatomy::SdfSample first = anatomy::SdfLookup(sdf, 0).sample(p);
  if (!first.inside) return s + "inside grid  no (outside the node hull: not clear)\n";
  s += "inside grid  yes\n";
  s += "field                             d_nom [mm]   c_lo [mm]   role\n";
  for (std::size_t i = 0; i < sdf.fields.size(); ++i) {
    const anatomy::SdfSample x = anatomy::SdfLookup(sdf, static_cast<int>(i)).sample(p);
    char b[160];
    std::snprintf(b, sizeof b, "  %-31s %10.3f  %10.3f   %s\n", sdf.fields[i].name.c_str(), x.d_nom, x.c_lo, role_name(sdf.fields[i].role));
    s += b;
  }
  return s + "(negative inside; c_lo is the guaranteed lower bound, d_nom the nominal distance; safety: minus the margin)\n";
}

std::string probe_json(const anatomy::Sdf& sdf, const Vec3& p, const Vec3& typed, bool ras) {
  std::string s = "{\"typed_mm\":" + jv(typed) + ",\"convention\":" + q(ras ? "RAS" : "LPS") + ",\"lps_mm\":" + jv(p) +
                  ",\"index\":" + jv(sdf.grid.to_index(p));
  const bool inside = anatomy::SdfLookup(sdf, 0).sample(p).inside;
  s += ",\"inside_grid\":" + std::string(inside ? "true" : "false");
  std::string d, c;
  for (std::size_t i = 0; i < sdf.fields.size() && inside; ++i) {
    const anatomy::SdfSample x = anatomy::SdfLookup(sdf, static_cast<int>(i)).sample(p);
    d += (i ? "," : "") + q(sdf.fields[i].name) + ":" + cli::num(x.d_nom);
    c += (i ? "," : "") + q(sdf.fields[i].name) + ":" + cli::num(x.c_lo);
  }
  s += inside ? ",\"distance_mm\":{" + d + "},\"c_lo_mm\":{" + c + "}" : ",\"distance_mm\":null,\"c_lo_mm\":null";
  return s + "}\n";
}

}  // namespace pcnl::anatomy_tool
