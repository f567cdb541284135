// FNV-1a 64: the project's one content hash. The scenario hash (src/plan/scenario.cpp), the
// calibration and registration file hashes (src/reg/calibration_file.cpp) run it over their
// canonical text; the event log's config and plan hashes (src/telemetry/event.cpp) over a file's
// bytes. Chained calls continue one hash: `h = fnv1a64(more, h)`.
#pragma once

#include <cstdint>
#include <string_view>

namespace pcnl::config {

inline constexpr std::uint64_t kFnv1aOffset = 0xcbf29ce484222325ull;
inline constexpr std::uint64_t kFnv1aPrime = 0x100000001b3ull;

constexpr std::uint64_t fnv1a64(std::string_view bytes, std::uint64_t h = kFnv1aOffset) noexcept {
  for (const char ch : bytes) h = (h ^ static_cast<unsigned char>(ch)) * kFnv1aPrime;
  return h;
}

}  // namespace pcnl::config
