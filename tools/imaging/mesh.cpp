// STL (binary, ASCII) and OBJ: reading into a triangle soup with source positions, the space
// rule, welding, the manifold / box / area checks, and the writers. See mesh.hpp.
#include "tools/imaging/mesh.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <unordered_map>

#include <Eigen/Geometry>

#include "src/config/fnv1a.hpp"

namespace pcnl::imaging {
namespace {

constexpr std::size_t kStlHeader = 80, kStlPrefix = 84, kStlRecord = 50;
constexpr double kMinExtentMm = 2.0, kMaxExtentMm = 500.0;
constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}
std::string pos(const Vec3& p) { return "(" + num(p.x()) + ", " + num(p.y()) + ", " + num(p.z()) + ")"; }
std::string quoted(std::string_view s) {
  constexpr std::size_t kShown = 40;
  std::string out = "'" + std::string(s.substr(0, kShown)) + (s.size() > kShown ? "…'" : "'");
  return out;
}

/// What the readers produce: corners in the file's coordinates, one source position each.
struct Soup {
  std::vector<Vec3> points;
  std::vector<std::array<std::int64_t, 3>> tris;  ///< indices into points
  std::vector<std::int32_t> lines;                 ///< per triangle; 0 for binary STL
  MeshFormat format = MeshFormat::stl_binary;
  MeshSpace file_space = MeshSpace::unspecified;
};

/// "FILE:LINE" or "FILE: triangle T (byte B)" — where a triangle came from.
std::string where(const std::string& file, const Soup& s, std::size_t t) {
  if (s.format == MeshFormat::stl_binary)
    return file + ": triangle " + std::to_string(t) + " (byte " + std::to_string(kStlPrefix + kStlRecord * t) + ")";
  return file + ":" + std::to_string(s.lines[t]) + ": triangle " + std::to_string(t);
}

// ------------------------------------------------------------------------------ SPACE=

/// The SPACE= declarations in `text`; throws on a value other than LPS/RAS or a disagreement.
MeshSpace space_in(std::string_view text, MeshSpace seen, const std::string& at) {
  for (std::size_t p = text.find("SPACE="); p != std::string_view::npos; p = text.find("SPACE=", p + 1)) {
    std::size_t e = p + 6;
    while (e < text.size() && std::isalpha(static_cast<unsigned char>(text[e]))) ++e;
    const std::string_view v = text.substr(p + 6, e - p - 6);
    const MeshSpace s = v == "LPS" ? MeshSpace::lps : v == "RAS" ? MeshSpace::ras : MeshSpace::unspecified;
    if (s == MeshSpace::unspecified)
      throw MeshError(at + ": SPACE: expected SPACE=LPS or SPACE=RAS, found SPACE=" + std::string(v));
    if (seen != MeshSpace::unspecified && seen != s)
      throw MeshError(at + ": SPACE: expected one coordinate system, found both SPACE=LPS and SPACE=RAS");
    seen = s;
  }
  return seen;
}

// ------------------------------------------------------------------------------ binary STL

std::uint32_t u32_at(std::string_view b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)]);
  return v;
}
float f32_at(std::string_view b, std::size_t at) { return std::bit_cast<float>(u32_at(b, at)); }

bool is_binary_stl(std::string_view b) {
  return b.size() >= kStlPrefix && b.size() == kStlPrefix + kStlRecord * std::size_t{u32_at(b, kStlHeader)};
}

Soup read_stl_binary(std::string_view b, const std::string& file) {
  Soup s;
  s.format = MeshFormat::stl_binary;
  s.file_space = space_in(b.substr(0, kStlHeader), MeshSpace::unspecified, file + ": header");
  const std::size_t n = u32_at(b, kStlHeader);
  s.points.reserve(3 * n);
  for (std::size_t t = 0; t < n; ++t) {
    const std::size_t rec = kStlPrefix + kStlRecord * t;
    for (std::size_t c = 0; c < 3; ++c) {
      const std::size_t at = rec + 12 * (c + 1);
      const Vec3 p(f32_at(b, at), f32_at(b, at + 4), f32_at(b, at + 8));
      if (!p.allFinite())
        throw MeshError(file + ": triangle " + std::to_string(t) + " (byte " + std::to_string(at) + "): vertex " +
                        std::to_string(c + 1) + ": expected finite coordinates, found " + pos(p) +
                        (b.starts_with("solid") ? " (the file starts with 'solid', but its size 84 + 50·n makes it "
                                                  "binary STL)"
                                                : ""));
      s.points.push_back(p);
    }
    const auto i0 = static_cast<std::int64_t>(3 * t);
    s.tris.push_back({i0, i0 + 1, i0 + 2});
    s.lines.push_back(0);
  }
  return s;
}

