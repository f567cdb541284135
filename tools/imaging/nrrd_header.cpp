#include "tools/imaging/nrrd_header.hpp"

#include <algorithm>
#include <cctype>
#include <string_view>

#include "tools/imaging/nrrd.hpp"

namespace pcnl::imaging::detail {

namespace {

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a])) != 0) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1])) != 0) --b;
  return std::string(s.substr(a, b - a));
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Teem's alternative spellings of field names, folded onto one.
std::string canonical(const std::string& name) {
  static const std::map<std::string, std::string> kSynonyms = {
      {"datafile", "data file"},     {"byteskip", "byte skip"},     {"lineskip", "line skip"},
      {"axismins", "axis mins"},     {"axismaxs", "axis maxs"},     {"oldmin", "old min"},
      {"oldmax", "old max"},         {"sampleunits", "sample units"}, {"centerings", "centers"},
      {"blocksize", "block size"},   {"spacedimension", "space dimension"}};
  const std::string l = lower(name);
  const auto it = kSynonyms.find(l);
  return it == kSynonyms.end() ? l : it->second;
}

// NRRD escapes "\n" and "\\" in key/value pairs.
std::string unescape(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 1 < s.size() && (s[i + 1] == 'n' || s[i + 1] == '\\')) {
      out += s[i + 1] == 'n' ? '\n' : '\\';
      ++i;
    } else {
      out += s[i];
    }
  }
  return out;
}

std::string printable(std::string_view s) {
  std::string out;
  for (const char c : s.substr(0, 40)) out += std::isprint(static_cast<unsigned char>(c)) != 0 ? c : '?';
  return out;
}

}  // namespace

std::vector<std::string> nrrd_tokens(const std::string& value) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < value.size()) {
    if (std::isspace(static_cast<unsigned char>(value[i])) != 0) {
      ++i;
      continue;
    }
    std::string tok;
    if (value[i] == '(') {
      while (i < value.size() && value[i] != ')') {
        if (std::isspace(static_cast<unsigned char>(value[i])) == 0) tok += value[i];
        ++i;
      }
      if (i < value.size()) tok += value[i++];
    } else {
      while (i < value.size() && std::isspace(static_cast<unsigned char>(value[i])) == 0) tok += value[i++];
    }
    out.push_back(tok);
  }
  return out;
}

NrrdHeader parse_nrrd_header(const std::vector<std::uint8_t>& bytes, const std::string& file) {
  NrrdHeader h;
  const std::string_view all(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  const std::string_view text = all.substr(0, std::min(all.size(), kMaxNrrdHeader));
  std::size_t at = 0;
  int line_no = 0;
  bool ended = false;
  std::map<std::string, int> key_lines;
  while (at < text.size()) {
    const std::size_t nl = text.find('\n', at);
    if (nl == std::string_view::npos && all.size() > kMaxNrrdHeader) break;  // header longer than 1 MiB
    std::string_view raw = text.substr(at, nl == std::string_view::npos ? std::string_view::npos : nl - at);
    at = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    if (line_no == 1) {
      if (raw.size() != 8 || raw.substr(0, 7) != "NRRD000" || raw[7] < '1' || raw[7] > '5')
        throw NrrdError(file, "magic", "expected NRRD0001 … NRRD0005, found \"" + printable(raw) + "\"");
      h.version = raw[7] - '0';
      continue;
    }
    if (raw.empty()) {
      ended = true;
      break;
    }
    if (raw.front() == '#') continue;
    const std::string ln = "line " + std::to_string(line_no);
    if (const std::size_t kv = raw.find(":="); kv != std::string_view::npos) {
      const std::string key(raw.substr(0, kv));
      if (key.empty()) throw NrrdError(file, ln, "expected key:=value, found an empty key");
      if (const auto it = key_lines.find(key); it != key_lines.end())
        throw NrrdError(file, key, "given twice (lines " + std::to_string(it->second) + " and " +
                                       std::to_string(line_no) + ")");
      key_lines[key] = line_no;
      h.keys[key] = unescape(std::string(raw.substr(kv + 2)));
      continue;
    }
    const std::size_t colon = raw.find(": ");
    if (colon == std::string_view::npos)
      throw NrrdError(file, ln, "expected \"field: value\" or \"key:=value\", found \"" + printable(raw) + "\"");
    const std::string name = canonical(trim(raw.substr(0, colon)));
    if (const auto it = h.fields.find(name); it != h.fields.end())
      throw NrrdError(file, name, "given twice (lines " + std::to_string(it->second.line) + " and " +
                                      std::to_string(line_no) + ")");
    h.fields[name] = NrrdField{trim(raw.substr(colon + 2)), line_no};
  }
  if (line_no == 0) throw NrrdError(file, "magic", "expected NRRD0001 … NRRD0005, found an empty file");
  if (!ended && all.size() > kMaxNrrdHeader)
    throw NrrdError(file, "header", "expected an empty line ending the header within 1 MiB, found none");
  h.data_offset = ended ? at : all.size();
  return h;
}

}  // namespace pcnl::imaging::detail
