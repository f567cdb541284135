// Small pieces pcnl-register's subcommands share: a JSON object whose values may be nested
// (arrays of arrays, objects, null — cli::JsonObject writes flat objects only), whole-number
// options checked with the option named, millimetre formatting and the UTC time of a file.
#pragma once

#include <string>
#include <vector>

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

/// One JSON object, keys in insertion order; each value already JSON text.
class Json {
 public:
  Json& raw(const std::string& key, const std::string& json);
  Json& str(const std::string& key, const std::string& text) { return raw(key, quote(text)); }
  Json& num(const std::string& key, double v) { return raw(key, cli::num(v)); }  ///< null when not finite
  Json& integer(const std::string& key, long v) { return raw(key, std::to_string(v)); }
  Json& boolean(const std::string& key, bool v) { return raw(key, v ? "true" : "false"); }
  Json& null(const std::string& key) { return raw(key, "null"); }
  std::string text() const { return "{" + body_ + "}"; }

  static std::string quote(const std::string& s) { return "\"" + cli::json_escape(s) + "\""; }
  /// [a, b, …] of numbers (null for a non-finite one).
  static std::string array(const std::vector<double>& v);
  /// [x, y, z] in mm of an SI vector.
  template <class V>
  static std::string mm3(const V& si) {
    return array({si[0] * 1e3, si[1] * 1e3, si[2] * 1e3});
  }
  /// [e1, e2, …] of JSON texts.
  static std::string list(const std::vector<std::string>& items);

 private:
  std::string body_;
};

/// --NAME as a whole number in [lo, hi], `fallback` when absent; a usage error names the option.
long whole_option(const cli::Args& a, const char* name, long fallback, long lo, long hi);

/// "%.*f" of an SI length in mm.
std::string mm(double m, int decimals = 3);
/// "(x, y, z)" in mm of an SI vector.
std::string mm3(double x, double y, double z, int decimals = 3);

/// The time now, UTC ISO 8601 to the second ("2026-05-04T09:12:44Z"); `unix_s` for another time.
std::string utc_now();
std::string utc_time(double unix_s);

/// The plot directory of --plot (made if missing), or "" when not asked for.
std::string plot_dir(const cli::Args& a);

}  // namespace pcnl::register_tool