// ------------------------------------------------------------------------------ text tokens

/// Whitespace-separated tokens with their 1-based line numbers.
class Tokens {
 public:
  explicit Tokens(std::string_view t) : text_(t) {}
  /// The next token, empty at the end of the text.
  std::string_view next() {
    skip_space();
    const std::size_t b = at_;
    while (at_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[at_]))) ++at_;
    tok_line_ = line_;
    return text_.substr(b, at_ - b);
  }
  /// The rest of the current line (consumed, without its line break).
  std::string_view rest_of_line() {
    const std::size_t b = at_;
    while (at_ < text_.size() && text_[at_] != '\n') ++at_;
    return text_.substr(b, at_ - b);
  }
  int line() const { return tok_line_; }

 private:
  void skip_space() {
    while (at_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[at_]))) {
      if (text_[at_] == '\n') ++line_;
      ++at_;
    }
  }
  std::string_view text_;
  std::size_t at_ = 0;
  int line_ = 1, tok_line_ = 1;
};

bool parse_double(std::string_view t, double& v) {
  if (t.size() > 1 && t[0] == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

bool keyword(std::string_view tok, std::string_view word) {
  return tok.size() == word.size() && std::equal(tok.begin(), tok.end(), word.begin(), [](char a, char b) {
           return std::tolower(static_cast<unsigned char>(a)) == b;
         });
}

// ------------------------------------------------------------------------------ ASCII STL

Soup read_stl_ascii(std::string_view text, const std::string& file) {
  const std::string why =
      text.size() < kStlPrefix
          ? " (ASCII STL: the file is shorter than a binary STL's 84 bytes)"
          : " (ASCII STL: the size " + std::to_string(text.size()) + " is not 84 + 50·n for the n = " +
                std::to_string(u32_at(text, kStlHeader)) + " at byte 80)";
  Tokens tk(text);
  const auto fail = [&](const std::string& expected, std::string_view found) {
    throw MeshError(file + ":" + std::to_string(tk.line()) + ": expected " + expected + ", found " +
                    (found.empty() ? std::string("the end of the file") : quoted(found)) + why);
  };
  const auto expect = [&](std::string_view word) {
    const std::string_view t = tk.next();
    if (!keyword(t, word)) fail("'" + std::string(word) + "'", t);
  };
  const auto number = [&](bool finite) {
    const std::string_view t = tk.next();
    double v = 0;
    if (!parse_double(t, v)) fail("a number", t);
    if (finite && !std::isfinite(v)) fail("a finite coordinate", t);
    return v;
  };
  Soup s;
  s.format = MeshFormat::stl_ascii;
  expect("solid");
  s.file_space = space_in(tk.rest_of_line(), MeshSpace::unspecified, file + ":1");
  for (;;) {
    const std::string_view t = tk.next();
    if (keyword(t, "endsolid")) break;
    if (!keyword(t, "facet")) fail("'facet' or 'endsolid'", t);
    const int line = tk.line();
    expect("normal");
    for (int c = 0; c < 3; ++c) number(false);
    expect("outer");
    expect("loop");
    const auto i0 = static_cast<std::int64_t>(s.points.size());
    for (int c = 0; c < 3; ++c) {
      expect("vertex");
      const double x = number(true), y = number(true), z = number(true);
      s.points.emplace_back(x, y, z);
    }
    expect("endloop");
    expect("endfacet");
    s.tris.push_back({i0, i0 + 1, i0 + 2});
    s.lines.push_back(line);
  }
  tk.rest_of_line();  // endsolid's name
  if (const std::string_view t = tk.next(); !t.empty()) fail("nothing after 'endsolid'", t);
  return s;
}

// ------------------------------------------------------------------------------ OBJ

/// One `f` reference: "a", "a/t", "a/t/n" or "a//n"; only a (the vertex) is used.
bool obj_ref(std::string_view r, std::int64_t& v) {
  const std::size_t slash = r.find('/');
  const std::string_view a = r.substr(0, slash);
  auto integer = [](std::string_view t, std::int64_t& x) {
    const auto res = std::from_chars(t.data(), t.data() + t.size(), x);
    return !t.empty() && res.ec == std::errc() && res.ptr == t.data() + t.size() && x != 0;
  };
  if (!integer(a, v)) return false;
  if (slash == std::string_view::npos) return true;
  const std::string_view rest = r.substr(slash + 1);
  const std::size_t slash2 = rest.find('/');
  std::int64_t ignored = 0;
  if (slash2 == std::string_view::npos) return integer(rest, ignored);       // a/t
  const std::string_view t = rest.substr(0, slash2), n = rest.substr(slash2 + 1);
  return (t.empty() || integer(t, ignored)) && integer(n, ignored);          // a/t/n, a//n
}

Soup read_obj(std::string_view text, const std::string& file) {
  Soup s;
  s.format = MeshFormat::obj;
  struct Pending { std::int64_t ref; int line; };  // positive references, resolved at the end
  std::vector<std::array<Pending, 3>> faces;
  int line = 0;
  for (std::size_t b = 0; b < text.size();) {
    std::size_t e = text.find('\n', b);
    if (e == std::string_view::npos) e = text.size();
    std::string_view ln = text.substr(b, e - b);
    b = e + 1;
    ++line;
    const std::string at = file + ":" + std::to_string(line);
    if (const std::size_t hash = ln.find('#'); hash != std::string_view::npos) {
      s.file_space = space_in(ln.substr(hash), s.file_space, at);
      ln = ln.substr(0, hash);
    }
    Tokens tk(ln);
    const std::string_view cmd = tk.next();
    if (cmd == "v") {
      std::vector<double> c;
      for (std::string_view t = tk.next(); !t.empty(); t = tk.next()) {
        double x = 0;
        if (!parse_double(t, x)) throw MeshError(at + ": v: expected a number, found " + quoted(t));
        c.push_back(x);
      }
      // x y z, x y z w (w = 1 only: no projective vertices), x y z r g b (colours ignored)
      if (c.size() != 3 && c.size() != 6 && !(c.size() == 4 && c[3] == 1.0))
        throw MeshError(at + ": v: expected x y z (optionally w = 1, or r g b), found " + std::to_string(c.size()) +
                        " numbers" + (c.size() == 4 ? " with w ≠ 1" : ""));
      const Vec3 p(c[0], c[1], c[2]);
      if (!p.allFinite()) throw MeshError(at + ": v: expected finite coordinates, found " + pos(p));
      s.points.push_back(p);
    } else if (cmd == "f") {
      std::vector<Pending> refs;
      for (std::string_view t = tk.next(); !t.empty(); t = tk.next()) {
        std::int64_t v = 0;
        if (!obj_ref(t, v))
          throw MeshError(at + ": f: expected a vertex reference a, a/t, a/t/n or a//n (non-zero integers), found " +
                          quoted(t));
        if (v < 0) {  // relative to the vertices read so far
          v += static_cast<std::int64_t>(s.points.size()) + 1;
          if (v < 1) throw MeshError(at + ": f: expected a negative index within the " + std::to_string(s.points.size()) +
                                     " vertices read so far, found " + quoted(t));
        }
        refs.push_back({v, line});
      }
      if (refs.size() < 3) throw MeshError(at + ": f: expected at least 3 vertices, found " + std::to_string(refs.size()));
      for (std::size_t i = 1; i + 1 < refs.size(); ++i) faces.push_back({refs[0], refs[i], refs[i + 1]});  // fan
    }
    // every other statement (vt, vn, g, o, s, usemtl, mtllib, l, p, …) is ignored
  }
  const auto nv = static_cast<std::int64_t>(s.points.size());
  for (const auto& f : faces) {
    std::array<std::int64_t, 3> t{};
    for (std::size_t c = 0; c < 3; ++c) {
      if (f[c].ref > nv)
        throw MeshError(file + ":" + std::to_string(f[c].line) + ": f: expected a vertex index 1…" + std::to_string(nv) +
                        ", found " + std::to_string(f[c].ref));
      t[c] = f[c].ref - 1;
    }
    s.tris.push_back(t);
    s.lines.push_back(f[0].line);
  }
  return s;
}

// ------------------------------------------------------------------------------ weld + checks

struct KeyHash {
  std::size_t operator()(const std::array<std::uint64_t, 3>& k) const {
    std::uint64_t h = config::kFnv1aOffset;
    for (const std::uint64_t w : k) h = (h ^ w) * config::kFnv1aPrime;
    return static_cast<std::size_t>(h);
  }
};

/// Welds equal coordinates (−0 = +0); vertices numbered by first use in triangle order, so every
/// format of one surface yields the same Mesh. Fills mesh.vertices (file coordinates), triangles.
void weld(const Soup& s, Mesh& m) {
  std::unordered_map<std::array<std::uint64_t, 3>, std::int32_t, KeyHash> index;
  index.reserve(s.points.size());
  for (const auto& t : s.tris) {
    std::array<std::int32_t, 3> out{};
    for (std::size_t c = 0; c < 3; ++c) {
      const Vec3 p = s.points[static_cast<std::size_t>(t[c])] + Vec3::Zero();  // + 0: −0 becomes +0
      const std::array<std::uint64_t, 3> k{std::bit_cast<std::uint64_t>(p.x()), std::bit_cast<std::uint64_t>(p.y()),
                                           std::bit_cast<std::uint64_t>(p.z())};
      const auto [it, fresh] = index.emplace(k, static_cast<std::int32_t>(m.vertices.size()));
      if (fresh) m.vertices.push_back(p);
      out[c] = it->second;
    }
    m.triangles.push_back(out);
  }
}

void check_areas(const Soup& s, const Mesh& m, const std::string& file) {
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tr = m.triangles[t];
    const Vec3 &a = m.vertices[static_cast<std::size_t>(tr[0])], &b = m.vertices[static_cast<std::size_t>(tr[1])],
               &c = m.vertices[static_cast<std::size_t>(tr[2])];
    if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2] || (b - a).cross(c - a) == Vec3::Zero())
      throw MeshError(where(file, s, t) + ": expected a triangle of non-zero area, found corners " + pos(a) + ", " +
                      pos(b) + ", " + pos(c) + " mm");
  }
}

