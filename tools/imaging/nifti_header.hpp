// The NIfTI header's meaning (internal to the NIfTI reader, specs/imaging-anatomy.md §1.2, §2):
// the fields that matter, copied out of a NIfTI-1 (float32) or NIfTI-2 (double) header into one
// neutral record, and the rules of §1.2's table applied to it — dimensions, datatype, scaling,
// units and the qform/sform choice — before a single data byte is read. Pure: no niftilib, no
// files; nifti.cpp fills the record from niftilib's header and reads the data after.
//
// Geometry: the chosen form maps the voxel centre n = (i, j, k) to RAS in the file's units,
// p_RAS = M n + q; the grid is p_LPS = F (M n + q) · s (F = diag(−1, −1, 1), s = mm per unit).
// The qform is rebuilt here from the quatern fields (never from niftilib's qto_xyz, which
// silently renormalises an invalid quaternion): a = √(1 − b² − c² − d²), a radicand below −1e-6
// is refused, smaller negatives clamp to a = 0.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "src/anatomy/grid.hpp"

namespace pcnl::imaging {

enum class NiftiXform : std::uint8_t;

namespace detail {

/// The header fields §1.2 reads, widened to double / int64 (NIfTI-1 floats convert exactly).
struct NiftiHeader {
  int version = 1;                       ///< 1 (348-byte header) or 2 (540)
  std::array<std::int64_t, 8> dim{};     ///< dim[0] = number of dimensions
  int datatype = 0;
  int bitpix = 0;
  std::array<double, 8> pixdim{};        ///< pixdim[0] = qfac
  double vox_offset = 0;
  double scl_slope = 0, scl_inter = 0;
  int xyzt_units = 0;
  int qform_code = 0, sform_code = 0;
  double quatern_b = 0, quatern_c = 0, quatern_d = 0;
  double qoffset_x = 0, qoffset_y = 0, qoffset_z = 0;
  std::array<std::array<double, 4>, 3> srow{};  ///< srow_x, srow_y, srow_z
};

/// A voxel-centre → RAS map in the file's units: p = m n + q.
struct RasForm {
  anatomy::Mat3 m = anatomy::Mat3::Identity();
  anatomy::Vec3 q = anatomy::Vec3::Zero();
};

/// What the checks decided.
struct NiftiLayout {
  anatomy::Index3 dims{0, 0, 0};
  int bytes_per_voxel = 0;
  bool qform_used = false;         ///< else the sform
  double disagreement_mm = -1;     ///< max corner distance of the two forms [mm], −1 if not compared
  double mm_per_unit = 1;
  anatomy::Grid3 grid;             ///< LPS, mm
  std::vector<std::string> warnings;  ///< "FILE: FIELD: …"
};

/// Bytes per voxel of a supported datatype, 0 for any other.
int nifti_datatype_bytes(int datatype);
/// "UINT16" etc. for messages (our own names; niftilib's string for the rest is the caller's).
std::string nifti_datatype_name(int datatype);
/// "SCANNER_ANAT" etc. for a form code, "code N" otherwise.
std::string nifti_xform_code_name(int code);

/// The qform (quatern_b/c/d, qoffset, pixdim, qfac = pixdim[0]) as RAS. Throws NiftiError
/// naming `file` for a radicand below −1e-6, non-finite fields, pixdim[1..3] ≤ 0 or a qfac
/// other than −1, 0 (read as 1) or 1.
RasForm qform_of(const NiftiHeader& h, const std::string& file);
/// The sform (srow_x/y/z). Throws NiftiError for non-finite rows, a zero column or axes not
/// orthogonal within anatomy::kMaxAxisCos.
RasForm sform_of(const NiftiHeader& h, const std::string& file);
/// Largest distance between the two forms' images of the 8 corner voxel centres [file units].
double corner_disagreement(const RasForm& a, const RasForm& b, const anatomy::Index3& dims);

/// The bytes of a file (shared by the reader and the writer's read-back; the one I/O helper
/// here). Throws NiftiError (field `file`) if it cannot be read.
std::vector<std::uint8_t> read_file_bytes(const std::string& path);

/// Applies every rule of §1.2 to `h`; throws NiftiError "FILE: FIELD: expected …, found …".
NiftiLayout check_nifti_header(const NiftiHeader& h, NiftiXform xform, const std::string& file);

}  // namespace detail
}  // namespace pcnl::imaging
