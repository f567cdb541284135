// Shared between the NRRD reader's files (nrrd.cpp, nrrd_seg.cpp, nrrd_write.cpp); not an API.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "tools/imaging/nrrd.hpp"

namespace pcnl::imaging::detail {

/// The whole file at `path`; throws NrrdError(file, field, "cannot open PATH: …") (PATH left out
/// when it is `file` itself).
std::vector<std::uint8_t> read_bytes(const std::string& path, const std::string& file, const std::string& field);
/// The whole string as one number (std::from_chars; "nan" and "inf" parse, callers check).
bool parse_double(const std::string& s, double& out);
bool parse_int(const std::string& s, long long& out);

/// The Segment metadata of a .seg.nrrd into img.volume.segments, warnings into img.warnings;
/// throws NrrdError for what §1.1 refuses (representation, layer range, (layer, value) reuse, …).
void read_segments(NrrdImage& img, const std::string& file);

/// Per segment (same order as v.segments): the data's i0 i1 j0 j1 k0 k1 of its (layer, value)
/// voxels (inverted when none) and the voxel count.
struct SegmentStats {
  std::array<std::int32_t, 6> extent{0, -1, 0, -1, 0, -1};
  std::size_t voxels = 0;
};
std::vector<SegmentStats> segment_stats(const anatomy::LabelVolume& v);

}  // namespace pcnl::imaging::detail
