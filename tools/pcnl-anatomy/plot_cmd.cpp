#include "tools/pcnl-anatomy/plot_cmd.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "src/anatomy/label_table.hpp"
#include "src/anatomy/sdf.hpp"
#include "src/anatomy/sdf_lookup.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "tools/common/plot.hpp"
#include "tools/imaging/import_inputs.hpp"

namespace pcnl::anatomy_tool {

const char* const kPlotUsage = R"(usage:
  pcnl-anatomy plot SCENARIO --out PNG [--path PATH.toml] [--target NAME] [--view supine|prone]
                    [--half-width-mm W]

Slices of the scenario's labelmaps (its [imaging] files, read through its label table) through
the target: axial, coronal and sagittal, axis-aligned in LPS at the finest voxel spacing, each
pixel the label of the nearest voxel centre (labels are never interpolated), coloured by the
segment colours of a .seg.nrrd or by class, named in the legend. With --path (a pcnl-plan path
file of this scenario) the path is drawn over them (solid within 2 mm of a plane, dashed beyond),
a fourth plane passes through its entry, target and closest approach, and the closest approach is
marked with its clearance against margin + tool radius + grid allowance. Edge letters (R/L, A/P,
S/I) come from the plotted axes: radiological convention, axial seen from the feet; --view prone
turns the axial 180 degrees (posterior up, as the surgeon stands).
  --target NAME       the target the slices pass through (default: the path's, else the first)
  --half-width-mm W   each plane spans +-W mm about the target, 10 to 300 (default 90, or the
                      whole path and 10 mm)
)";

namespace {

using anatomy::Vec3;
namespace det = imaging::detail;

std::string json_vec(const Vec3& v) {
  char b[128];
  std::snprintf(b, sizeof b, "[%.9g, %.9g, %.9g]", v.x(), v.y(), v.z());
  return b;
}

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) >= 0x20) o += c;
  }
  return o + "\"";
}

/// The class palette for structures without a segment colour.
std::array<double, 3> class_colour(anatomy::TissueClass c) {
  switch (c) {
    case anatomy::TissueClass::bone: return {0.85, 0.82, 0.70};
    case anatomy::TissueClass::organ: return {0.72, 0.45, 0.30};
    case anatomy::TissueClass::vessel: return {0.80, 0.15, 0.15};
    case anatomy::TissueClass::tissue_surface: return {0.55, 0.75, 0.90};
    case anatomy::TissueClass::bowel: return {0.60, 0.50, 0.20};
    case anatomy::TissueClass::collecting_system: return {0.95, 0.90, 0.30};
    case anatomy::TissueClass::stone: return {0.15, 0.15, 0.15};
    case anatomy::TissueClass::kidney: return {0.85, 0.55, 0.55};
    case anatomy::TissueClass::body: return {0.95, 0.85, 0.75};
    default: return {0.97, 0.92, 0.80};
  }
}

struct Plane {
  std::string name, file;
  Vec3 center, du, dv;  ///< LPS: the target; per column (screen right) and per row (screen up) [mm]
  int half = 0;         ///< pixels each side of the centre
};

}  // namespace