std::uint64_t edge_key(std::int32_t a, std::int32_t b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

/// Every undirected edge in exactly two triangles, once in each direction.
void check_manifold(const Soup& s, const Mesh& m, const std::string& file) {
  const auto edge = [&](std::int32_t a, std::int32_t b) {
    return file + ": edge " + pos(m.vertices[static_cast<std::size_t>(a)]) + "–" +
           pos(m.vertices[static_cast<std::size_t>(b)]) + " mm";
  };
  const auto tri = [&](std::size_t t) {
    return s.format == MeshFormat::stl_binary ? "triangle " + std::to_string(t)
                                              : "triangle " + std::to_string(t) + " (line " + std::to_string(s.lines[t]) + ")";
  };
  std::unordered_map<std::uint64_t, std::size_t> directed;
  directed.reserve(3 * m.triangles.size());
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (std::size_t c = 0; c < 3; ++c) {
      const std::int32_t a = m.triangles[t][c], b = m.triangles[t][(c + 1) % 3];
      const auto [it, fresh] = directed.emplace(edge_key(a, b), t);
      if (!fresh)
        throw MeshError(edge(a, b) + ": expected in two triangles with opposite directions, found the same direction in " +
                        tri(it->second) + " and " + tri(t) +
                        " (a flipped triangle: inconsistent orientation; or more than two triangles on one edge)");
    }
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (std::size_t c = 0; c < 3; ++c) {
      const std::int32_t a = m.triangles[t][c], b = m.triangles[t][(c + 1) % 3];
      if (!directed.contains(edge_key(b, a)))
        throw MeshError(edge(a, b) + ": expected in two triangles, found only in " + tri(t) +
                        " (the mesh is open: a hole or a missing triangle)");
    }
}

void check_box(const Mesh& m, const std::string& file) {
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
  for (const Vec3& p : m.vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Vec3 ext = hi - lo;
  const double largest = ext.maxCoeff();
  if (!(largest >= kMinExtentMm && largest <= kMaxExtentMm))
    throw MeshError(file + ": bounding box: expected the largest extent within " + num(kMinExtentMm) + "–" +
                    num(kMaxExtentMm) + " mm, found " + num(largest) + " mm (x " + num(ext.x()) + ", y " +
                    num(ext.y()) + ", z " + num(ext.z()) + "): not millimetres?");
}

MeshSpace requested_space(std::string_view s, const std::string& file) {
  if (s.empty()) return MeshSpace::unspecified;
  if (s == "LPS") return MeshSpace::lps;
  if (s == "RAS") return MeshSpace::ras;
  throw MeshError(file + ": mesh_space: expected \"LPS\" or \"RAS\", found \"" + std::string(s) + "\"");
}

/// STL or OBJ by the name's extension (any case); binary vs ASCII STL is decided by the size.
MeshFormat format_of(const std::string& name) {
  std::string ext = name.substr(std::min(name.size(), name.rfind('.') == std::string::npos ? name.size() : name.rfind('.')));
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext == ".stl") return MeshFormat::stl_ascii;
  if (ext == ".obj") return MeshFormat::obj;
  throw MeshError(name + ": file name: expected the extension .stl or .obj, found " +
                  (ext.empty() ? std::string("none") : "'" + ext + "'"));
}

const char* space_name(MeshSpace s) { return s == MeshSpace::ras ? "RAS" : "LPS"; }

}  // namespace

