// Helpers of the importer tests (test_import*.cpp): small labelmaps built from boxes, written with
// the tools/imaging writers into a fresh folder, a label table beside them, and the reference
// the importer's fields must equal (a direct EDT of the masks, then int16 floor).
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/label_table.hpp"
#include "src/anatomy/sdf.hpp"
#include "test/imaging/nrrd_fixture.hpp"
#include "tools/imaging/import.hpp"
#include "tools/imaging/nrrd.hpp"

namespace pcnl::imaging::testing {

using anatomy::Index3;
using anatomy::LabelVolume;
using anatomy::Vec3;

/// fresh_dir without the doubled slash of a TempDir ending in '/' (messages name normalised paths).
inline std::string case_dir(const std::string& tag) {
  return std::filesystem::path(fresh_dir(tag)).lexically_normal().string();
}

/// A volume of `dims` voxels of spacing h (axes along LPS), origin o, every value 0.
inline LabelVolume blank(Index3 dims, Vec3 h = Vec3(1, 1, 1), Vec3 o = Vec3(-20, -22, -24), int layers = 1) {
  LabelVolume v;
  v.grid.dims = dims;
  v.grid.axes = h.asDiagonal();
  v.grid.origin = o;
  v.layers = layers;
  v.values.assign(v.grid.voxels() * static_cast<std::size_t>(layers), 0);
  return v;
}

/// Sets voxels lo ≤ n < hi of `layer` to `value`.
inline void box(LabelVolume& v, Index3 lo, Index3 hi, std::uint16_t value, int layer = 0) {
  for (int k = lo[2]; k < hi[2]; ++k)
    for (int j = lo[1]; j < hi[1]; ++j)
      for (int i = lo[0]; i < hi[0]; ++i)
        v.values[static_cast<std::size_t>(layer) + static_cast<std::size_t>(v.layers) * v.grid.linear(i, j, k)] = value;
}

inline std::size_t box_voxels(Index3 lo, Index3 hi) {
  return static_cast<std::size_t>(hi[0] - lo[0]) * static_cast<std::size_t>(hi[1] - lo[1]) *
         static_cast<std::size_t>(hi[2] - lo[2]);
}

// The scene: 40 × 44 × 48 voxels of 1 mm. Body 1 (entry), kidney 2 (traversed), stone 3 (target,
// inside the kidney's hole), rib 4 (bone), liver 5 (organ).
inline const Index3 kDims{40, 44, 48};
inline const Index3 kBodyLo{2, 2, 2}, kBodyHi{38, 42, 46};
inline const Index3 kKidneyLo{10, 10, 10}, kKidneyHi{30, 30, 30};
inline const Index3 kStoneLo{18, 18, 18}, kStoneHi{22, 22, 22};
inline const Index3 kRibLo{5, 34, 5}, kRibHi{35, 37, 40};
inline const Index3 kLiverLo{4, 4, 32}, kLiverHi{16, 16, 44};

inline LabelVolume scene(Vec3 h = Vec3(1, 1, 1)) {
  LabelVolume v = blank(kDims, h);
  box(v, kBodyLo, kBodyHi, 1);
  box(v, kKidneyLo, kKidneyHi, 2);
  box(v, kStoneLo, kStoneHi, 3);
  box(v, kRibLo, kRibHi, 4);
  box(v, kLiverLo, kLiverHi, 5);
  return v;
}

inline const char* const kSceneTable = R"([imaging]
labelmaps = ["scene.nrrd"]
[[structure]]
name = "body"
label = 1
class = "body"
[[structure]]
name = "kidney_right"
label = 2
class = "kidney"
[[structure]]
name = "stone"
label = 3
class = "stone"
[[structure]]
name = "rib 12 right"
label = 4
class = "bone"
[[structure]]
name = "liver"
label = 5
class = "organ"
)";

inline void put_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

inline NrrdWriteOptions raw() {
  NrrdWriteOptions o;
  o.encoding = NrrdEncoding::raw;
  return o;
}

/// The scene written as DIR/scene.nrrd with `table` as DIR/t.toml; the parsed table.
inline anatomy::LabelTable write_case(const std::string& dir, const LabelVolume& v, const std::string& table,
                                      const std::string& name = "scene.nrrd") {
  write_nrrd(v, dir + "/" + name, raw());
  put_text(dir + "/t.toml", table);
  return anatomy::load_label_table(dir + "/t.toml");
}

/// The mask of the voxels whose value (in `layer`) is one of `values`.
inline std::vector<std::uint8_t> mask_of(const LabelVolume& v, std::vector<std::uint16_t> values, int layer = 0) {
  std::vector<std::uint8_t> m(v.grid.voxels(), 0);
  for (std::size_t k = 0; k < m.size(); ++k) {
    const std::uint16_t x = v.values[static_cast<std::size_t>(layer) + static_cast<std::size_t>(v.layers) * k];
    for (const std::uint16_t w : values) m[k] = m[k] || x == w;
  }
  return m;
}

/// What a field built from `mask` must hold: φ by a direct EDT (whole grid, clamped), on `roi`.
inline std::vector<double> direct_phi(const anatomy::Grid3& g, const std::vector<std::uint8_t>& mask, double clamp,
                                      const anatomy::Roi& roi) {
  anatomy::EdtOptions o;
  o.clamp_mm = clamp;
  const anatomy::SignedDistance d = anatomy::signed_distance(g, mask, o);
  std::vector<double> out;
  for (int k = 0; k < roi.size[2]; ++k)
    for (int j = 0; j < roi.size[1]; ++j)
      for (int i = 0; i < roi.size[0]; ++i) out.push_back(d.phi[g.linear(roi.lo[0] + i, roi.lo[1] + j, roi.lo[2] + k)]);
  return out;
}

/// A Slicer segment: name, ID "Segment_NAME", value in its layer.
inline anatomy::Segment seg(const char* name, int value, int layer) {
  anatomy::Segment s;
  s.name = name;
  s.id = std::string("Segment_") + name;
  s.label_value = static_cast<std::uint16_t>(value);
  s.layer = layer;
  return s;
}

inline std::string error_of(const anatomy::LabelTable& t) {
  try {
    import_anatomy(t);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace pcnl::imaging::testing
