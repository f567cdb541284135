// SHA-256 (FIPS 180-4) of a file, for the preflight's config rows: the digest `sha256sum`
// prints, so that an engineer compares the files on the box with the ones released. Small and
// self-contained (no OpenSSL on the box's image); not used in the tick.
#pragma once

#include <string>

namespace pcnl::pcnld {

/// The digest of `text` as 64 lower-case hex digits.
std::string sha256_hex(const std::string& text);
/// The digest of the file's bytes; false with `why` set ("cannot open the file: …") otherwise.
bool sha256_file(const std::string& file, std::string& hex, std::string& why);

}  // namespace pcnl::pcnld