Mesh parse_mesh(std::string_view bytes, const std::string& name, std::string_view mesh_space) {
  const MeshSpace asked = requested_space(mesh_space, name);
  const MeshFormat kind = format_of(name);
  Soup s = kind == MeshFormat::obj    ? read_obj(bytes, name)
           : is_binary_stl(bytes) ? read_stl_binary(bytes, name)
                                  : read_stl_ascii(bytes, name);
  if (s.tris.empty()) throw MeshError(name + ": triangles: expected at least one, found none");
  if (s.tris.size() >= (std::size_t{1} << 31) / 3) throw MeshError(name + ": triangles: too many");

  Mesh m;
  m.format = s.format;
  m.file_space = s.file_space;
  m.source = name;
  m.fnv1a = config::fnv1a64(bytes);
  if (s.file_space == MeshSpace::unspecified && asked == MeshSpace::unspecified)
    throw MeshError(name + ": SPACE: expected SPACE=LPS or SPACE=RAS in the file (header text or comment) or a "
                    "mesh_space = \"LPS\" | \"RAS\", found neither (3D Slicer ≥ 4.11 writes LPS, older versions RAS)");
  if (s.file_space != MeshSpace::unspecified && asked != MeshSpace::unspecified && s.file_space != asked)
    throw MeshError(name + ": SPACE: the file says SPACE=" + space_name(s.file_space) + ", mesh_space says \"" +
                    space_name(asked) + "\": expected them to agree");
  m.space = s.file_space != MeshSpace::unspecified ? s.file_space : asked;

  weld(s, m);
  m.lines = s.lines;
  check_areas(s, m, name);
  check_manifold(s, m, name);
  check_box(m, name);

  if (m.space == MeshSpace::ras)
    for (Vec3& p : m.vertices) p = Vec3(-p.x(), -p.y(), p.z()) + Vec3::Zero();  // F = diag(−1, −1, 1)
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[static_cast<std::size_t>(t[0])], &b = m.vertices[static_cast<std::size_t>(t[1])],
               &c = m.vertices[static_cast<std::size_t>(t[2])];
    m.volume_mm3 += a.dot(b.cross(c)) / 6.0;
  }
  return m;
}

