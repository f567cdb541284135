// Helpers of the NRRD tests: a fresh temp folder per test, files written from header lines and
// bytes, and a small valid header whose lines the refusal tests replace one at a time.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "test/support/process.hpp"
#include "tools/imaging/nrrd.hpp"

namespace pcnl::imaging::testing {

/// A folder for this test alone (removed first if a previous run left it).
inline std::string fresh_dir(const std::string& tag) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string dir = ::testing::TempDir() + "/nrrd-" + std::to_string(getpid()) + "-" + tag + "-" +
                          (info != nullptr ? info->name() : "x");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::vector<std::uint8_t> file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void put_file(const std::string& path, const std::string& head, const std::vector<std::uint8_t>& body = {}) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(head.data(), static_cast<std::streamsize>(head.size()));
  out.write(reinterpret_cast<const char*>(body.data()), static_cast<std::streamsize>(body.size()));
}

/// A valid 3 × 4 × 2 uint8 raw LPS file, as lines without the empty line that ends the header.
inline std::vector<std::string> small_header() {
  return {"NRRD0004",
          "type: uint8",
          "dimension: 3",
          "space: left-posterior-superior",
          "sizes: 3 4 2",
          "space directions: (0.5,0,0) (0,0.75,0) (0,0,2)",
          "kinds: domain domain domain",
          "encoding: raw",
          "space origin: (1,2,3)"};
}

/// Its 24 samples: 0 … 23, i fastest.
inline std::vector<std::uint8_t> small_data() {
  std::vector<std::uint8_t> d(24);
  for (std::size_t e = 0; e < d.size(); ++e) d[e] = static_cast<std::uint8_t>(e);
  return d;
}

inline std::string joined(const std::vector<std::string>& lines, const char* eol = "\n") {
  std::string s;
  for (const auto& l : lines) s += l + eol;
  return s + eol;
}

/// `lines` with the line starting with `prefix` replaced by `with` (dropped when `with` is empty;
/// appended when no line starts with `prefix`).
inline std::vector<std::string> replaced(std::vector<std::string> lines, const std::string& prefix, const std::string& with) {
  for (auto it = lines.begin(); it != lines.end(); ++it) {
    if (it->rfind(prefix, 0) == 0) {
      if (with.empty()) lines.erase(it);
      else *it = with;
      return lines;
    }
  }
  if (!with.empty()) lines.push_back(with);
  return lines;
}

/// The message of the NrrdError reading `path` throws ("" if it reads).
inline std::string refusal(const std::string& path) {
  try {
    (void)read_nrrd(path);
  } catch (const NrrdError& e) {
    return e.what();
  }
  return "";
}

/// teem-unu (Debian teem-apps), the independent NRRD writer, is installed.
inline bool have_unu() { return pcnl::testing::run_shell("command -v teem-unu").status == 0; }

/// Success when reading `path` is refused with a message starting "PATH: FIELD: ".
inline ::testing::AssertionResult refused_naming(const std::string& path, const std::string& field) {
  const std::string msg = refusal(path);
  if (msg.rfind(path + ": " + field + ": ", 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "expected \"" << path << ": " << field << ": …\", found \"" << msg << "\"";
}

/// `lines` with one line replaced as replaced() does, or `line` appended when `prefix` is empty.
inline std::vector<std::string> mutated(const std::vector<std::string>& lines, const std::string& prefix,
                                        const std::string& line) {
  if (!prefix.empty()) return replaced(lines, prefix, line);
  std::vector<std::string> out = lines;
  if (!line.empty()) out.push_back(line);
  return out;
}

}  // namespace pcnl::imaging::testing
