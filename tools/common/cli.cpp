#include "tools/common/cli.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace pcnl::cli {

Args::Args(int argc, char** argv, int first, const std::vector<std::string>& valued, const std::vector<std::string>& flags) {
  auto is = [](const std::vector<std::string>& set, const std::string& s) {
    return std::find(set.begin(), set.end(), s) != set.end();
  };
  for (int i = first; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0) throw UsageError("unexpected argument '" + a + "'");
    std::string name = a.substr(2), inline_value;
    const auto eq = name.find('=');
    const bool has_inline = eq != std::string::npos;
    if (has_inline) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (is(flags, name)) {
      if (has_inline) throw UsageError("option --" + name + " takes no value");
      flags_[name] = true;
    } else if (is(valued, name)) {
      if (has_inline) {
        values_[name] = inline_value;
      } else {
        if (i + 1 >= argc) throw UsageError("option --" + name + " needs a value");
        values_[name] = argv[++i];
      }
    } else {
      throw UsageError("unknown option --" + name);
    }
  }
}

std::optional<std::string> Args::value(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string Args::value_or(const std::string& name, const std::string& fallback) const { return value(name).value_or(fallback); }

double Args::number_or(const std::string& name, double fallback) const {
  auto v = value(name);
  if (!v) return fallback;
  return parse_numbers(*v, 1, "--" + name, "a number")[0];
}

std::vector<double> Args::numbers(const std::string& name, std::size_t n, const char* what) const {
  auto v = value(name);
  if (!v) throw UsageError("missing --" + name + " " + what);
  return parse_numbers(*v, n, "--" + name, what);
}

double Args::quantity_or(const std::string& name, Dim dim, double fallback_si, Range range) const {
  auto v = value(name);
  if (!v) return fallback_si;
  return parse_quantity(*v, dim, bare_unit(*this, dim), range, "--" + name);
}

double Args::quantity_or(const std::string& name, const std::string& older, Dim dim, double fallback_si, Range range) const {
  if (value(name) && value(older)) throw UsageError("--" + name + " and --" + older + " are the same option; give one");
  return quantity_or(value(older) ? older : name, dim, fallback_si, range);
}

std::vector<double> Args::quantities(const std::string& name, std::size_t n, Dim dim, Range range, const char* what) const {
  auto v = value(name);
  if (!v) throw UsageError("missing --" + name + " " + what + " [" + human_unit(dim) + "]");
  return parse_quantities(*v, n, dim, bare_unit(*this, dim), range, "--" + name, what);
}

namespace {

struct UnitInfo {
  Unit unit;
  Dim dim;
  const char* suffix;
  double to_si;
};

constexpr double kPi = 3.14159265358979323846;
constexpr UnitInfo kUnits[] = {
    {Unit::mm, Dim::length, "mm", 1e-3},  {Unit::m, Dim::length, "m", 1.0},          {Unit::deg, Dim::angle, "deg", kPi / 180.0},
    {Unit::rad, Dim::angle, "rad", 1.0},  {Unit::mm_s, Dim::velocity, "mm/s", 1e-3}, {Unit::m_s, Dim::velocity, "m/s", 1.0},
    {Unit::newton, Dim::force, "N", 1.0},
};

/// The unit people type and read for each dimension (kUnits' first of that dimension).
Unit human_of(Dim dim) {
  switch (dim) {
    case Dim::length: return Unit::mm;
    case Dim::angle: return Unit::deg;
    case Dim::velocity: return Unit::mm_s;
    case Dim::force: return Unit::newton;
  }
  return Unit::mm;
}

const UnitInfo& info(Unit u) {
  for (const UnitInfo& i : kUnits) {
    if (i.unit == u) return i;
  }
  return kUnits[0];
}

std::string suffixes(Dim dim) {
  std::string out;
  for (const UnitInfo& i : kUnits) {
    if (i.dim == dim) out += (out.empty() ? "" : "|") + std::string(i.suffix);
  }
  return out;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") + 1 - a);
}

}  // namespace

const char* human_unit(Dim dim) { return info(human_of(dim)).suffix; }

std::string human(double si, Dim dim) {
  // Rounded to a millionth of the unit (a nanometre, 2e-8 rad): below that a figure is round-off,
  // and "5.3e-15 mm" only hides the value people read.
  const double v = std::round(si / info(human_of(dim)).to_si * 1e6) / 1e6;
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v == 0.0 ? 0.0 : v);  // no "-0"
  return buf;
}