Mesh read_mesh(const std::string& path, std::string_view mesh_space) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MeshError(path + ": cannot open the file");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0 || static_cast<std::size_t>(size) > kMaxFileBytes)
    throw MeshError(path + ": size: expected at most 1 GiB, found " + std::to_string(size) + " bytes");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), size)) throw MeshError(path + ": cannot read the file");
  return parse_mesh(bytes, path, mesh_space);
}

// ------------------------------------------------------------------------------ writers

namespace {

Vec3 written(const Vec3& lps, MeshSpace s) { return s == MeshSpace::ras ? Vec3(-lps.x(), -lps.y(), lps.z()) : lps; }
std::string space_text(const MeshWriteOptions& o) {
  return o.declare_space ? std::string(" SPACE=") + space_name(o.space) : std::string();
}
std::string g17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string corner(const Mesh& m, const std::array<std::int32_t, 3>& t, std::size_t c, MeshSpace s) {
  const Vec3 p = written(m.vertices[static_cast<std::size_t>(t[c])], s);
  return g17(p.x()) + " " + g17(p.y()) + " " + g17(p.z());
}
Vec3 unit_normal(const Mesh& m, const std::array<std::int32_t, 3>& t, MeshSpace s) {
  const Vec3 a = written(m.vertices[static_cast<std::size_t>(t[0])], s),
             b = written(m.vertices[static_cast<std::size_t>(t[1])], s),
             c = written(m.vertices[static_cast<std::size_t>(t[2])], s);
  const Vec3 n = (b - a).cross(c - a);
  return n.norm() > 0 ? Vec3(n.normalized()) : Vec3::Zero();
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}
void put_f32(std::string& out, double v) { put_u32(out, std::bit_cast<std::uint32_t>(static_cast<float>(v))); }

}  // namespace

