// Surface meshes (tools/imaging/mesh.hpp, rasterize.hpp; specs/imaging-anatomy.md §1.3, §7.3):
// one cube and one icosphere in every format read to the same Mesh; SPACE=/mesh_space; every
// refusal names the file and the line, triangle or edge; the rasteriser's inside set equals the
// analytic one node by node — faces on node planes, vertices and edges on the rays, oblique axes.
// All files are generated here (written into the test temp dir); shapes are built in code.
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "src/config/fnv1a.hpp"
#include "tools/imaging/mesh.hpp"
#include "tools/imaging/rasterize.hpp"

namespace pcnl::imaging {
namespace {

using anatomy::Grid3;
using anatomy::Index3;
using anatomy::Mat3;
using Tri = std::array<std::int32_t, 3>;

// ------------------------------------------------------------------------------ shapes

Mesh make(std::vector<Vec3> v, std::vector<Tri> t) {
  Mesh m;
  m.vertices = std::move(v);
  m.triangles = std::move(t);
  return m;
}

/// An axis-aligned box, 12 triangles, outward.
Mesh box(const Vec3& lo, const Vec3& hi) {
  std::vector<Vec3> v;
  for (int c = 0; c < 8; ++c) v.emplace_back(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z());
  return make(v, {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                  {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}});
}

/// A subdivided icosahedron on a sphere, outward; `float_exact` rounds vertices to float32.
Mesh icosphere(const Vec3& centre, double r, int levels, bool float_exact) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3> u = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Tri> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                        {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                        {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (Vec3& p : u) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    const auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto [it, fresh] = mid.emplace(key, static_cast<int>(u.size()));
      if (fresh) u.push_back((u[static_cast<std::size_t>(a)] + u[static_cast<std::size_t>(b)]).normalized());
      return it->second;
    };
    std::vector<Tri> g;
    for (const Tri& x : f) {
      const int ab = midpoint(x[0], x[1]), bc = midpoint(x[1], x[2]), ca = midpoint(x[2], x[0]);
      g.insert(g.end(), {{x[0], ab, ca}, {x[1], bc, ab}, {x[2], ca, bc}, {ab, bc, ca}});
    }
    f = g;
  }
  for (Vec3& p : u) {
    p = centre + r * p;
    if (float_exact)
      for (int c = 0; c < 3; ++c) {  // volatile: GCC 12 -O2 dropped a plain double→float→double here
        const volatile float rounded = static_cast<float>(p[c]);
        p[c] = rounded;
      }
  }
  return make(u, f);
}

/// The surface of a union of index-space cells [c·size + off, (c + 1)·size + off], mapped by `to_lps`;
/// one quad (two triangles) per exposed cell face, outward. The cells must meet face to face.
Mesh polycube(const std::set<Index3>& cells, const Vec3& size, const Vec3& off,
              const std::function<Vec3(const Vec3&)>& to_lps) {
  std::vector<Vec3> v;
  std::vector<Tri> t;
  for (const Index3& c : cells)
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        Index3 nb = c;
        nb[static_cast<std::size_t>(a)] += s ? 1 : -1;
        if (cells.contains(nb)) continue;
        const int b = (a + 1) % 3, d = (a + 2) % 3;
        const auto corner = [&](int ub, int ud) {
          Vec3 n(c[0], c[1], c[2]);
          n[a] += s;
          n[b] += ub;
          n[d] += ud;
          v.push_back(to_lps(n.cwiseProduct(size) + off));
          return static_cast<std::int32_t>(v.size() - 1);
        };
        std::array<std::int32_t, 4> q = {corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)};
        if (!s) std::swap(q[1], q[3]);  // e_b × e_d = e_a: counter-clockwise seen from +a
        t.push_back({q[0], q[1], q[2]});
        t.push_back({q[0], q[2], q[3]});
      }
  return make(v, t);
}

/// A cross of five cells with one more on top: concave edges, faces meeting in planes.
std::set<Index3> cross_cells() { return {{1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 1, 0}, {1, 2, 0}, {1, 1, 1}}; }

// ------------------------------------------------------------------------------ files

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "/mesh-" + name; }

