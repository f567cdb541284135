// A NIfTI-1 / NIfTI-2 file built byte by byte for the NIfTI tests, independently of niftilib:
// the header offsets are the standard's (nifti1.h, nifti2.h), the qform quaternion comes from
// Eigen, and every field can be set to a value the reader must refuse. Big or little endian,
// one file (n+1 / n+2) or a .hdr/.img pair (ni1 / ni2), plain or gzip.
#pragma once

#include <zlib.h>

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "src/anatomy/label_volume.hpp"

namespace pcnl::imaging::testing {

struct RawNifti {
  int version = 1;
  bool big_endian = false;
  bool pair = false;                         ///< magic ni1 / ni2: data in the .img beside the .hdr
  std::array<std::int64_t, 8> dim{3, 2, 2, 2, 1, 1, 1, 1};
  int datatype = 512, bitpix = 16;
  std::array<double, 8> pixdim{1, 1, 1, 1, 0, 0, 0, 0};
  double vox_offset = -1;                    ///< −1: right after the header and its extender
  double scl_slope = 0, scl_inter = 0;
  int xyzt_units = 2;                        ///< mm
  int qform_code = 0, sform_code = 1;
  double quatern_b = 0, quatern_c = 0, quatern_d = 0, qoffset_x = 0, qoffset_y = 0, qoffset_z = 0;
  std::array<std::array<double, 4>, 3> srow{{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}}};
  std::string magic;                         ///< "": the right one for version and pair
  std::int32_t sizeof_hdr = 0;               ///< 0: 348 or 540
  std::vector<std::uint8_t> data;            ///< voxel bytes as stored (see set_values)

  std::size_t header_size() const { return version == 1 ? 348 : 540; }

  template <class T>
  void put(std::vector<std::uint8_t>& b, std::size_t at, T v) const {
    std::uint8_t tmp[sizeof(T)];
    std::memcpy(tmp, &v, sizeof(T));
    for (std::size_t i = 0; i < sizeof(T); ++i) b[at + i] = tmp[big_endian ? sizeof(T) - 1 - i : i];
  }

  /// Voxel values in file order (i fastest), encoded in the file's byte order.
  template <class T>
  void set_values(const std::vector<T>& v) {
    data.assign(v.size() * sizeof(T), 0);
    for (std::size_t n = 0; n < v.size(); ++n) put<T>(data, n * sizeof(T), v[n]);
    bitpix = static_cast<int>(8 * sizeof(T));
  }

  std::vector<std::uint8_t> header() const {
    std::vector<std::uint8_t> b(header_size() + 4, 0);  // + the extender: no extensions
    const auto off = vox_offset >= 0 ? vox_offset : (pair ? 0.0 : static_cast<double>(header_size() + 4));
    const std::int32_t size = sizeof_hdr ? sizeof_hdr : static_cast<std::int32_t>(header_size());
    put<std::int32_t>(b, 0, size);
    if (version == 1) {
      for (std::size_t i = 0; i < 8; ++i) {
        put<std::int16_t>(b, 40 + 2 * i, static_cast<std::int16_t>(dim[i]));
        put<float>(b, 76 + 4 * i, static_cast<float>(pixdim[i]));
      }
      put<std::int16_t>(b, 70, static_cast<std::int16_t>(datatype));
      put<std::int16_t>(b, 72, static_cast<std::int16_t>(bitpix));
      put<float>(b, 108, static_cast<float>(off));
      put<float>(b, 112, static_cast<float>(scl_slope));
      put<float>(b, 116, static_cast<float>(scl_inter));
      b[123] = static_cast<std::uint8_t>(xyzt_units);
      put<std::int16_t>(b, 252, static_cast<std::int16_t>(qform_code));
      put<std::int16_t>(b, 254, static_cast<std::int16_t>(sform_code));
      const double q[6] = {quatern_b, quatern_c, quatern_d, qoffset_x, qoffset_y, qoffset_z};
      for (std::size_t i = 0; i < 6; ++i) put<float>(b, 256 + 4 * i, static_cast<float>(q[i]));
      for (std::size_t r = 0; r < 3; ++r)
        for (std::size_t c = 0; c < 4; ++c) put<float>(b, 280 + 16 * r + 4 * c, static_cast<float>(srow[r][c]));
      const std::string m = magic.empty() ? std::string(pair ? "ni1" : "n+1", 4) : magic;
      std::memcpy(b.data() + 344, m.data(), std::min<std::size_t>(m.size(), 4));
    } else {
      for (std::size_t i = 0; i < 8; ++i) {
        put<std::int64_t>(b, 16 + 8 * i, dim[i]);
        put<double>(b, 104 + 8 * i, pixdim[i]);
      }
      put<std::int16_t>(b, 12, static_cast<std::int16_t>(datatype));
      put<std::int16_t>(b, 14, static_cast<std::int16_t>(bitpix));
      put<std::int64_t>(b, 168, static_cast<std::int64_t>(off));
      put<double>(b, 176, scl_slope);
      put<double>(b, 184, scl_inter);
      put<std::int32_t>(b, 344, qform_code);
      put<std::int32_t>(b, 348, sform_code);
      const double q[6] = {quatern_b, quatern_c, quatern_d, qoffset_x, qoffset_y, qoffset_z};
      for (std::size_t i = 0; i < 6; ++i) put<double>(b, 352 + 8 * i, q[i]);
      for (std::size_t r = 0; r < 3; ++r)
        for (std::size_t c = 0; c < 4; ++c) put<double>(b, 400 + 32 * r + 8 * c, srow[r][c]);
      put<std::int32_t>(b, 500, xyzt_units);
      const std::string m = magic.empty() ? std::string(pair ? "ni2\0\r\n\032\n" : "n+2\0\r\n\032\n", 8) : magic;
      std::memcpy(b.data() + 4, m.data(), std::min<std::size_t>(m.size(), 8));
    }
    return b;
  }

