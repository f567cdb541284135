// zlib inflate and deflate for the image readers and writers (specs/imaging-anatomy.md §1.1).
// Inflation auto-detects gzip or zlib framing (inflateInit2, window bits 15 + 32), lets zlib check
// the trailer (gzip CRC-32 and length, zlib Adler-32), and refuses a stream that is damaged, ends
// early, is followed by any byte (a second member included) or inflates to a size other than the
// one expected; inflation stops one byte past the expected size, so a bomb costs nothing.
// Deflation writes a gzip member with a fixed level, no file name and mtime 0: the same input
// gives the same bytes (for a given zlib), which the phantom's byte-identical outputs rely on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace pcnl::imaging {

/// A refused stream; what() is the detail only ("expected …, found …"): the caller adds FILE: FIELD.
class GzipError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kGzipLevel = 6;  ///< the one level every writer uses (zlib's default)

/// Inflates one complete gzip (or zlib) stream of exactly `expected` bytes. Throws GzipError for
/// a damaged or truncated stream, a trailer that does not check, trailing bytes, or another size.
std::vector<std::uint8_t> gunzip(const std::uint8_t* data, std::size_t size, std::size_t expected);

/// One gzip member of `data` at kGzipLevel (mtime 0, no name). Throws GzipError if zlib fails.
std::vector<std::uint8_t> gzip(const std::uint8_t* data, std::size_t size);

}  // namespace pcnl::imaging