std::string write_file(const std::string& name, const std::string& bytes) {
  const std::string p = temp_path(name);
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

/// Writes bytes as NAME and reads them back; "" if read, else the message.
std::string error_of(const std::string& name, const std::string& bytes, std::string_view space = {}) {
  try {
    read_mesh(write_file(name, bytes), space);
  } catch (const MeshError& e) {
    return e.what();
  }
  return "";
}

std::string mm(double x, double y, double z) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.9g, %.9g, %.9g)", x, y, z);
  return b;
}

Mesh tetra(double s) { return make({{0, 0, 0}, {s, 0, 0}, {0, s, 0}, {0, 0, s}}, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}); }

// ------------------------------------------------------------------------------ formats

struct Format {
  const char* file;
  std::function<std::string(const Mesh&)> write;
};

std::vector<Format> every_format() {
  const auto obj = [](ObjFaces f, bool neg) {
    return [f, neg](const Mesh& m) { return write_obj(m, {MeshSpace::lps, true, f, neg}); };
  };
  return {{"binary.stl", [](const Mesh& m) { return write_stl_binary(m); }},
          {"ascii.stl", [](const Mesh& m) { return write_stl_ascii(m); }},
          {"faces-v.obj", obj(ObjFaces::v, false)},
          {"faces-vt.obj", obj(ObjFaces::v_t, false)},
          {"faces-vtn.obj", obj(ObjFaces::v_t_n, false)},
          {"faces-vn.OBJ", obj(ObjFaces::v_n, false)},
          {"negative-v.obj", obj(ObjFaces::v, true)},
          {"negative-vtn.obj", obj(ObjFaces::v_t_n, true)},
          {"negative-vn.obj", obj(ObjFaces::v_n, true)}};
}

TEST(MeshFormats, GIVEN_a_cube_and_an_icosphere_in_every_format_WHEN_read_THEN_each_gives_the_same_welded_mesh) {
  for (const Mesh& shape : {box({-10, -5, 2}, {12.5, 20, 30}), icosphere({3, -7, 40}, 20.3, 2, true)}) {
    const Mesh ref = read_mesh(write_file("ref.stl", write_stl_binary(shape)));
    EXPECT_EQ(ref.vertices.size(), shape.vertices.size());  // welded: 3 corners per triangle → shared vertices
    EXPECT_EQ(ref.triangles.size(), shape.triangles.size());
    EXPECT_GT(ref.volume_mm3, 0);
    for (const Format& f : every_format()) {
      SCOPED_TRACE(f.file);
      const std::string bytes = f.write(shape);
      const Mesh m = read_mesh(write_file(f.file, bytes));
      EXPECT_EQ(m.vertices, ref.vertices);
      EXPECT_EQ(m.triangles, ref.triangles);
      EXPECT_EQ(m.file_space, MeshSpace::lps);
      EXPECT_EQ(m.fnv1a, config::fnv1a64(bytes));
      EXPECT_EQ(m.lines.size(), m.triangles.size());
    }
  }
}

TEST(MeshFormats, GIVEN_an_obj_with_quads_and_other_statements_WHEN_read_THEN_polygons_are_fanned_and_the_rest_ignored) {
  std::string obj = "# a cube of quads SPACE=LPS\nmtllib x.mtl\no cube\n";
  for (int c = 0; c < 8; ++c)
    obj += "v " + std::to_string(c & 1 ? 10 : 0) + " " + std::to_string(c & 2 ? 10 : 0) + " " +
           std::to_string(c & 4 ? 10 : 0) + "\n";
  obj += "vt 0 0\nvn 1 0 0\ns off\nusemtl m\n"
         "f 1 3 4 2\nf 5/1 6/1 8/1 7/1\nf 1//1 2//1 6//1 5//1\nf -6/1/1 -2/1/1 -1/1/1 -5/1/1\nf 1 5 7 3\nf 2 4 8 6\n"
         "l 1 2\n";
  const Mesh m = read_mesh(write_file("quads.obj", obj));
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_NEAR(m.volume_mm3, 1000.0, 1e-9);
  EXPECT_EQ(m.lines[0], 16);  // the first `f` line
  EXPECT_EQ(m.lines[11], 21);
}

TEST(MeshFormats, GIVEN_a_binary_stl_whose_header_starts_with_solid_WHEN_read_THEN_its_size_makes_it_binary) {
  std::string bytes = write_stl_binary(box({0, 0, 0}, {8, 8, 8}));
  bytes.replace(0, 16, "solid SPACE=LPS ");
  const Mesh m = read_mesh(write_file("solid-header.stl", bytes));
  EXPECT_EQ(m.format, MeshFormat::stl_binary);
  EXPECT_EQ(m.triangles.size(), 12u);
}

