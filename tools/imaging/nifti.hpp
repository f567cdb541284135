// NIfTI-1 and NIfTI-2 labelmaps in and out through Debian's niftilib (specs/imaging-anatomy.md
// §1.2, §2): `.nii`, `.nii.gz` and `.hdr`/`.img` pairs, either byte order.
//
// Reading: the header is read alone (nifti_read_header) and every rule of §1.2's table applied
// before any data is read — dimensions 3, or 4–5 with trailing 1s; the eight integer/float
// datatypes (floats only if every value is an integer 0…65535); scl_slope 0, NaN, or 1 with
// intercept 0; spatial units mm, m, µm (scaled to mm) or unknown (mm, with a warning); the
// qform/sform rule with `nifti_xform` = auto | sform | qform. Then nifti_image_read reads the
// data (one call for both versions). Geometry: p_LPS = F (M n + q) in mm, F = diag(−1, −1, 1).
// Every refusal throws NiftiError "FILE: FIELD: expected …, found …" and returns nothing.
// niftilib's own messages are silenced (nifti_set_debug_level(0)). Where niftilib 3.0.1 would
// quietly change the labels the reader refuses instead: a short file (zero-filled), NaN or ±Inf
// floats (set to 0), and x.nii beside x.nii.gz (it reads x.nii's voxels under x.nii.gz's header,
// even reporting x.nii.gz as the image file): niftilib's voxels are compared byte for byte with
// the file's own.
//
// Writing (tests now, pcnl-phantom later): NIfTI-1 `.nii` / `.nii.gz` through niftilib
// (nifti_make_new_nim; sform = qform, both codes 1 SCANNER_ANAT; the qform from the quatern
// fields of nifti_dmat44_to_quatern; nifti_set_filenames, nifti_image_write), and NIfTI-2
// `.nii` / `.nii.gz` (niftilib 3.0.1's nifti_image_write writes only NIfTI-1 headers, so the
// header comes from nifti_convert_nim2n2hdr and is written here). Units mm, little-endian,
// gzip at a fixed level with mtime 0: the same volume gives the same bytes.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "src/anatomy/label_volume.hpp"

namespace pcnl::imaging {

/// Every refused NIfTI file; what() = "FILE: FIELD: detail".
class NiftiError : public std::runtime_error {
 public:
  NiftiError(std::string file, std::string field, const std::string& detail);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_, field_;
};

/// The scenario's `nifti_xform`: which form wins when qform and sform both exist (§1.2).
enum class NiftiXform : std::uint8_t { automatic, sform, qform };

/// "auto", "sform" or "qform"; throws std::invalid_argument naming the value otherwise.
NiftiXform parse_nifti_xform(std::string_view text);
std::string_view to_string(NiftiXform x);

/// The datatypes the writer can produce (NIfTI codes), the ones §1.2 reads.
enum class NiftiDatatype : std::int16_t {
  uint8 = 2, int16 = 4, int32 = 8, float32 = 16, float64 = 64, int8 = 256, uint16 = 512, uint32 = 768
};

struct NiftiImage {
  anatomy::LabelVolume volume;     ///< grid in LPS mm, one layer; fnv1a of the file(s)
  int version = 1;                 ///< 1 or 2
  bool pair = false;               ///< a .hdr/.img pair (magic ni1 / ni2)
  bool big_endian = false;
  int datatype = 0;                ///< the file's NIfTI datatype code
  int qform_code = 0, sform_code = 0;
  bool qform_used = false;         ///< else the sform
  double disagreement_mm = -1;     ///< corner distance of the two forms [mm]; −1: only one form
  double mm_per_unit = 1;          ///< xyzt_units scale (1000 for m, 0.001 for µm)
  std::vector<std::string> warnings;  ///< "FILE: FIELD: …" (unknown units, trailing bytes)
};

/// Reads `path`. volume.fnv1a = FNV-1a 64 of the file's bytes (a pair: the header's, continued
/// over the image file's). Throws NiftiError for every refusal of §1.2 and unreadable files.
NiftiImage read_nifti(const std::string& path, NiftiXform xform = NiftiXform::automatic);

struct NiftiWriteOptions {
  int version = 1;                                ///< 1 or 2
  NiftiDatatype datatype = NiftiDatatype::uint16; ///< every value must fit
};

/// Writes `v` (one layer) to `path` (.nii or .nii.gz) atomically (a temporary name, then
/// rename). Returns the FNV-1a 64 of the written file. Throws NiftiError (field `write`) for a
/// value that does not fit the datatype, a grid that is not orthogonal, another extension or a
/// file that cannot be written.
std::uint64_t write_nifti(const anatomy::LabelVolume& v, const std::string& path,
                          const NiftiWriteOptions& options = {});

}  // namespace pcnl::imaging
