// Small helpers shared by the command-line tools: strict argument parsing (every bad value is
// named with what was expected), number lists, lengths, angles, velocities and forces typed with
// an optional unit suffix (people type and read mm, degrees, mm/s and N; the code works in SI),
// a minimal JSON object writer (SI values, the unit in the key's name), and the one search order
// by which every tool finds its config files.
#pragma once

#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcnl::cli {

/// A usage error: the tool prints it with a hint to --help and exits with status 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// `--name value` and `--flag` options after a subcommand. Options listed in `flags` take no
/// value; all others take exactly one. Unknown options are usage errors.
class Args;

/// What a typed number measures. Inside, lengths are metres, angles radians, velocities m/s and
/// forces newtons.
enum class Dim { length, angle, velocity, force };
/// The units a number may be typed in: the suffixes mm, m (lengths), deg, rad (angles), mm/s,
/// m/s (velocities) and N (forces).
enum class Unit { mm, m, deg, rad, mm_s, m_s, newton };
/// An accepted range in SI (m, rad, m/s or N), both ends included.
struct Range {
  double lo, hi;
};
/// The flags that say what a bare number means, for a tool's flag list: --mm (the default) or
/// --m for lengths (and velocities: mm/s or m/s), --deg (the default) or --rad for angles.
inline const std::vector<std::string> kUnitFlags = {"mm", "m", "deg", "rad"};
/// The length flags alone, for a tool that takes no angles.
inline const std::vector<std::string> kLengthUnitFlags = {"mm", "m"};

/// Parses one number with an optional unit suffix of its dimension ("90", "90deg", "1.5rad",
/// "12mm", "0.012m", "20mm/s", "1.5N"; a bare number is in `bare`) into SI, checked against
/// `range` (a refusal shows the range in the human unit, whatever was typed). Throws
/// UsageError naming `where`, the text, what was expected and what was found, e.g.
/// "--joints: '90x': expected a number with an optional unit deg|rad".
double parse_quantity(const std::string& text, Dim dim, Unit bare, Range range, const std::string& where);
/// Exactly n comma-separated such numbers; `what` names them (e.g. "q1,...,q6").
std::vector<double> parse_quantities(const std::string& text, std::size_t n, Dim dim, Unit bare, Range range,
                                     const std::string& where, const char* what);
/// The unit of a bare number of `dim`: mm, deg and mm/s unless --m or --rad (both of a pair is an
/// error); a force is always N.
Unit bare_unit(const Args& args, Dim dim);
/// The unit people read: "mm", "deg", "mm/s" or "N".
const char* human_unit(Dim dim);
/// An SI value in the human unit (mm, deg, mm/s or N), shortest form with 6 significant digits.
std::string human(double si, Dim dim);

class Args {
 public:
  Args(int argc, char** argv, int first, const std::vector<std::string>& valued, const std::vector<std::string>& flags);

  bool flag(const std::string& name) const { return flags_.count(name) != 0; }
  std::optional<std::string> value(const std::string& name) const;
  std::string value_or(const std::string& name, const std::string& fallback) const;
  double number_or(const std::string& name, double fallback) const;
  /// Exactly n comma-separated finite numbers, e.g. "0.1,0,-0.2".
  std::vector<double> numbers(const std::string& name, std::size_t n, const char* what) const;
  /// `--name` as one length or angle in SI (see parse_quantity), or `fallback_si` if absent.
  /// A bare number is in mm/deg unless the tool takes kUnitFlags and --m/--rad is given.
  double quantity_or(const std::string& name, Dim dim, double fallback_si, Range range) const;
  /// The same for an option that also answers to an older name (e.g. --spacing and --spacing-mm);
  /// both given is a usage error.
  double quantity_or(const std::string& name, const std::string& older, Dim dim, double fallback_si, Range range) const;
  /// `--name` as exactly n lengths or angles in SI; missing is a usage error.
  std::vector<double> quantities(const std::string& name, std::size_t n, Dim dim, Range range, const char* what) const;

