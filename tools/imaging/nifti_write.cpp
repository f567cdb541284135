// The NIfTI writer (see nifti.hpp): NIfTI-1 through niftilib's own writer, NIfTI-2 with
// niftilib's header conversion and our bytes (3.0.1's nifti_image_write cannot write NIfTI-2).
#include <nifti2_io.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "src/config/fnv1a.hpp"
#include "tools/imaging/nifti.hpp"
#include "tools/imaging/nifti_header.hpp"

namespace pcnl::imaging {

namespace {

using anatomy::Mat3;
using anatomy::Vec3;

struct NimFree {
  void operator()(nifti_image* p) const { nifti_image_free(p); }
};

[[noreturn]] void refuse(const std::string& path, const std::string& detail) { throw NiftiError(path, "write", detail); }

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() > n && s.compare(s.size() - n, n, suffix) == 0;
}

/// The largest value a datatype holds (all are ≥ 0 … max for labels).
long max_of(NiftiDatatype t) {
  switch (t) {
    case NiftiDatatype::uint8: return 255;
    case NiftiDatatype::int8: return 127;
    case NiftiDatatype::int16: return 32767;
    default: return 65535;
  }
}

void check_volume(const anatomy::LabelVolume& v, const std::string& path, const NiftiWriteOptions& o) {
  if (o.version != 1 && o.version != 2) refuse(path, "expected NIfTI version 1 or 2, found " + std::to_string(o.version));
  if (!ends_with(path, ".nii") && !ends_with(path, ".nii.gz")) refuse(path, "expected a name ending in .nii or .nii.gz");
  if (v.layers != 1) refuse(path, "expected one layer (NIfTI holds one value per voxel), found " + std::to_string(v.layers));
  for (const std::int32_t n : v.grid.dims)
    if (n < 1) refuse(path, "expected ≥ 1 voxel per axis, found " + std::to_string(n));
  if (v.values.size() != v.grid.voxels())
    refuse(path, "expected " + std::to_string(v.grid.voxels()) + " values, found " + std::to_string(v.values.size()));
  if (!v.grid.axes.allFinite() || !v.grid.origin.allFinite()) refuse(path, "expected a finite grid");
  for (int c = 0; c < 3; ++c)
    if (v.grid.axes.col(c).norm() == 0) refuse(path, "expected non-zero axis vectors");
  if (anatomy::axis_obliquity(v.grid.axes) > anatomy::kMaxAxisCos) refuse(path, "expected orthogonal axes (a qform needs them)");
  const long top = max_of(o.datatype);
  for (std::size_t n = 0; n < v.values.size(); ++n)
    if (v.values[n] > top)
      refuse(path, "expected values ≤ " + std::to_string(top) + " for " +
                       detail::nifti_datatype_name(static_cast<int>(o.datatype)) + ", found " + std::to_string(v.values[n]));
}

template <class T>
void fill(void* data, const std::vector<std::uint16_t>& values) {
  T* out = static_cast<T*>(data);
  for (std::size_t n = 0; n < values.size(); ++n) out[n] = static_cast<T>(values[n]);
}

void fill_data(nifti_image& nim, NiftiDatatype t, const std::vector<std::uint16_t>& values) {
  switch (t) {
    case NiftiDatatype::uint8: fill<std::uint8_t>(nim.data, values); break;
    case NiftiDatatype::int8: fill<std::int8_t>(nim.data, values); break;
    case NiftiDatatype::int16: fill<std::int16_t>(nim.data, values); break;
    case NiftiDatatype::uint16: fill<std::uint16_t>(nim.data, values); break;
    case NiftiDatatype::int32: fill<std::int32_t>(nim.data, values); break;
    case NiftiDatatype::uint32: fill<std::uint32_t>(nim.data, values); break;
    case NiftiDatatype::float32: fill<float>(nim.data, values); break;
    case NiftiDatatype::float64: fill<double>(nim.data, values); break;
  }
}

/// Both forms from the grid: sform = the RAS matrix, qform = its quaternion (the writer uses the
/// quatern fields, not qto_xyz), codes 1 SCANNER_ANAT, units mm.
void set_geometry(nifti_image& nim, const anatomy::Grid3& g) {
  const Mat3 flip = Vec3(-1, -1, 1).asDiagonal();
  const Mat3 m = flip * g.axes;
  const Vec3 q = flip * g.origin;
  nifti_dmat44 r{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.m[i][j] = m(i, j);
    r.m[i][3] = q(i);
  }
  r.m[3][3] = 1;
  double qb, qc, qd, qx, qy, qz, dx, dy, dz, qfac;
  nifti_dmat44_to_quatern(r, &qb, &qc, &qd, &qx, &qy, &qz, &dx, &dy, &dz, &qfac);
  nim.quatern_b = qb;
  nim.quatern_c = qc;
  nim.quatern_d = qd;
  nim.qoffset_x = qx;
  nim.qoffset_y = qy;
  nim.qoffset_z = qz;
  nim.qfac = qfac;
  nim.pixdim[0] = qfac;
  nim.dx = nim.pixdim[1] = dx;
  nim.dy = nim.pixdim[2] = dy;
  nim.dz = nim.pixdim[3] = dz;
  nim.qto_xyz = nifti_quatern_to_dmat44(qb, qc, qd, qx, qy, qz, dx, dy, dz, qfac);
  nim.qto_ijk = nifti_dmat44_inverse(nim.qto_xyz);
  nim.sto_xyz = r;
  nim.sto_ijk = nifti_dmat44_inverse(r);
  nim.qform_code = NIFTI_XFORM_SCANNER_ANAT;
  nim.sform_code = NIFTI_XFORM_SCANNER_ANAT;
  nim.xyz_units = NIFTI_UNITS_MM;
  nim.time_units = NIFTI_UNITS_UNKNOWN;
  nim.scl_slope = 0;  // "no scaling" (§1.2)
  nim.scl_inter = 0;
  std::snprintf(nim.descrip, sizeof nim.descrip, "pcnl labelmap");
}

/// NIfTI-2, one file: niftilib's header, its 4-byte extender (no extensions), the voxels.
void write_nifti2(nifti_image& nim, const std::string& tmp, bool gz, const std::string& path) {
  nim.nifti_type = NIFTI_FTYPE_NIFTI2_1;
  nim.iname_offset = 544;
  nifti_2_header hdr;
  if (nifti_convert_nim2n2hdr(&nim, &hdr) != 0) refuse(path, "expected niftilib to build the NIfTI-2 header, found it failed");
  static const char kMagic[8] = {'n', '+', '2', '\0', '\r', '\n', '\032', '\n'};
  std::memcpy(hdr.magic, kMagic, sizeof kMagic);
  hdr.vox_offset = 544;
  gzFile f = gzopen(tmp.c_str(), gz ? "wb6" : "wbT");
  if (!f) refuse(path, std::string("expected to create ") + tmp + ", found: " + std::strerror(errno));
  const char extender[4] = {0, 0, 0, 0};
  bool ok = gzwrite(f, &hdr, sizeof hdr) == static_cast<int>(sizeof hdr) && gzwrite(f, extender, 4) == 4;
  const auto* data = static_cast<const char*>(nim.data);
  const auto total = static_cast<std::size_t>(nim.nvox) * static_cast<std::size_t>(nim.nbyper);
  for (std::size_t at = 0; ok && at < total;) {  // gzwrite takes an unsigned count: 1 GiB at a time
    const auto n = static_cast<unsigned>(std::min<std::size_t>(total - at, std::size_t{1} << 30));
    ok = gzwrite(f, data + at, n) == static_cast<int>(n);
    at += n;
  }
  if (gzclose(f) != Z_OK || !ok) refuse(path, "expected to write " + tmp + ", found a write error");
}

}  // namespace