// ------------------------------------------------------------------------------ SPACE

TEST(MeshSpaces, GIVEN_SPACE_RAS_in_the_header_WHEN_read_THEN_x_and_y_are_negated_and_the_orientation_kept) {
  const Mesh shape = icosphere({30, -12, 5}, 9, 1, true);
  std::string text = write_stl_ascii(shape);
  const Mesh lps = read_mesh(write_file("lps.stl", text));
  text.replace(text.find("SPACE=LPS"), 9, "SPACE=RAS");
  const Mesh ras = read_mesh(write_file("ras.stl", text));
  EXPECT_EQ(ras.space, MeshSpace::ras);
  ASSERT_EQ(ras.vertices.size(), lps.vertices.size());
  for (std::size_t i = 0; i < lps.vertices.size(); ++i)
    EXPECT_EQ(ras.vertices[i], Vec3(-lps.vertices[i].x(), -lps.vertices[i].y(), lps.vertices[i].z()));
  EXPECT_NEAR(ras.volume_mm3, lps.volume_mm3, 1e-9 * lps.volume_mm3);  // det F = +1
  // Written in RAS by the writers (binary header, OBJ comment): back to the same LPS mesh.
  for (const std::string& bytes : {write_stl_binary(shape, {MeshSpace::ras}), write_obj(shape, {MeshSpace::ras})}) {
    const Mesh m = read_mesh(write_file(bytes[0] == '#' ? "ras.obj" : "ras-bin.stl", bytes));
    EXPECT_EQ(m.vertices, lps.vertices);
  }
}

TEST(MeshSpaces, GIVEN_no_SPACE_in_the_file_WHEN_read_THEN_mesh_space_decides_and_is_required) {
  const MeshWriteOptions bare{MeshSpace::lps, false};
  const Mesh shape = tetra(10);
  for (const auto& [name, bytes] : std::vector<std::pair<std::string, std::string>>{
           {"bare.stl", write_stl_binary(shape, bare)}, {"bare-a.stl", write_stl_ascii(shape, bare)},
           {"bare.obj", write_obj(shape, bare)}}) {
    SCOPED_TRACE(name);
    const std::string e = error_of(name, bytes);
    EXPECT_NE(e.find(name + ": SPACE: expected SPACE=LPS or SPACE=RAS"), std::string::npos) << e;
    EXPECT_NE(e.find("mesh_space"), std::string::npos) << e;
    EXPECT_EQ(read_mesh(temp_path(name), "LPS").vertices[1], Vec3(0, 10, 0));  // first use: the triangle 0 2 1
    EXPECT_EQ(read_mesh(temp_path(name), "RAS").vertices[1], Vec3(-0.0, -10, 0));
    EXPECT_NE(error_of(name, bytes, "lps").find("mesh_space: expected \"LPS\" or \"RAS\", found \"lps\""),
              std::string::npos);
  }
}

TEST(MeshSpaces, GIVEN_a_contradiction_or_an_unknown_SPACE_WHEN_read_THEN_refused_naming_both) {
  const std::string text = write_stl_ascii(tetra(10));
  EXPECT_NE(error_of("says-lps.stl", text, "RAS").find("the file says SPACE=LPS, mesh_space says \"RAS\""),
            std::string::npos);
  std::string xyz = text;
  xyz.replace(xyz.find("SPACE=LPS"), 9, "SPACE=XYZ");
  EXPECT_NE(error_of("xyz.stl", xyz).find("xyz.stl:1: SPACE: expected SPACE=LPS or SPACE=RAS, found SPACE=XYZ"),
            std::string::npos);
  const std::string both = "# SPACE=LPS\n# SPACE=RAS\n" + write_obj(tetra(10), {MeshSpace::lps, false});
  EXPECT_NE(error_of("both.obj", both).find("both.obj:2: SPACE: expected one coordinate system"), std::string::npos);
}

// ------------------------------------------------------------------------------ refusals

