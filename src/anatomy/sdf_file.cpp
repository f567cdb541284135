#include "src/anatomy/sdf_file.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

#include "src/field/field_file.hpp"  // the project's crc32

namespace pcnl::anatomy {

namespace {

constexpr char kMagic[8] = {'P', 'C', 'N', 'L', 'S', 'D', 'F', '1'};
constexpr std::size_t kFixed = 156;      // bytes before the descriptors
constexpr std::size_t kDescriptor = 64;  // bytes per field descriptor
constexpr std::size_t kAt_version = 8, kAt_header = 12, kAt_axes = 16, kAt_origin = 88, kAt_dims = 112,
                      kAt_count = 124, kAt_hash = 128, kAt_clamp = 136, kAt_half = 144, kAt_algorithm = 152;
// within a descriptor
constexpr std::size_t kD_class = 32, kD_role = 33, kD_encoding = 34, kD_rounding = 35, kD_lsb = 36, kD_margin = 40,
                      kD_offset = 48, kD_crc = 56, kD_reserved = 60;

std::size_t header_bytes(std::size_t fields) { return kFixed + kDescriptor * fields + 4; }

std::size_t value_bytes(Encoding e) { return e == Encoding::f32 ? 4 : 2; }

template <class T>
void put(std::uint8_t* b, std::size_t at, T v) {
  std::memcpy(b + at, &v, sizeof(T));  // the box and every supported host are little-endian
}

template <class T>
T get(const std::uint8_t* b, std::size_t at) {
  T v;
  std::memcpy(&v, b + at, sizeof(T));
  return v;
}

std::uint32_t crc(const std::uint8_t* p, std::size_t n) { return field::crc32(p, n); }

const std::uint8_t* payload_bytes(const SdfField& f) {
  return f.encoding == Encoding::f32 ? reinterpret_cast<const std::uint8_t*>(f.f32.data())
                                     : reinterpret_cast<const std::uint8_t*>(f.i16.data());
}

/// The checks of one parse, each failure naming the file.
class Parse {
 public:
  Parse(const std::uint8_t* b, std::size_t n, const std::string& name) : b_(b), n_(n), name_(name) {}
  [[noreturn]] void fail(const std::string& msg) const { throw SdfError(name_ + ": " + msg); }
  double finite(std::size_t at, const std::string& what) const {
    const double v = get<double>(b_, at);
    if (!std::isfinite(v)) fail(what + ": expected a finite number, found " + std::to_string(v));
    return v;
  }
  Sdf run() const;