Unit bare_unit(const Args& args, Dim dim) {
  if (dim == Dim::force) return Unit::newton;
  // A velocity's bare unit follows the lengths': mm/s, or m/s under --m.
  const bool angle = dim == Dim::angle;
  const char* human_flag = angle ? "deg" : "mm";
  const char* si_flag = angle ? "rad" : "m";
  if (args.flag(human_flag) && args.flag(si_flag)) {
    throw UsageError(std::string("--") + human_flag + " and --" + si_flag + " contradict each other; give one");
  }
  if (!args.flag(si_flag)) return human_of(dim);
  return angle ? Unit::rad : dim == Dim::length ? Unit::m : Unit::m_s;
}

double parse_quantity(const std::string& text, Dim dim, Unit bare, Range range, const std::string& where) {
  std::string p = trim(text);
  const std::string shown = "'" + p + "'";
  if (!p.empty() && p[0] == '+') p.erase(0, 1);
  double v = 0.0;
  const auto r = std::from_chars(p.data(), p.data() + p.size(), v);
  const std::string suffix = r.ec == std::errc() ? trim(p.substr(static_cast<std::size_t>(r.ptr - p.data()))) : "";
  const UnitInfo* unit = suffix.empty() ? &info(bare) : nullptr;
  for (const UnitInfo& i : kUnits) {
    if (i.dim == dim && suffix == i.suffix) unit = &i;
  }
  if (r.ec != std::errc() || !unit || !std::isfinite(v)) {
    throw UsageError(where + ": " + shown + ": expected a number with an optional unit " + suffixes(dim) + " (a bare number is " +
                     info(bare).suffix + ")");
  }
  const double si = v * unit->to_si;
  if (!(si >= range.lo && si <= range.hi)) {
    throw UsageError(where + ": " + shown + ": expected a value in [" + human(range.lo, dim) + ", " + human(range.hi, dim) +
                     "] " + human_unit(dim) + ", found " + human(si, dim) + " " + human_unit(dim));
  }
  return si;
}

