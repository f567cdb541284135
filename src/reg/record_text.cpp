#include "src/reg/record_text.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "src/plan/scenario.hpp"
#include "src/reg/transform.hpp"

namespace pcnl::reg {

std::string toml_string(const std::string& v) {
  std::ostringstream o;
  const toml::value<std::string> node(v);
  o << toml::toml_formatter(node, toml::format_flags::allow_unicode_strings);
  return o.str();
}

// ---------------------------------------------------------------------------- canonical

void CanonicalText::section(const char* name) { s += std::string("[") + name + "];"; }
void CanonicalText::str(const char* key, const std::string& v) { s += std::string(key) + "=" + (quote ? toml_string(v) : v) + ";"; }
void CanonicalText::integer(const char* key, int v) { s += std::string(key) + "=" + std::to_string(v) + ";"; }
void CanonicalText::boolean(const char* key, bool v) { s += std::string(key) + (v ? "=true;" : "=false;"); }
void CanonicalText::num(const char* key, double v) { s += std::string(key) + "=" + exact_number(v) + ";"; }
void CanonicalText::vec(const char* key, const double* v, int n) { s += std::string(key) + "=" + exact_vector(v, n) + ";"; }
void CanonicalText::map(const char* key, const std::map<std::string, double>& m) {
  s += std::string(key) + "={";
  for (const auto& [n, v] : m) s += toml_string(n) + "=" + exact_number(v) + ",";
  s += "};";
}
void CanonicalText::transform(const Rigid& t) { s += transform_toml(t, RotationStorage::matrix); }

// ---------------------------------------------------------------------------- TOML

void TomlText::section(const char* name) { s += std::string(s.empty() ? "" : "\n") + "[" + name + "]\n"; }
void TomlText::str(const char* key, const std::string& v) { s += std::string(key) + " = " + toml_string(v) + "\n"; }
void TomlText::integer(const char* key, int v) { s += std::string(key) + " = " + std::to_string(v) + "\n"; }
void TomlText::boolean(const char* key, bool v) { s += std::string(key) + (v ? " = true\n" : " = false\n"); }
void TomlText::num(const char* key, double v) { s += std::string(key) + " = " + exact_number(v) + "\n"; }
void TomlText::vec(const char* key, const double* v, int n) { s += std::string(key) + " = " + exact_vector(v, n) + "\n"; }
void TomlText::map(const char* key, const std::map<std::string, double>& m) {
  s += std::string(key) + " = {";
  const char* sep = " ";
  for (const auto& [n, v] : m) s += sep + toml_string(n) + " = " + exact_number(v), sep = ", ";
  s += m.empty() ? "}\n" : " }\n";
}
void TomlText::transform(const Rigid& t) { s += transform_toml(t, RotationStorage::matrix); }
void TomlText::after_created() { s += "hash = \"" + plan::hash_hex(hash) + "\"\n"; }

void write_record_file(const std::string& path, const std::string& text, const char* what) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open the file for writing " + what);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(path + ": cannot write " + what);
}

}  // namespace pcnl::reg
