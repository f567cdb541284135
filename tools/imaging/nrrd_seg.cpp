// 3D Slicer's segment metadata (specs/imaging-anatomy.md §1.1, "Slicer segmentations"): the keys
// Segmentation_* and SegmentN_*, N = 0 … segments − 1. Slicer's own reader loops while
// SegmentN_ID exists, takes LabelValue 1 and Layer N when those keys are missing (files before
// shared labelmaps) and crops each segment to its SegmentN_Extent (in stored-voxel indices; the
// extent of a shared layer, so it may exceed the segment): voxels outside it would vanish in
// Slicer, hence the warning.
#include <array>
#include <map>
#include <regex>
#include <set>

#include "src/config/format_text.hpp"
#include "tools/imaging/nrrd_header.hpp"
#include "tools/imaging/nrrd_internal.hpp"

namespace pcnl::imaging::detail {

using config::format_text;

namespace {

std::string seg_key(std::size_t n, const char* what) { return format_text("Segment%zu_%s", n, what); }

const std::string* find(const NrrdImage& img, const std::string& key) {
  const auto it = img.keys.find(key);
  return it == img.keys.end() ? nullptr : &it->second;
}

void check_representation(const NrrdImage& img, const std::string& file) {
  const char* names[] = {"Segmentation_SourceRepresentation", "Segmentation_MasterRepresentation"};
  for (const char* name : names) {
    if (const std::string* v = find(img, name)) {
      if (*v != "Binary labelmap")
        throw NrrdError(file, name, "expected \"Binary labelmap\", found \"" + *v + "\"");
      return;
    }
  }
  throw NrrdError(file, "Segmentation_SourceRepresentation",
                  "missing (older files: Segmentation_MasterRepresentation); expected \"Binary labelmap\"");
}

// The count: N = 0 … count − 1, every N with an ID (Slicer stops at the first missing one).
std::size_t segment_count(const NrrdImage& img, const std::string& file) {
  static const std::regex kKey("Segment([0-9]+)_.*");
  std::size_t count = 0;
  std::smatch m;
  for (const auto& [key, value] : img.keys)
    if (std::regex_match(key, m, kKey)) count = std::max(count, static_cast<std::size_t>(std::stoul(m[1].str())) + 1);
  for (std::size_t n = 0; n < count; ++n)
    if (find(img, seg_key(n, "ID")) == nullptr)
      throw NrrdError(file, seg_key(n, "ID"), format_text("missing; expected an ID for every segment 0 … %zu", count - 1));
  return count;
}

long long integer(const NrrdImage& img, const std::string& file, const std::string& key, long long fallback, long long lo,
                  long long hi) {
  const std::string* v = find(img, key);
  if (v == nullptr) {
    if (fallback < lo || fallback > hi)
      throw NrrdError(file, key, format_text("missing, and 3D Slicer's default %lld is outside %lld … %lld", fallback, lo, hi));
    return fallback;
  }
  long long x = 0;
  if (!parse_int(*v, x) || x < lo || x > hi)
    throw NrrdError(file, key, format_text("expected an integer %lld … %lld, found \"%s\"", lo, hi, v->c_str()));
  return x;
}

template <std::size_t N, class T>
bool numbers(const std::string& text, std::array<T, N>& out) {
  const auto tok = nrrd_tokens(text);
  if (tok.size() != N) return false;
  for (std::size_t i = 0; i < N; ++i) {
    if constexpr (std::is_floating_point_v<T>) {
      if (!parse_double(tok[i], out[i])) return false;
    } else {
      long long x = 0;
      if (!parse_int(tok[i], x) || x < -2147483648LL || x > 2147483647LL) return false;
      out[i] = static_cast<T>(x);
    }
  }
  return true;
}

anatomy::Segment segment(const NrrdImage& img, const std::string& file, std::size_t n) {
  anatomy::Segment s;
  const std::string* id = find(img, seg_key(n, "ID"));
  if (id == nullptr) throw NrrdError(file, seg_key(n, "ID"), "missing; expected the segment's unique ID");
  s.id = *id;
  const std::string* name = find(img, seg_key(n, "Name"));
  if (name == nullptr) throw NrrdError(file, seg_key(n, "Name"), "missing; expected the segment's display name");
  s.name = *name;
  s.label_value = static_cast<std::uint16_t>(integer(img, file, seg_key(n, "LabelValue"), 1, 1, 65535));
  const int layers = img.volume.layers;
  s.layer = static_cast<int>(integer(img, file, seg_key(n, "Layer"), static_cast<long long>(n), 0, layers - 1));
  if (const std::string* c = find(img, seg_key(n, "Color"))) {
    if (!numbers(*c, s.color) || std::any_of(s.color.begin(), s.color.end(), [](double x) { return !(x >= 0 && x <= 1); }))
      throw NrrdError(file, seg_key(n, "Color"), "expected r g b in 0–1, found \"" + *c + "\"");
  }
  if (const std::string* t = find(img, seg_key(n, "Tags"))) s.tags = *t;
  return s;
}

bool contains(const std::array<std::int32_t, 6>& outer, const std::array<std::int32_t, 6>& inner) {
  for (int a = 0; a < 3; ++a)
    if (inner[2 * a] < outer[2 * a] || inner[2 * a + 1] > outer[2 * a + 1]) return false;
  return true;
}

std::string extent_text(const std::array<std::int32_t, 6>& e) {
  return format_text("%d %d %d %d %d %d", e[0], e[1], e[2], e[3], e[4], e[5]);
}

}  // namespace

std::vector<SegmentStats> segment_stats(const anatomy::LabelVolume& v) {
  std::vector<SegmentStats> out(v.segments.size());
  const std::size_t layers = static_cast<std::size_t>(v.layers);
  std::vector<int> owner(layers * 65536, -1);
  for (std::size_t s = 0; s < v.segments.size(); ++s)
    owner[static_cast<std::size_t>(v.segments[s].layer) * 65536 + v.segments[s].label_value] = static_cast<int>(s);
  const auto& d = v.grid.dims;
  std::size_t e = 0;
  for (std::int32_t k = 0; k < d[2]; ++k)
    for (std::int32_t j = 0; j < d[1]; ++j)
      for (std::int32_t i = 0; i < d[0]; ++i)
        for (std::size_t l = 0; l < layers; ++l, ++e) {
          const std::uint16_t value = v.values[e];
          const int s = value == 0 ? -1 : owner[l * 65536 + value];
          if (s < 0) continue;
          SegmentStats& st = out[static_cast<std::size_t>(s)];
          auto& x = st.extent;
          if (st.voxels++ == 0) x = {i, i, j, j, k, k};
          x = {std::min(x[0], i), std::max(x[1], i), std::min(x[2], j), std::max(x[3], j), std::min(x[4], k), std::max(x[5], k)};
        }
  return out;
}

void read_segments(NrrdImage& img, const std::string& file) {
  check_representation(img, file);
  const std::size_t count = segment_count(img, file);
  anatomy::LabelVolume& v = img.volume;
  std::map<std::pair<int, int>, std::size_t> used;
  std::map<std::string, std::size_t> ids;
  for (std::size_t n = 0; n < count; ++n) {
    anatomy::Segment s = segment(img, file, n);
    if (const auto it = ids.find(s.id); it != ids.end())
      throw NrrdError(file, seg_key(n, "ID"), format_text("\"%s\" is already Segment%zu's ID; expected unique IDs", s.id.c_str(), it->second));
    ids[s.id] = n;
    const std::pair<int, int> lv{s.layer, s.label_value};
    if (const auto it = used.find(lv); it != used.end())
      throw NrrdError(file, seg_key(n, "LabelValue"),
                      format_text("layer %d value %d is already Segment%zu's; expected unique (layer, value) pairs", s.layer,
                                  s.label_value, it->second));
    used[lv] = n;
    v.segments.push_back(s);
  }
  if (const std::string* off = find(img, "Segmentation_ReferenceImageExtentOffset")) {
    std::array<std::int32_t, 3> o{};
    if (!numbers(*off, o))
      img.warnings.push_back(file + ": Segmentation_ReferenceImageExtentOffset: expected three integers, found \"" + *off +
                             "\" (ignored: geometry comes from space origin)");
  }
  const std::vector<SegmentStats> stats = segment_stats(v);
  std::size_t unowned = 0;
  for (const std::uint16_t x : v.values) unowned += x != 0 ? 1 : 0;
  for (std::size_t n = 0; n < count; ++n) {
    anatomy::Segment& s = v.segments[n];
    unowned -= stats[n].voxels;
    const std::string key = seg_key(n, "Extent");
    std::array<std::int32_t, 6> declared{};
    const std::string* e = find(img, key);
    if (e != nullptr && !numbers(*e, declared)) {
      img.warnings.push_back(file + ": " + key + ": expected i0 i1 j0 j1 k0 k1, found \"" + *e + "\"");
    } else if (stats[n].voxels == 0) {
      img.warnings.push_back(file + ": " + seg_key(n, "Name") +
                             format_text(": segment \"%s\" (layer %d value %d) has no voxel (an error if it is mapped as a "
                                         "target or entry surface)", s.name.c_str(), s.layer, s.label_value));
    } else if (e == nullptr) {
      img.warnings.push_back(file + ": " + key + ": missing (3D Slicer would warn and use the whole image)");
    } else if (!contains(declared, stats[n].extent)) {
      img.warnings.push_back(file + ": " + key + ": \"" + *e + "\" does not hold the segment's voxels (" +
                             extent_text(stats[n].extent) + "); 3D Slicer would crop them");
    }
    s.extent = stats[n].extent;
  }
  if (unowned > 0)
    img.warnings.push_back(file + format_text(": data: %zu non-zero samples belong to no segment", unowned));
}

}  // namespace pcnl::imaging::detail