TEST(MeshRefusals, GIVEN_a_size_not_84_plus_50n_starting_with_solid_WHEN_read_THEN_parsed_as_ascii_and_refused_with_the_line) {
  std::string bytes = write_stl_binary(box({0, 0, 0}, {8, 8, 8}));
  bytes.replace(0, 16, "solid SPACE=LPS ");
  bytes += '\0';  // 84 + 50·12 + 1 bytes: not binary
  const std::string e = error_of("odd-size.stl", bytes);
  EXPECT_NE(e.find("odd-size.stl:"), std::string::npos) << e;
  EXPECT_NE(e.find("expected 'facet' or 'endsolid'"), std::string::npos) << e;
  EXPECT_NE(e.find("the size 685 is not 84 + 50·n for the n = 12"), std::string::npos) << e;
}

TEST(MeshRefusals, GIVEN_ascii_grammar_errors_WHEN_read_THEN_each_names_its_line_and_what_was_expected) {
  const std::string good = write_stl_ascii(tetra(10));  // line 1 solid; each facet 7 lines
  const auto mutate = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  EXPECT_NE(error_of("g1.stl", mutate("    endloop\n", "")).find("g1.stl:7: expected 'endloop', found 'endfacet'"),
            std::string::npos);
  EXPECT_NE(error_of("g2.stl", mutate("vertex 0 0 0", "vertex 0 zero 0")).find("g2.stl:4: expected a number, found 'zero'"),
            std::string::npos);
  EXPECT_NE(error_of("g3.stl", good.substr(0, good.size() - 15)).find("found the end of the file"), std::string::npos);
  EXPECT_NE(error_of("g4.stl", good + "solid again\n").find("expected nothing after 'endsolid', found 'solid'"),
            std::string::npos);
  EXPECT_NE(error_of("g5.stl", "cube\n").find("g5.stl:1: expected 'solid', found 'cube'"), std::string::npos);
  EXPECT_NE(error_of("g6.stl", "solid x SPACE=LPS\nendsolid x\n").find("triangles: expected at least one"),
            std::string::npos);
  EXPECT_NE(error_of("g7.ply", good).find("g7.ply: file name: expected the extension .stl or .obj, found '.ply'"),
            std::string::npos);
  EXPECT_NE(error_of("g8.stl", mutate("vertex 0 0 0", "vertex 0 nan 0")).find("g8.stl:4: expected a finite coordinate"),
            std::string::npos);
  EXPECT_NE(error_of("g9.stl", mutate("vertex 0 0 0", "vertex 0 1e999 0")).find("g9.stl:4: expected a number"),
            std::string::npos);
  try {
    read_mesh(temp_path("no-such-file.stl"), "LPS");
    ADD_FAILURE();
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-file.stl: cannot open"), std::string::npos);
  }
}

TEST(MeshRefusals, GIVEN_obj_errors_WHEN_read_THEN_each_names_its_line) {
  const std::string v = "# SPACE=LPS\nv 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\n";  // f lines from 6
  EXPECT_NE(error_of("o1.obj", v + "f 1 3 2\nf 1 2 0\n").find("o1.obj:7: f: expected a vertex reference"), std::string::npos);
  EXPECT_NE(error_of("o2.obj", v + "f 1 3 9\n").find("o2.obj:6: f: expected a vertex index 1…4, found 9"), std::string::npos);
  EXPECT_NE(error_of("o3.obj", v + "f -1 -2 -5\n").find("o3.obj:6: f: expected a negative index within the 4"),
            std::string::npos);
  EXPECT_NE(error_of("o4.obj", v + "f 1 2\n").find("o4.obj:6: f: expected at least 3 vertices, found 2"), std::string::npos);
  EXPECT_NE(error_of("o5.obj", v + "v 1 2\n").find("o5.obj:6: v: expected x y z"), std::string::npos);
  EXPECT_NE(error_of("o6.obj", v + "f 1/2/3/4 2 3\n").find("o6.obj:6: f: expected a vertex reference"), std::string::npos);
  EXPECT_NE(error_of("o7.obj", v + "v nan 0 0\n").find("o7.obj:6: v: expected finite coordinates"), std::string::npos);
  EXPECT_NE(error_of("o8.obj", v + "v 1 2 3 0.5\n").find("with w ≠ 1"), std::string::npos);
}