std::vector<double> parse_quantities(const std::string& text, std::size_t n, Dim dim, Unit bare, Range range,
                                     const std::string& where, const char* what) {
  const std::vector<std::string> parts = split_csv(text);
  if (parts.size() != n) {
    throw UsageError(where + ": expected " + std::to_string(n) + " values " + what + " [" + human_unit(dim) +
                     " unless suffixed " + suffixes(dim) + "], found '" + text + "' (" + std::to_string(parts.size()) +
                     " values)");
  }
  std::vector<double> out;
  for (const std::string& part : parts) out.push_back(parse_quantity(part, dim, bare, range, where));
  return out;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::vector<double> parse_numbers(const std::string& text, std::size_t n, const std::string& where, const char* what) {
  const std::vector<std::string> parts = split_csv(text);
  std::vector<double> out;
  auto bad = [&](const std::string& why) {
    return UsageError(where + ": expected " + std::to_string(n) + (n == 1 ? " number " : " numbers ") + what + ", found '" +
                      text + "' (" + why + ")");
  };
  if (parts.size() != n) throw bad(std::to_string(parts.size()) + " values");
  for (const std::string& raw : parts) {
    std::string p = raw;
    p.erase(0, p.find_first_not_of(" \t"));
    p.erase(p.find_last_not_of(" \t") + 1);
    if (!p.empty() && p[0] == '+') p.erase(0, 1);
    double v = 0.0;
    const auto r = std::from_chars(p.data(), p.data() + p.size(), v);
    if (p.empty() || r.ec != std::errc() || r.ptr != p.data() + p.size()) {
      throw bad("'" + raw + "' is not a number");
    }
    if (!std::isfinite(v)) throw bad("'" + raw + "' is not finite");
    out.push_back(v);
  }
  return out;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

void JsonObject::key(const std::string& k) {
  if (!body_.empty()) body_ += ",";
  body_ += "\"" + json_escape(k) + "\":";
}

JsonObject& JsonObject::field(const std::string& k, const std::string& text) {
  key(k);
  body_ += "\"" + json_escape(text) + "\"";
  return *this;
}

JsonObject& JsonObject::field(const std::string& k, double v) {
  key(k);
  body_ += num(v);
  return *this;
}

JsonObject& JsonObject::field(const std::string& k, int v) {
  key(k);
  body_ += std::to_string(v);
  return *this;
}

JsonObject& JsonObject::field(const std::string& k, bool v) {
  key(k);
  body_ += v ? "true" : "false";
  return *this;
}

JsonObject& JsonObject::array(const std::string& k, const double* v, std::size_t n) {
  key(k);
  body_ += "[";
  for (std::size_t i = 0; i < n; ++i) body_ += (i ? "," : "") + num(v[i]);
  body_ += "]";
  return *this;
}

const char* const kConfigSearchHelp =
    R"help(config files: a file given with its option (--config FILE, --robot FILE, ...) is used as it
is; otherwise the tool looks for the file by name in $PCNL_CONFIG_DIR, then /etc/pcnl (the
installed configs), then config/ under the working directory (the repository), and takes the
first it finds; it names the file it used in one line on stderr ("TOOL: config FILE (from
PLACE)"), and a file found nowhere is an error listing every place looked in.
)help";

std::string with_config_help(const char* usage) { return std::string(usage) + "\n" + kConfigSearchHelp; }

namespace {

/// One place a config file may be, and how the one-line notice names it.
struct ConfigPlace {
  std::string dir;
  std::string why;
};

std::vector<ConfigPlace> config_places() {
  std::vector<ConfigPlace> out;
  const char* env = std::getenv("PCNL_CONFIG_DIR");
  if (env && *env) out.push_back({env, "$PCNL_CONFIG_DIR"});
  out.push_back({kSystemConfigDir, kSystemConfigDir});
  out.push_back({"config", "the repository's config/"});
  return out;
}

std::string working_directory() {
  std::error_code ec;
  const std::filesystem::path cwd = std::filesystem::current_path(ec);
  return ec ? std::string("?") : cwd.string();
}

}  // namespace

std::string find_config(const char* tool, const std::optional<std::string>& given, const std::string& option,
                        const std::string& name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (given) {
    if (!fs::exists(*given, ec))
      throw std::runtime_error("--" + option + " " + *given +
                               ": cannot open the file: it does not exist (looked only there: a file given with --" + option +
                               " is used as it is, relative to the working directory " + working_directory() + ")");
    std::fprintf(stderr, "%s: config %s (from --%s)\n", tool, given->c_str(), option.c_str());
    return *given;
  }
  std::string looked;
  for (const ConfigPlace& p : config_places()) {
    const std::string f = (fs::path(p.dir) / name).string();
    if (fs::exists(f, ec)) {
      std::fprintf(stderr, "%s: config %s (from %s)\n", tool, f.c_str(), p.why.c_str());
      return f;
    }
    looked +=
        (looked.empty() ? "" : ", ") + f + (p.dir == "config" ? " (from the working directory " + working_directory() + ")" : "");
  }
  const char* env = std::getenv("PCNL_CONFIG_DIR");
  throw std::runtime_error(name + ": no such config file; looked in " + looked +
                           (env && *env ? "" : " ($PCNL_CONFIG_DIR is not set)") + "; give --" + option +
                           " FILE or set PCNL_CONFIG_DIR to the directory that holds it");
}

std::string config_file(const char* tool, const Args& args, const std::string& option, const std::string& name) {
  return find_config(tool, args.value(option), option, name);
}

std::string script_path(const std::string& repo_relative) {
  // tools/<tool>/<file> installs as share/pcnl/<tool>/<file> (tools/install/install.mk); found
  // relative to the executable, so an install under any PREFIX or DESTDIR needs no rebuild.
  const std::string installed = repo_relative.rfind("tools/", 0) == 0 ? repo_relative.substr(6) : repo_relative;
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n > 0) {
    self[n] = 0;
    std::string dir(self);
    dir = dir.substr(0, dir.rfind('/'));
    for (const std::string& c : {dir + "/../../../" + repo_relative, dir + "/../share/pcnl/" + installed}) {
      if (std::ifstream(c).good()) return c;
    }
  }
  return repo_relative;
}

int run_main(const char* name, const char* usage, int argc, char** argv, const std::function<int()>& body,
             bool arguments_required) {
  if (argc < 2 && arguments_required) {
    std::fputs(usage, stderr);
    return 2;
  }
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help" || a == "help") {
      std::fputs(usage, stdout);
      return 0;
    }
  }
  try {
    return body();
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: %s (see %s --help)\n", name, e.what(), name);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
  }
  return 2;
}

std::string python3() { return std::ifstream("/usr/bin/python3").good() ? "/usr/bin/python3" : "python3"; }

}  // namespace pcnl::cli