 private:
  std::map<std::string, std::string> values_;
  std::map<std::string, bool> flags_;
};

/// Parses exactly n comma-separated finite numbers from `text`; throws UsageError naming
/// `where` and `what` (e.g. "--tip", "x,y,z [m]").
std::vector<double> parse_numbers(const std::string& text, std::size_t n, const std::string& where, const char* what);
/// Splits one CSV line on commas (no quoting: the tools' CSV is numeric).
std::vector<std::string> split_csv(const std::string& line);

/// Shortest text that reads back as the same double.
std::string num(double v);

/// Writes one JSON object, keys in insertion order.
class JsonObject {
 public:
  JsonObject& field(const std::string& key, const std::string& text);  ///< a JSON string
  /// Also a JSON string (without this overload a string literal would pick the bool one).
  JsonObject& field(const std::string& key, const char* text) { return field(key, std::string(text)); }
  JsonObject& field(const std::string& key, double v);
  JsonObject& field(const std::string& key, int v);
  JsonObject& field(const std::string& key, bool v);
  JsonObject& array(const std::string& key, const double* v, std::size_t n);
  template <typename Vec>
  JsonObject& vec(const std::string& key, const Vec& v) {
    std::vector<double> tmp(v.data(), v.data() + v.size());
    return array(key, tmp.data(), tmp.size());
  }
  std::string str() const { return "{" + body_ + "}"; }

 private:
  void key(const std::string& k);
  std::string body_;
};

std::string json_escape(const std::string& s);

/// A tool's main: the usage on stderr and status 2 without arguments (unless
/// `arguments_required` is false: a tool that has something to do without any), on stdout and
/// status 0 for -h, --help or help anywhere; otherwise `body`, whose UsageError prints as
/// "name: message (see name --help)" and any other exception (config, file) as "name: message",
/// both with status 2.
int run_main(const char* name, const char* usage, int argc, char** argv, const std::function<int()>& body,
             bool arguments_required = true);

/// Where a config file not given on the command line is looked for, in this order: the
/// directory $PCNL_CONFIG_DIR (when set and not empty), /etc/pcnl (the installed configs), then
/// the repository's config/ relative to the working directory.
inline constexpr const char* kSystemConfigDir = "/etc/pcnl";
/// The paragraph of every config-reading tool's --help that states the search order.
extern const char* const kConfigSearchHelp;
/// `usage` followed by kConfigSearchHelp, for the --help of a tool that reads config files.
std::string with_config_help(const char* usage);
/// The config file `name` ("meca500.toml", "scenarios/phantom.toml"): `given` (the value of
/// `--<option>`, used as it is, relative to the working directory) if there is one, else the
/// first of $PCNL_CONFIG_DIR/<name>, /etc/pcnl/<name> and config/<name> that exists. Says which
/// file it took, and why there, in one line on stderr ("pcnl-ik: config /etc/pcnl/meca500.toml
/// (from /etc/pcnl)"), never on stdout (JSON stays clean). Throws std::runtime_error naming every
/// place it looked in when none holds the file (or the given file does not exist).
std::string find_config(const char* tool, const std::optional<std::string>& given, const std::string& option,
                        const std::string& name);
/// The same for `--<option>` of `args`.
std::string config_file(const char* tool, const Args& args, const std::string& option, const std::string& name);

/// A helper script shipped with the tools, `repo_relative` e.g. "tools/pcnl-field/plot_slice.py":
/// found beside the repository's build tree (build/<conf>/bin/../../../tools/<tool>/<name>), or
/// installed (<bindir>/../share/pcnl/<tool>/<name>), else `repo_relative` from the working
/// directory.
std::string script_path(const std::string& repo_relative);
/// Debian's matplotlib belongs to /usr/bin/python3, whatever else is first on PATH.
std::string python3();

}  // namespace pcnl::cli
