#include "tools/pcnl-ik/ik_tool.hpp"

#include <cctype>
#include <cstdio>
#include <istream>
#include <vector>

namespace pcnl::tools {

namespace {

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

/// Reads every non-empty, non-comment line of `in` as `min` or `max` numbers. Throws
/// UsageError naming the line, before anything is computed, so bad input prints nothing.
std::vector<std::vector<double>> read_rows(std::istream& in, std::size_t min, std::size_t max, const char* what) {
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
    const std::size_t want = cli::split_csv(line).size() == max ? max : min;
    rows.push_back(cli::parse_numbers(line, want, "stdin line " + std::to_string(no), what));
  }
  return rows;
}

/// The pose keys both fk and ik print: flange position, rotation (row-major), tip, shaft point.
void add_pose(cli::JsonObject& o, const kin::ChainState& s) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> r = s.flange_rotation;
  o.vec("flange", s.flange_position)
      .array("flange_rotation", r.data(), 9)
      .vec("tip", s.tip)
      .vec("shaft_point", s.shaft_point)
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
        .vec("joints", q)
        .field("depth_m", depth);
    add_pose(o, s);
    o.field("tip_error_m", 0.0).field("rcm_error_m", 0.0).field("within_limits", inside);
    std::printf("%s\n", o.str().c_str());
    return;
  }
  std::printf("joints [rad]       %s\n", row(q.data(), 6).c_str());
  std::printf("depth [m]          %s\n", cli::num(depth).c_str());
  std::printf("flange [m]         %s\n", row(s.flange_position.data(), 3).c_str());
  for (int i = 0; i < 3; ++i) {
    std::printf("%s%s\n", i == 0 ? "flange rotation    " : "                   ", row(r.data() + 3 * i, 3).c_str());
  }
  std::printf("tip [m]            %s\n", row(s.tip.data(), 3).c_str());
  std::printf("shaft point [m]    %s\n", row(s.shaft_point.data(), 3).c_str());
  std::printf("shaft direction    %s\n", row(s.shaft_direction.data(), 3).c_str());
  std::printf("within limits      %s (%s)\n", inside ? "yes" : "NO", limits_name_.c_str());
}

int IkTool::fk(const cli::Args& args) const {
  const kin::Joints q = joints(args.numbers("joints", 6, "q1,...,q6 [rad]"));
  const double depth = args.number_or("depth", 0.0);
  if (depth < 0.0 || depth > ik_.chain().tool_length()) {
    throw cli::UsageError("--depth: expected a depth from 0 to the tool length " + cli::num(ik_.chain().tool_length()) +
                          " m, found " + cli::num(depth));
  }
  print_fk(q, depth);
  return 0;
}

void IkTool::print_ik(const kin::TwoPointTarget& t, const kin::IkResult& r) const {
  kin::ChainState s;
  ik_.chain().forward(r.q, t.depth, s);
  if (json_) {
    cli::JsonObject o;
    o.field("status", std::string(kin::to_string(r.status)))
        .field("reason", std::string(kin::to_string(r.reason)))
        .field("limits", limits_name_)
        .vec("joints", r.q)
        .field("iterations", r.iterations)
        .field("attempts", r.attempts)
        .field("depth_m", t.depth);
    add_pose(o, s);
    o.vec("target_tip", t.tip)
        .vec("entry", t.shaft_point)
        .field("tip_error_m", r.tip_error)
        .field("shaft_error_m", r.shaft_error)
        .field("rcm_error_m", r.rcm_error);
    std::printf("%s\n", o.str().c_str());
    return;
  }
  std::printf("status             %s", kin::to_string(r.status));
  if (r.reason != kin::IkReason::none) std::printf(" (%s)", kin::to_string(r.reason));
  std::printf("\nlimits             %s\n", limits_name_.c_str());
  std::printf("joints [rad]       %s\n", row(r.q.data(), 6).c_str());
  std::printf("iterations         %d (%d attempt%s)\n", r.iterations, r.attempts, r.attempts == 1 ? "" : "s");
  std::printf("depth [m]          %s\n", cli::num(t.depth).c_str());
  std::printf("tip [m]            %s\n", row(s.tip.data(), 3).c_str());
  std::printf("shaft point [m]    %s\n", row(s.shaft_point.data(), 3).c_str());
  std::printf("flange [m]         %s\n", row(s.flange_position.data(), 3).c_str());
  std::printf("tip error [m]      %.3g\n", r.tip_error);
  std::printf("rcm error [m]      %.3g\n", r.rcm_error);
}

int IkTool::ik(const cli::Args& args) const {
  const kin::Vec3 tip = vec3(args.numbers("tip", 3, "x,y,z [m]"));
  const kin::Vec3 entry = vec3(args.numbers("entry", 3, "x,y,z [m]"));
  const auto t = kin::TwoPointTarget::through_entry(tip, entry);
  const kin::IkResult r =
      args.value("seed") ? ik_.solve(t, joints(args.numbers("seed", 6, "q1,...,q6 [rad]"))) : ik_.solve_cold(t);
  print_ik(t, r);
  return r.usable() ? 0 : 1;
}

int IkTool::fk_batch(std::istream& in) const {
  const auto rows = read_rows(in, 6, 7, "q1,...,q6[,depth]");
  std::printf(
      "q1,q2,q3,q4,q5,q6,depth_m,flange_x,flange_y,flange_z,tip_x,tip_y,tip_z,"
      "shaft_x,shaft_y,shaft_z,within_limits\n");
  kin::ChainState s;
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

int IkTool::ik_batch(std::istream& in) const {
  const auto rows = read_rows(in, 6, 12, "tx,ty,tz,ex,ey,ez[,q1,...,q6]");
  std::printf("status,reason,q1,q2,q3,q4,q5,q6,iterations,tip_error_m,rcm_error_m\n");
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
    std::printf("%s,%s,%s,%d,%.6g,%.6g\n", kin::to_string(r.status), kin::to_string(r.reason), row(r.q.data(), 6, ",").c_str(),
                r.iterations, r.tip_error, r.rcm_error);
  }
  return all_ok ? 0 : 1;
}

}  // namespace pcnl::tools