  /// The sform of an LPS grid: srow = F·[A o] (RAS).
  void set_sform(const anatomy::Grid3& g, int code = 1) {
    const anatomy::Mat3 m = anatomy::Vec3(-1, -1, 1).asDiagonal() * g.axes;
    const anatomy::Vec3 q = anatomy::Vec3(-1, -1, 1).asDiagonal() * g.origin;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) srow[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)] = m(r, c);
      srow[static_cast<std::size_t>(r)][3] = q(r);
    }
    sform_code = code;
  }

  /// The qform of an LPS grid: quaternion of F·A's rotation by Eigen (a ≥ 0), qfac from its
  /// handedness, pixdim = the spacings.
  void set_qform(const anatomy::Grid3& g, int code = 1) {
    anatomy::Mat3 m = anatomy::Vec3(-1, -1, 1).asDiagonal() * g.axes;
    const anatomy::Vec3 h = g.spacing();
    m = m * h.cwiseInverse().asDiagonal();
    double qfac = 1;
    if (m.determinant() < 0) {
      qfac = -1;
      m.col(2) *= -1;
    }
    Eigen::Quaterniond quat(m);
    quat.normalize();
    if (quat.w() < 0) quat.coeffs() *= -1;
    quatern_b = quat.x();
    quatern_c = quat.y();
    quatern_d = quat.z();
    const anatomy::Vec3 q = anatomy::Vec3(-1, -1, 1).asDiagonal() * g.origin;
    qoffset_x = q(0);
    qoffset_y = q(1);
    qoffset_z = q(2);
    pixdim = {qfac, h(0), h(1), h(2), 0, 0, 0, 0};
    qform_code = code;
  }

  /// A labelmap's dims and uint16 values (geometry is set separately).
  void set_volume(const anatomy::LabelVolume& v) {
    dim = {3, v.grid.dims[0], v.grid.dims[1], v.grid.dims[2], 1, 1, 1, 1};
    datatype = 512;
    set_values(v.values);
  }

  /// Writes `path` (.nii, .nii.gz; for a pair the .hdr, its .img beside it). Gzip if `.gz`.
  void write(const std::string& path) const {
    const auto h = header();
    if (!pair) {
      std::vector<std::uint8_t> all = h;
      const auto off = static_cast<std::size_t>(vox_offset >= 0 ? vox_offset : static_cast<double>(h.size()));
      all.resize(std::max(all.size(), off), 0);
      all.insert(all.end(), data.begin(), data.end());
      save(path, all);
    } else {
      save(path, std::vector<std::uint8_t>(h.begin(), h.end() - 4));
      save(path.substr(0, path.rfind(".hdr")) + ".img", data);
    }
  }

  static void save(const std::string& path, const std::vector<std::uint8_t>& bytes) {
    if (path.size() > 3 && path.compare(path.size() - 3, 3, ".gz") == 0) {
      gzFile f = gzopen(path.c_str(), "wb6");
      gzwrite(f, bytes.data(), static_cast<unsigned>(bytes.size()));
      gzclose(f);
      return;
    }
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                static_cast<std::streamsize>(bytes.size()));
  }
};

}  // namespace pcnl::imaging::testing
