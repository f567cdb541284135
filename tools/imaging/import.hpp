// The anatomy importer (specs/imaging-anatomy.md §1.4, §3, §4.1–4.4): a label table's labelmaps
// and mask files → one grid → per-structure voxel sets → distance fields on a region of interest
// → the SDF file. Host-tool code (it reads NRRD, NIfTI and meshes); the box loads only the result.
//
// Stages (each reported through ImportOptions::progress):
// 1. read: every labelmap ([imaging] labelmaps, the first is the reference grid) and every mask
//    file (a labelmap format, or a closed STL/OBJ rasterised onto the reference grid); each
//    file's FNV-1a 64 checked against its [imaging.fnv1a] pin; every file on the reference grid
//    (same dimensions, axis vectors within 1e-6 mm, origins within 1e-4 mm, §1.4); nifti_xform.
// 2. map: structures to voxels (a label value, in one layer or any; a segment by name or ID; a
//    mask's non-zero voxels). Every value present in a labelmap must be mapped or ignored (0 is
//    background unless mapped): the error lists each unmapped value with its voxel count and one
//    voxel's LPS position. An empty structure is a warning, an error for a target or the entry.
//    A voxel in both a target and an obstacle (layered files, or two files) is refused with the
//    count.
// 3. fields: each target and each entry structure its own field (named after it; the entry's
//    mask filled — every voxel the grid's faces cannot reach without crossing it is inside, so
//    organs cut out of a body label do not make inner skins); obstacles one
//    field per class (named after the class), except a structure whose margin_mm differs from its
//    class's, which gets its own; traversed structures one display field per class (nearest
//    rounding); soft tissue and role "ignore" none. EDT (src/anatomy/edt) on the ROI ⊕ clamp_mm,
//    int16 floor fields, and ψ ("safety") = min over the obstacle fields of (φ − margin), floor.
//    ‖h‖ > 2 mm warns; > 4 mm is refused unless allow_coarse_grid.
// 4. the report: per structure and per field, the grid, the ROI, the file size, plausibility
//    warnings (§3: flipped headers, no bowel label).
//
// ROI (§4.3), index-aligned: the bounding box of the target structures' voxels and of the entry
// patch (the table's [entry_patch] center_mm ± radius_mm when given, else the entry structure's
// outer-surface voxel — beside a voxel of no structure — nearest the targets' centre), grown by
// roi_margin_mm and cut at the grid. The
// whole grid instead with ImportOptions::whole, without a target (a warning), or when the grid
// has at most kWholeGridNodes nodes. A scenario's corridor is not known here: roi_margin_mm is
// what covers it.
//
// Every refusal throws ImportError "FILE: FIELD: message" (a table key: "TABLE:LINE: KEY: …"),
// or the readers' own NrrdError / NiftiError / MeshError; nothing is written.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/label_table.hpp"
#include "src/anatomy/sdf.hpp"

namespace pcnl::imaging {

class ImportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Grids up to this many nodes are imported whole (128³: 2 bytes × 2 M nodes per int16 field).
inline constexpr std::size_t kWholeGridNodes = std::size_t{1} << 21;
/// §4.2: ‖h‖ above this warns [mm] …
inline constexpr double kCoarseWarnMm = 2.0;
/// … and above this is refused unless allow_coarse_grid [mm].
inline constexpr double kCoarseRefuseMm = 4.0;

/// Stage name ("read", "map", "fields", "write") and the fraction of the whole import done.
using ImportProgress = std::function<void(const std::string& stage, double fraction)>;

struct ImportOptions {
  bool whole = false;  ///< the whole grid as the ROI
  int threads = 2;     ///< EDT workers
  ImportProgress progress;
};

struct StructureReport {
  std::string name;
  std::string selector;  ///< "label 114", "label 1 layer 1", "segment \"kidney_right\"", "file masks/colon.nii.gz"
  std::string file;      ///< the labelmap or mask file it was read from
  anatomy::TissueClass tissue{};
  anatomy::Role role{};
  double margin_mm = 0;
  std::size_t voxels = 0;
  anatomy::Index3 lo{0, 0, 0}, hi{-1, -1, -1};  ///< index bounding box (hi < lo: empty)
  anatomy::Vec3 lo_mm = anatomy::Vec3::Zero(), hi_mm = anatomy::Vec3::Zero();  ///< LPS box of the voxel centres
  anatomy::Vec3 centroid_mm = anatomy::Vec3::Zero();
  int components = 0;  ///< 26-connected
  std::string field;   ///< the field that holds it ("" for none)
};

struct FieldReport {
  std::string name;
  std::string tissue;  ///< class name ("" for ψ)
  anatomy::FieldRole role{};
  double margin_mm = 0;             ///< the margin folded into ψ for it (obstacles), 0 otherwise
  std::vector<std::string> members;  ///< structure names
};

struct ImportResult {
  anatomy::Sdf sdf;          ///< the fields on the ROI (sdf.grid = the ROI's crop)
  anatomy::Grid3 grid;       ///< the reference grid (whole)
  anatomy::Roi roi;          ///< in the reference grid's voxels
  bool whole = false;        ///< the ROI is the whole grid
  std::vector<StructureReport> structures;
  std::vector<FieldReport> fields;  ///< in sdf.fields order
  std::vector<std::string> files;   ///< input_files order
  std::vector<std::uint64_t> file_hashes;
  std::vector<std::string> warnings;
  std::size_t file_bytes = 0;  ///< the SDF file's size
  double seconds = 0;          ///< wall time of the import
};

/// Runs stages 1–4. Throws ImportError (or a reader's error) for every refusal.
ImportResult import_anatomy(const anatomy::LabelTable& table, const ImportOptions& options = {});

/// import_anatomy, then save_sdf(result.sdf, path) (atomically: temp file, rename).
ImportResult import_to_file(const anatomy::LabelTable& table, const std::string& path, const ImportOptions& options = {});

}  // namespace pcnl::imaging