 private:
  void check_preamble() const;
  Grid3 grid() const;
  SdfField descriptor(std::size_t i, std::size_t nodes, std::uint64_t& offset, std::uint32_t& payload_crc) const;
  const std::uint8_t* b_;
  std::size_t n_;
  const std::string& name_;
};

void Parse::check_preamble() const {
  if (n_ < 8 || std::memcmp(b_, kMagic, 7) != 0) fail("not a pcnl SDF file (bad magic)");
  if (n_ < kAt_count + 4) fail("truncated: " + std::to_string(n_) + " bytes, shorter than the header");
  const auto version = get<std::uint32_t>(b_, kAt_version);
  if (b_[7] != '1' || version != kSdfVersion) {
    fail("version: expected " + std::to_string(kSdfVersion) + ", found " + std::to_string(version) +
         " (magic '" + std::string(1, char(b_[7])) + "'); rebuild it with this pcnl-anatomy");
  }
  const auto count = get<std::uint32_t>(b_, kAt_count);
  if (count < 1 || count > static_cast<std::uint32_t>(kMaxFields)) {
    fail("field count: expected 1 to " + std::to_string(kMaxFields) + ", found " + std::to_string(count));
  }
  const auto header = get<std::uint32_t>(b_, kAt_header);
  if (header != header_bytes(count)) {
    fail("header bytes: expected " + std::to_string(header_bytes(count)) + " for " + std::to_string(count) +
         " fields, found " + std::to_string(header));
  }
  if (n_ < header) fail("truncated: " + std::to_string(n_) + " bytes, shorter than the " + std::to_string(header) + "-byte header");
  if (crc(b_, header - 4) != get<std::uint32_t>(b_, header - 4)) fail("header CRC mismatch: the file is corrupted");
}

Grid3 Parse::grid() const {
  Grid3 g;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) {
      g.axes(r, c) = finite(kAt_axes + 8 * static_cast<std::size_t>(3 * c + r), "A[" + std::to_string(r) + "][" + std::to_string(c) + "]");
    }
  for (int r = 0; r < 3; ++r) g.origin[r] = finite(kAt_origin + 8 * static_cast<std::size_t>(r), "origin[" + std::to_string(r) + "]");
  for (int a = 0; a < 3; ++a) {
    g.dims[a] = get<std::int32_t>(b_, kAt_dims + 4 * static_cast<std::size_t>(a));
    if (g.dims[a] < kMinSdfDim || g.dims[a] > kMaxSdfDim) {
      fail("dims[" + std::to_string(a) + "]: expected " + std::to_string(kMinSdfDim) + " to " + std::to_string(kMaxSdfDim) +
           " nodes, found " + std::to_string(g.dims[a]));
    }
    if (!(g.axes.col(a).norm() > 0)) fail("A: axis " + std::to_string(a) + " is zero: impossible grid");
  }
  const double cos = axis_obliquity(g.axes);
  if (cos > kMaxAxisCos) {
    fail("A: axes not orthogonal (largest |cos| " + std::to_string(cos) + ", at most " + std::to_string(kMaxAxisCos) + ")");
  }
  return g;
}

SdfField Parse::descriptor(std::size_t i, std::size_t nodes, std::uint64_t& offset, std::uint32_t& payload_crc) const {
  const std::size_t at = kFixed + kDescriptor * i;
  const std::string where = "field " + std::to_string(i);
  const char* name = reinterpret_cast<const char*>(b_ + at);
  const std::size_t len = strnlen(name, 32);
  if (len == 0 || len > kMaxFieldName) fail(where + ": name: expected 1 to 31 bytes and a NUL, found " + std::to_string(len));
  for (std::size_t k = len; k < 32; ++k)
    if (name[k] != 0) fail(where + ": name: bytes after the NUL must be zero");
  SdfField f;
  f.name.assign(name, len);
  const std::string w = where + " (" + f.name + ")";
  f.tissue_class = b_[at + kD_class];
  if (b_[at + kD_role] > static_cast<std::uint8_t>(FieldRole::safety)) fail(w + ": role: expected 0 to 4, found " + std::to_string(b_[at + kD_role]));
  f.role = static_cast<FieldRole>(b_[at + kD_role]);
  if (b_[at + kD_encoding] > 1) fail(w + ": encoding: expected 0 (f32) or 1 (int16), found " + std::to_string(b_[at + kD_encoding]));
  f.encoding = static_cast<Encoding>(b_[at + kD_encoding]);
  if (b_[at + kD_rounding] > 1) fail(w + ": rounding: expected 0 (nearest) or 1 (floor), found " + std::to_string(b_[at + kD_rounding]));
  f.rounding = static_cast<Rounding>(b_[at + kD_rounding]);
  if (f.role == FieldRole::safety && f.rounding != Rounding::floor) {
    fail(w + ": rounding: a safety field must be floor-rounded (stored <= true), found nearest");
  }
  f.lsb = double(get<float>(b_, at + kD_lsb));
  if (!(std::isfinite(f.lsb) && f.lsb > 0)) fail(w + ": LSB: expected a finite value > 0, found " + std::to_string(f.lsb));
  if (f.encoding == Encoding::f32 && f.lsb != 1.0) fail(w + ": LSB: expected 1 for f32, found " + std::to_string(f.lsb));
  f.margin_mm = finite(at + kD_margin, w + ": margin");
  if (get<std::uint32_t>(b_, at + kD_reserved) != 0) fail(w + ": reserved: expected 0");
  offset = get<std::uint64_t>(b_, at + kD_offset);
  payload_crc = get<std::uint32_t>(b_, at + kD_crc);
  if (f.encoding == Encoding::f32) {
    f.f32.resize(nodes);
  } else {
    f.i16.resize(nodes);
  }
  return f;
}

Sdf Parse::run() const {
  check_preamble();
  Sdf s;
  s.grid = grid();
  s.input_hash = get<std::uint64_t>(b_, kAt_hash);
  s.clamp_mm = finite(kAt_clamp, "clamp_mm");
  if (!(s.clamp_mm > 0)) fail("clamp_mm: expected > 0, found " + std::to_string(s.clamp_mm));
  const double half = finite(kAt_half, "half diagonal");
  if (std::fabs(half - s.half_diagonal()) > 1e-9 * std::fmax(1.0, half)) {
    fail("half diagonal: the header says " + std::to_string(half) + " mm, A gives " + std::to_string(s.half_diagonal()) +
         " mm: impossible grid");
  }
  const auto algorithm = get<std::uint32_t>(b_, kAt_algorithm);
  if (algorithm < 1 || algorithm > 2) fail("EDT algorithm: expected 1 or 2, found " + std::to_string(algorithm));
  s.algorithm = static_cast<EdtAlgorithm>(algorithm);

  const std::size_t count = get<std::uint32_t>(b_, kAt_count), nodes = s.grid.voxels(), header = header_bytes(count);
  std::vector<std::uint64_t> offsets(count);
  std::vector<std::uint32_t> crcs(count);
  std::uint64_t total = header + 4;
  for (std::size_t i = 0; i < count; ++i) {
    s.fields.push_back(descriptor(i, nodes, offsets[i], crcs[i]));
    if (s.find(s.fields.back().name) != static_cast<int>(i)) fail("field " + std::to_string(i) + ": name '" + s.fields.back().name + "' repeated");
    total += nodes * value_bytes(s.fields[i].encoding);
  }
  if (n_ != total) {
    fail(std::string(n_ < total ? "truncated" : "excess bytes") + ": " + std::to_string(n_) + " bytes, expected " +
         std::to_string(total) + " for " + std::to_string(count) + " fields of " + std::to_string(nodes) + " nodes");
  }
  std::vector<std::size_t> order(count);
  for (std::size_t i = 0; i < count; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return offsets[a] < offsets[b]; });
  std::uint64_t end_of_previous = header;
  for (std::size_t i : order) {
    const std::uint64_t bytes = nodes * value_bytes(s.fields[i].encoding);
    const std::string w = "field " + std::to_string(i) + " (" + s.fields[i].name + "): payload at " + std::to_string(offsets[i]);
    if (offsets[i] < header || offsets[i] > n_ - 4 || bytes > n_ - 4 - offsets[i]) {
      fail(w + ", " + std::to_string(bytes) + " bytes: outside the payload area " + std::to_string(header) + " to " +
           std::to_string(n_ - 4));
    }
    if (offsets[i] < end_of_previous) fail(w + ": overlaps the payload before it (ending at " + std::to_string(end_of_previous) + ")");
    end_of_previous = offsets[i] + bytes;
  }
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t bytes = nodes * value_bytes(s.fields[i].encoding);
    if (crc(b_ + offsets[i], bytes) != crcs[i]) fail("field " + std::to_string(i) + " (" + s.fields[i].name + "): payload CRC mismatch: the file is corrupted");
  }
  if (crc(b_ + header, n_ - 4 - header) != get<std::uint32_t>(b_, n_ - 4)) fail("trailer CRC mismatch: the file is corrupted");
  for (std::size_t i = 0; i < count; ++i) {
    SdfField& f = s.fields[i];
    const std::size_t bytes = nodes * value_bytes(f.encoding);
    if (f.encoding == Encoding::f32) {
      std::memcpy(f.f32.data(), b_ + offsets[i], bytes);
      for (std::size_t k = 0; k < nodes; ++k)
        if (!std::isfinite(f.f32[k])) fail("field " + std::to_string(i) + " (" + f.name + "): node " + std::to_string(k) + ": non-finite value");
    } else {
      std::memcpy(f.i16.data(), b_ + offsets[i], bytes);
    }
  }
  return s;
}

}  // namespace