TEST(MeshRefusals, GIVEN_a_cube_with_one_triangle_removed_WHEN_read_THEN_the_open_edge_is_named_by_its_vertices) {
  Mesh cube = box({0, 0, 0}, {10, 20, 30});
  const Tri gone = cube.triangles[5];  // {0, 5, 4}: corners (0,0,0), (10,0,30), (0,0,30)
  cube.triangles.erase(cube.triangles.begin() + 5);
  for (const auto& [name, bytes] : std::vector<std::pair<std::string, std::string>>{
           {"open.stl", write_stl_binary(cube)}, {"open-a.stl", write_stl_ascii(cube)}, {"open.obj", write_obj(cube)}}) {
    const std::string e = error_of(name, bytes);
    EXPECT_NE(e.find(name + ": edge "), std::string::npos) << e;
    EXPECT_NE(e.find("the mesh is open"), std::string::npos) << e;
    int named = 0;
    for (const std::int32_t c : gone) {
      const Vec3& p = cube.vertices[static_cast<std::size_t>(c)];
      named += e.find(mm(p.x(), p.y(), p.z())) != std::string::npos;
    }
    EXPECT_EQ(named, 2) << e;  // an edge of the hole: two of the removed triangle's corners
  }
}

TEST(MeshRefusals, GIVEN_one_flipped_triangle_WHEN_read_THEN_the_inconsistent_orientation_is_named) {
  Mesh s = icosphere({0, 0, 0}, 15, 1, true);
  std::swap(s.triangles[17][1], s.triangles[17][2]);
  const std::string e = error_of("flipped.obj", write_obj(s));
  EXPECT_NE(e.find("flipped.obj: edge ("), std::string::npos) << e;
  EXPECT_NE(e.find("found the same direction in triangle"), std::string::npos) << e;
  EXPECT_NE(e.find("triangle 17 (line"), std::string::npos) << e;
  EXPECT_NE(e.find("inconsistent orientation"), std::string::npos) << e;
}

TEST(MeshRefusals, GIVEN_boxes_of_1_and_600_mm_WHEN_read_THEN_refused_and_2_and_500_mm_accepted) {
  EXPECT_NE(error_of("b1.stl", write_stl_binary(box({0, 0, 0}, {1, 1, 1})))
                .find("b1.stl: bounding box: expected the largest extent within 2–500 mm, found 1 mm"),
            std::string::npos);
  EXPECT_NE(error_of("b600.stl", write_stl_ascii(box({-300, 0, 0}, {300, 100, 100}))).find("found 600 mm (x 600, y 100"),
            std::string::npos);
  EXPECT_EQ(error_of("b2.stl", write_stl_binary(box({0, 0, 0}, {2, 1, 1}))), "");
  EXPECT_EQ(error_of("b500.obj", write_obj(box({-250, 0, 0}, {250, 100, 100}))), "");
}

TEST(MeshRefusals, GIVEN_a_NaN_in_a_binary_stl_WHEN_read_THEN_the_triangle_and_its_byte_offset_are_named) {
  std::string bytes = write_stl_binary(box({0, 0, 0}, {8, 8, 8}));
  const std::size_t at = 84 + 50 * 3 + 12 * 2 + 4;  // triangle 3, vertex 2, y
  bytes.replace(at, 4, std::string("\x00\x00\xc0\x7f", 4));
  const std::string e = error_of("nan.stl", bytes);
  EXPECT_NE(e.find("nan.stl: triangle 3 (byte " + std::to_string(at - 4) + "): vertex 2: expected finite coordinates"),
            std::string::npos)
      << e;
}

TEST(MeshRefusals, GIVEN_a_zero_area_triangle_WHEN_read_THEN_refused_naming_its_line) {
  // A tetrahedron with one extra vertex on an edge, the face split there into a zero-area sliver.
  std::string obj = "# SPACE=LPS\nv 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nv 5 0 0\n";
  obj += "f 1 3 2\nf 1 5 4\nf 5 2 4\nf 1 4 3\nf 2 3 4\nf 1 2 5\n";
  const std::string e = error_of("sliver.obj", obj);
  EXPECT_NE(e.find("sliver.obj:12: triangle 5: expected a triangle of non-zero area"), std::string::npos) << e;
}

// ------------------------------------------------------------------------------ rasterisation

Grid3 aligned_grid(const Index3& dims, double h, const Vec3& origin) {
  Grid3 g;
  g.dims = dims;
  g.axes = h * Mat3::Identity();
  g.origin = origin;
  return g;
}

