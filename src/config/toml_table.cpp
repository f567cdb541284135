#include "src/config/toml_table.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace pcnl::config {

namespace {

std::string locate(const std::string& file, int line, int column) {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line);
  if (line > 0 && column > 0) s += ":" + std::to_string(column);
  return s;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

ConfigError::ConfigError(std::string file, std::string key, int line, int column, const std::string& what)
    : std::runtime_error(locate(file, line, column) + ": " + (key.empty() ? "" : key + ": ") + what),
      file_(std::move(file)),
      key_(std::move(key)),
      detail_(what),
      line_(line),
      column_(column) {}

std::string format_number(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string describe(const toml::node& n) {
  if (n.is_string()) return "the string \"" + std::string(n.as_string()->get()) + "\"";
  if (n.is_integer()) return "the integer " + std::to_string(n.as_integer()->get());
  if (n.is_floating_point()) return "the number " + format_number(n.as_floating_point()->get());
  if (n.is_boolean()) return n.as_boolean()->get() ? "true" : "false";
  if (n.is_array()) {
    const auto& a = *n.as_array();
    if (a.empty()) return "an empty array";
    return "an array of " + std::to_string(a.size()) + (a.size() == 1 ? " element" : " elements");
  }
  if (n.is_table()) return "a table";
  return "a date or time";
}

std::string range_text(const Range& r) {
  std::string s = "[" + format_number(r.lo) + ", " + format_number(r.hi) + "]";
  if (r.unit && *r.unit) s += std::string(" ") + r.unit;
  return s;
}

// ------------------------------------------------------------------------------ documents

TomlDocument TomlDocument::parse_file(const std::string& path) {
  const std::string why = unreadable_file(path);
  if (!why.empty()) throw ConfigError(printable_path(path), "", 0, 0, why);
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path, "", 0, 0, std::string("cannot read the file: ") + std::strerror(errno));
  return parse_string(text.str(), path);
}

std::string unreadable_file(const std::string& path) {
  if (path.empty()) return "cannot open the file: the name is empty";
  if (path.find('\0') != std::string::npos) return "cannot open the file: the name holds a NUL character";
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (st.type() == std::filesystem::file_type::directory) return "cannot open the file: it is a directory";
  if (st.type() != std::filesystem::file_type::not_found && st.type() != std::filesystem::file_type::regular &&
      st.type() != std::filesystem::file_type::none && !ec) {
    return "cannot open the file: it is not a regular file";
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::string("cannot open the file: ") + std::strerror(errno);
  return "";
}

std::string printable_path(const std::string& path) {
  std::string out;
  for (const char ch : path) out += ch == '\0' ? std::string("\\0") : std::string(1, ch);
  return out;
}

TomlDocument TomlDocument::parse_string(std::string_view text, const std::string& name) {
  try {
    return TomlDocument(name, std::make_shared<toml::table>(toml::parse(text, name)));
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw ConfigError(name, "", static_cast<int>(b.line), static_cast<int>(b.column),
                      "TOML syntax error: " + std::string(e.description()));
  }
}

// ------------------------------------------------------------------------------ tables

TomlTable::TomlTable(const toml::table& table, std::string file, std::string path)
    : table_(&table), file_(std::move(file)), path_(std::move(path)) {}

std::string TomlTable::dotted(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool TomlTable::has(std::string_view key) const { return table_->contains(key); }

std::vector<std::string> TomlTable::keys() const {
  std::vector<std::pair<toml::source_position, std::string>> ks;
  for (auto&& [k, v] : *table_) ks.emplace_back(k.source().begin, std::string(k.str()));
  std::stable_sort(ks.begin(), ks.end(), [](const auto& a, const auto& b) {
    return a.first.line != b.first.line ? a.first.line < b.first.line : a.first.column < b.first.column;
  });
  std::vector<std::string> out;
  for (auto& k : ks) out.push_back(std::move(k.second));
  return out;
}

void TomlTable::fail(std::string_view key, const std::string& message) const {
  const toml::node* n = key.empty() ? nullptr : table_->get(key);
  const auto& src = n ? n->source() : table_->source();
  throw ConfigError(file_, key.empty() ? path_ : dotted(key), static_cast<int>(src.begin.line),
                    static_cast<int>(src.begin.column), message);
}

const toml::node& TomlTable::get(std::string_view key, const char* expected) {
  read_.emplace(key);
  const toml::node* n = table_->get(key);
  if (!n) {
    // A key that is missing while a near-miss stands unread in its place is a typo: say so.
    for (auto&& [k, v] : *table_) {
      const std::string_view name = k.str();
      if (!read_.count(name) && edit_distance(name, key) < 3) {
        throw ConfigError(file_, dotted(name), static_cast<int>(k.source().begin.line), static_cast<int>(k.source().begin.column),
                          "unknown key (did you mean '" + std::string(key) + "'?)");
      }
    }
    const auto& src = table_->source();
    throw ConfigError(file_, dotted(key), static_cast<int>(src.begin.line), static_cast<int>(src.begin.column),
                      std::string("missing key; expected ") + expected);
  }
  return *n;
}

double TomlTable::number(std::string_view key) {
  const toml::node& n = get(key, "a number");
  if (n.is_integer()) return static_cast<double>(n.as_integer()->get());
  if (n.is_floating_point()) {
    const double v = n.as_floating_point()->get();
    if (!std::isfinite(v)) fail(key, "expected a finite number, found " + describe(n));
    return v;
  }
  fail(key, "expected a number, found " + describe(n));
}

double TomlTable::number_or(std::string_view key, double fallback) {
  return has(key) ? number(key) : (read_.emplace(key), fallback);
}

std::int64_t TomlTable::integer(std::string_view key, std::int64_t lo, std::int64_t hi) {
  const toml::node& n = get(key, "an integer");
  if (!n.is_integer()) fail(key, "expected an integer, found " + describe(n));
  const std::int64_t v = n.as_integer()->get();
  if (v < lo || v > hi) {
    fail(key, "expected an integer from " + std::to_string(lo) + " to " + std::to_string(hi) + ", found " + std::to_string(v));
  }
  return v;
}

std::int64_t TomlTable::integer_or(std::string_view key, std::int64_t fallback, std::int64_t lo, std::int64_t hi) {
  return has(key) ? integer(key, lo, hi) : (read_.emplace(key), fallback);
}

bool TomlTable::boolean_or(std::string_view key, bool fallback) {
  if (!has(key)) return read_.emplace(key), fallback;
  const toml::node& n = get(key, "true or false");
  if (!n.is_boolean()) fail(key, "expected true or false, found " + describe(n));
  return n.as_boolean()->get();
}

std::string TomlTable::string(std::string_view key) {
  const toml::node& n = get(key, "a string");
  if (!n.is_string()) fail(key, "expected a string, found " + describe(n));
  return std::string(n.as_string()->get());
}

std::string TomlTable::string_or(std::string_view key, std::string fallback) {
  return has(key) ? string(key) : (read_.emplace(key), std::move(fallback));
}

void TomlTable::read_numbers(std::string_view key, double* out, std::size_t count) {
  const std::string expected = "an array of " + std::to_string(count) + " numbers";
  const toml::node& n = get(key, expected.c_str());
  if (!n.is_array()) fail(key, "expected " + expected + ", found " + describe(n));
  const toml::array& a = *n.as_array();
  if (a.size() != count) {
    fail(key, "expected " + expected + ", found an array of " + std::to_string(a.size()));
  }
  read_elements(key, a, "", out, count);
}

void TomlTable::read_elements(std::string_view key, const toml::array& a, const std::string& prefix, double* out,
                              std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    const toml::node& e = *a.get(i);
    const std::string where = prefix + "element " + std::to_string(i + 1) + " of " + std::to_string(count);
    if (e.is_integer()) {
      out[i] = static_cast<double>(e.as_integer()->get());
    } else if (e.is_floating_point() && std::isfinite(e.as_floating_point()->get())) {
      out[i] = e.as_floating_point()->get();
    } else {
      throw ConfigError(file_, dotted(key), static_cast<int>(e.source().begin.line), static_cast<int>(e.source().begin.column),
                        where + ": expected a finite number, found " + describe(e));
    }
  }
}

std::size_t TomlTable::count_rows(std::string_view key, std::size_t n, std::size_t lo, std::size_t hi) {
  const std::string expected =
      "an array of " + std::to_string(lo) + " to " + std::to_string(hi) + " rows of " + std::to_string(n) + " numbers";
  const toml::node& node = get(key, expected.c_str());
  if (!node.is_array()) fail(key, "expected " + expected + ", found " + describe(node));
  const toml::array& a = *node.as_array();
  if (a.size() < lo || a.size() > hi) {
    fail(key, "expected " + expected + ", found " + std::to_string(a.size()) + " rows");
  }
  return a.size();
}

void TomlTable::read_row(std::string_view key, std::size_t row, double* out, std::size_t n) {
  const toml::array& a = *table_->get(key)->as_array();
  const toml::node& r = *a.get(row);
  const std::string where = "row " + std::to_string(row + 1) + ": ";
  if (!r.is_array() || r.as_array()->size() != n) {
    throw ConfigError(file_, dotted(key), static_cast<int>(r.source().begin.line), static_cast<int>(r.source().begin.column),
                      where + "expected an array of " + std::to_string(n) + " numbers, found " + describe(r));
  }
  read_elements(key, *r.as_array(), where, out, n);
}

TomlTable TomlTable::table(std::string_view key) {
  const toml::node& n = get(key, "a table");
  if (!n.is_table()) fail(key, "expected a table, found " + describe(n));
  return TomlTable(*n.as_table(), file_, dotted(key));
}

std::vector<TomlTable> TomlTable::tables_or_empty(std::string_view key) {
  std::vector<TomlTable> out;
  if (!has(key)) return read_.emplace(key), out;
  const toml::node& n = get(key, "an array of tables");
  if (!n.is_array_of_tables()) fail(key, "expected an array of tables ([[" + dotted(key) + "]]), found " + describe(n));
  const toml::array& a = *n.as_array();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const toml::node* e = a.get(i);
    const toml::table* t = e ? e->as_table() : nullptr;
    if (!t) fail(key, "element " + std::to_string(i + 1) + ": expected a table");
    out.emplace_back(*t, file_, dotted(key) + "[" + std::to_string(i + 1) + "]");
  }
  return out;
}

void TomlTable::finish() const {
  for (const std::string& k : keys()) {
    if (read_.count(k)) continue;
    std::string msg = "unknown key";
    std::string accepted, nearest;
    std::size_t best = 3;  // suggest only close matches
    for (const std::string& r : read_) {
      accepted += (accepted.empty() ? "" : ", ") + r;
      const std::size_t d = edit_distance(k, r);
      if (d < best) best = d, nearest = r;
    }
    if (!nearest.empty()) msg += " (did you mean '" + nearest + "'?)";
    msg += accepted.empty() ? "; this table takes no keys" : "; expected one of: " + accepted;
    for (auto&& [key, v] : *table_) {  // point at the key itself, not its value
      if (key.str() != k) continue;
      throw ConfigError(file_, dotted(k), static_cast<int>(key.source().begin.line), static_cast<int>(key.source().begin.column),
                        msg);
    }
    fail(k, msg);
  }
}

// ------------------------------------------------------------------------------ ranges

namespace {

/// The value a range message quotes: the number itself, else what the node holds.
std::string found_text(const toml::node& n) {
  if (n.is_integer()) return std::to_string(n.as_integer()->get());
  if (n.is_floating_point()) return format_number(n.as_floating_point()->get());
  return describe(n);
}

bool number_of(const toml::node& n, double& v) {
  if (n.is_integer()) return v = static_cast<double>(n.as_integer()->get()), true;
  if (n.is_floating_point()) return v = n.as_floating_point()->get(), true;
  return false;
}

bool inside(double v, const Range& r) { return v >= r.lo && v <= r.hi; }  // false for NaN

}  // namespace

void TomlTable::out_of_range(const std::string& dotted_key, const toml::node& n, const Range& r, bool whole) const {
  throw ConfigError(
      file_, dotted_key, static_cast<int>(n.source().begin.line), static_cast<int>(n.source().begin.column),
      std::string(whole ? "expected a whole number in " : "expected a value in ") + range_text(r) + ", found " + found_text(n));
}

double TomlTable::number_in(std::string_view key, const Range& r) {
  const std::string expected = "a value in " + range_text(r);
  const toml::node& n = get(key, expected.c_str());
  double v = 0;
  if (!number_of(n, v) || !inside(v, r)) out_of_range(dotted(key), n, r, false);
  return v;
}

double TomlTable::number_in_or(std::string_view key, double fallback, const Range& r) {
  return has(key) ? number_in(key, r) : (read_.emplace(key), fallback);
}

std::int64_t TomlTable::integer_in(std::string_view key, const Range& r) {
  const std::string expected = "a whole number in " + range_text(r);
  const toml::node& n = get(key, expected.c_str());
  if (!n.is_integer() || !inside(static_cast<double>(n.as_integer()->get()), r)) out_of_range(dotted(key), n, r, true);
  return n.as_integer()->get();
}

std::int64_t TomlTable::integer_in_or(std::string_view key, std::int64_t fallback, const Range& r) {
  return has(key) ? integer_in(key, r) : (read_.emplace(key), fallback);
}

void TomlTable::read_numbers_in(std::string_view key, double* out, const Range* r, std::size_t count, std::size_t stride) {
  const std::string expected = "an array of " + std::to_string(count) + " numbers";
  const toml::node& n = get(key, expected.c_str());
  if (!n.is_array()) fail(key, "expected " + expected + ", found " + describe(n));
  const toml::array& a = *n.as_array();
  if (a.size() != count) fail(key, "expected " + expected + ", found an array of " + std::to_string(a.size()));
  for (std::size_t i = 0; i < count; ++i) {
    const toml::node& e = *a.get(i);
    const Range& ri = r[i * stride];
    if (!number_of(e, out[i]) || !inside(out[i], ri)) out_of_range(dotted(key) + "[" + std::to_string(i + 1) + "]", e, ri, false);
  }
}

void TomlTable::read_row_in(std::string_view key, std::size_t row, double* out, std::size_t n, const Range& r) {
  const toml::node* outer = table_->get(key);
  const toml::node* rn = outer && outer->is_array() ? outer->as_array()->get(row) : nullptr;
  const toml::array* a = rn ? rn->as_array() : nullptr;
  if (!a || a->size() != n) return read_row(key, row, out, n);  // throws its shape message
  for (std::size_t i = 0; i < n; ++i) {
    const toml::node* e = a->get(i);
    if (e && number_of(*e, out[i]) && inside(out[i], r)) continue;
    if (!e) return read_row(key, row, out, n);
    out_of_range(dotted(key) + "[" + std::to_string(row + 1) + "][" + std::to_string(i + 1) + "]", *e, r, false);
  }
}

void TomlTable::require_in(std::string_view key, double value, const Range& r) const {
  if (!inside(value, r)) fail(key, "expected a value in " + range_text(r) + ", found " + format_number(value));
}

}  // namespace pcnl::config
