// NRRD labelmaps in and out (specs/imaging-anatomy.md §1.1, §2): `.nrrd` (header and data in one
// file), `.nhdr` + a detached data file (raw or gzip, relative to the header's folder) and 3D
// Slicer's `.seg.nrrd` (Segment metadata; 3-D, or 4-D with a first `list` axis of layers).
//
// Reading follows §1.1's table field by field: every supported form is read, every refused one
// throws NrrdError, whose what() reads "FILE: FIELD: expected …, found …" (FIELD is the header
// field, the key, `data` or `header` with a line number); nothing is returned on a refusal.
// Geometry: space directions D (columns), space origin o_s = the centre of the first sample;
// LPS is kept, RAS and LAS are mapped to LPS (§2), so volume.grid is p_LPS = A n + o in mm.
// Values: 8/16/32-bit integers and exactly integral float/double, each 0…65535, delivered as
// uint16 (layer fastest for a layered .seg.nrrd, as in the file).
//
// Writing (tests now, pcnl-phantom later): LPS, RAS or LAS; raw or gzip (kGzipLevel, so the same
// volume gives the same bytes); attached or .nhdr + data; uint8 or uint16; little or big endian;
// geometry at %.17g (it reads back bit-exact); segments as Slicer writes them.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/anatomy/label_volume.hpp"

namespace pcnl::imaging {

/// Every refused NRRD; what() = "FILE: FIELD: detail".
class NrrdError : public std::runtime_error {
 public:
  NrrdError(std::string file, std::string field, const std::string& detail);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_, field_;
};

/// The anatomical spaces §1.1 accepts (the space of the numbers in the header).
enum class NrrdSpace { lps, ras, las };

struct NrrdImage {
  anatomy::LabelVolume volume;                 ///< grid in LPS mm; segments for a .seg.nrrd
  NrrdSpace space = NrrdSpace::lps;            ///< the header's space (before mapping to LPS)
  bool segmentation = false;                   ///< Segment metadata present (a .seg.nrrd)
  std::map<std::string, std::string> keys;     ///< every `key:=value` pair, unescaped
  std::vector<std::string> warnings;           ///< "FILE: KEY: …" (extent mismatch, empty segment, …)
};

/// Reads `path` (.nrrd, .nhdr or .seg.nrrd). volume.fnv1a = FNV-1a 64 of the header file's bytes,
/// continued over the detached data file's bytes when there is one (so either change shows).
/// Throws NrrdError for everything §1.1 refuses and for unreadable files.
NrrdImage read_nrrd(const std::string& path);

enum class NrrdEncoding { raw, gzip };

struct NrrdWriteOptions {
  NrrdSpace space = NrrdSpace::lps;
  NrrdEncoding encoding = NrrdEncoding::gzip;
  bool detached = false;     ///< header at `path`, data beside it in STEM.raw or STEM.raw.gz
  int bytes_per_value = 2;   ///< 1 (uint8: every value must be ≤ 255) or 2 (uint16)
  bool big_endian = false;
};

/// Writes `v` (its segments too, if any: Slicer's keys, extents computed from the data).
/// Throws NrrdError (field `write`) for a value that does not fit or a file that cannot be written.
void write_nrrd(const anatomy::LabelVolume& v, const std::string& path, const NrrdWriteOptions& options = {});

}  // namespace pcnl::imaging