int plot_cmd(const std::string& scenario, const cli::Args& a) {
  const std::optional<std::string> scen_file = scenario;
  const auto out = a.value("out");
  if (!out) throw cli::UsageError("plot: --out PNG is required");
  const std::string view = a.value_or("view", "supine");
  if (view != "supine" && view != "prone") throw cli::UsageError("--view: expected supine or prone, found '" + view + "'");
  const bool half_given = a.value("half-width-mm").has_value();
  double half_mm = a.quantity_or("half-width-mm", cli::Dim::length, 0.090, {0.010, 0.300}) * 1e3;

  const plan::Scenario s = plan::load_scenario(*scen_file);
  if (!s.sdf) throw cli::UsageError("plot: " + *scen_file + " has no [imaging]: nothing to slice (pcnl-plan plot draws convex scenarios)");
  const anatomy::LabelTable table = anatomy::load_label_table(*scen_file);
  std::vector<Vec3> path;
  std::string target_name = a.value_or("target", "");
  plan::PlannedPath pp;
  const bool has_path = a.value("path").has_value();
  if (has_path) {
    pp = plan::load_path_file(*a.value("path"), s);
    path = plan::sample_path(pp.control, 400);
    if (target_name.empty()) target_name = pp.target;
  }
  if (target_name.empty()) target_name = s.targets.front().name;
  const int ti = s.target_index(target_name);
  if (ti < 0) throw cli::UsageError("--target: no target \"" + target_name + "\" in " + *scen_file);
  const Vec3 target = s.targets[static_cast<std::size_t>(ti)].position * 1e3;
  if (!half_given)  // the whole path in view
    for (const Vec3& p : path) half_mm = std::max(half_mm, (p * 1e3 - target).norm() + 10.0);

  // The labels: each voxel's structure (the last in table order that holds it: a stone over its calyx).
  det::Inputs in = det::read_inputs(table, {});
  const anatomy::Grid3& g = in.grid;
  const std::size_t n = g.voxels();
  std::vector<std::int16_t> label(n, -1);
  for (std::size_t k = 0; k < table.structures.size(); ++k) {
    const det::Planes planes = det::planes_for(in, {static_cast<int>(k)});
    for (std::size_t v = 0; v < n; ++v)
      if (det::contains(in, planes, v)) label[v] = static_cast<std::int16_t>(k);
  }
  // Segment colours where the structure is a segment of a .seg.nrrd.
  std::vector<std::array<double, 3>> colour(table.structures.size());
  for (std::size_t k = 0; k < table.structures.size(); ++k) {
    const anatomy::ImagedStructure& st = table.structures[k];
    colour[k] = class_colour(st.tissue);
    if (st.sel.kind != anatomy::LabelSelector::Kind::segment && st.sel.kind != anatomy::LabelSelector::Kind::segment_id) continue;
    for (const anatomy::LabelVolume& vol : in.volumes)
      for (const anatomy::Segment& seg : vol.segments)
        if ((st.sel.kind == anatomy::LabelSelector::Kind::segment ? seg.name : seg.id) == st.sel.segment) colour[k] = seg.color;
  }

  // The planes: axis-aligned in LPS at the finest spacing; column → screen right, row → up.
  const double h = g.spacing().minCoeff();
  const int half = static_cast<int>(std::ceil(half_mm / h));
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  std::vector<Plane> planes;
  if (view == "prone") planes.push_back({"axial (prone: from the feet, turned 180°)", "axial.i16", target, -X * h, Y * h, half});
  else planes.push_back({"axial (from the feet)", "axial.i16", target, X * h, -Y * h, half});
  planes.push_back({"coronal (from the front)", "coronal.i16", target, X * h, Z * h, half});
  planes.push_back({"sagittal (anterior left)", "sagittal.i16", target, Y * h, Z * h, half});

  // The closest approach along the path: the obstacle field with the least d_nom − margin.
  Vec3 closest = Vec3::Zero();
  std::string note;
  if (has_path) {
    double best = std::numeric_limits<double>::infinity();
    int best_field = -1;
    for (std::size_t f = 0; f < s.sdf->fields.size(); ++f) {
      const anatomy::SdfField& fi = s.sdf->fields[f];
      if (fi.role != anatomy::FieldRole::obstacle) continue;
      const anatomy::SdfLookup look(*s.sdf, static_cast<int>(f));
      double margin = 0;
      for (const plan::Structure& st : s.structures)
        if (st.imaged && st.field == static_cast<int>(f)) margin = std::max(margin, st.margin * 1e3);
      for (const Vec3& p : path) {
        const anatomy::SdfSample v = look.sample(p * 1e3);
        if (v.inside && v.d_nom - margin < best) best = v.d_nom - margin, best_field = static_cast<int>(f), closest = p * 1e3;
      }
    }
    if (best_field >= 0) {
      const anatomy::SdfField& fi = s.sdf->fields[static_cast<std::size_t>(best_field)];
      const anatomy::SdfSample v = anatomy::SdfLookup(*s.sdf, best_field).sample(closest);
      double margin = 0;
      for (const plan::Structure& st : s.structures)
        if (st.imaged && st.field == best_field) margin = std::max(margin, st.margin * 1e3);
      const double allowance = v.d_nom - v.c_lo;
      char b[200];
      std::snprintf(b, sizeof b, "%s: %.2f mm %s margin %.3g + tool %.2f + grid %.2f", fi.name.c_str(), v.d_nom,
                    v.d_nom >= margin + s.tool.radius * 1e3 + allowance ? "≥" : "<", margin, s.tool.radius * 1e3, allowance);
      note = b;
      // The path plane through entry, target and the closest approach.
      const Vec3 e = path.front() * 1e3, t = path.back() * 1e3;
      const Vec3 u = (t - e).normalized();
      Vec3 w = closest - e - (closest - e).dot(u) * u;
      if (w.norm() < 1e-3) w = u.unitOrthogonal();
      w.normalize();
      planes.push_back({"path plane (entry, target, closest approach)", "path.i16", target, u * h, w * h, half});
    }
  }

  cli::Plot plot("pcnl-anatomy", "tools/pcnl-anatomy/plot_slices.py");
  if (!plot.available()) return 1;
  std::string planes_json;
  for (const Plane& p : planes) {
    const int w = 2 * p.half + 1;
    std::vector<std::int16_t> img(static_cast<std::size_t>(w) * static_cast<std::size_t>(w), -1);
    const Vec3 origin = p.center - p.half * p.du - p.half * p.dv;
    for (int r = 0; r < w; ++r)
      for (int c = 0; c < w; ++c) {
        const Vec3 x = g.to_index(origin + c * p.du + r * p.dv);
        const long i = std::lround(x.x()), j = std::lround(x.y()), k = std::lround(x.z());
        if (i < 0 || j < 0 || k < 0 || i >= g.dims[0] || j >= g.dims[1] || k >= g.dims[2]) continue;
        img[static_cast<std::size_t>(r) * static_cast<std::size_t>(w) + static_cast<std::size_t>(c)] = label[g.linear(i, j, k)];
      }
    std::ofstream f(plot.data_file(p.file), std::ios::binary);
    for (const std::int16_t v : img) {
      const auto u = static_cast<std::uint16_t>(v);
      const char le[2] = {static_cast<char>(u & 0xff), static_cast<char>(u >> 8)};
      f.write(le, 2);
    }
    if (!planes_json.empty()) planes_json += ",\n";
    planes_json += "{\"name\": " + json_str(p.name) + ", \"width\": " + std::to_string(w) + ", \"height\": " + std::to_string(w) +
                   ", \"file\": " + json_str(p.file) + ", \"origin_mm\": " + json_vec(origin) + ", \"du_mm\": " + json_vec(p.du) +
                   ", \"dv_mm\": " + json_vec(p.dv) + ", \"center_mm\": " + json_vec(p.center) + "}";
  }
  std::string legend;
  for (std::size_t k = 0; k < table.structures.size(); ++k) {
    const anatomy::ImagedStructure& st = table.structures[k];
    if (!legend.empty()) legend += ",\n";
    char rgb[80];
    std::snprintf(rgb, sizeof rgb, "[%.4f, %.4f, %.4f]", colour[k][0], colour[k][1], colour[k][2]);
    legend += "{\"index\": " + std::to_string(k) + ", \"name\": " + json_str(st.name) + ", \"class\": " + json_str(anatomy::name(st.tissue)) +
              ", \"role\": " + json_str(anatomy::name(st.role)) + ", \"rgb\": " + rgb + "}";
  }
  {
    std::ofstream j(plot.data_file("slices.json"));
    j << "{\"title\": " << json_str(s.name + ": " + *scen_file + (has_path ? ", path " + *a.value("path") : "")) << ", \"view\": "
      << json_str(view) << ",\n\"planes\": [" << planes_json << "],\n\"legend\": [" << legend << "]}\n";
  }
  if (has_path) {
    std::ofstream p(plot.data_file("path.csv"));
    p << "x_mm,y_mm,z_mm\n";
    for (const Vec3& q : path) p << cli::num(q.x() * 1e3) << ',' << cli::num(q.y() * 1e3) << ',' << cli::num(q.z() * 1e3) << '\n';
  }
  {
    std::ofstream m(plot.data_file("marks.csv"));
    m << "kind,name,x_mm,y_mm,z_mm,note\n";
    auto row = [&](const char* kind, const std::string& name, const Vec3& q, const std::string& text) {
      std::string clean = text;
      std::replace(clean.begin(), clean.end(), ',', ';');
      m << kind << ',' << name << ',' << cli::num(q.x()) << ',' << cli::num(q.y()) << ',' << cli::num(q.z()) << ',' << clean << '\n';
    };
    row("target", target_name, target, "");
    if (has_path) {
      row("entry", pp.entry, path.front() * 1e3, "");
      if (!note.empty()) row("closest", "closest approach", closest, note);
    }
  }
  cli::make_directories(std::filesystem::path(*out).parent_path().empty() ? "." : std::filesystem::path(*out).parent_path().string());
  const cli::Plot::Outcome o = plot.run({plot.data_dir(), *out});
  if (o != cli::Plot::Outcome::drawn) return 1;
  if (!note.empty()) std::printf("closest approach: %s\n", note.c_str());
  return 0;
}

}  // namespace pcnl::anatomy_tool
