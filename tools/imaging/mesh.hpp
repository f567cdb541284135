// Surface meshes, one structure per file, in millimetres (specs/imaging-anatomy.md §1.3): binary
// STL, ASCII STL and Wavefront OBJ in, a welded triangle mesh in the image frame (LPS) out, and
// writers of the same three formats (the tests, and pcnl-phantom's analytic surfaces).
//
// - STL or OBJ by the file name's extension (.stl / .obj, any case); other names are refused.
// - Binary vs ASCII STL is decided ONLY by the size: exactly 84 + 50·n bytes (n = the u32 at byte
//   80) is binary, anything else is ASCII — a binary header may well start with "solid".
// - The coordinate system: `SPACE=LPS` or `SPACE=RAS` in the STL header text (the 80-byte binary
//   header, the ASCII `solid` line) or in an OBJ comment, as 3D Slicer writes it (LPS since
//   4.11, RAS before). Without it the caller's `mesh_space` ("LPS" | "RAS") is required: there is
//   no default. A file that says one and a `mesh_space` that says the other is refused too.
//   RAS → LPS is F = diag(−1, −1, 1) (det +1: orientation kept).
// - Vertices with exactly the same coordinates are one vertex (STL stores each triangle's corners).
// - The mesh must be a closed, consistently oriented 2-manifold (every undirected edge in exactly
//   two triangles, once in each direction), with finite coordinates, no zero-area triangle, and a
//   bounding box whose largest extent is 2–500 mm (a structure, not metres or micrometres).
//
// Every refusal throws MeshError "FILE: WHERE: expected …, found …", WHERE being a line (ASCII
// STL, OBJ), a triangle index and byte offset (binary STL) or, for the edge checks, the edge's
// two vertex positions in the file's own coordinates (what a reader of the file finds).
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "src/anatomy/grid.hpp"

namespace pcnl::imaging {

using anatomy::Vec3;

/// Thrown for every refused mesh; what() = "FILE: WHERE: message".
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class MeshFormat : std::uint8_t { stl_binary, stl_ascii, obj };
enum class MeshSpace : std::uint8_t { unspecified, lps, ras };

struct Mesh {
  std::vector<Vec3> vertices;                        ///< LPS [mm], welded (no two equal)
  std::vector<std::array<std::int32_t, 3>> triangles;  ///< vertex indices, consistently oriented
  /// Where each triangle came from: its line (ASCII STL `facet`, OBJ `f`), 0 for binary STL.
  std::vector<std::int32_t> lines;
  MeshFormat format = MeshFormat::stl_binary;
  MeshSpace file_space = MeshSpace::unspecified;     ///< what the file declared (SPACE=…), if anything
  MeshSpace space = MeshSpace::lps;                  ///< what was used to convert to LPS
  std::string source;                                ///< the file name (for messages)
  std::uint64_t fnv1a = 0;                           ///< FNV-1a 64 of the file's bytes
  double volume_mm3 = 0;  ///< signed enclosed volume (> 0: outward normals; parity ignores the sign)
};

/// Reads and checks FILE. `mesh_space` is "" (the file must say), "LPS" or "RAS".
/// Throws MeshError (also for a file that cannot be read).
Mesh read_mesh(const std::string& path, std::string_view mesh_space = {});

/// The same from the file's bytes; `name` is used in messages.
Mesh parse_mesh(std::string_view bytes, const std::string& name, std::string_view mesh_space = {});

/// OBJ face syntax for the writer: `f a b c`, `f a/t …`, `f a/t/n …`, `f a//n …`.
enum class ObjFaces : std::uint8_t { v, v_t, v_t_n, v_n };

struct MeshWriteOptions {
  MeshSpace space = MeshSpace::lps;  ///< the coordinates written (converted from LPS)
  bool declare_space = true;         ///< write SPACE=… into the header / a comment
  ObjFaces obj_faces = ObjFaces::v;
  bool obj_negative_indices = false;  ///< relative indices (each face after its own vertices)
};

/// File images of `mesh` (vertices LPS). Binary STL stores float32; the ASCII forms print every
/// coordinate with %.17g, so they read back bit-identical.
std::string write_stl_binary(const Mesh& mesh, const MeshWriteOptions& opt = {});
std::string write_stl_ascii(const Mesh& mesh, const MeshWriteOptions& opt = {});
std::string write_obj(const Mesh& mesh, const MeshWriteOptions& opt = {});

/// Writes bytes to path atomically (temp file, rename); throws MeshError.
void save_mesh_file(const std::string& bytes, const std::string& path);

}  // namespace pcnl::imaging
