#include "tools/pcnl-register/csv_input.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

namespace {

struct Field {
  std::string text;  ///< trimmed
  int column = 1;    ///< 1-based, where the text starts (or where the field starts when empty)
};

std::vector<Field> fields_of(const std::string& line) {
  std::vector<Field> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string raw = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const std::size_t a = raw.find_first_not_of(" \t");
    Field f;
    f.column = static_cast<int>(start + (a == std::string::npos ? 0 : a)) + 1;
    f.text = a == std::string::npos ? "" : raw.substr(a, raw.find_last_not_of(" \t") + 1 - a);
    out.push_back(f);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string where(const std::string& path, int line, int column) {
  return path + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
}

/// The file's data lines (header checked), each with its line number.
class CsvFile {
 public:
  CsvFile(const std::string& path, const char* header) : path_(path), header_(header), in_(path) {
    if (!in_) throw InputError(path + ": cannot open the file (it does not exist or is not readable)");
    std::string line;
    while (next_line(line)) {
      const std::vector<Field> got = fields_of(line), want = fields_of(header);
      for (std::size_t k = 0; k < std::max(got.size(), want.size()); ++k) {
        if (k < got.size() && k < want.size() && got[k].text == want[k].text) continue;
        const int col = k < got.size() ? got[k].column : static_cast<int>(line.size()) + 1;
        throw InputError(where(path, line_, col) + "expected the header \"" + header + "\", found \"" + line + "\"");
      }
      return;
    }
    throw InputError(where(path, line_ + 1, 1) + "expected the header \"" + std::string(header) + "\", found an empty file");
  }

  /// The next data row's fields (exactly the header's count), false at the end.
  bool row(std::vector<Field>& out) {
    std::string line;
    if (!next_line(line)) return false;
    out = fields_of(line);
    const std::vector<Field> names = fields_of(header_);
    if (out.size() != names.size()) {
      const int col = out.size() < names.size() ? static_cast<int>(line.size()) + 1 : out[names.size()].column;
      throw InputError(where(path_, line_, col) + "expected " + std::to_string(names.size()) + " fields (" + header_ +
                       "), found " + std::to_string(out.size()));
    }
    return true;
  }

  /// Field k as a number in [lo, hi].
  double number(const std::vector<Field>& f, std::size_t k, double lo, double hi) const {
    const std::string name = fields_of(header_)[k].text;
    std::string t = f[k].text;
    if (!t.empty() && t[0] == '+') t.erase(0, 1);
    double v = 0.0;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size() || !std::isfinite(v)) {
      throw InputError(where(path_, line_, f[k].column) + name + ": expected a number, found \"" + f[k].text + "\"");
    }
    if (!(v >= lo && v <= hi)) {
      throw InputError(where(path_, line_, f[k].column) + name + ": expected a value in [" + cli::num(lo) + ", " + cli::num(hi) +
                       "], found " + f[k].text);
    }
    return v;
  }

  void check_count(int rows, int max_rows, int column) const {
    if (rows > max_rows) {
      throw InputError(where(path_, line_, column) + "expected at most " + std::to_string(max_rows) +
                       " rows (the solver's capacity), found more");
    }
  }

  int line() const { return line_; }
  const std::string& path() const { return path_; }

 private:
  bool next_line(std::string& line) {
    while (std::getline(in_, line)) {
      ++line_;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      const std::size_t a = line.find_first_not_of(" \t");
      if (a == std::string::npos || line[a] == '#') continue;
      return true;
    }
    return false;
  }

  std::string path_;
  const char* header_;
  std::ifstream in_;
  int line_ = 0;
};

template <std::size_t N>
std::vector<Row<N>> read_rows(const std::string& path, const char* header, int max_rows,
                              const std::array<std::pair<double, double>, N>& ranges) {
  CsvFile csv(path, header);
  std::vector<Row<N>> out;
  std::vector<Field> f;
  while (csv.row(f)) {
    csv.check_count(static_cast<int>(out.size()) + 1, max_rows, 1);
    Row<N> r;
    r.line = csv.line();
    for (std::size_t k = 0; k < N; ++k) r.v[k] = csv.number(f, k, ranges[k].first, ranges[k].second);
    out.push_back(r);
  }
  return out;
}

constexpr double kMaxMm = 2000, kMaxDeg = 360, kMaxJointDeg = 36000;

/// Field 0 of a row as a name: 1–47 bytes, not seen before in the file.
std::string unique_name(const std::string& path, int line, const Field& f, std::map<std::string, int>& seen, const char* what) {
  const std::string name = f.text;
  if (name.empty() || name.size() > 47) {
    throw InputError(where(path, line, f.column) + what + ": expected 1 to 47 characters, found \"" + name + "\"");
  }
  const auto [it, fresh] = seen.emplace(name, line);
  if (!fresh) {
    throw InputError(where(path, line, f.column) + what + ": expected each name once, found \"" + name +
                     "\" again (first on line " + std::to_string(it->second) + ")");
  }
  return name;
}

}  // namespace

std::vector<PoseRow> read_poses(const std::string& path, int max_rows) {
  const std::pair<double, double> mm{-kMaxMm, kMaxMm}, deg{-kMaxDeg, kMaxDeg};
  return read_rows<6>(path, kPoseHeader, max_rows, {mm, mm, mm, deg, deg, deg});
}

std::vector<JointRow> read_joints(const std::string& path, int max_rows) {
  const std::pair<double, double> q{-kMaxJointDeg, kMaxJointDeg};
  return read_rows<7>(path, kJointHeader, max_rows, {std::pair<double, double>{0.0, 1e10}, q, q, q, q, q, q});
}

std::vector<NamedPoint> read_points(const std::string& path, int max_rows) {
  CsvFile csv(path, kPointHeader);
  std::vector<NamedPoint> out;
  std::map<std::string, int> seen;
  std::vector<Field> f;
  while (csv.row(f)) {
    csv.check_count(static_cast<int>(out.size()) + 1, max_rows, 1);
    NamedPoint p;
    p.line = csv.line();
    p.name = unique_name(path, p.line, f[0], seen, "name");
    for (std::size_t k = 0; k < 3; ++k) p.mm[k] = csv.number(f, k + 1, -kMaxMm, kMaxMm);
    out.push_back(p);
  }
  return out;
}

std::vector<TouchRow> read_touches(const std::string& path, int max_rows) {
  CsvFile csv(path, kTouchHeader);
  std::vector<TouchRow> out;
  std::map<std::string, int> seen;
  std::vector<Field> f;
  while (csv.row(f)) {
    csv.check_count(static_cast<int>(out.size()) + 1, max_rows, 1);
    TouchRow t;
    t.line = csv.line();
    t.column = f[0].column;
    t.fiducial = unique_name(path, t.line, f[0], seen, "fiducial");
    for (std::size_t k = 0; k < 6; ++k) t.q_deg[k] = csv.number(f, k + 1, -kMaxJointDeg, kMaxJointDeg);
    out.push_back(t);
  }
  return out;
}

}  // namespace pcnl::register_tool
