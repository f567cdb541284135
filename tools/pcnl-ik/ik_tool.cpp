#include "tools/pcnl-ik/ik_tool.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <istream>
#include <vector>

namespace pcnl::tools {

namespace {

using cli::Dim;

/// Typed coordinates in the base frame: the arm reaches about 0.5 m, so ±1 m catches a slip of
/// units (a metre figure typed as millimetres is 1000 times too small, not out of range, but a
/// millimetre figure typed with an `m` suffix is).
constexpr cli::Range kCoordinate{-1.0, 1.0};
/// Typed joints: one turn either way (every Meca500 limit lies inside).
constexpr cli::Range kJointAngle{-2.0 * 3.14159265358979323846, 2.0 * 3.14159265358979323846};

kin::Vec3 vec3(const std::vector<double>& v, std::size_t at = 0) { return {v[at], v[at + 1], v[at + 2]}; }

kin::Joints joints(const std::vector<double>& v, std::size_t at = 0) {
  kin::Joints q;
  for (int i = 0; i < kin::kJoints; ++i) q[i] = v[at + i];
  return q;
}

std::string row(const double* v, int n, const char* sep = " ") {
  std::string s;
  for (int i = 0; i < n; ++i) s += (i ? sep : "") + cli::num(v[i]);
  return s;
}

/// A row of direction cosines for people: to nine decimals (below that a figure is round-off:
/// "-3.7e-33" and "1.2e-16" are zeros), no "-0".
std::string cosine_row(const double* v, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) {
    const double c = std::round(v[i] * 1e9) / 1e9;
    char buf[24];
    std::snprintf(buf, sizeof buf, "%s%.9g", i ? " " : "", c == 0.0 ? 0.0 : c);
    s += buf;
  }
  return s;
}

/// A row for people: mm or deg.
std::string human_row(const double* v, int n, Dim dim) {
  std::string s;
  for (int i = 0; i < n; ++i) s += (i ? " " : "") + cli::human(v[i], dim);
  return s;
}

/// Why a solve failed, in words (the IK's reason codes are terse).
const char* explain(kin::IkStatus status, kin::IkReason reason) {
  if (status == kin::IkStatus::max_iterations) return "the iteration bound was hit before the tolerance was met";
  switch (reason) {
    case kin::IkReason::non_finite_input: return "a target or the depth is not a finite number";
    case kin::IkReason::depth_out_of_range: return "the insertion depth |tip - entry| is negative or beyond the tool length";
    case kin::IkReason::inconsistent_depth: return "the tip-to-entry distance does not match the depth";
    case kin::IkReason::out_of_reach: return "a target point lies beyond the arm's reach";
    case kin::IkReason::stalled: return "the solver stalled in a local minimum (try another --seed)";
    case kin::IkReason::none: break;
  }
  return "no solution within the tolerances";
}

/// The dimension of each column of a batch row: `lengths` first-of-row lengths then angles
/// (ik: tx..ez then q1..q6), or angles then lengths (fk: q1..q6 then depth).
struct Columns {
  std::size_t count;
  std::size_t lengths_from, lengths_to;  ///< [from, to) are lengths, the rest angles
};

/// Reads every non-empty, non-comment line of `in` as `min` or `max` lengths and angles (each
/// with an optional unit suffix; bare numbers in `args`' units). Throws UsageError naming the
/// line, before anything is computed, so bad input prints nothing.
std::vector<std::vector<double>> read_rows(std::istream& in, const cli::Args& args, Columns min, Columns max, const char* what) {
  std::vector<std::vector<double>> rows;
  std::string line;
  bool first = true;
  for (int no = 1; std::getline(in, line); ++no) {
    const auto start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    // The first row may be a header: it starts with a name, not a number.
    const bool header = first && std::isalpha(static_cast<unsigned char>(line[start]));
    first = false;
    if (header) continue;
    const std::vector<std::string> parts = cli::split_csv(line);
    const std::string where = "stdin line " + std::to_string(no);
    const Columns c = parts.size() == max.count ? max : min;
    if (parts.size() != c.count) {
      throw cli::UsageError(where + ": expected " + std::to_string(min.count) + " or " + std::to_string(max.count) + " values " +
                            what + ", found " + std::to_string(parts.size()));
    }
    std::vector<double> v;
    for (std::size_t i = 0; i < parts.size(); ++i) {
      const Dim dim = i >= c.lengths_from && i < c.lengths_to ? Dim::length : Dim::angle;
      const cli::Range range = dim == Dim::length ? kCoordinate : kJointAngle;
      v.push_back(
          cli::parse_quantity(parts[i], dim, cli::bare_unit(args, dim), range, where + " column " + std::to_string(i + 1)));
    }
    rows.push_back(v);
  }
  return rows;
}

/// The pose keys both fk and ik print: flange position, rotation (row-major), tip, shaft point.
void add_pose(cli::JsonObject& o, const kin::ChainState& s) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> r = s.flange_rotation;
  o.vec("flange_m", s.flange_position)
      .array("flange_rotation", r.data(), 9)
      .vec("tip_m", s.tip)
      .vec("shaft_point_m", s.shaft_point)
      .vec("shaft_direction", s.shaft_direction);
}

}  // namespace

