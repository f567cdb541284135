// The text of the setup files (specs/registration.md §5.4), shared by the calibration and the
// registration writers: one record's fields go, in the file's order, either to the canonical
// text the hash runs over (`key=value;`, numbers %.17g, maps in name order) or to the TOML the
// file holds (the hash line after `created`). Each writer keeps only its own field list.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "src/reg/rigid.hpp"

namespace pcnl::reg {

/// A TOML basic string (double quotes; quotes, backslashes and control characters escaped; UTF-8
/// kept).
std::string toml_string(const std::string& v);

/// The canonical text of a record. `quote_strings`: strings as TOML basic strings (the
/// registration's canonical form) or raw (the calibration's); fixed per format, since it is
/// what existing files' hashes were computed over.
struct CanonicalText {
  explicit CanonicalText(bool quote_strings) : quote(quote_strings) {}
  std::string s;
  bool quote;
  void section(const char* name);
  void str(const char* key, const std::string& v);
  void integer(const char* key, int v);
  void boolean(const char* key, bool v);
  void num(const char* key, double v);
  void vec(const char* key, const double* v, int n);
  void map(const char* key, const std::map<std::string, double>& m);
  void transform(const Rigid& t);
  void after_created() {}
};

/// The TOML text of a record, starting with `header` (a comment line); `hash` goes after `created`.
struct TomlText {
  TomlText(std::string header, std::uint64_t record_hash) : s(std::move(header)), hash(record_hash) {}
  std::string s;
  std::uint64_t hash;
  void section(const char* name);
  void str(const char* key, const std::string& v);
  void integer(const char* key, int v);
  void boolean(const char* key, bool v);
  void num(const char* key, double v);
  void vec(const char* key, const double* v, int n);
  void map(const char* key, const std::map<std::string, double>& m);
  void transform(const Rigid& t);
  void after_created();
};

/// Writes `text` to `path` (replacing it); throws std::runtime_error naming the path and `what`
/// ("the calibration") when the file cannot be opened or written.
void write_record_file(const std::string& path, const std::string& text, const char* what);

}  // namespace pcnl::reg
