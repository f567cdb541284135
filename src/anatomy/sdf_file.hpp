// The SDF file `PCNLSDF1` (specs/imaging-anatomy.md §4.4), what the anatomy tool writes and the
// box loads (never NRRD or NIfTI). In the spirit of src/field/field_file.hpp: versioned,
// checksummed with the project's crc32, written atomically, and refused with a message that
// names the file and what is wrong; a failed load returns nothing, so the caller's anatomy is
// untouched.
//
// Layout, little-endian (offsets in bytes):
//     0  magic "PCNLSDF1"            8  u32 version (1)         12  u32 header bytes = 160 + 64·n
//    16  f64[9] A (index → LPS mm, column-major: the axis vectors)   88  f64[3] o (voxel 0's centre)
//   112  i32[3] dims (2…1024)      124  u32 field count n (1…32)
//   128  u64 FNV-1a of the input files and the canonical label table
//   136  f64 clamp_mm (D_max)      144  f64 ½‖h‖ (recomputed from A on load and compared)
//   152  u32 EDT algorithm (1 double, 2 integer)
//   156  n descriptors of 64 bytes: name[32] (NUL-terminated, zero-padded), u8 class, u8 role,
//        u8 encoding (0 f32, 1 int16), u8 rounding (0 nearest, 1 floor), f32 LSB [mm], f64 folded
//        margin [mm], u64 payload offset, u32 payload CRC-32, u32 reserved (0)
//   156 + 64n  u32 CRC-32 of the header before it
// then the payloads (each field's nodes, i fastest: f32 or int16), tiling the bytes up to the
// trailer u32 CRC-32 of all payload bytes.
//
// Refused: wrong magic or version, a header size that does not match the field count,
// truncation or excess bytes, a bad header, payload or trailer CRC, an impossible grid (dims,
// zero or non-finite axes, non-orthogonal axes |cos| > 1e-4, ½‖h‖ disagreeing with A), a
// non-finite clamp, margin, LSB or f32 value, unknown role, encoding, rounding or algorithm,
// a bad or repeated name, overlapping or out-of-file payloads, a safety field not floor-rounded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/anatomy/sdf.hpp"

namespace pcnl::anatomy {

inline constexpr std::uint32_t kSdfVersion = 1;
inline constexpr int kMinSdfDim = 2;
inline constexpr int kMaxSdfDim = 1024;

/// The file's bytes. Throws SdfError ("NAME: …") for an Sdf that cannot be written (no field or
/// more than 32, a field's node count ≠ the grid's, a long name).
std::vector<std::uint8_t> serialize_sdf(const Sdf& sdf, const std::string& name = "sdf");
/// Parses a complete file image; throws SdfError naming `name`.
Sdf parse_sdf(const std::uint8_t* bytes, std::size_t size, const std::string& name);

/// Writes atomically (PATH.tmp, then rename); throws SdfError.
void save_sdf(const Sdf& sdf, const std::string& path);
/// Reads and checks the whole file; throws SdfError. The caller assigns the result only on
/// success, so a refused file changes nothing.
Sdf load_sdf(const std::string& path);

}  // namespace pcnl::anatomy