Grid3 oblique_grid() {  // the spec's known oblique volume (§2)
  Grid3 g;
  g.dims = {37, 41, 29};
  const Mat3 r = (Eigen::AngleAxisd(20 * std::numbers::pi / 180, Vec3::UnitZ()) *
                  Eigen::AngleAxisd(-35 * std::numbers::pi / 180, Vec3::UnitX()))
                     .toRotationMatrix();
  g.axes = r * Vec3(0.7, 0.9, 1.6).asDiagonal();
  g.origin = Vec3(-120.25, 33.5, 17.75);
  return g;
}

/// Inside a convex mesh around `centre` by its face planes; counts the nodes within 1 nm of the
/// surface (where the comparison would be ambiguous). Balls of the in- and circumradius skip the
/// plane loop away from the surface.
class ConvexTest {
 public:
  ConvexTest(const Mesh& m, const Vec3& centre) : c_(centre) {
    for (const Tri& t : m.triangles) {
      const Vec3 &a = m.vertices[static_cast<std::size_t>(t[0])], &b = m.vertices[static_cast<std::size_t>(t[1])],
                 &c = m.vertices[static_cast<std::size_t>(t[2])];
      const Vec3 n = (b - a).cross(c - a).normalized();
      normals_.push_back(n);
      offsets_.push_back(n.dot(a));
      r_in_ = std::fmin(r_in_, n.dot(a - centre));
    }
    for (const Vec3& v : m.vertices) r_out_ = std::fmax(r_out_, (v - centre).norm());
  }
  bool operator()(const Vec3& p) {
    const double r = (p - c_).norm();
    if (r > r_out_ + 1e-6) return false;
    if (r < r_in_ - 1e-6) return true;
    double worst = -INFINITY;
    for (std::size_t f = 0; f < normals_.size(); ++f) worst = std::fmax(worst, normals_[f].dot(p) - offsets_[f]);
    close_ += std::fabs(worst) < 1e-6;
    return worst < 0;
  }
  std::size_t close() const { return close_; }

 private:
  Vec3 c_;
  std::vector<Vec3> normals_;
  std::vector<double> offsets_;
  double r_in_ = INFINITY, r_out_ = 0;
  std::size_t close_ = 0;
};

/// Rasterises and compares with `inside(n)` at every node; returns the inside count.
std::size_t expect_mask(const Mesh& m, const Grid3& g, const std::function<bool(const Index3&)>& inside) {
  const anatomy::LabelVolume v = rasterize(m, g);
  std::size_t count = 0, wrong = 0;
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j)
      for (int i = 0; i < g.dims[0]; ++i) {
        const bool got = v.at(i, j, k) != 0, want = inside({i, j, k});
        count += got;
        if (got != want && ++wrong <= 5) ADD_FAILURE() << "node (" << i << ", " << j << ", " << k << "): " << got;
      }
  EXPECT_EQ(wrong, 0u);
  return count;
}

TEST(Rasterize, GIVEN_a_cube_with_faces_on_node_planes_WHEN_rasterised_THEN_exactly_the_half_open_node_box) {
  const Grid3 g = aligned_grid({20, 14, 22}, 0.5, {-10.25, 3.5, 7});
  const Index3 a{3, 4, 5}, b{13, 10, 17};  // 10 × 6 × 12 nodes
  const auto on = [&](const Index3& n) { return g.to_lps(Vec3(n[0], n[1], n[2])); };
  const auto in = [&](const Index3& n) {
    for (int x = 0; x < 3; ++x)
      if (n[x] < a[x] || n[x] >= b[x]) return false;
    return true;
  };
  EXPECT_EQ(expect_mask(box(on(a), on(b)), g, in), 720u);
  // The same box with every face cut at every node: all vertices and edges lie on node rows.
  const std::set<Index3> unit = [&] {
    std::set<Index3> s;
    for (int i = a[0]; i < b[0]; ++i)
      for (int j = a[1]; j < b[1]; ++j)
        for (int k = a[2]; k < b[2]; ++k) s.insert({i, j, k});
    return s;
  }();
  const Mesh fine = polycube(unit, Vec3::Ones(), Vec3::Zero(), [&](const Vec3& n) { return g.to_lps(n); });
  EXPECT_EQ(expect_mask(read_mesh(write_file("fine.stl", write_stl_binary(fine))), g, in), 720u);
}

