// Stage 2 of the importer (tools/imaging/import.hpp): what the voxels say about the label table —
// unmapped values, empty structures, targets overlapping obstacles — and each structure's
// figures for the report (voxels, box, centroid, 26-connected components).
#include <algorithm>
#include <cstdio>
#include <deque>

#include "tools/imaging/import_inputs.hpp"

namespace pcnl::imaging::detail {

namespace {

using anatomy::ImagedStructure;
using anatomy::LabelSelector;
using anatomy::LabelTable;
using anatomy::LabelVolume;
using anatomy::Role;
using anatomy::Vec3;

constexpr std::size_t kValues = 65536;

std::string selector_text(const ImagedStructure& s) {
  const LabelSelector& sel = s.sel;
  switch (sel.kind) {
    case LabelSelector::Kind::label:
      return "label " + std::to_string(sel.label) + (sel.layer >= 0 ? " layer " + std::to_string(sel.layer) : "");
    case LabelSelector::Kind::segment: return "segment \"" + sel.segment + "\"";
    case LabelSelector::Kind::segment_id: return "segment_id \"" + sel.segment + "\"";
    case LabelSelector::Kind::file: return "file " + sel.file;
  }
  return "";
}

/// Every value present in a labelmap is mapped (by a structure of any role), ignored, or 0.
void check_unmapped(const LabelTable& t, const Inputs& in) {
  std::vector<int> all(t.structures.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const Planes mapped = planes_for(in, all);
  std::vector<std::uint8_t> ignored(kValues, 0);
  for (const int v : t.imaging.ignore) ignored[static_cast<std::size_t>(v)] = 1;
  for (std::size_t vi = 0; vi < in.volumes.size(); ++vi) {
    if (in.mask_file[vi]) continue;
    const LabelVolume& v = in.volumes[vi];
    const std::size_t n = v.grid.voxels();
    for (int l = 0; l < v.layers; ++l) {
      const std::uint8_t* lut = nullptr;
      for (const Plane& p : mapped)
        if (p.volume == static_cast<int>(vi) && p.layer == l) lut = p.lut.data();
      std::vector<std::size_t> count(kValues, 0), first(kValues, 0);
      for (std::size_t k = 0; k < n; ++k) {
        const std::uint16_t x = v.values[static_cast<std::size_t>(l) + static_cast<std::size_t>(v.layers) * k];
        if (count[x]++ == 0) first[x] = k;
      }
      std::string list;
      int unmapped = 0;
      for (std::size_t x = 1; x < kValues; ++x) {
        if (!count[x] || ignored[x] || (lut && lut[x])) continue;
        if (++unmapped > 20) continue;  // the first 20 are listed
        const std::size_t k = first[x];
        const auto nx = static_cast<std::size_t>(v.grid.dims[0]), ny = static_cast<std::size_t>(v.grid.dims[1]);
        const Vec3 idx(double(k % nx), double((k / nx) % ny), double(k / (nx * ny)));
        std::string seg;
        for (const anatomy::Segment& g : v.segments)
          if (g.label_value == x && g.layer == l) seg = " (segment \"" + g.name + "\")";
        list += "\n  value " + std::to_string(x) + seg + (v.layers > 1 ? " layer " + std::to_string(l) : "") + ": " +
                std::to_string(count[x]) + " voxels, e.g. at LPS " + lps_text(v.grid.to_lps(idx));
      }
      if (unmapped > 0) {
        throw ImportError(v.source + ": labels: expected every value mapped by a [[structure]] of " + t.file +
                          " or listed in [imaging] ignore, found " + std::to_string(unmapped) + " unmapped" +
                          (unmapped > 20 ? " (the first 20 listed)" : "") + ":" + list);
      }
    }
  }
}

/// A voxel in a target and an obstacle cannot be both reached and avoided.
void check_overlap(const LabelTable& t, const Inputs& in) {
  std::vector<int> targets, obstacles;
  for (std::size_t i = 0; i < t.structures.size(); ++i) {
    if (t.structures[i].role == Role::target) targets.push_back(static_cast<int>(i));
    if (t.structures[i].role == Role::obstacle) obstacles.push_back(static_cast<int>(i));
  }
  if (targets.empty() || obstacles.empty()) return;
  {
    const Planes pt = planes_for(in, targets), po = planes_for(in, obstacles);
    bool any = false;
    const std::size_t n = in.grid.voxels();
    for (std::size_t k = 0; k < n && !any; ++k) any = contains(in, pt, k) && contains(in, po, k);
    if (!any) return;
  }
  for (const int a : targets) {
    const Planes pa = planes_for(in, {a});
    for (const int b : obstacles) {
      const Planes pb = planes_for(in, {b});
      std::size_t both = 0;
      const std::size_t n = in.grid.voxels();
      for (std::size_t k = 0; k < n; ++k) both += contains(in, pa, k) && contains(in, pb, k);
      if (both == 0) continue;
      const ImagedStructure& sa = t.structures[static_cast<std::size_t>(a)];
      const ImagedStructure& sb = t.structures[static_cast<std::size_t>(b)];
      table_fail(t, sb, "role", "expected an obstacle disjoint from the target \"" + sa.name + "\" (" + sa.key + "), found " +
                                    std::to_string(both) + " voxels in both (overlapping layers or files)");
    }
  }
}

/// Voxels, box, centroid and 26-connected components of one structure.
void measure(const Inputs& in, const Planes& planes, StructureReport& r) {
  const anatomy::Grid3& g = in.grid;
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  Vec3 sum = Vec3::Zero();
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        if (!contains(in, planes, g.linear(i, j, k))) continue;
        if (r.voxels++ == 0) r.lo = {i, j, k}, r.hi = {i, j, k};
        r.lo = {std::min(r.lo[0], i), std::min(r.lo[1], j), std::min(r.lo[2], k)};
        r.hi = {std::max(r.hi[0], i), std::max(r.hi[1], j), std::max(r.hi[2], k)};
        sum += Vec3(i, j, k);
      }
  if (r.voxels == 0) return;
  r.centroid_mm = g.to_lps(sum / double(r.voxels));
  r.lo_mm = Vec3::Constant(1e300), r.hi_mm = Vec3::Constant(-1e300);
  for (int c = 0; c < 8; ++c) {
    const Vec3 p = g.to_lps(Vec3(c & 1 ? r.hi[0] : r.lo[0], c & 2 ? r.hi[1] : r.lo[1], c & 4 ? r.hi[2] : r.lo[2]));
    r.lo_mm = r.lo_mm.cwiseMin(p), r.hi_mm = r.hi_mm.cwiseMax(p);
  }
  // Components: flood fill inside the box.
  const int bx = r.hi[0] - r.lo[0] + 1, by = r.hi[1] - r.lo[1] + 1, bz = r.hi[2] - r.lo[2] + 1;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(bx) * static_cast<std::size_t>(by) * static_cast<std::size_t>(bz), 0);
  auto local = [&](int i, int j, int k) {
    return static_cast<std::size_t>(i - r.lo[0]) +
           static_cast<std::size_t>(bx) * (static_cast<std::size_t>(j - r.lo[1]) + static_cast<std::size_t>(by) * static_cast<std::size_t>(k - r.lo[2]));
  };
  std::deque<anatomy::Index3> queue;
  for (int k = r.lo[2]; k <= r.hi[2]; ++k)
    for (int j = r.lo[1]; j <= r.hi[1]; ++j)
      for (int i = r.lo[0]; i <= r.hi[0]; ++i) {
        if (seen[local(i, j, k)] || !contains(in, planes, g.linear(i, j, k))) continue;
        ++r.components;
        seen[local(i, j, k)] = 1;
        queue.push_back({i, j, k});
        while (!queue.empty()) {
          const anatomy::Index3 q = queue.front();
          queue.pop_front();
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const int a = q[0] + dx, b = q[1] + dy, c = q[2] + dz;
                if (a < r.lo[0] || a > r.hi[0] || b < r.lo[1] || b > r.hi[1] || c < r.lo[2] || c > r.hi[2]) continue;
                if (seen[local(a, b, c)] || !contains(in, planes, g.linear(a, b, c))) continue;
                seen[local(a, b, c)] = 1;
                queue.push_back({a, b, c});
              }
        }
      }
}

}  // namespace

std::vector<StructureReport> map_structures(const LabelTable& t, Inputs& in) {
  check_unmapped(t, in);
  std::vector<StructureReport> out;
  for (std::size_t i = 0; i < t.structures.size(); ++i) {
    const ImagedStructure& s = t.structures[i];
    StructureReport r;
    r.name = s.name;
    r.selector = selector_text(s);
    r.file = in.files[static_cast<std::size_t>(in.bindings[i].volume)];
    r.tissue = s.tissue;
    r.role = s.role;
    r.margin_mm = s.margin_mm;
    measure(in, planes_for(in, {static_cast<int>(i)}), r);
    if (r.voxels == 0) {
      if (s.role == Role::target || s.role == Role::entry) {
        table_fail(t, s, "", std::string("expected voxels for a ") + name(s.role) + " structure, found none: its " + r.selector +
                                 " is empty in " + r.file);
      }
      in.warnings.push_back(t.file + ":" + std::to_string(s.line) + ": " + s.key + " (\"" + s.name + "\"): " + r.selector +
                            " is empty in " + r.file + ": no field");
    }
    out.push_back(std::move(r));
  }
  check_overlap(t, in);
  return out;
}

}  // namespace pcnl::imaging::detail
