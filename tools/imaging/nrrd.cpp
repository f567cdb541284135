// The NRRD reader: §1.1's table, one function per group of fields. The segment metadata of a
// .seg.nrrd is read in nrrd_seg.cpp, the writer is nrrd_write.cpp.
#include "tools/imaging/nrrd.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "src/config/fnv1a.hpp"
#include "src/config/format_text.hpp"
#include "tools/imaging/gzip.hpp"
#include "tools/imaging/nrrd_header.hpp"
#include "tools/imaging/nrrd_internal.hpp"

namespace pcnl::imaging {

using anatomy::Mat3;
using anatomy::Vec3;
using config::format_text;
using detail::NrrdHeader;

NrrdError::NrrdError(std::string file, std::string field, const std::string& detail)
    : std::runtime_error(file + ": " + field + ": " + detail), file_(std::move(file)), field_(std::move(field)) {}

namespace detail {

std::vector<std::uint8_t> read_bytes(const std::string& path, const std::string& file, const std::string& field) {
  std::ifstream in(path, std::ios::binary);
  const std::string which = path == file ? std::string() : " " + path;
  if (!in) throw NrrdError(file, field, "cannot open" + which + ": " + std::strerror(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0) throw NrrdError(file, field, "cannot tell the size of" + which);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (in.gcount() != size) throw NrrdError(file, field, "read error" + which);
  return bytes;
}

bool parse_double(const std::string& s, double& out) {
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return r.ec == std::errc() && r.ptr == end;
}

bool parse_int(const std::string& s, long long& out) {
  const char* b = s.data() + (!s.empty() && s[0] == '+' ? 1 : 0);
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(b, end, out);
  return !s.empty() && r.ec == std::errc() && r.ptr == end;
}

}  // namespace detail

namespace {

using detail::parse_double;
using detail::parse_int;

struct SampleType {
  int bytes;
  bool is_signed;
  bool is_float;
};

std::string lower_collapsed(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (std::isspace(static_cast<unsigned char>(c)) != 0) {
      if (!out.empty() && out.back() != ' ') out += ' ';
    } else {
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  if (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// Every spelling the NRRD format defines for the types §1.1 reads.
SampleType sample_type(const std::string& file, const detail::NrrdField& f) {
  static const std::map<std::string, SampleType> kTypes = {
      {"signed char", {1, true, false}},    {"int8", {1, true, false}},         {"int8_t", {1, true, false}},
      {"uchar", {1, false, false}},         {"unsigned char", {1, false, false}}, {"uint8", {1, false, false}},
      {"uint8_t", {1, false, false}},       {"short", {2, true, false}},        {"short int", {2, true, false}},
      {"signed short", {2, true, false}},   {"signed short int", {2, true, false}}, {"int16", {2, true, false}},
      {"int16_t", {2, true, false}},        {"ushort", {2, false, false}},      {"unsigned short", {2, false, false}},
      {"unsigned short int", {2, false, false}}, {"uint16", {2, false, false}}, {"uint16_t", {2, false, false}},
      {"int", {4, true, false}},            {"signed int", {4, true, false}},   {"int32", {4, true, false}},
      {"int32_t", {4, true, false}},        {"uint", {4, false, false}},        {"unsigned int", {4, false, false}},
      {"uint32", {4, false, false}},        {"uint32_t", {4, false, false}},    {"float", {4, true, true}},
      {"double", {8, true, true}}};
  static const std::set<std::string> k64 = {"longlong", "long long", "long long int", "signed long long",
                                            "signed long long int", "int64", "int64_t", "ulonglong",
                                            "unsigned long long", "unsigned long long int", "uint64", "uint64_t"};
  const std::string t = lower_collapsed(f.value);
  if (const auto it = kTypes.find(t); it != kTypes.end()) return it->second;
  if (k64.count(t) != 0)
    throw NrrdError(file, "type", "expected an 8/16/32-bit integer or float/double, found the 64-bit \"" + f.value + "\"");
  if (t == "block") throw NrrdError(file, "type", "expected a numeric type, found \"block\" (opaque blocks)");
  throw NrrdError(file, "type", "expected a NRRD sample type (uchar, short, uint16, int32, float, …), found \"" +
                                    f.value + "\"");
}

const detail::NrrdField& need(const NrrdHeader& h, const std::string& file, const std::string& name,
                              const std::string& what) {
  const auto it = h.fields.find(name);
  if (it == h.fields.end()) throw NrrdError(file, name, "missing; expected " + what);
  return it->second;
}

// Fields §1.1 reads, refuses by name, or reads and ignores; anything else is refused as unknown.
void check_field_names(const NrrdHeader& h, const std::string& file) {
  static const std::set<std::string> kRead = {"type", "dimension", "sizes", "space", "space directions",
                                              "space origin", "space units", "kinds", "encoding", "endian",
                                              "data file", "byte skip", "line skip"};
  static const std::set<std::string> kIgnored = {"centers", "thicknesses", "labels", "units", "content", "min",
                                                 "max", "old min", "old max", "measurement frame", "sample units",
                                                 "number"};
  const bool has_directions = h.fields.count("space directions") != 0;
  for (const auto& [name, f] : h.fields) {
    if (kRead.count(name) != 0 || kIgnored.count(name) != 0) continue;
    if (name == "spacings" || name == "axis mins" || name == "axis maxs")
      throw NrrdError(file, name,
                      has_directions ? "found next to space directions (two geometries); expected space directions only"
                                     : "found as the only geometry (no orientation); expected space directions and space origin");
    if (name == "space dimension")
      throw NrrdError(file, name, "found \"" + f.value +
                                      "\" (a space without anatomical meaning); expected space: "
                                      "left-posterior-superior, right-anterior-superior or left-anterior-superior");
    if (name == "block size") throw NrrdError(file, name, "found (type block); expected a numeric type");
    throw NrrdError(file, name, format_text("unknown field (line %d); expected one of the NRRD format's fields", f.line));
  }
}

int dimension(const NrrdHeader& h, const std::string& file, bool segmentation) {
  const auto& f = need(h, file, "dimension", "3 (or 4 for a layered .seg.nrrd)");
  long long d = 0;
  if (!parse_int(f.value, d) || !(d == 3 || (d == 4 && segmentation)))
    throw NrrdError(file, "dimension", "expected 3 (or 4 for a layered .seg.nrrd), found \"" + f.value + "\"");
  return static_cast<int>(d);
}

std::vector<std::int64_t> sizes(const NrrdHeader& h, const std::string& file, int dim, bool segmentation) {
  const auto& f = need(h, file, "sizes", "one size per axis");
  const auto tok = detail::nrrd_tokens(f.value);
  if (static_cast<int>(tok.size()) != dim)
    throw NrrdError(file, "sizes", format_text("expected %d sizes, found \"%s\"", dim, f.value.c_str()));
  std::vector<std::int64_t> out;
  double product = 1;
  for (const auto& t : tok) {
    long long s = 0;
    if (!parse_int(t, s) || s < 1) throw NrrdError(file, "sizes", "expected positive integers, found \"" + f.value + "\"");
    out.push_back(s);
    product *= static_cast<double>(s);
  }
  const std::size_t first = dim == 4 ? 1 : 0;
  if (segmentation && out[first] == 1 && out[first + 1] == 1 && out[first + 2] == 1)
    throw NrrdError(file, "sizes", "found \"" + f.value +
                                       "\": a one-voxel .seg.nrrd is 3D Slicer's marker for \"no image data\"; "
                                       "expected a segmentation with its labelmap");
  for (std::size_t a = first; a < out.size(); ++a)
    if (out[a] < 2) throw NrrdError(file, "sizes", "expected ≥ 2 voxels on every spatial axis, found \"" + f.value + "\"");
  if (product >= 2147483648.0)
    throw NrrdError(file, "sizes", "expected fewer than 2^31 samples in all, found \"" + f.value + "\"");
  return out;
}

// p_LPS = M p_space (§2).
Mat3 space_to_lps(const NrrdHeader& h, const std::string& file, NrrdSpace& space) {
  const auto& f = need(h, file, "space", "left-posterior-superior, right-anterior-superior or left-anterior-superior");
  const std::string s = lower_collapsed(f.value);
  if (s == "left-posterior-superior" || s == "lps") {
    space = NrrdSpace::lps;
    return Vec3(1, 1, 1).asDiagonal();
  }
  if (s == "right-anterior-superior" || s == "ras") {
    space = NrrdSpace::ras;
    return Vec3(-1, -1, 1).asDiagonal();
  }
  if (s == "left-anterior-superior" || s == "las") {
    space = NrrdSpace::las;
    return Vec3(1, -1, 1).asDiagonal();
  }
  throw NrrdError(file, "space", "found \"" + f.value +
                                     "\" (no anatomical meaning for a labelmap); expected left-posterior-superior, "
                                     "right-anterior-superior or left-anterior-superior");
}

bool parse_vector(const std::string& tok, Vec3& v) {
  if (tok.size() < 2 || tok.front() != '(' || tok.back() != ')') return false;
  const std::string inner = tok.substr(1, tok.size() - 2);
  std::size_t at = 0;
  for (int c = 0; c < 3; ++c) {
    const std::size_t comma = inner.find(',', at);
    if ((c < 2) != (comma != std::string::npos)) return false;
    if (!parse_double(inner.substr(at, comma == std::string::npos ? std::string::npos : comma - at), v[c])) return false;
    at = comma + 1;
  }
  return true;
}

// Space directions and origin → (A, o) in LPS. `list` is the list axis (-1 for none).
anatomy::Grid3 geometry(const NrrdHeader& h, const std::string& file, const Mat3& m, int dim, int list) {
  const auto& f = need(h, file, "space directions", "one vector per axis (none for a list axis)");
  const auto tok = detail::nrrd_tokens(f.value);
  if (static_cast<int>(tok.size()) != dim)
    throw NrrdError(file, "space directions", format_text("expected %d entries, found \"%s\"", dim, f.value.c_str()));
  anatomy::Grid3 g;
  int col = 0;
  for (int a = 0; a < dim; ++a) {
    if (a == list) {
      if (tok[a] != "none")
        throw NrrdError(file, "space directions", "expected none for the list axis 0, found \"" + tok[a] + "\"");
      continue;
    }
    Vec3 d;
    if (tok[a] == "none")
      throw NrrdError(file, "space directions", format_text("expected a vector for spatial axis %d, found none", a));
    if (!parse_vector(tok[a], d))
      throw NrrdError(file, "space directions", format_text("expected (x,y,z) for axis %d, found \"%s\"", a, tok[a].c_str()));
    if (!d.allFinite())
      throw NrrdError(file, "space directions", format_text("axis %d is not finite: \"%s\"", a, tok[a].c_str()));
    if (d.norm() == 0.0) throw NrrdError(file, "space directions", format_text("axis %d is the zero vector", a));
    g.axes.col(col++) = m * d;
  }
  const double cosine = anatomy::axis_obliquity(g.axes);
  if (cosine > anatomy::kMaxAxisCos)
    throw NrrdError(file, "space directions",
                    format_text("axes not orthogonal (largest |cos| %.3g > %.0e: gantry tilt or shear); resample in Slicer",
                                cosine, anatomy::kMaxAxisCos));
  const auto& o = need(h, file, "space origin", "(x,y,z): the centre of the first sample");
  Vec3 origin;
  if (!parse_vector(o.value, origin) || !origin.allFinite())
    throw NrrdError(file, "space origin", "expected (x,y,z) with finite numbers, found \"" + o.value + "\"");
  g.origin = m * origin;
  if (const auto u = h.fields.find("space units"); u != h.fields.end()) {
    const auto units = detail::nrrd_tokens(u->second.value);
    if (units.size() != 3 || std::any_of(units.begin(), units.end(), [](const std::string& s) { return s != "\"mm\""; }))
      throw NrrdError(file, "space units", "expected \"mm\" \"mm\" \"mm\", found " + u->second.value);
  }
  return g;
}

// The list axis (0 in a 4-D file) and the kinds check.
int kinds(const NrrdHeader& h, const std::string& file, int dim) {
  const auto it = h.fields.find("kinds");
  if (it == h.fields.end()) {
    if (dim == 4) throw NrrdError(file, "kinds", "missing; expected list domain domain domain for a 4-D .seg.nrrd");
    return -1;
  }
  const auto tok = detail::nrrd_tokens(it->second.value);
  if (static_cast<int>(tok.size()) != dim)
    throw NrrdError(file, "kinds", format_text("expected %d kinds, found \"%s\"", dim, it->second.value.c_str()));
  for (int a = 0; a < dim; ++a) {
    const std::string k = lower_collapsed(tok[a]);
    if (dim == 4 && a == 0) {
      if (k != "list") throw NrrdError(file, "kinds", "expected list on axis 0 of a 4-D .seg.nrrd, found \"" + tok[a] + "\"");
    } else if (k == "list") {
      throw NrrdError(file, "kinds", format_text("a list axis must be the first of a 4-D .seg.nrrd, found it on axis %d", a));
    } else if (k != "domain" && k != "space") {
      throw NrrdError(file, "kinds", format_text("expected domain or space on spatial axis %d, found \"%s\"", a, tok[a].c_str()));
    }
  }
  return dim == 4 ? 0 : -1;
}

struct DataLayout {
  bool gzip = false;
  bool big_endian = false;
  bool skip_to_end = false;  ///< byte skip: -1 (raw only): the data are the file's last bytes
  std::string data_file;     ///< empty: attached
};

DataLayout layout(const NrrdHeader& h, const std::string& file, const SampleType& t) {
  DataLayout d;
  const auto& enc = need(h, file, "encoding", "raw or gzip");
  const std::string e = lower_collapsed(enc.value);
  if (e == "gzip" || e == "gz") {
    d.gzip = true;
  } else if (e != "raw") {
    const bool known = e == "txt" || e == "text" || e == "ascii" || e == "hex" || e == "bzip2" || e == "bz2";
    throw NrrdError(file, "encoding", std::string("expected raw or gzip, found ") + (known ? "the unsupported " : "") +
                                          "\"" + enc.value + "\"");
  }
  if (const auto it = h.fields.find("endian"); it != h.fields.end()) {
    const std::string en = lower_collapsed(it->second.value);
    if (en != "little" && en != "big") throw NrrdError(file, "endian", "expected little or big, found \"" + it->second.value + "\"");
    d.big_endian = en == "big";
  } else if (t.bytes > 1) {
    throw NrrdError(file, "endian", format_text("missing; expected little or big for a %d-byte type", t.bytes));
  }
  if (const auto it = h.fields.find("line skip"); it != h.fields.end() && it->second.value != "0")
    throw NrrdError(file, "line skip", "expected 0, found \"" + it->second.value + "\"");
  if (const auto it = h.fields.find("byte skip"); it != h.fields.end() && it->second.value != "0") {
    if (it->second.value != "-1" || d.gzip)
      throw NrrdError(file, "byte skip", "expected 0 (or -1 with raw encoding), found \"" + it->second.value + "\"" +
                                             (d.gzip ? " with gzip" : ""));
    d.skip_to_end = true;
  }
  if (const auto it = h.fields.find("data file"); it != h.fields.end()) {
    const std::string& v = it->second.value;
    const auto tok = detail::nrrd_tokens(v);
    if (tok.empty()) throw NrrdError(file, "data file", "expected a file name, found nothing");
    if (tok[0] == "LIST") throw NrrdError(file, "data file", "found a LIST of files; expected one data file");
    if (tok.size() >= 4 && tok[0].find('%') != std::string::npos)
      throw NrrdError(file, "data file", "found the formatted multi-file form \"" + v + "\"; expected one data file");
    d.data_file = v;
  }
  return d;
}

// The samples' bytes: in `held` when inflated or detached, else pointing into the header file.
struct Samples {
  std::vector<std::uint8_t> held;
  const std::uint8_t* p = nullptr;
  std::size_t n = 0;
};

Samples data_bytes(const std::vector<std::uint8_t>& header_file, const NrrdHeader& h, const std::string& file,
                   const DataLayout& d, std::size_t expected, std::uint64_t& hash) {
  Samples out;
  std::vector<std::uint8_t>& detached = out.held;
  const std::uint8_t* p = header_file.data() + h.data_offset;
  std::size_t n = header_file.size() - h.data_offset;
  std::string where = "data";
  if (!d.data_file.empty()) {
    std::filesystem::path path(d.data_file);
    if (path.is_relative()) path = std::filesystem::path(file).parent_path() / path;
    detached = detail::read_bytes(path.string(), file, "data file");
    hash = config::fnv1a64(std::string_view(reinterpret_cast<const char*>(detached.data()), detached.size()), hash);
    p = detached.data();
    n = detached.size();
    where = "data (" + path.string() + ")";
  }
  if (d.gzip) {
    try {
      out.held = gunzip(p, n, expected);
      out.p = out.held.data();
      out.n = out.held.size();
      return out;
    } catch (const GzipError& e) {
      throw NrrdError(file, where, e.what());
    }
  }
  if (d.skip_to_end && n >= expected) {
    p += n - expected;
    n = expected;
  }
  if (n != expected)
    throw NrrdError(file, where,
                    format_text("expected %zu bytes, found %zu (%s)", expected, n, n < expected ? "truncated" : "trailing bytes"));
  out.p = p;
  out.n = n;
  return out;
}

std::string element_at(const anatomy::Grid3& g, int layers, std::size_t e) {
  const std::size_t lin = e / static_cast<std::size_t>(layers);
  const std::size_t nx = static_cast<std::size_t>(g.dims[0]), ny = static_cast<std::size_t>(g.dims[1]);
  std::string s = format_text("voxel (%zu, %zu, %zu)", lin % nx, (lin / nx) % ny, lin / (nx * ny));
  if (layers > 1) s += format_text(" layer %zu", e % static_cast<std::size_t>(layers));
  return s;
}

template <class T>
T load(const std::uint8_t* p, bool swap) {
  using U = std::conditional_t<sizeof(T) == 1, std::uint8_t,
                               std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                                  std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
  U u;
  std::memcpy(&u, p, sizeof(U));
  if (swap) {
    U r = 0;
    for (std::size_t b = 0; b < sizeof(U); ++b) r = static_cast<U>((r << 8) | ((u >> (8 * b)) & 0xffu));
    u = r;
  }
  T v;
  std::memcpy(&v, &u, sizeof(T));
  return v;
}

template <class T>
void convert(const Samples& raw, bool swap, anatomy::LabelVolume& v, const std::string& file) {
  v.values.resize(raw.n / sizeof(T));
  for (std::size_t e = 0; e < v.values.size(); ++e) {
    const T x = load<T>(raw.p + e * sizeof(T), swap);
    if constexpr (std::is_floating_point_v<T>) {
      if (!(x >= 0 && x <= 65535 && std::floor(x) == x))
        throw NrrdError(file, "type",
                        format_text("floating-point data must hold exact integers 0…65535; %s holds %.17g",
                                    element_at(v.grid, v.layers, e).c_str(), static_cast<double>(x)));
    } else if (x < 0 || static_cast<std::int64_t>(x) > 65535) {
      throw NrrdError(file, "data", format_text("expected labels 0…65535; %s holds %lld",
                                                element_at(v.grid, v.layers, e).c_str(), static_cast<long long>(x)));
    }
    v.values[e] = static_cast<std::uint16_t>(x);
  }
}

void to_labels(const Samples& raw, const SampleType& t, bool big, anatomy::LabelVolume& v,
               const std::string& file) {
  const bool swap = big != (std::endian::native == std::endian::big) && t.bytes > 1;
  if (t.is_float) {
    if (t.bytes == 4) convert<float>(raw, swap, v, file);
    else convert<double>(raw, swap, v, file);
  } else if (t.bytes == 1) {
    if (t.is_signed) convert<std::int8_t>(raw, swap, v, file);
    else convert<std::uint8_t>(raw, swap, v, file);
  } else if (t.bytes == 2) {
    if (t.is_signed) convert<std::int16_t>(raw, swap, v, file);
    else convert<std::uint16_t>(raw, swap, v, file);
  } else {
    if (t.is_signed) convert<std::int32_t>(raw, swap, v, file);
    else convert<std::uint32_t>(raw, swap, v, file);
  }
}

bool looks_like_segmentation(const std::string& file, const NrrdHeader& h) {
  const auto ends = [&](const char* s) {
    const std::size_t n = std::strlen(s);
    return file.size() >= n && file.compare(file.size() - n, n, s) == 0;
  };
  if (ends(".seg.nrrd") || ends(".seg.nhdr")) return true;
  return std::any_of(h.keys.begin(), h.keys.end(), [](const auto& kv) { return kv.first.rfind("Segment", 0) == 0; });
}

}  // namespace

NrrdImage read_nrrd(const std::string& path) {
  const std::vector<std::uint8_t> bytes = detail::read_bytes(path, path, "file");
  const NrrdHeader h = detail::parse_nrrd_header(bytes, path);
  check_field_names(h, path);
  NrrdImage img;
  img.segmentation = looks_like_segmentation(path, h);
  img.keys = h.keys;
  const int dim = dimension(h, path, img.segmentation);
  const SampleType type = sample_type(path, need(h, path, "type", "a sample type"));
  const std::vector<std::int64_t> size = sizes(h, path, dim, img.segmentation);
  const int list = kinds(h, path, dim);
  const Mat3 m = space_to_lps(h, path, img.space);
  anatomy::LabelVolume& v = img.volume;
  v.grid = geometry(h, path, m, dim, list);
  const std::size_t first = list == 0 ? 1 : 0;
  for (int a = 0; a < 3; ++a) v.grid.dims[a] = static_cast<std::int32_t>(size[first + static_cast<std::size_t>(a)]);
  v.layers = list == 0 ? static_cast<int>(size[0]) : 1;
  const DataLayout d = layout(h, path, type);
  std::uint64_t hash = config::fnv1a64(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  const std::size_t samples = v.grid.voxels() * static_cast<std::size_t>(v.layers);
  const Samples raw = data_bytes(bytes, h, path, d, samples * static_cast<std::size_t>(type.bytes), hash);
  to_labels(raw, type, d.big_endian, v, path);
  v.source = path;
  v.fnv1a = hash;
  if (img.segmentation) detail::read_segments(img, path);
  return img;
}

}  // namespace pcnl::imaging