TEST(Rasterize, GIVEN_meshes_with_every_vertex_on_a_node_row_WHEN_rasterised_THEN_no_leak_against_the_analytic_test) {
  const Grid3 g = aligned_grid({24, 22, 20}, 1.0, {-4, 2, 9});
  const auto lps = [&](const Vec3& n) { return g.to_lps(n); };
  // An octahedron |i − 10.3| + |j − 10| + |k − 9| ≤ 6: vertices and edges on rows, no node on the surface.
  const Vec3 c(10.3, 10, 9);
  std::vector<Vec3> v;
  for (int a = 0; a < 3; ++a)
    for (const double s : {6.0, -6.0}) v.push_back(lps(c + s * Vec3::Unit(a)));
  const Mesh octa = make(v, {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}});
  ASSERT_GT(read_mesh(write_file("octa.stl", write_stl_ascii(octa))).volume_mm3, 0);
  const std::size_t n = expect_mask(octa, g, [&](const Index3& p) {
    return std::fabs(p[0] - 10.3) + std::fabs(p[1] - 10.0) + std::fabs(p[2] - 9.0) < 6;
  });
  EXPECT_GT(n, 200u);
  // Centred on a node: 4·6² + 2 nodes lie on its oblique faces, decided by the perturbation
  // n + (ε³, ε, ε²) — evaluated here with ε = 10⁻³ (exact enough for coefficients ±1).
  Mesh on = octa;
  for (Vec3& p : on.vertices) p = g.to_lps(g.to_index(p) - Vec3(0.3, 0, 0));
  std::size_t on_surface = 0;
  expect_mask(on, g, [&](const Index3& p) {
    on_surface += std::abs(p[0] - 10) + std::abs(p[1] - 10) + std::abs(p[2] - 9) == 6;
    return std::fabs(p[0] - 10.0 + 1e-9) + std::fabs(p[1] - 10.0 + 1e-3) + std::fabs(p[2] - 9.0 + 1e-6) < 6;
  });
  EXPECT_EQ(on_surface, 4u * 6u * 6u + 2u);
  // A non-convex union of 2 × 2 × 2-node cells, i faces at x.3, j and k faces on node planes.
  const Vec3 size(2, 2, 2), off(4.3, 5, 6);
  const auto in_cells = [&](const Index3& p) {
    const Index3 cell{static_cast<int>(std::floor((p[0] - off.x()) / 2)), static_cast<int>(std::floor((p[1] - off.y()) / 2)),
                      static_cast<int>(std::floor((p[2] - off.z()) / 2))};
    return cross_cells().contains(cell);
  };
  const Mesh cross = read_mesh(write_file("cross.obj", write_obj(polycube(cross_cells(), size, off, lps))));
  EXPECT_EQ(expect_mask(cross, g, in_cells), 6u * 8u);
}

TEST(Rasterize, GIVEN_a_sphere_WHEN_rasterised_THEN_its_voxel_volume_is_within_2_percent_and_equals_the_polyhedron_test) {
  const double r = 20.3, h = 0.8;
  const Grid3 g = aligned_grid({60, 60, 60}, h, {-23.9, -24.1, -23.7});
  const Vec3 centre(0.137, -0.271, 0.05);
  const Mesh s = icosphere(centre, r, 4, false);
  ConvexTest inside(s, centre);
  const std::size_t n = expect_mask(s, g, [&](const Index3& q) { return inside(g.to_lps(Vec3(q[0], q[1], q[2]))); });
  EXPECT_EQ(inside.close(), 0u);
  const double voxels = static_cast<double>(n) * h * h * h, ball = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_NEAR(voxels / ball, 1.0, 0.02);
  std::printf("sphere R %.1f mm at %.1f mm: %zu nodes, voxel volume %.1f mm³, ball %.1f mm³ (%+.3f %%)\n", r, h, n,
              voxels, ball, 100 * (voxels / ball - 1));
}