std::vector<std::uint8_t> serialize_sdf(const Sdf& sdf, const std::string& name) {
  const std::size_t count = sdf.fields.size(), nodes = sdf.grid.voxels();
  if (count < 1 || count > static_cast<std::size_t>(kMaxFields)) {
    throw SdfError(name + ": " + std::to_string(count) + " fields, expected 1 to " + std::to_string(kMaxFields));
  }
  const std::size_t header = header_bytes(count);
  std::size_t total = header + 4;
  for (const SdfField& f : sdf.fields) {
    if (f.nodes() != nodes || f.name.empty() || f.name.size() > kMaxFieldName) {
      throw SdfError(name + ": field '" + f.name + "': " + std::to_string(f.nodes()) + " nodes and a " +
                     std::to_string(f.name.size()) + "-byte name, expected " + std::to_string(nodes) + " and 1 to 31");
    }
    total += nodes * value_bytes(f.encoding);
  }
  std::vector<std::uint8_t> file(total, 0);
  std::uint8_t* const b = file.data();
  if (b == nullptr) throw SdfError(name + ": out of memory");  // (never: total > 0; it tells -Wnull-dereference)
  std::memcpy(b, kMagic, 8);
  put<std::uint32_t>(b, kAt_version, kSdfVersion);
  put<std::uint32_t>(b, kAt_header, static_cast<std::uint32_t>(header));
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) put<double>(b, kAt_axes + 8 * static_cast<std::size_t>(3 * c + r), sdf.grid.axes(r, c));
  for (int r = 0; r < 3; ++r) put<double>(b, kAt_origin + 8 * static_cast<std::size_t>(r), sdf.grid.origin[r]);
  for (int a = 0; a < 3; ++a) put<std::int32_t>(b, kAt_dims + 4 * static_cast<std::size_t>(a), sdf.grid.dims[a]);
  put<std::uint32_t>(b, kAt_count, static_cast<std::uint32_t>(count));
  put<std::uint64_t>(b, kAt_hash, sdf.input_hash);
  put<double>(b, kAt_clamp, sdf.clamp_mm);
  put<double>(b, kAt_half, sdf.half_diagonal());
  put<std::uint32_t>(b, kAt_algorithm, static_cast<std::uint32_t>(sdf.algorithm));
  std::size_t offset = header;
  for (std::size_t i = 0; i < count; ++i) {
    const SdfField& f = sdf.fields[i];
    const std::size_t at = kFixed + kDescriptor * i, bytes = nodes * value_bytes(f.encoding);
    std::memcpy(b + at, f.name.data(), f.name.size());
    b[at + kD_class] = f.tissue_class;
    b[at + kD_role] = static_cast<std::uint8_t>(f.role);
    b[at + kD_encoding] = static_cast<std::uint8_t>(f.encoding);
    b[at + kD_rounding] = static_cast<std::uint8_t>(f.rounding);
    put<float>(b, at + kD_lsb, static_cast<float>(f.lsb));
    put<double>(b, at + kD_margin, f.margin_mm);
    put<std::uint64_t>(b, at + kD_offset, offset);
    put<std::uint32_t>(b, at + kD_crc, crc(payload_bytes(f), bytes));
    std::memcpy(b + offset, payload_bytes(f), bytes);
    offset += bytes;
  }
  put<std::uint32_t>(b, header - 4, crc(b, header - 4));
  put<std::uint32_t>(b, total - 4, crc(b + header, total - 4 - header));
  return file;
}

Sdf parse_sdf(const std::uint8_t* bytes, std::size_t size, const std::string& name) { return Parse(bytes, size, name).run(); }

void save_sdf(const Sdf& sdf, const std::string& path) {
  const std::vector<std::uint8_t> bytes = serialize_sdf(sdf, path);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw SdfError(path + ": cannot write " + tmp + ": " + std::strerror(errno));
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::remove(tmp.c_str());
      throw SdfError(path + ": write failed: " + std::strerror(errno));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    throw SdfError(path + ": cannot rename the temporary file: " + std::strerror(e));
  }
}

Sdf load_sdf(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SdfError(path + ": cannot open: " + std::strerror(errno));
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_sdf(bytes.data(), bytes.size(), path);
}

}  // namespace pcnl::anatomy