IkTool::IkTool(const config::RobotConfig& cfg, const kin::JointLimits& limits, std::string limits_name, bool json)
    : cfg_(cfg), limits_(limits), limits_name_(std::move(limits_name)), json_(json), ik_(cfg.chain, limits, cfg.ik) {}

void IkTool::print_fk(const kin::Joints& q, double depth) const {
  kin::ChainState s;
  ik_.chain().forward(q, depth, s);
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> r = s.flange_rotation;
  const bool inside = limits_.contains(q);
  if (json_) {
    cli::JsonObject o;
    o.field("status", std::string(inside ? "ok" : "outside_limits"))
        .field("limits", limits_name_)
        .vec("joints_rad", q)
        .field("depth_m", depth);
    add_pose(o, s);
    o.field("tip_error_m", 0.0).field("rcm_error_m", 0.0).field("within_limits", inside);
    std::printf("%s\n", o.str().c_str());
    return;
  }
  std::printf("joints [deg]       %s\n", human_row(q.data(), 6, Dim::angle).c_str());
  std::printf("depth [mm]         %s\n", cli::human(depth, Dim::length).c_str());
  std::printf("flange [mm]        %s\n", human_row(s.flange_position.data(), 3, Dim::length).c_str());
  for (int i = 0; i < 3; ++i) {
    std::printf("%s%s\n", i == 0 ? "flange rotation    " : "                   ", cosine_row(r.data() + 3 * i, 3).c_str());
  }
  std::printf("tip [mm]           %s\n", human_row(s.tip.data(), 3, Dim::length).c_str());
  std::printf("shaft point [mm]   %s\n", human_row(s.shaft_point.data(), 3, Dim::length).c_str());
  std::printf("shaft direction    %s\n", cosine_row(s.shaft_direction.data(), 3).c_str());
  std::printf("within limits      %s (%s)\n", inside ? "yes" : "NO", limits_name_.c_str());
}

int IkTool::fk(const cli::Args& args) const {
  const kin::Joints q = joints(args.quantities("joints", 6, Dim::angle, kJointAngle, "q1,...,q6"));
  const double depth = args.quantity_or("depth", Dim::length, 0.0, {0.0, ik_.chain().tool_length()});
  print_fk(q, depth);
  return 0;
}

void IkTool::print_ik(const kin::TwoPointTarget& t, const kin::IkResult& r) const {
  // A result that is not usable carries the seed's joints and zero errors: printing them as a
  // pose and errors would be fake figures, so only the target and why it failed are shown.
  const bool solved = r.usable();
  kin::ChainState s;
  if (solved) ik_.chain().forward(r.q, t.depth, s);
  if (json_) {
    cli::JsonObject o;
    o.field("status", std::string(kin::to_string(r.status)))
        .field("reason", std::string(kin::to_string(r.reason)))
        .field("solved", solved)
        .field("limits", limits_name_)
        .field("iterations", r.iterations)
        .field("attempts", r.attempts)
        .vec("target_tip_m", t.tip)
        .vec("entry_m", t.shaft_point)
        .field("depth_m", t.depth);
    if (solved) {
      o.vec("joints_rad", r.q);
      add_pose(o, s);
      o.field("tip_error_m", r.tip_error).field("shaft_error_m", r.shaft_error).field("rcm_error_m", r.rcm_error);
    } else {
      o.field("why", std::string(explain(r.status, r.reason)));
    }
    std::printf("%s\n", o.str().c_str());
    return;
  }
  std::printf("status             %s", kin::to_string(r.status));
  if (r.reason != kin::IkReason::none) std::printf(" (%s)", kin::to_string(r.reason));
  std::printf("\nlimits             %s\n", limits_name_.c_str());
  if (!solved) {
    std::printf("ik failed: %s; no joints, pose or errors to show\n", explain(r.status, r.reason));
    std::printf("target tip [mm]    %s\n", human_row(t.tip.data(), 3, Dim::length).c_str());
    std::printf("entry [mm]         %s\n", human_row(t.shaft_point.data(), 3, Dim::length).c_str());
    std::printf("iterations         %d (%d attempt%s)\n", r.iterations, r.attempts, r.attempts == 1 ? "" : "s");
    return;
  }
  std::printf("joints [deg]       %s\n", human_row(r.q.data(), 6, Dim::angle).c_str());
  std::printf("iterations         %d (%d attempt%s)\n", r.iterations, r.attempts, r.attempts == 1 ? "" : "s");
  std::printf("depth [mm]         %s\n", cli::human(t.depth, Dim::length).c_str());
  std::printf("tip [mm]           %s\n", human_row(s.tip.data(), 3, Dim::length).c_str());
  std::printf("shaft point [mm]   %s\n", human_row(s.shaft_point.data(), 3, Dim::length).c_str());
  std::printf("flange [mm]        %s\n", human_row(s.flange_position.data(), 3, Dim::length).c_str());
  std::printf("tip error [mm]     %.3g\n", r.tip_error * 1e3);
  std::printf("rcm error [mm]     %.3g\n", r.rcm_error * 1e3);
}