TEST(Rasterize, GIVEN_the_oblique_grid_WHEN_rasterising_a_sphere_and_node_aligned_cells_THEN_the_analytic_inside_sets) {
  const Grid3 g = oblique_grid();
  const Vec3 centre = g.to_lps(Vec3(18.1234, 20.0567, 13.911));
  const Mesh s = icosphere(centre, 9.5, 3, false);
  ConvexTest inside(s, centre);
  EXPECT_GT(expect_mask(s, g, [&](const Index3& q) { return inside(g.to_lps(Vec3(q[0], q[1], q[2]))); }), 1000u);
  EXPECT_EQ(inside.close(), 0u);  // no node within 1 nm of the surface: the comparison is unambiguous
  // Cells whose faces all lie on node planes, mapped through the oblique A: ties everywhere.
  const Vec3 size(3, 4, 2), off(10, 12, 8);
  const Mesh cells = polycube(cross_cells(), size, off, [&](const Vec3& n) { return g.to_lps(n); });
  const std::size_t n = expect_mask(cells, g, [&](const Index3& p) {
    const Index3 cell{static_cast<int>(std::floor((p[0] - off.x()) / size.x())),
                      static_cast<int>(std::floor((p[1] - off.y()) / size.y())),
                      static_cast<int>(std::floor((p[2] - off.z()) / size.z()))};
    return cross_cells().contains(cell);
  });
  EXPECT_EQ(n, 6u * 3u * 4u * 2u);
}

TEST(Rasterize, GIVEN_an_inside_out_mesh_and_a_hollow_shell_WHEN_rasterised_THEN_parity_ignores_orientation) {
  const Grid3 g = aligned_grid({30, 30, 30}, 1.0, {0, 0, 0});
  const Mesh outer = icosphere({14.6, 15.2, 14.9}, 12, 2, false), inner = icosphere({14.6, 15.2, 14.9}, 6, 2, false);
  Mesh flipped = outer;
  for (Tri& t : flipped.triangles) std::swap(t[1], t[2]);
  EXPECT_EQ(rasterize(flipped, g).values, rasterize(outer, g).values);
  Mesh shell = outer;  // the inner sphere reversed: a cavity
  const auto base = static_cast<std::int32_t>(shell.vertices.size());
  shell.vertices.insert(shell.vertices.end(), inner.vertices.begin(), inner.vertices.end());
  for (Tri t : inner.triangles) shell.triangles.push_back({t[0] + base, t[2] + base, t[1] + base});
  const Mesh read = read_mesh(write_file("shell.stl", write_stl_ascii(shell)));
  const anatomy::LabelVolume a = rasterize(read, g), o = rasterize(outer, g), in = rasterize(inner, g);
  for (std::size_t v = 0; v < a.values.size(); ++v) ASSERT_EQ(a.values[v], o.values[v] && !in.values[v] ? 1 : 0) << v;
}

TEST(Rasterize, GIVEN_a_label_value_WHEN_rasterised_THEN_the_mask_carries_it_with_the_mesh_source_and_hash) {
  const Grid3 g = aligned_grid({10, 10, 10}, 1.0, {0, 0, 0});
  const std::string bytes = write_stl_binary(box({2.5, 2.5, 2.5}, {6.5, 7.5, 8.5}));
  const Mesh m = read_mesh(write_file("label.stl", bytes));
  const anatomy::LabelVolume v = rasterize(m, g, 14);
  std::size_t n = 0;
  for (const std::uint16_t x : v.values) {
    EXPECT_TRUE(x == 0 || x == 14);
    n += x == 14;
  }
  EXPECT_EQ(n, 4u * 5u * 6u);
  EXPECT_EQ(v.layers, 1);
  EXPECT_EQ(v.grid.dims, g.dims);
  EXPECT_EQ(v.source, m.source);
  EXPECT_EQ(v.fnv1a, config::fnv1a64(bytes));
  // A mesh outside the grid gives an empty mask; label 0 and a mesh beyond ±2²⁰ voxels are refused.
  Mesh away = m;
  for (Vec3& p : away.vertices) p.x() += 100;
  for (const std::uint16_t x : rasterize(away, g).values) ASSERT_EQ(x, 0);
  const auto refusal = [&](const Mesh& mesh, const Grid3& grid, std::uint16_t label) {
    try {
      rasterize(mesh, grid, label);
    } catch (const MeshError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refusal(m, g, 0).find("label.stl: rasterise: label: expected a value 1…65535, found 0"), std::string::npos);
  EXPECT_NE(refusal(m, aligned_grid({10, 10, 10}, 1e-6, {0, 0, 0}), 1).find("expected within ±2²⁰ voxels"),
            std::string::npos);
  EXPECT_NE(refusal(m, aligned_grid({10, 0, 10}, 1.0, {0, 0, 0}), 1).find("grid: expected"), std::string::npos);
}

}  // namespace
}  // namespace pcnl::imaging
