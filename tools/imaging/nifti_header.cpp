// The rules of specs/imaging-anatomy.md §1.2 on a NIfTI header (see nifti_header.hpp).
#include "tools/imaging/nifti_header.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include "tools/imaging/nifti.hpp"

namespace pcnl::imaging::detail {

namespace {

using anatomy::Mat3;
using anatomy::Vec3;

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

[[noreturn]] void refuse(const std::string& file, const std::string& field, const std::string& detail) {
  throw NiftiError(file, field, detail);
}

void check_dims(const NiftiHeader& h, const std::string& file, NiftiLayout& out) {
  const std::int64_t nd = h.dim[0];
  if (nd < 3 || nd > 5)
    refuse(file, "dim[0]", "expected 3, or 4–5 with dim[4..] = 1 (one volume of scalar voxels), found " +
                               std::to_string(nd));
  for (int a = 4; a <= nd; ++a)
    if (h.dim[static_cast<std::size_t>(a)] != 1)
      refuse(file, "dim[" + std::to_string(a) + "]",
             "expected 1 (one volume of scalar voxels: no time series, no vector voxels), found " +
                 std::to_string(h.dim[static_cast<std::size_t>(a)]));
  std::int64_t product = 1;
  for (int a = 1; a <= 3; ++a) {
    const std::int64_t n = h.dim[static_cast<std::size_t>(a)];
    if (n < 1 || n > std::numeric_limits<std::int32_t>::max())
      refuse(file, "dim[" + std::to_string(a) + "]", "expected 1 … 2147483647 voxels, found " + std::to_string(n));
    product *= n;
    if (product >= (std::int64_t{1} << 31))
      refuse(file, "dim[1..3]", "expected fewer than 2^31 voxels, found " + std::to_string(h.dim[1]) + " × " +
                                    std::to_string(h.dim[2]) + " × " + std::to_string(h.dim[3]) + " or more");
    out.dims[static_cast<std::size_t>(a - 1)] = static_cast<std::int32_t>(n);
  }
}

void check_datatype(const NiftiHeader& h, const std::string& file, NiftiLayout& out) {
  out.bytes_per_voxel = nifti_datatype_bytes(h.datatype);
  if (out.bytes_per_voxel == 0)
    refuse(file, "datatype",
           "expected UINT8 (2), INT16 (4), INT32 (8), INT8 (256), UINT16 (512), UINT32 (768), or FLOAT32 (16) / "
           "FLOAT64 (64) holding integers, found " + nifti_datatype_name(h.datatype) + " (" +
               std::to_string(h.datatype) + ")");
  if (h.bitpix != 8 * out.bytes_per_voxel)
    refuse(file, "bitpix",
           "expected " + std::to_string(8 * out.bytes_per_voxel) + " for " + nifti_datatype_name(h.datatype) +
               ", found " + std::to_string(h.bitpix));
}

void check_scaling(const NiftiHeader& h, const std::string& file) {
  // The standard scales only for a non-zero slope; 1·x + 0 is the identity. Anything else would
  // turn labels into other numbers (or non-integers): refused, not guessed.
  if (h.scl_slope == 0 || std::isnan(h.scl_slope)) return;
  if (h.scl_slope == 1 && h.scl_inter == 0) return;
  refuse(file, "scl_slope, scl_inter",
         "expected no scaling (scl_slope 0 or NaN, or 1 with scl_inter 0: the values must be the labels), found "
         "scl_slope " + num(h.scl_slope) + ", scl_inter " + num(h.scl_inter));
}

void check_units(const NiftiHeader& h, const std::string& file, NiftiLayout& out) {
  switch (h.xyzt_units & 0x07) {
    case 0:
      out.mm_per_unit = 1;
      out.warnings.push_back(file + ": xyzt_units: spatial unit unknown (0), read as mm");
      return;
    case 1: out.mm_per_unit = 1000; return;   // NIFTI_UNITS_METER
    case 2: out.mm_per_unit = 1; return;      // NIFTI_UNITS_MM
    case 3: out.mm_per_unit = 1e-3; return;   // NIFTI_UNITS_MICRON
    default:
      refuse(file, "xyzt_units",
             "expected spatial units 0 (unknown, read as mm), 1 (m), 2 (mm) or 3 (µm) in bits 0–2, found " +
                 std::to_string(h.xyzt_units & 0x07) + " (xyzt_units " + std::to_string(h.xyzt_units) + ")");
  }
}

void check_code(int code, const char* field, const std::string& file) {
  if (code < 0) refuse(file, field, "expected 0 (none) or a NIFTI_XFORM_* code > 0, found " + std::to_string(code));
}

Vec3 corner(const anatomy::Index3& dims, int c) {
  return {(c & 1) ? dims[0] - 1.0 : 0.0, (c & 2) ? dims[1] - 1.0 : 0.0, (c & 4) ? dims[2] - 1.0 : 0.0};
}

std::string both_codes(const NiftiHeader& h) {
  return "qform_code " + std::to_string(h.qform_code) + " (" + nifti_xform_code_name(h.qform_code) + "), sform_code " +
         std::to_string(h.sform_code) + " (" + nifti_xform_code_name(h.sform_code) + ")";
}

// Which form gives the grid: §1.2 "qform or sform".
RasForm choose_form(const NiftiHeader& h, NiftiXform xform, const std::string& file, NiftiLayout& out) {
  check_code(h.qform_code, "qform_code", file);
  check_code(h.sform_code, "sform_code", file);
  const bool has_q = h.qform_code > 0, has_s = h.sform_code > 0;
  if (!has_q && !has_s)
    refuse(file, "qform_code, sform_code",
           "expected a form with code > 0, found both 0 (\"method 1\": no orientation, the image cannot be placed)");
  if (xform == NiftiXform::sform || xform == NiftiXform::qform) {
    const bool want_q = xform == NiftiXform::qform;
    if (!(want_q ? has_q : has_s))
      refuse(file, want_q ? "qform_code" : "sform_code",
             std::string("expected > 0 for nifti_xform = \"") + (want_q ? "qform" : "sform") + "\", found 0");
    out.qform_used = want_q;
    return want_q ? qform_of(h, file) : sform_of(h, file);
  }
  if (has_q && has_s) {
    const RasForm q = qform_of(h, file), s = sform_of(h, file);
    out.disagreement_mm = corner_disagreement(q, s, out.dims) * out.mm_per_unit;
    if (!(out.disagreement_mm <= 0.01))
      refuse(file, "qform_code, sform_code",
             "expected the qform and the sform to agree within 0.01 mm at the 8 corner voxel centres, found " +
                 num(out.disagreement_mm) + " mm apart with " + both_codes(h) +
                 "; choose one with nifti_xform = \"qform\" or \"sform\"");
    out.qform_used = false;  // as nibabel's get_best_affine and ITK for SCANNER_ANAT: the sform
    return s;
  }
  out.qform_used = has_q;
  return has_q ? qform_of(h, file) : sform_of(h, file);
}

}  // namespace

int nifti_datatype_bytes(int datatype) {
  switch (datatype) {
    case 2: case 256: return 1;
    case 4: case 512: return 2;
    case 8: case 768: case 16: return 4;
    case 64: return 8;
    default: return 0;
  }
}

std::string nifti_datatype_name(int datatype) {
  switch (datatype) {
    case 0: return "UNKNOWN";
    case 1: return "BINARY";
    case 2: return "UINT8";
    case 4: return "INT16";
    case 8: return "INT32";
    case 16: return "FLOAT32";
    case 32: return "COMPLEX64";
    case 64: return "FLOAT64";
    case 128: return "RGB24";
    case 256: return "INT8";
    case 512: return "UINT16";
    case 768: return "UINT32";
    case 1024: return "INT64";
    case 1280: return "UINT64";
    case 1536: return "FLOAT128";
    case 1792: return "COMPLEX128";
    case 2048: return "COMPLEX256";
    case 2304: return "RGBA32";
    default: return "datatype " + std::to_string(datatype);
  }
}

std::string nifti_xform_code_name(int code) {
  switch (code) {
    case 0: return "UNKNOWN";
    case 1: return "SCANNER_ANAT";
    case 2: return "ALIGNED_ANAT";
    case 3: return "TALAIRACH";
    case 4: return "MNI_152";
    case 5: return "TEMPLATE_OTHER";
    default: return "code " + std::to_string(code);
  }
}

RasForm qform_of(const NiftiHeader& h, const std::string& file) {
  const double b = h.quatern_b, c = h.quatern_c, d = h.quatern_d;
  if (!std::isfinite(b) || !std::isfinite(c) || !std::isfinite(d))
    refuse(file, "quatern_b, quatern_c, quatern_d", "expected finite numbers, found " + num(b) + ", " + num(c) + ", " + num(d));
  const double radicand = 1.0 - (b * b + c * c + d * d);
  if (radicand < -1e-6)
    refuse(file, "quatern_b, quatern_c, quatern_d",
           "expected b² + c² + d² ≤ 1 (a unit quaternion), found " + num(1.0 - radicand));
  const double a = std::sqrt(std::fmax(radicand, 0.0));
  for (int k = 1; k <= 3; ++k) {
    const double p = h.pixdim[static_cast<std::size_t>(k)];
    if (!(std::isfinite(p) && p > 0))
      refuse(file, "pixdim[" + std::to_string(k) + "]", "expected a voxel size > 0 for the qform, found " + num(p));
  }
  double qfac = h.pixdim[0];
  if (qfac == 0) qfac = 1;
  if (qfac != 1 && qfac != -1)
    refuse(file, "pixdim[0]", "expected qfac −1 or 1 (0 read as 1), found " + num(h.pixdim[0]));
  if (!std::isfinite(h.qoffset_x) || !std::isfinite(h.qoffset_y) || !std::isfinite(h.qoffset_z))
    refuse(file, "qoffset_x, qoffset_y, qoffset_z", "expected finite numbers, found " + num(h.qoffset_x) + ", " +
                                                         num(h.qoffset_y) + ", " + num(h.qoffset_z));
  Mat3 r;
  r << a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c),  //
      2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b),     //
      2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b;
  RasForm f;
  f.m = r * Vec3(h.pixdim[1], h.pixdim[2], qfac * h.pixdim[3]).asDiagonal();
  f.q = Vec3(h.qoffset_x, h.qoffset_y, h.qoffset_z);
  return f;
}