std::uint64_t write_nifti(const anatomy::LabelVolume& v, const std::string& path, const NiftiWriteOptions& options) {
  nifti_set_debug_level(0);
  check_volume(v, path, options);
  const bool gz = ends_with(path, ".gz");
  const std::string stem = path.substr(0, path.size() - (gz ? 7 : 4));
  const std::string tmp = stem + ".partial-" + std::to_string(::getpid()) + (gz ? ".nii.gz" : ".nii");

  const std::int64_t dims[8] = {3, v.grid.dims[0], v.grid.dims[1], v.grid.dims[2], 1, 1, 1, 1};
  std::unique_ptr<nifti_image, NimFree> nim(nifti_make_new_nim(dims, static_cast<int>(options.datatype), 1));
  if (!nim || !nim->data) refuse(path, "expected niftilib to make an image, found it failed");
  fill_data(*nim, options.datatype, v.values);
  set_geometry(*nim, v.grid);

  std::remove(tmp.c_str());
  if (options.version == 1) {
    if (nifti_set_filenames(nim.get(), tmp.c_str(), 0, 1) != 0) refuse(path, "expected niftilib to take the name " + tmp);
    nim->nifti_type = NIFTI_FTYPE_NIFTI1_1;
    nifti_image_write(nim.get());  // void: success is checked by the file below
    if (::access(tmp.c_str(), F_OK) != 0) refuse(path, "expected niftilib to write " + tmp + ", found no file");
  } else {
    write_nifti2(*nim, tmp, gz, path);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    refuse(path, "expected to rename " + tmp + " to it, found: " + why);
  }
  const std::vector<std::uint8_t> bytes = detail::read_file_bytes(path);
  return config::fnv1a64(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace pcnl::imaging
