// Strict, typed reading of TOML config files (toml++). Every error names the file, the dotted
// key, its line and column, what was expected and what was found; keys a reader did not ask for
// are errors (`finish()`), so a typo never falls back silently to a default.
//
// Config is read once, before the control loop starts; errors are thrown as ConfigError and the
// caller's previous configuration is left untouched (loaders build a fresh struct and return it).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "src/config/config_error.hpp"

namespace pcnl::config {

/// A physical range [lo, hi] in `unit` ("mm", "deg/s", "" for a ratio): the bounds a key's value
/// must lie in so that it means what its comment says (docs/config-ranges.md lists every key's).
/// No bound is so wide that a value inside it switches a safety function off.
struct Range {
  double lo, hi;
  const char* unit;
};

/// "[lo, hi] unit", as the messages quote a range.
std::string range_text(const Range& r);

/// A parsed file: keeps the document alive for the TomlTable views into it.
class TomlDocument {
 public:
  /// Reads and parses `path`; throws ConfigError on I/O or syntax errors (with line:column).
  static TomlDocument parse_file(const std::string& path);
  /// Parses `text` as if read from `name` (tests, embedded defaults).
  static TomlDocument parse_string(std::string_view text, const std::string& name);

  const std::string& file() const { return file_; }
  const toml::table& root() const { return *root_; }

 private:
  TomlDocument(std::string file, std::shared_ptr<toml::table> root) : file_(std::move(file)), root_(std::move(root)) {}
  std::string file_;
  std::shared_ptr<toml::table> root_;
};

/// A view of one table with the keys read so far.
class TomlTable {
 public:
  TomlTable(const toml::table& table, std::string file, std::string path);
  static TomlTable root(const TomlDocument& doc) { return {doc.root(), doc.file(), ""}; }

  bool has(std::string_view key) const;
  std::vector<std::string> keys() const;  ///< in file order

  double number(std::string_view key);  ///< integer or float
  double number_or(std::string_view key, double fallback);
  std::int64_t integer(std::string_view key, std::int64_t lo, std::int64_t hi);
  std::int64_t integer_or(std::string_view key, std::int64_t fallback, std::int64_t lo, std::int64_t hi);
  bool boolean_or(std::string_view key, bool fallback);
  std::string string(std::string_view key);
  std::string string_or(std::string_view key, std::string fallback);
  template <std::size_t N>
  std::array<double, N> numbers(std::string_view key) {
    std::array<double, N> out{};
    read_numbers(key, out.data(), N);
    return out;
  }
  /// An array of rows of N numbers each, e.g. `points_mm = [[0, 0, 0], [1, 0, 0]]`, with
  /// `lo` to `hi` rows.
  template <std::size_t N>
  std::vector<std::array<double, N>> rows(std::string_view key, std::size_t lo, std::size_t hi) {
    std::vector<std::array<double, N>> out(count_rows(key, N, lo, hi));
    for (std::size_t i = 0; i < out.size(); ++i) read_row(key, i, out[i].data(), N);
    return out;
  }
  /// A number inside `r`, else "expected a value in [lo, hi] unit, found v" at the key (NaN, ±inf
  /// and values of another type are reported the same way).
  double number_in(std::string_view key, const Range& r);
  double number_in_or(std::string_view key, double fallback, const Range& r);
  /// A whole number inside `r`: "expected a whole number in [lo, hi] unit, found v".
  std::int64_t integer_in(std::string_view key, const Range& r);
  std::int64_t integer_in_or(std::string_view key, std::int64_t fallback, const Range& r);
  /// An array of N numbers, element i inside r[i]; an element out of range is reported at the
  /// element's own line and column as `key[i]` (1-based).
  template <std::size_t N>
  std::array<double, N> numbers_in(std::string_view key, const std::array<Range, N>& r) {
    std::array<double, N> out{};
    read_numbers_in(key, out.data(), r.data(), N, 1);
    return out;
  }
  template <std::size_t N>
  std::array<double, N> numbers_in(std::string_view key, const Range& r) {
    std::array<double, N> out{};
    read_numbers_in(key, out.data(), &r, N, 0);
    return out;
  }
  /// Rows of N numbers, every element inside `r`; reported as `key[row][i]`.
  template <std::size_t N>
  std::vector<std::array<double, N>> rows_in(std::string_view key, std::size_t lo, std::size_t hi, const Range& r) {
    std::vector<std::array<double, N>> out(count_rows(key, N, lo, hi));
    for (std::size_t i = 0; i < out.size(); ++i) read_row_in(key, i, out[i].data(), N, r);
    return out;
  }
  /// The range check of a value already read (or derived) from `key`.
  void require_in(std::string_view key, double value, const Range& r) const;

  TomlTable table(std::string_view key);
  /// An array of tables (`[[key]]`); an absent key reads as an empty array.
  std::vector<TomlTable> tables_or_empty(std::string_view key);

  /// Throws "unknown key" for every key nobody read (the first one, in file order), listing the
  /// keys this table accepts and the nearest one.
  void finish() const;

  /// Throws a ConfigError located at `key` (or at the table when it is absent).
  [[noreturn]] void fail(std::string_view key, const std::string& message) const;

  const std::string& file() const { return file_; }
  std::string dotted(std::string_view key) const;

 private:
  const toml::node& get(std::string_view key, const char* expected);
  void read_numbers(std::string_view key, double* out, std::size_t n);
  std::size_t count_rows(std::string_view key, std::size_t n, std::size_t lo, std::size_t hi);
  void read_row(std::string_view key, std::size_t row, double* out, std::size_t n);
  void read_numbers_in(std::string_view key, double* out, const Range* r, std::size_t n, std::size_t stride);
  void read_row_in(std::string_view key, std::size_t row, double* out, std::size_t n, const Range& r);
  [[noreturn]] void out_of_range(const std::string& dotted_key, const toml::node& n, const Range& r, bool whole) const;
  void read_elements(std::string_view key, const toml::array& a, const std::string& prefix, double* out, std::size_t n);

  const toml::table* table_;
  std::string file_;
  std::string path_;
  std::set<std::string, std::less<>> read_;
};

/// "" when `path` names a regular file this process can open, else why not ("cannot open the
/// file: it is a directory", "… the name holds a NUL character", "… No such file or directory").
std::string unreadable_file(const std::string& path);
/// `path` with any NUL written as \0, fit to print.
std::string printable_path(const std::string& path);

/// "a string \"x\"", "an array of 5 elements", …: what a node holds, for error messages.
std::string describe(const toml::node& node);

/// Formats a number the way the messages quote values (shortest round-trip form).
std::string format_number(double v);

}  // namespace pcnl::config
