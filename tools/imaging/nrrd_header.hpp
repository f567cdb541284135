// The NRRD header as text (internal to the NRRD reader): the magic line, `field: value` lines,
// `key:=value` pairs and `#` comments up to the first empty line (or the end of a detached
// header), CR LF tolerated, at most kMaxNrrdHeader bytes. Field names are matched without case
// and with Teem's spellings folded (`datafile` → `data file`, `centerings` → `centers`, …).
// Only the syntax is checked here; nrrd.cpp gives each field its meaning.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace pcnl::imaging::detail {

inline constexpr std::size_t kMaxNrrdHeader = std::size_t{1} << 20;  ///< 1 MiB (§1.1)

struct NrrdField {
  std::string value;  ///< trimmed
  int line = 0;       ///< 1-based line in the header
};

struct NrrdHeader {
  int version = 0;                              ///< the digit of NRRD000X
  std::map<std::string, NrrdField> fields;      ///< by canonical lower-case name
  std::map<std::string, std::string> keys;      ///< key:=value, unescaped
  std::size_t data_offset = 0;                  ///< first byte after the empty line (or file size)
};

/// Parses the header at the start of `bytes`; throws NrrdError naming `file`.
NrrdHeader parse_nrrd_header(const std::vector<std::uint8_t>& bytes, const std::string& file);

/// Whitespace-separated tokens; a parenthesised vector "(a, b, c)" is one token, spaces removed.
std::vector<std::string> nrrd_tokens(const std::string& value);

}  // namespace pcnl::imaging::detail
