// The field file: what the builder writes and the controller loads before the loop.
//
// Layout (little-endian):
//   header  "PCNLFLD1" magic, u32 version, u32 header size, grid (origin f64×3, spacing f64,
//           dims i32×3), build parameters (f64 ×11, u32 stiffness kind, u32 reserved), u64 hash
//           of the resampled demonstrations, u32 kernel points, u64 payload bytes, u32 CRC-32
//           of everything before it
//   payload f32 × 4 per node: −∇Φ x, y, z [N] and Ψ [N·s/m], x fastest
//   trailer u32 CRC-32 of the payload
// A file that is truncated, too long, of another version, with a bad CRC, impossible grid or
// non-finite value is refused with a message that names the file and the fault; the caller's
// field is untouched (load returns a fresh FieldGrid or throws).
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/field/field.hpp"

namespace pcnl::field {

inline constexpr std::uint32_t kFieldVersion = 1;
inline constexpr int kMaxDim = 1024;  ///< nodes per axis

/// Thrown for every refused file; what() = "FILE: message".
class FieldFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::vector<std::uint8_t> serialize(const FieldGrid& f);
/// Parses a complete file image; throws FieldFileError naming `name`.
FieldGrid parse_field(const std::uint8_t* bytes, std::size_t size, const std::string& name);

/// Writes atomically (temp file, then rename); throws FieldFileError.
void save_field(const FieldGrid& f, const std::string& path);
FieldGrid load_field(const std::string& path);

std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0);

}  // namespace pcnl::field
