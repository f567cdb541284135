// The NIfTI reader (see nifti.hpp): our checks on the raw bytes and on niftilib's header first,
// then niftilib's data read, then the values.
#include "tools/imaging/nifti.hpp"

#include <nifti2_io.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <cstdio>
#include <memory>

#include "src/config/fnv1a.hpp"
#include "tools/imaging/nifti_header.hpp"

namespace pcnl::imaging {

NiftiError::NiftiError(std::string file, std::string field, const std::string& detail)
    : std::runtime_error(file + ": " + field + ": " + detail), file_(std::move(file)), field_(std::move(field)) {}

NiftiXform parse_nifti_xform(std::string_view text) {
  if (text == "auto") return NiftiXform::automatic;
  if (text == "sform") return NiftiXform::sform;
  if (text == "qform") return NiftiXform::qform;
  throw std::invalid_argument("nifti_xform: expected \"auto\", \"sform\" or \"qform\", found \"" + std::string(text) + "\"");
}

std::string_view to_string(NiftiXform x) {
  switch (x) {
    case NiftiXform::sform: return "sform";
    case NiftiXform::qform: return "qform";
    case NiftiXform::automatic: break;
  }
  return "auto";
}

namespace detail {

std::vector<std::uint8_t> read_file_bytes(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw NiftiError(path, "file", std::string("expected a readable file, found: ") + std::strerror(errno));
  std::vector<std::uint8_t> bytes;
  if (std::fseek(f, 0, SEEK_END) == 0) {
    const long size = std::ftell(f);
    if (size > 0) bytes.reserve(static_cast<std::size_t>(size));
    std::rewind(f);
  }
  std::uint8_t buf[1 << 16];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.insert(bytes.end(), buf, buf + got);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw NiftiError(path, "file", "expected a readable file, found a read error");
  return bytes;
}

}  // namespace detail

namespace {

using Bytes = std::vector<std::uint8_t>;

std::uint64_t fnv1a(const Bytes& b, std::uint64_t h = config::kFnv1aOffset) {
  return config::fnv1a64(std::string_view(reinterpret_cast<const char*>(b.data()), b.size()), h);
}

bool is_gzip(const Bytes& b) { return b.size() >= 2 && b[0] == 0x1f && b[1] == 0x8b; }

/// What niftilib will read of a gzip file: the inflation (one gzip member, trailer checked),
/// kept whole: the data section is checked against what niftilib delivers.
Bytes inflate_all(const Bytes& raw, const std::string& file) {
  z_stream z{};
  if (inflateInit2(&z, 15 + 16) != Z_OK) throw NiftiError(file, "gzip", "expected zlib to start, found it did not");
  std::unique_ptr<z_stream, int (*)(z_stream*)> guard(&z, inflateEnd);
  z.next_in = const_cast<Bytef*>(raw.data());
  z.avail_in = static_cast<uInt>(raw.size());  // NIfTI files handled here are < 4 GiB compressed
  Bytes out;
  std::vector<Bytef> buf(1 << 16);
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    z.next_out = buf.data();
    z.avail_out = static_cast<uInt>(buf.size());
    rc = inflate(&z, Z_NO_FLUSH);
    if (rc != Z_OK && rc != Z_STREAM_END)
      throw NiftiError(file, "gzip", std::string("expected an intact gzip stream, found ") +
                                         (rc == Z_BUF_ERROR ? "it ends early (truncated)" : (z.msg ? z.msg : "an error")));
    out.insert(out.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(buf.size() - z.avail_out));
  }
  if (z.avail_in != 0)
    throw NiftiError(file, "gzip", "expected one gzip member, found " + std::to_string(z.avail_in) + " bytes after it");
  return out;
}

std::uint32_t bswap32(std::uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

std::string printable(const std::uint8_t* p, std::size_t n) {
  std::string s = "\"";
  for (std::size_t i = 0; i < n; ++i) {
    char buf[8];
    if (p[i] >= 0x20 && p[i] < 0x7f) s += static_cast<char>(p[i]);
    else { std::snprintf(buf, sizeof buf, "\\x%02x", p[i]); s += buf; }
  }
  return s + "\"";
}

/// What the first bytes say: version, pair or single file, byte order. Refuses ANALYZE 7.5,
/// NIfTI-ASCII and anything that is not a NIfTI header.
struct Kind {
  int version = 1;
  bool pair = false;
  bool big_endian = false;
};

Kind kind_of(const Bytes& head, const std::string& file) {
  static const char kAscii[] = "<nifti_image";
  if (head.size() >= sizeof kAscii - 1 && std::memcmp(head.data(), kAscii, sizeof kAscii - 1) == 0)
    throw NiftiError(file, "nifti_type", "expected a binary NIfTI-1 or NIfTI-2 header, found NIfTI-ASCII (nifti_type 3)");
  if (head.size() < 4) throw NiftiError(file, "sizeof_hdr", "expected a 348- or 540-byte header, found " + std::to_string(head.size()) + " bytes");
  std::uint32_t size;
  std::memcpy(&size, head.data(), 4);
  Kind k;
  if (size != 348 && size != 540) {
    size = bswap32(size);
    k.big_endian = true;  // niftilib's header read does not swap (3.0.1): nifti.cpp does
  }
  if (size != 348 && size != 540)
    throw NiftiError(file, "sizeof_hdr", "expected 348 (NIfTI-1) or 540 (NIfTI-2) in either byte order, found " +
                                             std::to_string(bswap32(size)) + " / " + std::to_string(size));
  k.version = size == 540 ? 2 : 1;
  if (head.size() < size)
    throw NiftiError(file, "header", "expected " + std::to_string(size) + " bytes, found " + std::to_string(head.size()) + " (truncated)");
  if (k.version == 1) {
    const std::uint8_t* m = head.data() + 344;
    if (std::memcmp(m, "n+1\0", 4) != 0 && std::memcmp(m, "ni1\0", 4) != 0)
      throw NiftiError(file, "magic",
                       "expected \"n+1\" or \"ni1\" (NIfTI-1), found " + printable(m, 4) +
                           ": ANALYZE 7.5 (nifti_type 0, no orientation) or another format; convert it to NIfTI");
    k.pair = m[1] == 'i';
  } else {
    const std::uint8_t* m = head.data() + 4;
    if (std::memcmp(m, "n+2\0\r\n\032\n", 8) != 0 && std::memcmp(m, "ni2\0\r\n\032\n", 8) != 0)
      throw NiftiError(file, "magic", "expected \"n+2\" or \"ni2\" + \\r\\n\\032\\n (NIfTI-2), found " + printable(m, 8));
    k.pair = m[1] == 'i';
  }
  return k;
}

template <class H>
detail::NiftiHeader copy_header(const H& s, int version) {
  detail::NiftiHeader h;
  h.version = version;
  for (std::size_t i = 0; i < 8; ++i) {
    h.dim[i] = static_cast<std::int64_t>(s.dim[i]);
    h.pixdim[i] = static_cast<double>(s.pixdim[i]);
  }
  h.datatype = s.datatype;
  h.bitpix = s.bitpix;
  h.vox_offset = static_cast<double>(s.vox_offset);
  h.scl_slope = static_cast<double>(s.scl_slope);
  h.scl_inter = static_cast<double>(s.scl_inter);
  h.xyzt_units = static_cast<unsigned char>(s.xyzt_units);
  h.qform_code = s.qform_code;
  h.sform_code = s.sform_code;
  h.quatern_b = static_cast<double>(s.quatern_b);
  h.quatern_c = static_cast<double>(s.quatern_c);
  h.quatern_d = static_cast<double>(s.quatern_d);
  h.qoffset_x = static_cast<double>(s.qoffset_x);
  h.qoffset_y = static_cast<double>(s.qoffset_y);
  h.qoffset_z = static_cast<double>(s.qoffset_z);
  for (std::size_t c = 0; c < 4; ++c) {
    h.srow[0][c] = static_cast<double>(s.srow_x[c]);
    h.srow[1][c] = static_cast<double>(s.srow_y[c]);
    h.srow[2][c] = static_cast<double>(s.srow_z[c]);
  }
  return h;
}

/// niftilib's header of `path` in native byte order.
detail::NiftiHeader library_header(const std::string& path, const Kind& k) {
  int nver = -1;
  std::unique_ptr<void, void (*)(void*)> raw(nifti_read_header(path.c_str(), &nver, 0), std::free);
  if (!raw || nver != k.version)
    throw NiftiError(path, "header", "expected niftilib to read a NIfTI-" + std::to_string(k.version) +
                                         " header, found it did not (version " + std::to_string(nver) + ")");
  if (k.big_endian) swap_nifti_header(raw.get(), nver);
  if (nver == 1) return copy_header(*static_cast<const nifti_1_header*>(raw.get()), 1);
  return copy_header(*static_cast<const nifti_2_header*>(raw.get()), 2);
}

struct NimFree {
  void operator()(nifti_image* p) const { nifti_image_free(p); }
};
using NimPtr = std::unique_ptr<nifti_image, NimFree>;

template <class T>
void convert(const nifti_image& nim, const anatomy::Grid3& g, const std::string& file, std::vector<std::uint16_t>& out) {
  const T* src = static_cast<const T*>(nim.data);
  out.resize(g.voxels());
  for (std::size_t n = 0; n < out.size(); ++n) {
    const T v = src[n];
    bool ok;
    if constexpr (std::is_floating_point_v<T>) ok = v >= 0 && v <= 65535 && std::floor(v) == v;
    else if constexpr (std::is_signed_v<T>) ok = v >= 0 && v <= 65535;
    else ok = v <= 65535u;
    if (!ok) {
      const std::size_t i = n % static_cast<std::size_t>(g.dims[0]);
      const std::size_t j = (n / static_cast<std::size_t>(g.dims[0])) % static_cast<std::size_t>(g.dims[1]);
      const std::size_t k = n / (static_cast<std::size_t>(g.dims[0]) * static_cast<std::size_t>(g.dims[1]));
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g", static_cast<double>(v));
      throw NiftiError(file, "data",
                       "expected labels: integers 0…65535, found " + std::string(buf) + " at voxel (" + std::to_string(i) +
                           ", " + std::to_string(j) + ", " + std::to_string(k) + ")");
    }
    out[n] = static_cast<std::uint16_t>(v);
  }
}

void convert_data(const nifti_image& nim, int datatype, const anatomy::Grid3& g, const std::string& file,
                  std::vector<std::uint16_t>& out) {
  switch (datatype) {
    case 2: convert<std::uint8_t>(nim, g, file, out); break;
    case 4: convert<std::int16_t>(nim, g, file, out); break;
    case 8: convert<std::int32_t>(nim, g, file, out); break;
    case 16: convert<float>(nim, g, file, out); break;
    case 64: convert<double>(nim, g, file, out); break;
    case 256: convert<std::int8_t>(nim, g, file, out); break;
    case 512: convert<std::uint16_t>(nim, g, file, out); break;
    case 768: convert<std::uint32_t>(nim, g, file, out); break;
    default: throw NiftiError(file, "datatype", "expected a checked datatype, found " + std::to_string(datatype));
  }
}

/// The voxel bytes niftilib will read must all be there (it zero-fills a short file); extra
/// bytes only warn. Returns the data section's offset.
std::size_t check_data_size(const Bytes& c, double vox_offset, std::uint64_t need, const std::string& data_file,
                            std::vector<std::string>& warnings) {
  const auto offset = static_cast<std::uint64_t>(vox_offset);
  if (c.size() < offset + need)
    throw NiftiError(data_file, "data",
                     "expected " + std::to_string(need) + " bytes of voxels from byte " + std::to_string(offset) + ", found " +
                         std::to_string(c.size() > offset ? c.size() - offset : 0) + " (truncated)");
  if (c.size() > offset + need)
    warnings.push_back(data_file + ": data: " + std::to_string(c.size() - offset - need) + " bytes after the voxels, ignored");
  return static_cast<std::size_t>(offset);
}

/// Floats are labels only if finite; niftilib would turn NaN and ±Inf into 0 (background)
/// without a word, so they are looked for in the file's own bytes first.
template <class F, class U>
void check_finite(const std::uint8_t* p, std::size_t count, bool big_endian, const anatomy::Grid3& g, const std::string& file) {
  for (std::size_t n = 0; n < count; ++n) {
    U bits = 0;
    for (std::size_t b = 0; b < sizeof(U); ++b)
      bits |= static_cast<U>(static_cast<U>(p[n * sizeof(U) + b]) << (8 * (big_endian ? sizeof(U) - 1 - b : b)));
    F v;
    std::memcpy(&v, &bits, sizeof v);
    if (!std::isfinite(v)) {
      const std::size_t nx = static_cast<std::size_t>(g.dims[0]), ny = static_cast<std::size_t>(g.dims[1]);
      throw NiftiError(file, "data", "expected labels: integers 0…65535, found " + std::string(std::isnan(v) ? "NaN" : "infinity") +
                                         " at voxel (" + std::to_string(n % nx) + ", " + std::to_string(n / nx % ny) + ", " +
                                         std::to_string(n / (nx * ny)) + ")");
    }
  }
}

/// niftilib's voxels (native order) must be the file's bytes: it finds the image file by name
/// and takes x.nii's voxels when asked for x.nii.gz with both present.
void check_same_voxels(const nifti_image& nim, const std::uint8_t* file_bytes, std::uint64_t need, int bytes_per_voxel,
                       bool big_endian, const std::string& file) {
  const auto* got = static_cast<const std::uint8_t*>(nim.data);
  const auto w = static_cast<std::size_t>(bytes_per_voxel);
  const bool swap = big_endian && w > 1;
  if (!swap && std::memcmp(got, file_bytes, need) == 0) return;
  for (std::size_t n = 0; n < need; ++n) {
    const std::size_t src = swap ? (n / w) * w + (w - 1 - n % w) : n;
    if (got[n] != file_bytes[src])
      throw NiftiError(file, "data",
                       "expected niftilib to deliver this file's voxels, found others from byte " + std::to_string(n) +
                           " (is an x.nii beside an x.nii.gz, or an x.img beside an x.img.gz? niftilib picks by name)");
  }
}

/// niftilib finds voxels by trying names (x.nii before x.nii.gz, x.img before x.img.gz): with
/// both present it would mix two files. Refused by name here; check_same_voxels is the net.
void check_no_sibling(const std::string& path, bool pair) {
  const auto ends = [&](const char* suffix) {
    const std::size_t n = std::strlen(suffix);
    return path.size() > n && path.compare(path.size() - n, n, suffix) == 0;
  };
  std::string a, b;
  if (!pair && ends(".nii.gz")) {
    a = path;
    b = path.substr(0, path.size() - 3);
  } else if (pair && (ends(".hdr") || ends(".hdr.gz"))) {
    const std::string stem = path.substr(0, path.size() - (ends(".gz") ? 7 : 4));
    a = stem + ".img";
    b = stem + ".img.gz";
    if (::access(a.c_str(), F_OK) != 0) return;
  } else {
    return;
  }
  if (::access(b.c_str(), F_OK) == 0)
    throw NiftiError(path, "data", "expected one image file, found both " + a + " and " + b +
                                       " (niftilib would take the voxels of " + (pair ? a : b) + "): remove or rename one");
}

void check_vox_offset(const detail::NiftiHeader& h, const Kind& kind, const std::string& path) {
  const double least = kind.pair ? 0 : (kind.version == 1 ? 348 : 540);
  if (!(h.vox_offset >= least && std::floor(h.vox_offset) == h.vox_offset))
    throw NiftiError(path, "vox_offset",
                     "expected a whole byte offset ≥ " + std::to_string(static_cast<int>(least)) +
                         (kind.pair ? "" : " (past the header)") + ", found " + std::to_string(h.vox_offset));
}

NiftiImage summary_of(const Kind& kind, const detail::NiftiHeader& h, detail::NiftiLayout& layout) {
  NiftiImage out;
  out.version = kind.version;
  out.pair = kind.pair;
  out.big_endian = kind.big_endian;
  out.datatype = h.datatype;
  out.qform_code = h.qform_code;
  out.sform_code = h.sform_code;
  out.qform_used = layout.qform_used;
  out.disagreement_mm = layout.disagreement_mm;
  out.mm_per_unit = layout.mm_per_unit;
  out.warnings = std::move(layout.warnings);
  return out;
}

/// niftilib's image of `path`, header only, after the sibling check.
NimPtr open_image(const std::string& path, const Kind& kind) {
  check_no_sibling(path, kind.pair);
  NimPtr nim(nifti_image_read(path.c_str(), 0));
  if (!nim || !nim->iname || !nim->fname)
    throw NiftiError(path, "header", "expected niftilib to read it, found it refused the file");
  if (std::strcmp(nim->fname, path.c_str()) != 0)
    throw NiftiError(path, "header", std::string("expected niftilib to read this file, found it reading ") + nim->fname);
  return nim;
}

}  // namespace

NiftiImage read_nifti(const std::string& path, NiftiXform xform) {
  nifti_set_debug_level(0);
  const Bytes raw = detail::read_file_bytes(path);
  const Bytes inflated = is_gzip(raw) ? inflate_all(raw, path) : Bytes();
  const Bytes& content = is_gzip(raw) ? inflated : raw;
  const Kind kind = kind_of(content, path);
  const detail::NiftiHeader h = library_header(path, kind);
  check_vox_offset(h, kind, path);
  detail::NiftiLayout layout = detail::check_nifti_header(h, xform, path);
  NiftiImage out = summary_of(kind, h, layout);

  // The data: every byte present, floats finite, then niftilib's read checked against the file.
  NimPtr nim = open_image(path, kind);
  const std::uint64_t need = layout.grid.voxels() * static_cast<std::uint64_t>(layout.bytes_per_voxel);
  std::uint64_t hash = fnv1a(raw);
  Bytes image_content;  // a pair's .img (inflated)
  std::string data_file = path;
  if (kind.pair) {
    data_file = nim->iname;
    Bytes img = detail::read_file_bytes(data_file);
    hash = fnv1a(img, hash);
    image_content = is_gzip(img) ? inflate_all(img, data_file) : std::move(img);
  }
  const Bytes& data_bytes = kind.pair ? image_content : content;
  const std::uint8_t* voxels = data_bytes.data() + check_data_size(data_bytes, h.vox_offset, need, data_file, out.warnings);
  if (h.datatype == 16) check_finite<float, std::uint32_t>(voxels, layout.grid.voxels(), kind.big_endian, layout.grid, data_file);
  if (h.datatype == 64) check_finite<double, std::uint64_t>(voxels, layout.grid.voxels(), kind.big_endian, layout.grid, data_file);
  if (nim->nx != layout.dims[0] || nim->ny != layout.dims[1] || nim->nz != layout.dims[2] || nim->datatype != h.datatype ||
      nim->nbyper != layout.bytes_per_voxel)
    throw NiftiError(path, "header", "expected niftilib to see the dimensions and datatype checked, found others");
  if (nifti_image_load(nim.get()) < 0 || !nim->data)
    throw NiftiError(path, "data", "expected niftilib to read " + std::to_string(need) + " bytes of voxels, found it failed");
  check_same_voxels(*nim, voxels, need, layout.bytes_per_voxel, kind.big_endian, data_file);

  out.volume.grid = layout.grid;
  out.volume.layers = 1;
  out.volume.source = path;
  out.volume.fnv1a = hash;
  convert_data(*nim, h.datatype, layout.grid, data_file, out.volume.values);
  return out;
}

}  // namespace pcnl::imaging
