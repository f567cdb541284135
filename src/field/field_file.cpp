#include "src/field/field_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace pcnl::field {

namespace {

constexpr char kMagic[8] = {'P', 'C', 'N', 'L', 'F', 'L', 'D', '1'};
// magic 8 + version 4 + header size 4 + grid 32 + dims 12 + params 88 + kinds 8 + hash 8 +
// points 4 + payload bytes 8 + crc 4
constexpr std::uint32_t kHeaderSize = 8 + 4 + 4 + 32 + 12 + 88 + 8 + 8 + 4 + 8 + 4;

class Writer {
 public:
  std::vector<std::uint8_t> bytes;
  template <class T>
  void put(T v) {
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the box and every supported host are little-endian
    bytes.insert(bytes.end(), b, b + sizeof(T));
  }
};

class Reader {
 public:
  Reader(const std::uint8_t* p, std::size_t n, const std::string& name) : p_(p), n_(n), name_(name) {}
  template <class T>
  T get(const char* what) {
    if (at_ + sizeof(T) > n_) fail(std::string("truncated in the header at ") + what);
    T v;
    std::memcpy(&v, p_ + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  double finite(const char* what) {
    const double v = get<double>(what);
    if (!std::isfinite(v)) fail(std::string(what) + ": expected a finite number, found " + std::to_string(v));
    return v;
  }
  std::size_t at() const { return at_; }
  [[noreturn]] void fail(const std::string& msg) const { throw FieldFileError(name_ + ": " + msg); }

 private:
  const std::uint8_t* p_;
  std::size_t n_, at_ = 0;
  const std::string& name_;
};

}  // namespace

std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

std::vector<std::uint8_t> serialize(const FieldGrid& f) {
  Writer w;
  w.bytes.insert(w.bytes.end(), kMagic, kMagic + 8);
  w.put<std::uint32_t>(kFieldVersion);
  w.put<std::uint32_t>(kHeaderSize);
  for (int i = 0; i < 3; ++i) w.put<double>(f.grid.origin[i]);
  w.put<double>(f.grid.spacing);
  for (int i = 0; i < 3; ++i) w.put<std::int32_t>(f.grid.dims[i]);
  const FieldParams& p = f.params;
  const Stiffness& s = p.stiffness;
  for (double v : {p.resample_spacing, p.sigma_factor, p.push, p.damping, p.cutoff_weight, s.outside, s.inside, s.transition,
                   s.radius, s.center.x(), s.center.y()}) {
    w.put<double>(v);
  }
  w.put<std::uint32_t>(static_cast<std::uint32_t>(s.kind));
  w.put<std::uint32_t>(0);
  w.put<std::uint64_t>(f.demo_hash);
  w.put<std::uint32_t>(f.demo_points);
  w.put<std::uint64_t>(f.data.size() * sizeof(float));
  w.put<std::uint32_t>(crc32(w.bytes.data(), w.bytes.size()));
  const std::size_t payload_at = w.bytes.size();
  const auto* pb = reinterpret_cast<const std::uint8_t*>(f.data.data());
  w.bytes.insert(w.bytes.end(), pb, pb + f.data.size() * sizeof(float));
  w.put<std::uint32_t>(crc32(w.bytes.data() + payload_at, f.data.size() * sizeof(float)));
  return w.bytes;
}

FieldGrid parse_field(const std::uint8_t* bytes, std::size_t size, const std::string& name) {
  Reader r(bytes, size, name);
  if (size < 8 || std::memcmp(bytes, kMagic, 7) != 0) r.fail("not a pcnl field file (bad magic)");
  r.get<std::uint64_t>("magic");
  const auto version = r.get<std::uint32_t>("version");
  if (bytes[7] != '1' || version != kFieldVersion) {
    r.fail("field file version " + std::to_string(version) + ", expected " + std::to_string(kFieldVersion) +
           "; rebuild it with this pcnl-field");
  }
  const auto header = r.get<std::uint32_t>("header size");
  if (header != kHeaderSize) {
    r.fail("header size " + std::to_string(header) + ", expected " + std::to_string(kHeaderSize));
  }
  if (size < kHeaderSize) {
    r.fail("truncated: " + std::to_string(size) + " bytes, shorter than the " + std::to_string(kHeaderSize) + "-byte header");
  }
  const std::uint32_t header_crc = crc32(bytes, kHeaderSize - 4);
  std::uint32_t stored_header_crc;
  std::memcpy(&stored_header_crc, bytes + kHeaderSize - 4, 4);
  if (header_crc != stored_header_crc) r.fail("header checksum mismatch: the file is corrupted");

  FieldGrid f;
  for (int i = 0; i < 3; ++i) f.grid.origin[i] = r.finite("grid origin");
  f.grid.spacing = r.finite("grid spacing");
  if (!(f.grid.spacing > 0)) r.fail("grid spacing: expected > 0, found " + std::to_string(f.grid.spacing));
  for (int i = 0; i < 3; ++i) {
    f.grid.dims[i] = r.get<std::int32_t>("grid dimensions");
    if (f.grid.dims[i] < 2 || f.grid.dims[i] > kMaxDim) {
      r.fail("grid dimension " + std::to_string(i + 1) + ": expected 2 to " + std::to_string(kMaxDim) + " nodes, found " +
             std::to_string(f.grid.dims[i]));
    }
  }
  FieldParams& p = f.params;
  Stiffness& s = p.stiffness;
  double* fields[] = {&p.resample_spacing, &p.sigma_factor, &p.push,   &p.damping,    &p.cutoff_weight, &s.outside,
                      &s.inside,           &s.transition,   &s.radius, &s.center.x(), &s.center.y()};
  for (double* v : fields) *v = r.finite("build parameters");
  const auto kind = r.get<std::uint32_t>("stiffness kind");
  if (kind > 2) r.fail("stiffness kind " + std::to_string(kind) + ", expected 0 to 2");
  s.kind = static_cast<Stiffness::Kind>(kind);
  r.get<std::uint32_t>("reserved");
  f.demo_hash = r.get<std::uint64_t>("demonstration hash");
  f.demo_points = r.get<std::uint32_t>("kernel points");
  const auto payload = r.get<std::uint64_t>("payload size");
  const std::uint64_t expect = static_cast<std::uint64_t>(f.grid.nodes()) * 4 * sizeof(float);
  if (payload != expect) {
    r.fail("payload of " + std::to_string(payload) + " bytes, expected " + std::to_string(expect) + " for a " +
           std::to_string(f.grid.dims[0]) + "x" + std::to_string(f.grid.dims[1]) + "x" + std::to_string(f.grid.dims[2]) +
           " grid");
  }
  const std::uint64_t total = kHeaderSize + payload + 4;
  if (size != total) {
    r.fail(std::string(size < total ? "truncated" : "trailing bytes") + ": " + std::to_string(size) + " bytes, expected " +
           std::to_string(total));
  }
  const std::uint8_t* pay = bytes + kHeaderSize;
  std::uint32_t stored;
  std::memcpy(&stored, pay + payload, 4);
  if (crc32(pay, payload) != stored) r.fail("payload checksum mismatch: the file is corrupted");
  f.data.resize(payload / sizeof(float));
  std::memcpy(f.data.data(), pay, payload);
  for (std::size_t i = 0; i < f.data.size(); ++i) {
    if (!std::isfinite(f.data[i])) r.fail("non-finite value at node " + std::to_string(i / 4));
  }
  return f;
}

void save_field(const FieldGrid& f, const std::string& path) {
  const std::vector<std::uint8_t> bytes = serialize(f);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw FieldFileError(path + ": cannot write: " + std::strerror(errno));
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw FieldFileError(path + ": write failed: " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw FieldFileError(path + ": cannot rename the temporary file: " + std::strerror(errno));
  }
}

FieldGrid load_field(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FieldFileError(path + ": cannot open: " + std::strerror(errno));
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_field(bytes.data(), bytes.size(), path);
}

}  // namespace pcnl::field
