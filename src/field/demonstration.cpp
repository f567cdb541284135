#include "src/field/demonstration.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "src/config/config_error.hpp"

namespace pcnl::field {

namespace {

const char* const kColumns[] = {"t_s", "x_m", "y_m", "z_m"};

[[noreturn]] void fail(const std::string& file, int line, int column, const std::string& key, const std::string& msg) {
  throw config::ConfigError(file, key, line, column, msg);
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  return s;
}

}  // namespace

Demonstration parse_demonstration(const std::string& text, const std::string& name) {
  Demonstration d;
  d.source = name;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  bool header = false;
  while (std::getline(in, raw)) {
    ++line;
    const std::string_view s = trim(raw);
    if (s.empty() || s.front() == '#') continue;
    if (!header) {
      if (s != kDemoHeader) {
        fail(name, line, 1, "",
             std::string("expected the header \"") + kDemoHeader + "\", found \"" + std::string(s.substr(0, 60)) + "\"");
      }
      header = true;
      continue;
    }
    double v[4];
    std::size_t pos = 0;
    for (int c = 0; c < 4; ++c) {
      const std::size_t comma = s.find(',', pos);
      if (c < 3 && comma == std::string_view::npos) {
        fail(name, line, static_cast<int>(s.size()) + 1, kColumns[c + 1],
             "expected 4 comma-separated numbers, found " + std::to_string(c + 1));
      }
      if (c == 3 && comma != std::string_view::npos) {
        fail(name, line, static_cast<int>(comma) + 1, "", "expected 4 comma-separated numbers, found more");
      }
      const std::size_t end = c < 3 ? comma : s.size();
      const std::string_view field = trim(s.substr(pos, end - pos));
      const auto r = std::from_chars(field.data(), field.data() + field.size(), v[c]);
      if (field.empty() || r.ec != std::errc() || r.ptr != field.data() + field.size() || !std::isfinite(v[c])) {
        fail(name, line, static_cast<int>(pos) + 1, kColumns[c],
             "expected a finite number, found \"" + std::string(field.substr(0, 30)) + "\"");
      }
      pos = end + 1;
    }
    if (!d.t.empty() && !(v[0] > d.t.back())) {
      fail(name, line, 1, "t_s",
           "expected a time after the previous sample's " + std::to_string(d.t.back()) + " s, found " + std::to_string(v[0]));
    }
    d.t.push_back(v[0]);
    d.points.emplace_back(v[1], v[2], v[3]);
  }
  if (!header) fail(name, 0, 0, "", std::string("empty file; expected the header \"") + kDemoHeader + "\"");
  if (d.points.size() < 2) {
    fail(name, line, 0, "", "expected at least 2 samples, found " + std::to_string(d.points.size()));
  }
  if (arc_length(d.points) <= 0.0) fail(name, line, 0, "", "the tip never moves: the path has zero length");
  return d;
}

Demonstration read_demonstration(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, 0, 0, "", std::string("cannot open the file: ") + std::strerror(errno));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_demonstration(ss.str(), path);
}

std::string format_demonstration(const Demonstration& d) {
  std::string out = std::string(kDemoHeader) + "\n";
  char buf[128];
  for (std::size_t i = 0; i < d.points.size(); ++i) {
    const double t = i < d.t.size() ? d.t[i] : static_cast<double>(i) * 1e-3;
    std::snprintf(buf, sizeof buf, "%.6f,%.9g,%.9g,%.9g\n", t, d.points[i].x(), d.points[i].y(), d.points[i].z());
    out += buf;
  }
  return out;
}

double arc_length(const std::vector<kin::Vec3>& p) {
  double s = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) s += (p[i] - p[i - 1]).norm();
  return s;
}

Demonstration resample(const Demonstration& d, double spacing) {
  Demonstration out;
  out.source = d.source;
  if (d.points.empty()) return out;
  const double total = arc_length(d.points);
  out.points.push_back(d.points.front());
  if (total <= 0.0 || !(spacing > 0.0)) return out;
  double next = spacing;  // arc length of the next output point
  double s0 = 0.0;        // arc length at the start of the current segment
  for (std::size_t i = 1; i < d.points.size(); ++i) {
    const kin::Vec3 a = d.points[i - 1], b = d.points[i];
    const double len = (b - a).norm();
    if (len <= 0.0) continue;
    while (next < s0 + len && next < total - 1e-3 * spacing) {
      out.points.push_back(a + (b - a) * ((next - s0) / len));
      next += spacing;
    }
    s0 += len;
  }
  // Keep the goal exact without a sliver of a last interval (its σ would be tiny): the last
  // interval lies in [spacing/2, 3·spacing/2).
  if (out.points.size() > 1 && (d.points.back() - out.points.back()).norm() < 0.5 * spacing) out.points.pop_back();
  out.points.push_back(d.points.back());
  return out;
}

std::uint64_t hash_points(const std::vector<Demonstration>& demos) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  for (const Demonstration& d : demos) {
    const std::uint64_t n = d.points.size();
    mix(&n, sizeof n);
    for (const kin::Vec3& p : d.points) mix(p.data(), 3 * sizeof(double));
  }
  return h;
}

}  // namespace pcnl::field
