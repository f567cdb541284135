// Stage 2 of the importer (tools/imaging/import.hpp): what the voxels say about the label table —
// unmapped values, empty structures, targets overlapping obstacles — and each structure's
// figures for the report (voxels, box, centroid, 26-connected components).
#include <algorithm>
#include <cstdio>
#include <array>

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

/// Voxels, box and centroid of every structure, in one pass over the grid.
void measure_all(const Inputs& in, std::vector<StructureReport>& reps) {
  struct PlaneList {
    int volume, layer;
    std::vector<std::vector<int>> of;  // value → structures
  };
  std::vector<PlaneList> lists;
  for (std::size_t s = 0; s < in.bindings.size(); ++s) {
    const Binding& b = in.bindings[s];
    const int layers = in.volumes[static_cast<std::size_t>(b.volume)].layers;
    for (int l = 0; l < layers; ++l) {
      if (b.layer >= 0 && l != b.layer) continue;
      auto it = std::find_if(lists.begin(), lists.end(), [&](const PlaneList& p) { return p.volume == b.volume && p.layer == l; });
      if (it == lists.end()) it = lists.insert(lists.end(), PlaneList{b.volume, l, std::vector<std::vector<int>>(kValues)});
      if (b.nonzero) {
        for (std::size_t x = 1; x < kValues; ++x) it->of[x].push_back(static_cast<int>(s));
      } else {
        it->of[b.value].push_back(static_cast<int>(s));
      }
    }
  }
  const anatomy::Grid3& g = in.grid;
  const std::size_t n = g.voxels();
  std::vector<std::size_t> last(reps.size(), n);  // a voxel counts once per structure (any-layer labels)
  std::vector<std::array<double, 3>> sum(reps.size(), {0, 0, 0});
  const auto nx = static_cast<std::size_t>(g.dims[0]), ny = static_cast<std::size_t>(g.dims[1]);
  for (std::size_t k = 0; k < n; ++k) {
    for (const PlaneList& p : lists) {
      const LabelVolume& v = in.volumes[static_cast<std::size_t>(p.volume)];
      const std::vector<int>& who = p.of[v.values[static_cast<std::size_t>(p.layer) + static_cast<std::size_t>(v.layers) * k]];
      for (const int s : who) {
        const auto si = static_cast<std::size_t>(s);
        if (last[si] == k) continue;
        last[si] = k;
        StructureReport& r = reps[si];
        const int i = static_cast<int>(k % nx), j = static_cast<int>((k / nx) % ny), kk = static_cast<int>(k / (nx * ny));
        if (r.voxels++ == 0) r.lo = {i, j, kk}, r.hi = {i, j, kk};
        r.lo = {std::min(r.lo[0], i), std::min(r.lo[1], j), std::min(r.lo[2], kk)};
        r.hi = {std::max(r.hi[0], i), std::max(r.hi[1], j), std::max(r.hi[2], kk)};
        sum[si][0] += i, sum[si][1] += j, sum[si][2] += kk;
      }
    }
  }
  for (std::size_t s = 0; s < reps.size(); ++s) {
    StructureReport& r = reps[s];
    if (r.voxels == 0) continue;
    r.centroid_mm = g.to_lps(Vec3(sum[s][0], sum[s][1], sum[s][2]) / double(r.voxels));
    r.lo_mm = Vec3::Constant(1e300), r.hi_mm = Vec3::Constant(-1e300);
    for (int c = 0; c < 8; ++c) {
      const Vec3 p = g.to_lps(Vec3(c & 1 ? r.hi[0] : r.lo[0], c & 2 ? r.hi[1] : r.lo[1], c & 4 ? r.hi[2] : r.lo[2]));
      r.lo_mm = r.lo_mm.cwiseMin(p), r.hi_mm = r.hi_mm.cwiseMax(p);
    }
  }
}

/// 26-connected components of one structure inside its box: runs along i, joined by union-find
/// with the runs of the rows before them (j − 1 in the slice; j − 1 … j + 1 in the slice before)
/// whose i-range touches theirs grown by one voxel.
int components(const Inputs& in, const Planes& planes, const StructureReport& r) {
  const anatomy::Grid3& g = in.grid;
  struct Run {
    int i0, i1;  // inclusive
  };
  const int by = r.hi[1] - r.lo[1] + 1, bz = r.hi[2] - r.lo[2] + 1;
  std::vector<Run> runs;
  std::vector<std::size_t> row_start(static_cast<std::size_t>(by) * static_cast<std::size_t>(bz) + 1, 0);
  for (int k = 0; k < bz; ++k)
    for (int j = 0; j < by; ++j) {
      row_start[static_cast<std::size_t>(j + by * k)] = runs.size();
      bool open = false;
      for (int i = r.lo[0]; i <= r.hi[0]; ++i) {
        const bool on = contains(in, planes, g.linear(i, r.lo[1] + j, r.lo[2] + k));
        if (on && !open) runs.push_back({i, i});
        if (on) runs.back().i1 = i;
        open = on;
      }
    }
  row_start.back() = runs.size();
  std::vector<std::size_t> parent(runs.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto join_row = [&](std::size_t a, int j, int k) {
    if (j < 0 || j >= by || k < 0) return;
    const std::size_t row = static_cast<std::size_t>(j + by * k);
    for (std::size_t b = row_start[row]; b < row_start[row + 1]; ++b) {
      if (runs[b].i1 < runs[a].i0 - 1 || runs[b].i0 > runs[a].i1 + 1) continue;
      const std::size_t ra = find(a), rb = find(b);
      if (ra != rb) parent[ra] = rb;
    }
  };
  for (int k = 0; k < bz; ++k)
    for (int j = 0; j < by; ++j)
      for (std::size_t a = row_start[static_cast<std::size_t>(j + by * k)]; a < row_start[static_cast<std::size_t>(j + by * k) + 1]; ++a) {
        join_row(a, j - 1, k);
        for (int dj = -1; dj <= 1; ++dj) join_row(a, j + dj, k - 1);
      }
  int count = 0;
  for (std::size_t i = 0; i < runs.size(); ++i) count += find(i) == i;
  return count;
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
    out.push_back(std::move(r));
  }
  measure_all(in, out);
  for (std::size_t i = 0; i < t.structures.size(); ++i) {
    const ImagedStructure& s = t.structures[i];
    StructureReport& r = out[i];
    if (r.voxels > 0) r.components = components(in, planes_for(in, {static_cast<int>(i)}), r);
    if (r.voxels == 0) {
      if (s.role == Role::target || s.role == Role::entry) {
        table_fail(t, s, "", std::string("expected voxels for a ") + name(s.role) + " structure, found none: its " + r.selector +
                                 " is empty in " + r.file);
      }
      in.warnings.push_back(t.file + ":" + std::to_string(s.line) + ": " + s.key + " (\"" + s.name + "\"): " + r.selector +
                            " is empty in " + r.file + ": no field");
    }
  }
  check_overlap(t, in);
  return out;
}

}  // namespace pcnl::imaging::detail