std::string write_stl_binary(const Mesh& m, const MeshWriteOptions& o) {
  std::string out = "pcnl mesh" + space_text(o);
  out.resize(kStlHeader, ' ');
  put_u32(out, static_cast<std::uint32_t>(m.triangles.size()));
  for (const auto& t : m.triangles) {
    const Vec3 n = unit_normal(m, t, o.space);
    for (int a = 0; a < 3; ++a) put_f32(out, n[a]);
    for (std::size_t c = 0; c < 3; ++c) {
      const Vec3 p = written(m.vertices[static_cast<std::size_t>(t[c])], o.space);
      for (int a = 0; a < 3; ++a) put_f32(out, p[a]);
    }
    out.append(2, '\0');  // attribute byte count
  }
  return out;
}

std::string write_stl_ascii(const Mesh& m, const MeshWriteOptions& o) {
  std::string out = "solid pcnl" + space_text(o) + "\n";
  for (const auto& t : m.triangles) {
    const Vec3 n = unit_normal(m, t, o.space);
    out += "  facet normal " + g17(n.x()) + " " + g17(n.y()) + " " + g17(n.z()) + "\n    outer loop\n";
    for (std::size_t c = 0; c < 3; ++c) out += "      vertex " + corner(m, t, c, o.space) + "\n";
    out += "    endloop\n  endfacet\n";
  }
  return out + "endsolid pcnl\n";
}

std::string write_obj(const Mesh& m, const MeshWriteOptions& o) {
  std::string out = "# pcnl mesh" + space_text(o) + "\nvt 0 0\nvn 0 0 1\n";
  const auto ref = [&](std::int64_t v) {
    const std::string a = std::to_string(v), tn = o.obj_negative_indices ? "-1" : "1";
    switch (o.obj_faces) {
      case ObjFaces::v: return a;
      case ObjFaces::v_t: return a + "/" + tn;
      case ObjFaces::v_t_n: return a + "/" + tn + "/" + tn;
      case ObjFaces::v_n: return a + "//" + tn;
    }
    return a;
  };
  if (!o.obj_negative_indices)
    for (const Vec3& p : m.vertices) {
      const Vec3 w = written(p, o.space);
      out += "v " + g17(w.x()) + " " + g17(w.y()) + " " + g17(w.z()) + "\n";
    }
  for (const auto& t : m.triangles) {
    if (o.obj_negative_indices) {  // each face after its own three vertices: f -3 -2 -1
      for (std::size_t c = 0; c < 3; ++c) out += "v " + corner(m, t, c, o.space) + "\n";
      out += "f " + ref(-3) + " " + ref(-2) + " " + ref(-1) + "\n";
    } else {
      out += "f " + ref(t[0] + 1) + " " + ref(t[1] + 1) + " " + ref(t[2] + 1) + "\n";
    }
  }
  return out;
}

void save_mesh_file(const std::string& bytes, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out || !out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())) || !out.flush())
      throw MeshError(path + ": cannot write the file");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw MeshError(path + ": cannot rename the temporary file into place");
  }
}

}  // namespace pcnl::imaging
