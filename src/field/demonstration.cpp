#include "src/field/demonstration.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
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

namespace {

std::string mm(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g mm", v * 1e3);
  return b;
}

bool inside(const kin::Vec3& p, const DemoLimits& l) {
  return (p.array() >= l.box_min.array()).all() && (p.array() <= l.box_max.array()).all();
}

/// One sample row: the four numbers and the 1-based column each starts at.
struct Row {
  double v[4];
  int col[4];
};

Row parse_row(std::string_view s, const std::string& name, int line) {
  Row r{};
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
    r.col[c] = static_cast<int>(pos) + 1;
    const auto res = std::from_chars(field.data(), field.data() + field.size(), r.v[c]);
    if (field.empty() || res.ec != std::errc() || res.ptr != field.data() + field.size() || !std::isfinite(r.v[c])) {
      fail(name, line, r.col[c], kColumns[c], "expected a finite number, found \"" + std::string(field.substr(0, 30)) + "\"");
    }
    pos = end + 1;
  }
  return r;
}

const char* const kMmHint =
    "; this looks like millimetres: the header says metres (t_s,x_m,y_m,z_m), and the values / 1000 fit the workspace";

// The sample against the workspace box (config/field.toml demonstrations.workspace_*_mm).
void check_box(const Row& r, const kin::Vec3& p, const DemoLimits& l, const std::string& name, int line) {
  if (inside(p, l)) return;
  for (int a = 0; a < 3; ++a) {
    if (p[a] >= l.box_min[a] && p[a] <= l.box_max[a]) continue;
    fail(name, line, r.col[a + 1], kColumns[a + 1],
         "expected a position in the workspace [" + mm(l.box_min[a]) + ", " + mm(l.box_max[a]) + "] (" +
             "demonstrations.workspace_min_mm/max_mm), found " + mm(p[a]) + (inside(p * 1e-3, l) ? kMmHint : ""));
  }
}

// The step from the previous sample (demonstrations.max_step_mm).
void check_step(const Row& r, const kin::Vec3& prev, const kin::Vec3& p, const DemoLimits& l, const std::string& name, int line) {
  const double step = (p - prev).norm();
  if (step <= l.max_step) return;
  const bool looks_mm = step * 1e-3 <= l.max_step && inside(p * 1e-3, l) && inside(prev * 1e-3, l);
  fail(name, line, r.col[1], "x_m",
       "expected at most " + mm(l.max_step) + " from the previous sample (demonstrations.max_step_mm), found " + mm(step) +
           (looks_mm ? kMmHint : ""));
}

}  // namespace

std::size_t resampled_points_bound(double arc_length, double spacing) {
  if (!(spacing > 0.0)) return 1;
  const double n = std::floor(arc_length / spacing) + 2.0;
  return n >= 1e18 ? static_cast<std::size_t>(1e18) : static_cast<std::size_t>(n);
}

Demonstration parse_demonstration(const std::string& text, const std::string& name, const DemoLimits& limits) {
  Demonstration d;
  d.source = name;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  bool header = false;
  double length = 0.0;  // arc length so far: the memory budget is counted before resampling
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
    const Row r = parse_row(s, name, line);
    if (!d.t.empty() && !(r.v[0] > d.t.back())) {
      fail(name, line, r.col[0], "t_s",
           "expected a time after the previous sample's " + std::to_string(d.t.back()) + " s, found " + std::to_string(r.v[0]));
    }
    const kin::Vec3 p(r.v[1], r.v[2], r.v[3]);
    check_box(r, p, limits, name, line);
    if (!d.points.empty()) {
      check_step(r, d.points.back(), p, limits, name, line);
      length += (p - d.points.back()).norm();
    }
    if (resampled_points_bound(length, limits.spacing) > limits.max_points) {
      fail(name, line, 1, "",
           "expected at most " + std::to_string(limits.max_points) + " resampled points (" + limits.budget_key +
               ", the memory budget), found " + std::to_string(resampled_points_bound(length, limits.spacing)) + " at " +
               mm(limits.spacing) + " spacing by this line");
    }
    d.t.push_back(r.v[0]);
    d.points.push_back(p);
  }
  if (!header) fail(name, 0, 0, "", std::string("empty file; expected the header \"") + kDemoHeader + "\"");
  if (d.points.size() < 2) {
    fail(name, line, 0, "", "expected at least 2 samples, found " + std::to_string(d.points.size()));
  }
  if (arc_length(d.points) <= 0.0) fail(name, line, 0, "", "the tip never moves: the path has zero length");
  return d;
}

Demonstration read_demonstration(const std::string& path, const DemoLimits& limits) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, 0, 0, "", std::string("cannot open the file: ") + std::strerror(errno));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_demonstration(ss.str(), path, limits);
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