int IkTool::ik(const cli::Args& args) const {
  const kin::Vec3 tip = vec3(args.quantities("tip", 3, Dim::length, kCoordinate, "x,y,z"));
  const kin::Vec3 entry = vec3(args.quantities("entry", 3, Dim::length, kCoordinate, "x,y,z"));
  const auto t = kin::TwoPointTarget::through_entry(tip, entry);
  const kin::IkResult r = args.value("seed")
                              ? ik_.solve(t, joints(args.quantities("seed", 6, Dim::angle, kJointAngle, "q1,...,q6")))
                              : ik_.solve_cold(t);
  print_ik(t, r);
  return r.usable() ? 0 : 1;
}

int IkTool::fk_batch(std::istream& in, const cli::Args& args) const {
  const auto rows = read_rows(in, args, {6, 6, 6}, {7, 6, 7}, "q1,...,q6[,depth]");
  std::printf(
      "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,depth_m,flange_x_m,flange_y_m,flange_z_m,tip_x_m,tip_y_m,tip_z_m,"
      "shaft_x_m,shaft_y_m,shaft_z_m,within_limits\n");
  kin::ChainState s;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double depth = rows[i].size() == 7 ? rows[i][6] : 0.0;
    if (depth < 0.0 || depth > ik_.chain().tool_length()) {
      throw cli::UsageError("stdin row " + std::to_string(i + 1) + ": depth: expected a value in [0, " +
                            cli::human(ik_.chain().tool_length(), Dim::length) + "] mm, found " + cli::human(depth, Dim::length) +
                            " mm");
    }
  }
  for (const auto& v : rows) {
    const kin::Joints q = joints(v);
    const double depth = v.size() == 7 ? v[6] : 0.0;
    ik_.chain().forward(q, depth, s);
    std::printf("%s,%s,%s,%s,%s,%d\n", row(q.data(), 6, ",").c_str(), cli::num(depth).c_str(),
                row(s.flange_position.data(), 3, ",").c_str(), row(s.tip.data(), 3, ",").c_str(),
                row(s.shaft_point.data(), 3, ",").c_str(), limits_.contains(q) ? 1 : 0);
  }
  return 0;
}

int IkTool::ik_batch(std::istream& in, const cli::Args& args) const {
  const auto rows = read_rows(in, args, {6, 0, 6}, {12, 0, 6}, "tx,ty,tz,ex,ey,ez[,q1,...,q6]");
  std::printf("status,reason,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,iterations,tip_error_m,rcm_error_m\n");
  bool all_ok = true;
  kin::Joints last = limits_.mid_range();
  bool have_last = false;
  for (const auto& v : rows) {
    const auto t = kin::TwoPointTarget::through_entry(vec3(v), vec3(v, 3));
    kin::IkResult r;
    if (v.size() == 12) {
      r = ik_.solve(t, joints(v, 6));
    } else if (have_last) {
      r = ik_.solve(t, last);
      if (!r.usable()) r = ik_.solve_cold(t);
    } else {
      r = ik_.solve_cold(t);
    }
    if (r.usable()) last = r.q, have_last = true;
    all_ok = all_ok && r.usable();
    if (r.usable()) {
      std::printf("%s,%s,%s,%d,%.6g,%.6g\n", kin::to_string(r.status), kin::to_string(r.reason), row(r.q.data(), 6, ",").c_str(),
                  r.iterations, r.tip_error, r.rcm_error);
    } else {  // no fake joints or errors: empty fields
      std::printf("%s,%s,,,,,,,%d,,\n", kin::to_string(r.status), kin::to_string(r.reason), r.iterations);
    }
  }
  return all_ok ? 0 : 1;
}

}  // namespace pcnl::tools
