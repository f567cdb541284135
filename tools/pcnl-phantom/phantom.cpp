// pcnl-phantom's generator (see phantom.hpp).
#include "tools/pcnl-phantom/phantom.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <stdexcept>

#include "src/config/fnv1a.hpp"
#include "src/config/format_text.hpp"
#include "src/parallel/parallel_for.hpp"
#include "tools/imaging/mesh.hpp"
#include "tools/imaging/nifti.hpp"
#include "tools/imaging/nrrd.hpp"

namespace pcnl::phantom {

namespace {

using config::format_text;

constexpr double kDeg = std::numbers::pi / 180.0;

std::string g(double v) { return format_text("%.17g", v); }
/// Short, exact enough for people and TOML: 6 decimals.
std::string f6(double v) {
  std::string s = format_text("%.6f", v);
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s == "-0" ? "0" : s;
}
std::string vec_json(const Vec3& v) { return "[" + g(v.x()) + ", " + g(v.y()) + ", " + g(v.z()) + "]"; }
std::string vec_toml(const Vec3& v) { return "[" + f6(v.x()) + ", " + f6(v.y()) + ", " + f6(v.z()) + "]"; }

std::string points_json(const std::vector<Vec3>& pts) {
  std::string s = "[";
  for (std::size_t i = 0; i < pts.size(); ++i) s += (i ? ", " : "") + vec_json(pts[i]);
  return s + "]";
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  std::string bytes(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)), '\0');
  in.seekg(0);
  if (!in || size < 0 || !in.read(bytes.data(), size)) throw std::runtime_error(path + ": cannot read the file back");
  return bytes;
}

void put_text(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out) throw std::runtime_error(path + ": cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot rename " + tmp + ": " + ec.message());
}

imaging::Mesh to_mesh(const TriMesh& t, const std::string& name) {
  imaging::Mesh m;
  m.vertices = t.vertices;
  m.triangles = t.triangles;
  m.source = name;
  return m;
}

/// Per-label statistics of a plain labelmap.
struct Stats {
  std::size_t voxels = 0;
  Vec3 sum = Vec3::Zero();
};

std::vector<anatomy::Segment> segments(bool layered) {
  std::vector<anatomy::Segment> out;
  for (const LabelInfo& l : label_table()) {
    anatomy::Segment s;
    s.name = l.segment;
    s.id = format_text("Segment_%u", static_cast<unsigned>(l.value));
    s.label_value = l.value;
    s.layer = layered && l.value == kStone ? 1 : 0;
    s.color = l.color;
    s.tags = format_text("pcnl_label:%u|pcnl_class:%s", static_cast<unsigned>(l.value), anatomy::name(l.tissue));
    out.push_back(s);
  }
  return out;
}

}  // namespace

