// The property every TOML reader is fuzzed for (one target per file kind, test/fuzz/*_config.cpp,
// scenario.cpp, path_file.cpp, pareto_file.cpp): any byte string, given as the file's text,
// either loads or is refused with config::ConfigError whose message starts with the file's name
// (the house rule: an error names the file, key, line and column). Any other exception, a crash,
// a hang or an out-of-bounds read is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "src/config/config_error.hpp"

namespace pcnl::fuzz {

inline constexpr const char* kFuzzFile = "fuzz.toml";

/// Runs `read(text, kFuzzFile)` on the input; aborts unless it returns or throws a ConfigError
/// that names the file.
template <class Read>
int fuzz_config(const std::uint8_t* data, std::size_t size, Read read) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    read(text, std::string(kFuzzFile));
  } catch (const pcnl::config::ConfigError& e) {
    if (std::string(e.what()).rfind(kFuzzFile, 0) != 0) std::abort();  // the message names the file
  }
  return 0;
}

}  // namespace pcnl::fuzz