RasForm sform_of(const NiftiHeader& h, const std::string& file) {
  static const char* const kRow[3] = {"srow_x", "srow_y", "srow_z"};
  RasForm f;
  for (int r = 0; r < 3; ++r) {
    const auto& row = h.srow[static_cast<std::size_t>(r)];
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(row[static_cast<std::size_t>(c)]))
        refuse(file, kRow[r], "expected finite numbers, found " + num(row[0]) + " " + num(row[1]) + " " + num(row[2]) +
                                  " " + num(row[3]));
    for (int c = 0; c < 3; ++c) f.m(r, c) = row[static_cast<std::size_t>(c)];
    f.q(r) = row[3];
  }
  for (int c = 0; c < 3; ++c)
    if (f.m.col(c).norm() == 0)
      refuse(file, "srow_x, srow_y, srow_z", "expected a non-zero vector for voxel axis " + std::to_string(c) + ", found 0 0 0");
  const double cosine = anatomy::axis_obliquity(f.m);
  if (cosine > anatomy::kMaxAxisCos)
    refuse(file, "srow_x, srow_y, srow_z",
           "expected orthogonal voxel axes (|cos| ≤ 1e-4), found |cos| = " + num(cosine) +
               " (a sheared or gantry-tilted grid: resample it in 3D Slicer)");
  return f;
}

double corner_disagreement(const RasForm& a, const RasForm& b, const anatomy::Index3& dims) {
  double worst = 0;
  for (int c = 0; c < 8; ++c) {
    const Vec3 n = corner(dims, c);
    worst = std::fmax(worst, ((a.m * n + a.q) - (b.m * n + b.q)).norm());
  }
  return worst;
}

NiftiLayout check_nifti_header(const NiftiHeader& h, NiftiXform xform, const std::string& file) {
  NiftiLayout out;
  check_dims(h, file, out);
  check_datatype(h, file, out);
  check_scaling(h, file);
  check_units(h, file, out);
  const RasForm form = choose_form(h, xform, file, out);
  const Mat3 flip = Vec3(-1, -1, 1).asDiagonal();  // F: RAS ↔ LPS
  out.grid.dims = out.dims;
  out.grid.axes = flip * form.m * out.mm_per_unit;
  out.grid.origin = flip * form.q * out.mm_per_unit;
  return out;
}

}  // namespace pcnl::imaging::detail