std::vector<Component> components(const anatomy::LabelVolume& v, std::uint16_t value, std::vector<std::int32_t>& mark) {
  const auto& d = v.grid.dims;
  mark.assign(v.values.size(), -1);
  std::vector<Component> out;
  std::vector<std::size_t> stack;
  for (std::size_t n = 0; n < v.values.size(); ++n) {
    if (v.values[n] != value || mark[n] >= 0) continue;
    Component c;
    c.seed = n;
    const auto id = static_cast<std::int32_t>(out.size());
    stack.assign(1, n);
    mark[n] = id;
    while (!stack.empty()) {
      const std::size_t m = stack.back();
      stack.pop_back();
      const auto i = static_cast<std::int64_t>(m % static_cast<std::size_t>(d[0]));
      const auto j = static_cast<std::int64_t>((m / static_cast<std::size_t>(d[0])) % static_cast<std::size_t>(d[1]));
      const auto k = static_cast<std::int64_t>(m / (static_cast<std::size_t>(d[0]) * static_cast<std::size_t>(d[1])));
      ++c.voxels;
      c.centroid += v.grid.to_lps(Vec3(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
      for (int dk = -1; dk <= 1; ++dk)
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) {
            const std::int64_t a = i + di, b = j + dj, cc = k + dk;
            if (a < 0 || b < 0 || cc < 0 || a >= d[0] || b >= d[1] || cc >= d[2]) continue;
            const std::size_t q = v.grid.linear(a, b, cc);
            if (v.values[q] == value && mark[q] < 0) {
              mark[q] = id;
              stack.push_back(q);
            }
          }
    }
    c.centroid /= static_cast<double>(c.voxels);
    c.id = id;
    out.push_back(c);
  }
  std::stable_sort(out.begin(), out.end(), [](const Component& a, const Component& b) { return a.voxels > b.voxels; });
  std::vector<std::int32_t> rank(out.size());
  for (std::size_t r = 0; r < out.size(); ++r) rank[static_cast<std::size_t>(out[r].id)] = static_cast<std::int32_t>(r);
  for (std::int32_t& m : mark)
    if (m >= 0) m = rank[static_cast<std::size_t>(m)];
  return out;
}

std::string variant_name(const Options& o) {
  switch (o.variant) {
    case Variant::standard: return "default";
    case Variant::mm1: return "1mm";
    case Variant::aniso: return "aniso";
    case Variant::oblique: return "oblique";
    case Variant::custom: return "voxel-" + f6(o.voxel_mm);
  }
  return "default";
}

anatomy::Grid3 variant_grid(const Options& o) {
  // The box x ∈ [−170, 30], y ∈ [−80, 120], z ∈ [−120, 80] mm (LPS), first centre half a voxel in.
  const Vec3 lo = kBoxLo, size = kBoxHi - kBoxLo;
  anatomy::Grid3 g;
  Vec3 h(0.8, 0.8, 0.8);
  if (o.variant == Variant::mm1) h = Vec3(1, 1, 1);
  if (o.variant == Variant::aniso) h = Vec3(0.78, 0.78, 2.5);
  if (o.variant == Variant::custom || o.variant == Variant::oblique) h = Vec3::Constant(o.voxel_mm);
  for (int a = 0; a < 3; ++a) g.dims[a] = static_cast<std::int32_t>(std::floor(size[a] / h[a] + 1e-9));
  g.axes = h.asDiagonal();
  g.origin = lo + 0.5 * h;
  if (o.variant == Variant::standard) g.origin = Vec3(-169.6, -79.6, -119.6);
  if (o.variant == Variant::oblique) {
    // The anatomy turned 12° about S and 7° about L in the grid: the grid's axes are turned the
    // other way about the box centre.
    Mat3 rz, rx;
    const double cz = std::cos(12 * kDeg), sz = std::sin(12 * kDeg), cx = std::cos(7 * kDeg), sx = std::sin(7 * kDeg);
    rz << cz, -sz, 0, sz, cz, 0, 0, 0, 1;
    rx << 1, 0, 0, 0, cx, -sx, 0, sx, cx;
    g.axes = (rz * rx).transpose() * h.asDiagonal();
    const Vec3 centre = lo + 0.5 * size;
    const Vec3 mid = 0.5 * Vec3(g.dims[0] - 1, g.dims[1] - 1, g.dims[2] - 1);
    g.origin = centre - g.axes * mid;
  }
  return g;
}

anatomy::LabelVolume sample(const Anatomy& a, const anatomy::Grid3& g, int threads,
                            const std::function<void(double)>& progress, std::vector<std::uint16_t>* under_stone) {
  anatomy::LabelVolume v;
  v.grid = g;
  v.values.assign(g.voxels(), 0);
  if (under_stone) under_stone->assign(g.voxels(), 0);
  parallel::ForOptions opt;
  opt.threads = threads;
  opt.chunk = 1;
  if (progress) opt.progress = progress;
  parallel::parallel_for(static_cast<std::size_t>(g.dims[2]), opt, [&](std::size_t k0, std::size_t k1, int) {
    for (std::size_t k = k0; k < k1; ++k)
      for (std::int32_t j = 0; j < g.dims[1]; ++j)
        for (std::int32_t i = 0; i < g.dims[0]; ++i) {
          const Vec3 p = g.to_lps(Vec3(i, j, static_cast<double>(k)));
          std::uint8_t under = 0;
          const std::size_t n = g.linear(i, j, static_cast<std::int64_t>(k));
          v.values[n] = a.label(p, &under);
          if (under_stone) (*under_stone)[n] = under;
        }
  });
  return v;
}

Result generate(const Options& o) {
  using clock = std::chrono::steady_clock;
  Params base;
  base.retrorenal = o.retrorenal;
  if (o.fat_mm) base.fat_mm = *o.fat_mm;
  if (o.skin_calyx_mm) base.target_skin_calyx_mm = *o.skin_calyx_mm;
  int draw = 0;
  const Anatomy a = make_anatomy(base, o.seed, &draw);
  const Params& p = a.params();
  const anatomy::Grid3 grid = variant_grid(o);
  const std::string variant = variant_name(o);

  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (!std::filesystem::is_directory(o.out)) throw std::runtime_error(o.out + ": cannot create the output folder");
  const auto path = [&](const std::string& name) { return (std::filesystem::path(o.out) / name).string(); };

  Result r;
  r.fat_mm = a.fat_mm();
  r.skin_inside_box = a.fat_mm() <= a.box_fat_limit();
  r.skin_calyx_mm = a.skin_calyx_mm();
  const auto t0 = clock::now();
  std::vector<std::uint16_t> under;
  r.labels = sample(a, grid, o.threads, o.progress, &under);
  const auto t1 = clock::now();
  r.sample_seconds = std::chrono::duration<double>(t1 - t0).count();
  anatomy::LabelVolume& v = r.labels;

  // Statistics.
  std::map<std::uint16_t, Stats> stats;
  for (std::int32_t k = 0; k < grid.dims[2]; ++k)
    for (std::int32_t j = 0; j < grid.dims[1]; ++j)
      for (std::int32_t i = 0; i < grid.dims[0]; ++i) {
        const std::uint16_t x = v.values[grid.linear(i, j, k)];
        if (x == 0) continue;
        Stats& s = stats[x];
        ++s.voxels;
        s.sum += grid.to_lps(Vec3(i, j, k));
      }
  std::vector<std::int32_t> stone_rank;
  const std::vector<Component> stones = components(v, kStone, stone_rank);

  // Labelmaps.
  std::uint64_t seg_hash = 0, nii_hash = 0;
  if (o.nrrd) {
    imaging::NrrdWriteOptions w;
    w.bytes_per_value = 1;
    write_nrrd(v, path("phantom.nrrd"), w);
    r.files.push_back("phantom.nrrd");
    anatomy::LabelVolume s = v;
    s.segments = segments(false);
    write_nrrd(s, path("phantom.seg.nrrd"), w);
    r.files.push_back("phantom.seg.nrrd");
    const std::string bytes = read_all(path("phantom.seg.nrrd"));
    seg_hash = config::fnv1a64(bytes);
    anatomy::LabelVolume l;
    l.grid = grid;
    l.layers = 2;
    l.values.assign(2 * grid.voxels(), 0);
    for (std::size_t n = 0; n < grid.voxels(); ++n) {
      const bool stone = v.values[n] == kStone;
      l.values[2 * n] = stone ? under[n] : v.values[n];
      l.values[2 * n + 1] = stone ? static_cast<std::uint16_t>(kStone) : 0;
    }
    l.segments = segments(true);
    write_nrrd(l, path("phantom-layers.seg.nrrd"), w);
    r.files.push_back("phantom-layers.seg.nrrd");
  }
  if (o.nifti) {
    imaging::NiftiWriteOptions w;
    w.datatype = imaging::NiftiDatatype::uint8;
    nii_hash = imaging::write_nifti(v, path("phantom.nii.gz"), w);
    r.files.push_back("phantom.nii.gz");
    w.version = 2;
    imaging::write_nifti(v, path("phantom-n2.nii"), w);
    r.files.push_back("phantom-n2.nii");
  }

  // Surfaces.
  const std::vector<std::pair<std::string, TriMesh>> meshes = {
      {"kidney_right.stl", kidney_mesh(a)},
      {"rib_right_11.stl", tube_mesh(a.rib(11))},
      {"rib_right_12.stl", tube_mesh(a.rib(12))},
      {"colon.stl", tube_mesh(a.colon())},
  };
  for (const auto& [name, mesh] : meshes) {
    imaging::save_mesh_file(imaging::write_stl_ascii(to_mesh(mesh, name)), path(name));
    r.files.push_back(name);
  }

  // The entry patch over the lower pole: the skin exit of the calyx axis, its height kept 55 mm
  // inside the box so the 50 mm patch stays in the field of view.
  const Vec3 exit = a.skin_exit();
  const Vec3 patch = a.skin_point(exit.x(), exit.y(), std::clamp(exit.z(), -65.0, 15.0));
  const Vec3 patch_n = a.skin_normal(patch);
  // Fiducials on the skin of the right back, at angles about the body's axis (90° = straight
  // back, 180° = the right side) that keep them inside the field of view, spread over ~150 mm.
  struct Fid {
    const char* name;
    double angle_deg, z;
    const char* role;
  };
  const Fid fids[] = {{"F1", 120, 50, "fit"},  {"F2", 150, 50, "fit"},  {"F3", 120, -95, "fit"},
                      {"F4", 150, -95, "fit"}, {"F5", 135, 68, "fit"},  {"C1", 140, -45, "check"}};
  const auto fid_point = [&](const Fid& f) {
    return a.skin_point(p.body_center.x() + std::cos(f.angle_deg * kDeg), p.body_center.y() + std::sin(f.angle_deg * kDeg), f.z);
  };

  // truth.json.
  const Calyx& lp = a.lower_posterior();
  std::string t = "{\n";
  t += "  \"generator\": \"pcnl-phantom\",\n";
  t += format_text("  \"seed\": %llu,\n  \"jitter_draw\": %d,\n", static_cast<unsigned long long>(o.seed), draw);
  t += "  \"variant\": \"" + variant + "\",\n";
  t += std::string("  \"retrorenal\": ") + (o.retrorenal ? "true" : "false") + ",\n";
  t += "  \"frame\": \"LPS\",\n  \"units\": \"mm\",\n  \"patient_position\": \"prone\",\n";
  t += "  \"grid\": {\"dims\": [" + format_text("%d, %d, %d", grid.dims[0], grid.dims[1], grid.dims[2]) +
       "], \"axes_mm\": [" + vec_json(grid.axes.col(0)) + ", " + vec_json(grid.axes.col(1)) + ", " +
       vec_json(grid.axes.col(2)) + "], \"origin_mm\": " + vec_json(grid.origin) + "},\n";
  t += "  \"target_skin_calyx_mm\": " + g(p.target_skin_calyx_mm) + ",\n";
  t += "  \"skin_calyx_mm\": " + g(a.skin_calyx_mm()) + ",\n";
  t += "  \"fat_mm\": " + g(a.fat_mm()) + ",\n";
  t += std::string("  \"skin_inside_box\": ") + (a.fat_mm() <= a.box_fat_limit() ? "true" : "false") + ",\n";
  t += std::string("  \"fat_solved\": ") + (p.fat_mm ? "false" : "true") + ",\n";
  t += "  \"lower_posterior_calyx\": {\"infundibulum_start_mm\": " + vec_json(lp.start) + ", \"cup_center_mm\": " +
       vec_json(lp.cup) + ", \"cup_radius_mm\": " + g(lp.cup_radius) + ", \"axis\": " + vec_json(lp.axis) +
       ", \"axis_from\": \"infundibulum start to cup centre, continued outward (papilla to skin)\", "
       "\"skin_calyx_from\": \"cup centre\", \"skin_point_mm\": " +
       vec_json(exit) + ", \"skin_normal\": " + vec_json(a.skin_normal(exit)) + "},\n";
  t += "  \"entry_patch\": {\"center_mm\": " + vec_json(patch) + ", \"normal\": " + vec_json(patch_n) +
       ", \"radius_mm\": 50},\n";
  // Targets: stones by component rank (largest first: the scenario's stone, stone#2, stone#3).
  struct StoneTruth {
    const char* name;
    Vec3 point;
    const char* point_kind;
  };
  const StoneTruth stone_truth[] = {{"lower posterior calyx stone", a.stone_lower().c, "centre"},
                                    {"pelvis stone", a.stone_pelvis().c, "centre"},
                                    {"branched stone", a.branched()[0].c, "inside (deepest: centre of the largest sphere)"}};
  std::vector<std::string> stone_structure(3);  // per stone_truth entry: "stone", "stone#2", …
  t += "  \"targets\": [\n";
  for (int s = 0; s < 3; ++s) {
    int rank = -1;  // the component holding the voxel nearest the analytic point
    const Vec3 q = grid.to_index(stone_truth[s].point);
    const Vec3 n(std::round(q.x()), std::round(q.y()), std::round(q.z()));
    if ((n.array() >= 0).all() && n.x() < grid.dims[0] && n.y() < grid.dims[1] && n.z() < grid.dims[2])
      rank = stone_rank[grid.linear(static_cast<std::int64_t>(n.x()), static_cast<std::int64_t>(n.y()),
                                    static_cast<std::int64_t>(n.z()))];
    stone_structure[static_cast<std::size_t>(s)] = rank <= 0 ? "stone" : format_text("stone#%d", rank + 1);
    t += std::string("    {\"name\": \"") + stone_truth[s].name + "\", \"kind\": \"stone\", \"point_mm\": " +
         vec_json(stone_truth[s].point) + ", \"point\": \"" + stone_truth[s].point_kind + "\", \"component\": " +
         std::to_string(rank + 1) + "},\n";
  }
  t += "    {\"name\": \"lower posterior calyx\", \"kind\": \"calyx\", \"point_mm\": " + vec_json(lp.cup) +
       ", \"point\": \"cup centre\", \"approach_axis\": " + vec_json(-lp.axis) + "}\n  ],\n";
  t += "  \"stone_components\": [";
  for (std::size_t c = 0; c < stones.size(); ++c)
    t += (c ? ", " : "") + std::string("{\"voxels\": ") + std::to_string(stones[c].voxels) + ", \"centroid_mm\": " +
         vec_json(stones[c].centroid) + "}";
  t += "],\n";
  // Primitives.
  const Mat3 k = a.kidney_frame();
  t += "  \"primitives\": {\n";
  t += "    \"body\": {\"model\": \"elliptic cylinder along z\", \"center_mm\": " + vec_json(p.body_center) +
       ", \"muscle_semi_axes_mm\": [" + g(p.muscle_semi_x) + ", " + g(p.muscle_semi_y) + "], \"fat_mm\": " + g(a.fat_mm()) +
       ", \"skin_mm\": " + g(p.skin_mm) + "},\n";
  t += "    \"kidney\": {\"center_mm\": " + vec_json(p.kidney_center) + ", \"semi_axes_mm\": " + vec_json(p.kidney_semi) +
       ", \"long_axis\": " + vec_json(k.col(0)) + ", \"lateral_axis\": " + vec_json(k.col(1)) + ", \"posterior_axis\": " +
       vec_json(k.col(2)) + ", \"coronal_deg\": " + g(p.coronal_deg) + ", \"sagittal_deg\": " + g(p.sagittal_deg) +
       ", \"hilum_deg\": " + g(p.hilum_deg) + ", \"cortex_mm\": " + g(p.cortex_mm) + ", \"medulla_depth_mm\": " +
       g(p.medulla_depth_mm) + ", \"upper_pole_mm\": " + vec_json(a.kidney_pole(true)) + ", \"lower_pole_mm\": " +
       vec_json(a.kidney_pole(false)) + ", \"local_frame\": \"q = [long lateral posterior]^T (p - center)\"},\n";
  t += "    \"renal_sinus\": {\"center_local_mm\": " + vec_json(p.sinus_center_local) + ", \"semi_axes_mm\": " +
       vec_json(p.sinus_semi) + "},\n";
  t += "    \"renal_pelvis\": {\"center_mm\": " + vec_json(a.pelvis_center()) + ", \"center_local_mm\": " +
       vec_json(p.pelvis_center_local) + ", \"semi_axes_mm\": " + vec_json(p.pelvis_semi) + "},\n";
  t += "    \"ureter\": {\"radius_mm\": " + g(p.ureter_radius) + ", \"points_mm\": " + points_json(a.ureter().points) + "},\n";
  t += "    \"calyces\": [";
  for (std::size_t c = 0; c < a.calyces().size(); ++c) {
    const Calyx& cx = a.calyces()[c];
    t += std::string(c ? ",\n      " : "\n      ") + "{\"label\": " + std::to_string(cx.label) + ", \"segment\": \"" +
         find_label(cx.label)->segment + "\", \"infundibulum_start_mm\": " + vec_json(cx.start) + ", \"capsule_point_mm\": " +
         vec_json(cx.capsule) + ", \"cup_center_mm\": " + vec_json(cx.cup) + ", \"axis\": " + vec_json(cx.axis) +
         ", \"cup_radius_mm\": " + g(cx.cup_radius) + ", \"infundibulum_radius_mm\": " + g(p.infundibulum_radius) + "}";
  }
  t += "],\n";
  t += "    \"stones\": [{\"name\": \"lower posterior calyx stone\", \"center_mm\": " + vec_json(a.stone_lower().c) +
       ", \"radius_mm\": " + g(a.stone_lower().r) + "}, {\"name\": \"pelvis stone\", \"center_mm\": " +
       vec_json(a.stone_pelvis().c) + ", \"radius_mm\": " + g(a.stone_pelvis().r) +
       "}, {\"name\": \"branched stone\", \"spheres\": [";
  for (int s = 0; s < 3; ++s)
    t += std::string(s ? ", " : "") + "{\"center_mm\": " + vec_json(a.branched()[static_cast<std::size_t>(s)].c) +
         ", \"radius_mm\": " + g(a.branched()[static_cast<std::size_t>(s)].r) + "}";
  t += "], \"rod_radius_mm\": " + g(p.branched_rod_radius) + ", \"rods\": \"sphere 1 to 0, sphere 1 to 2\"}],\n";
  const auto bez = [&](const std::array<Vec3, 3>& b) { return points_json({b[0], b[1], b[2]}); };
  t += "    \"ribs\": [{\"name\": \"rib_right_11\", \"bezier_mm\": " + bez(p.rib11) + "}, {\"name\": \"rib_right_12\", \"bezier_mm\": " +
       bez(p.rib12) + "}], \"rib_section_semi_axes_mm\": [" + g(p.rib_semi_major) + ", " + g(p.rib_semi_minor) + "],\n";
  t += "    \"vertebrae\": {\"names\": [\"T11\", \"T12\", \"L1\", \"L2\", \"L3\"], \"body_center_z_mm\": [";
  for (std::size_t n = 0; n < a.vertebra_z().size(); ++n) t += (n ? ", " : "") + g(a.vertebra_z()[n]);
  t += "], \"body_semi_axes_mm\": [" + g(p.vertebra_semi_x) + ", " + g(p.vertebra_semi_y) + "], \"body_height_mm\": " +
       g(p.vertebra_height) + ", \"disc_mm\": " + g(p.disc_height) + ", \"spinous_to_y_mm\": " + g(p.spinous_to_y) +
       ", \"transverse_to_abs_x_mm\": " + g(p.transverse_to_x) + "},\n";
  t += "    \"liver\": {\"center_mm\": " + vec_json(p.liver_center) + ", \"semi_axes_mm\": " + vec_json(p.liver_semi) +
       ", \"minus_kidney_dilated_mm\": " + g(p.liver_kidney_gap) + "},\n";
  t += "    \"colon\": {\"radius_mm\": " + g(p.colon_radius) + ", \"points_mm\": " + points_json(a.colon().points) + "},\n";
  t += "    \"aorta\": {\"axis_xy_mm\": [" + g(p.aorta_xy.x()) + ", " + g(p.aorta_xy.y()) + "], \"radius_mm\": " + g(p.aorta_radius) + "},\n";
  t += "    \"ivc\": {\"axis_xy_mm\": [" + g(p.ivc_xy.x()) + ", " + g(p.ivc_xy.y()) + "], \"radius_mm\": " + g(p.ivc_radius) + "},\n";
  t += "    \"renal_artery\": {\"radius_mm\": " + g(p.artery_radius) + ", \"points_mm\": " + points_json(a.artery().points) + "},\n";
  t += "    \"renal_vein\": {\"radius_mm\": " + g(p.vein_radius) + ", \"points_mm\": " + points_json(a.vein().points) + "},\n";
  t += "    \"lung\": {\"thorax_wall_mm\": " + g(p.thorax_wall_mm) + ", \"medial_x_mm\": " + g(p.lung_medial_x) +
       ", \"dome\": \"z >= max(floor, top - ((x - cx)^2 + (y - cy)^2) / k)\", \"dome_top_z_mm\": " + g(p.dome_top_z) +
       ", \"floor_z_mm\": " + g(p.lung_floor_z) +
       ", \"dome_center_xy_mm\": [" + g(p.dome_center_x) + ", " + g(p.dome_center_y) + "], \"dome_k_mm\": " +
       g(p.dome_curvature_mm) + "},\n";
  t += "    \"pleural_recess\": {\"wedge_mm\": " + g(p.recess_mm) + ", \"down_to_z_mm\": " + g(p.rib12_level_z) + "}\n";
  t += "  },\n";
  t += "  \"fiducials\": [";
  for (std::size_t f = 0; f < std::size(fids); ++f) {
    const Vec3 q = fid_point(fids[f]);
    t += std::string(f ? ", " : "") + "{\"name\": \"" + fids[f].name + "\", \"role\": \"" + fids[f].role +
         "\", \"position_mm\": " + vec_json(q) + ", \"approach\": " + vec_json(a.skin_normal(q)) + "}";
  }
  t += "],\n";
  t += "  \"structures\": [\n";
  for (std::size_t n = 0; n < label_table().size(); ++n) {
    const LabelInfo& l = label_table()[n];
    const auto it = stats.find(l.value);
    const std::size_t cnt = it == stats.end() ? 0 : it->second.voxels;
    const Vec3 c = cnt ? Vec3(it->second.sum / static_cast<double>(cnt)) : Vec3::Zero();
    t += format_text("    {\"label\": %u, \"segment\": \"%s\", \"name\": \"%s\", \"class\": \"%s\", \"voxels\": %zu, ",
                     static_cast<unsigned>(l.value), l.segment, l.name, anatomy::name(l.tissue), cnt) +
         "\"centroid_mm\": " + vec_json(c) + "}" + (n + 1 < label_table().size() ? ",\n" : "\n");
  }
  t += "  ]\n}\n";
  put_text(path("truth.json"), t);
  r.files.push_back("truth.json");

  // phantom.toml: the planning scenario in the image frame.
  const bool seg = o.nrrd;
  const std::string map_file = seg ? "phantom.seg.nrrd" : "phantom.nii.gz";
  std::string s;
  s += "# Generated by pcnl-phantom (specs/imaging-anatomy.md §5): the synthetic right-kidney patient, prone.\n";
  s += "# Image frame (LPS mm of the labelmap's header). Do not edit: regenerate.\n\n";
  s += "[scenario]\nname = \"synthetic phantom\"\n";
  s += format_text("description = \"right-kidney phantom, patient prone, skin-to-calyx %s mm, fat %s mm, generated by "
                   "pcnl-phantom seed %llu variant %s%s\"\n\n",
                   f6(a.skin_calyx_mm()).c_str(), f6(a.fat_mm()).c_str(), static_cast<unsigned long long>(o.seed),
                   variant.c_str(), o.retrorenal ? " retrorenal" : "");
  s += "[frame]\nname = \"image\"\nconvention = \"LPS\"\n\n";
  s += "[imaging]\nlabelmaps = [\"" + map_file + "\"]   # relative to this file\n";
  s += "sdf_file = \"phantom.sdf\"           # built by `pcnl-anatomy import`\n";
  s += "roi_margin_mm = 20\nclamp_mm = 40\nignore = []\n\n";
  s += "[imaging.fnv1a]\n\"" + map_file + "\" = \"" + format_text("%016llx", static_cast<unsigned long long>(seg ? seg_hash : nii_hash)) + "\"\n\n";
  s += "[tool]\nname = \"18G needle\"\nradius_mm = 0.64\nmin_bend_radius_mm = 150\n\n";
  s += "[skin]                              # with [entry_patch]: the skin's mechanics only\n";
  s += "stiffness_n_per_mm = 0.6\nmax_stretch_mm = 6\nmax_entry_angle_deg = 45\n\n";
  s += "[margins_mm]\nbone = 5\norgan = 3\nvessel = 4\ntissue_surface = 2\nbowel = 4\ncollecting_system = 2\n\n";
  s += "[planner]\ncontrol_points = 3\ncorridor_radius_mm = 30\nsamples = 100\ninfluence_mm = 15\npopulation = 200\n"
       "generations = 250\nseed = 1\n\n";
  for (const LabelInfo& l : label_table()) {
    s += "[[structure]]\nname = \"" + std::string(l.name) + "\"\n";
    s += seg ? "segment = \"" + std::string(l.segment) + "\"\n" : format_text("label = %u\n", static_cast<unsigned>(l.value));
    s += "class = \"" + std::string(anatomy::name(l.tissue)) + "\"\n";
    if (*l.role) s += "role = \"" + std::string(l.role) + "\"\n";
    s += "\n";
  }
  for (int st = 0; st < 3; ++st) {
    // The pelvis stone sits inside the pelvis, an obstacle (collecting system, margin 2 mm): it is
    // no target for a percutaneous tract planned against the pelvis; truth.json keeps it.
    if (std::string(stone_truth[st].name) == "pelvis stone") continue;
    s += "[[target]]\nname = \"" + std::string(stone_truth[st].name) + "\"\nkind = \"stone\"\nfrom_structure = \"" +
         stone_structure[static_cast<std::size_t>(st)] + "\"\npoint = \"" + (st == 2 ? "deepest" : "centroid") + "\"\n\n";
  }
  s += "[[target]]\nname = \"lower posterior calyx\"\nkind = \"calyx\"\nfrom_structure = \"calyx lower posterior\"\n"
       "point = \"deepest\"\napproach = \"infundibulum\"\nmax_approach_deg = 25\n\n";
  s += "[entry_patch]\nfrom_structure = \"body\"\ncenter_mm = " + vec_toml(patch) + "\nradius_mm = 50\n\n";
  s += "[[entry]]                           # the lower posterior calyx's axis on the skin\nname = \"subcostal\"\n"
       "position_mm = " + vec_toml(exit) + "\n\n";
  for (const Fid& f : fids) {
    const Vec3 q = fid_point(f);
    s += "[[fiducial]]\nname = \"" + std::string(f.name) + "\"\nposition_mm = " + vec_toml(q) + "\nrole = \"" + f.role +
         "\"\napproach = " + vec_toml(a.skin_normal(q)) + "\n\n";
  }
  s.pop_back();
  put_text(path("phantom.toml"), s);
  r.files.push_back("phantom.toml");
  r.write_seconds = std::chrono::duration<double>(clock::now() - t1).count();
  return r;
}

}  // namespace pcnl::phantom
