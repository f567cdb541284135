// A labelmap as the importers deliver it (specs/imaging-anatomy.md §1): one grid, `layers`
// values per voxel (1 for a plain labelmap or a 3-D .seg.nrrd; L for a layered .seg.nrrd, the
// layer index varying fastest: element l + L·linear(i, j, k)), each value 0…65535 (0 background
// unless mapped), plus the segments a .seg.nrrd names. Frame and units: Grid3 (LPS, mm).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "src/anatomy/grid.hpp"

namespace pcnl::anatomy {

/// One Slicer segment (`SegmentN_*` keys of a .seg.nrrd).
struct Segment {
  std::string name;                      ///< SegmentN_Name (matched by [[structure]] segment = "…")
  std::string id;                        ///< SegmentN_ID (unique)
  std::uint16_t label_value = 0;         ///< SegmentN_LabelValue: its value inside its layer
  int layer = 0;                         ///< SegmentN_Layer, 0 … layers − 1
  std::array<double, 3> color{0.5, 0.5, 0.5};  ///< SegmentN_Color, r g b in 0–1
  std::string tags;                      ///< SegmentN_Tags, kept for the report
  std::array<std::int32_t, 6> extent{0, -1, 0, -1, 0, -1};  ///< i0 i1 j0 j1 k0 k1 (inverted: empty)
};

struct LabelVolume {
  Grid3 grid;
  int layers = 1;
  std::vector<std::uint16_t> values;  ///< layers × grid.voxels(), layer fastest
  std::vector<Segment> segments;      ///< empty unless the file is a .seg.nrrd
  std::string source;                 ///< the file it was read from (for messages)
  std::uint64_t fnv1a = 0;            ///< FNV-1a 64 of the file's bytes (pinned by the scenario)

  std::uint16_t at(std::int64_t i, std::int64_t j, std::int64_t k, int layer = 0) const {
    return values[static_cast<std::size_t>(layer) + static_cast<std::size_t>(layers) * grid.linear(i, j, k)];
  }
};

}  // namespace pcnl::anatomy
