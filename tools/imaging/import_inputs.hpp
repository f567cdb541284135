// The importer's first two stages (tools/imaging/import.hpp): the files read and checked onto
// one grid, and each structure bound to its voxels. Internal to tools/imaging/import*.cpp (and
// their tests).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "src/anatomy/label_table.hpp"
#include "src/anatomy/label_volume.hpp"
#include "tools/imaging/import.hpp"

namespace pcnl::imaging::detail {

/// Where a structure's voxels are: volume `volume`, layer `layer` (−1: any layer), the value
/// `value` (or any non-zero value for a mask file).
struct Binding {
  int volume = 0;
  int layer = -1;
  bool nonzero = false;
  std::uint16_t value = 0;
};

struct Inputs {
  anatomy::Grid3 grid;                         ///< the reference grid
  std::vector<anatomy::LabelVolume> volumes;   ///< input_files order: labelmaps, then masks
  std::vector<bool> mask_file;                 ///< volumes[i] is a structure's mask file
  std::vector<std::string> files;
  std::vector<std::uint64_t> hashes;
  std::vector<Binding> bindings;               ///< per structure of the table
  std::vector<std::string> warnings;
};

/// A set of structures as per-(volume, layer) value tables: voxel n is in the set when
/// lut[value of n in that plane] is non-zero for some plane.
struct Plane {
  int volume = 0, layer = 0;
  std::vector<std::uint8_t> lut;  ///< 65536 entries
};
using Planes = std::vector<Plane>;

Planes planes_for(const Inputs& in, const std::vector<int>& structures);

inline bool contains(const Inputs& in, const Planes& planes, std::size_t n) {
  for (const Plane& p : planes) {
    const anatomy::LabelVolume& v = in.volumes[static_cast<std::size_t>(p.volume)];
    if (p.lut[v.values[static_cast<std::size_t>(p.layer) + static_cast<std::size_t>(v.layers) * n]]) return true;
  }
  return false;
}

/// Stage 1 and the binding of stage 2: reads every file, checks pins and grids, binds each
/// structure (segment names and IDs, layers). Throws ImportError or a reader's error.
Inputs read_inputs(const anatomy::LabelTable& table, const ImportProgress& progress);

/// Stage 2's checks and per-structure figures: unmapped values, empty structures, overlap of
/// targets and obstacles; voxel counts, boxes, centroids, components. Throws ImportError.
std::vector<StructureReport> map_structures(const anatomy::LabelTable& table, Inputs& in);

/// "TABLE:LINE: structure[i].KEY: message" as an ImportError.
[[noreturn]] void table_fail(const anatomy::LabelTable& table, const anatomy::ImagedStructure& s, const std::string& key,
                             const std::string& message);

/// "(x, y, z) mm" of an LPS point, two decimals.
std::string lps_text(const anatomy::Vec3& p);

}  // namespace pcnl::imaging::detail
