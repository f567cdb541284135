#include "src/plan/access.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

namespace pcnl::plan {

namespace {
constexpr double kShaft = 0.03;  // [m] outside the body the shaft point trails the tip on the axis

std::string mm(double m) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f mm", m * 1e3);
  return b;
}
}  // namespace

std::vector<kin::Vec3> resample_polyline(const std::vector<kin::Vec3>& p, double spacing) {
  std::vector<kin::Vec3> out;
  if (p.empty()) return out;
  out.push_back(p.front());
  double carry = 0.0;  // arc length since the last output point
  for (std::size_t i = 1; i < p.size(); ++i) {
    const kin::Vec3 a = p[i - 1], d = p[i] - p[i - 1];
    const double len = d.norm();
    double at = spacing - carry;
    while (at <= len) {
      out.push_back(a + d * (at / len));
      at += spacing;
    }
    carry = len - (at - spacing);
  }
  if ((out.back() - p.back()).norm() > 0.25 * spacing) out.push_back(p.back());
  else out.back() = p.back();
  return out;
}

namespace {

/// Outside the body: stand-off → entry along the axis, the shaft point trailing the tip.
void add_approach(AccessRoute& r, const AccessOptions& o) {
  const int outside = static_cast<int>(std::lround(o.standoff / o.spacing));
  for (int k = 0; k < outside; ++k) {
    RoutePoint p;
    p.s = k * o.spacing;
    p.tip = r.standoff + p.s * r.axis;
    p.target = {p.tip, p.tip - kShaft * r.axis, kShaft};
    r.route.push_back(p);
  }
}

/// The compensated target of an inside point `depth` deep, blended in from the rigid one;
/// updates the warm-start pose, the tract and the route's extremes.
void compensate(AccessRoute& r, RoutePoint& p, double depth, const bend::Compensator& comp, bend::BasePose& pose,
                std::vector<kin::Vec3>& tract, const AccessOptions& o) {
  tract.push_back(p.tip);
  const bend::Compensation c = comp.solve(p.tip, pose, tract.data(), static_cast<int>(tract.size()));
  if (!c.usable())
    throw std::runtime_error("bending compensation found no pose for the waypoint " + mm(depth) + " deep (" +
                             bend::to_string(c.status) + ", " + bend::to_string(c.reason) + ")");
  pose = c.pose;
  // Blend in from the rigid target over the first millimetres, where the deflection is
  // small but the compensated pose's tilt would be a step in the joints.
  const double w = std::min(1.0, depth / o.blend_depth);
  const kin::TwoPointTarget rigid = kin::TwoPointTarget::through_entry(p.tip, r.entry);
  const kin::TwoPointTarget comp_t = comp.ik_target(pose);
  p.target.tip = rigid.tip + w * (comp_t.tip - rigid.tip);
  p.target.shaft_point = rigid.shaft_point + w * (comp_t.shaft_point - rigid.shaft_point);
  p.target.depth = (p.target.tip - p.target.shaft_point).norm();
  p.deflection = w * (c.beam.tip - comp_t.tip);
  r.max_offset = std::max(r.max_offset, std::hypot(pose.o1, pose.o2));
  r.max_model_error = std::max(r.max_model_error, c.tip_error);
  r.max_deflection = std::max(r.max_deflection, p.deflection.norm());
}

/// Inside the body: along the path to the calyx (arc length calyx_s from the entry); the rest
/// is the navigation reference.
void add_inside(AccessRoute& r, const std::vector<kin::Vec3>& fine, double calyx_s, const kin::Vec3& skin_normal,
                const AccessOptions& o) {
  bend::EntryFrame ef;
  ef.puncture = r.entry;
  ef.skin_normal = skin_normal.normalized();
  ef.direction = r.axis;
  ef.u1 = r.axis.unitOrthogonal();
  std::unique_ptr<bend::Compensator> comp;
  if (o.model) comp = std::make_unique<bend::Compensator>(*o.model, ef, o.comp);
  r.compensated = comp != nullptr;
  std::vector<kin::Vec3> tract{r.entry};
  bend::BasePose pose;
  double s_in = 0.0;
  for (std::size_t i = 0; i < fine.size(); ++i) {
    if (i > 0) s_in += (fine[i] - fine[i - 1]).norm();
    if (s_in > calyx_s + 1e-9) {
      if (r.nav.empty()) r.nav.push_back(r.route.back().tip);
      r.nav.push_back(fine[i]);
      continue;
    }
    RoutePoint p;
    p.s = o.standoff + s_in;
    p.tip = fine[i];
    p.inside = i > 0;
    const double depth = (p.tip - r.entry).norm();
    if (depth < 1e-3) p.target = {p.tip, p.tip - kShaft * r.axis, kShaft};
    else if (comp) compensate(r, p, depth, *comp, pose, tract, o);
    else p.target = kin::TwoPointTarget::through_entry(p.tip, r.entry);
    r.route.push_back(p);
  }
  if (r.nav.empty()) r.nav = {r.route.back().tip, r.stone};
}

/// Reach: cold at the stand-off pose, then warm along the route as the loop will.
void check_reach(AccessRoute& r, const kin::RcmIk& ik, const AccessOptions& o) {
  const kin::IkResult cold = ik.solve_cold(r.route.front().target);
  if (!cold.usable())
    throw std::runtime_error(std::string("the arm cannot reach the stand-off pose ") + mm(o.standoff) +
                             " above the entry point (" + kin::to_string(cold.reason) + ")");
  r.q_standoff = cold.q;
  kin::Joints q = cold.q;
  for (const RoutePoint& p : r.route) {
    const kin::IkResult w = ik.solve(p.target, q);
    if (!w.usable())
      throw std::runtime_error("the arm cannot follow the route at " + mm(p.s) + " from the stand-off point (" +
                               kin::to_string(w.reason) + ")");
    q = w.q;
  }
}

}  // namespace

AccessRoute prepare_access(const std::vector<kin::Vec3>& path, const kin::Vec3& skin_normal, const kin::RcmIk& ik,
                           const AccessOptions& o) {
  if (path.size() < 2) throw std::runtime_error("the access path needs at least two points");
  AccessRoute r;
  r.entry = path.front();
  r.stone = path.back();
  const std::vector<kin::Vec3> fine = resample_polyline(path, o.spacing);
  r.axis = (fine[std::min<std::size_t>(3, fine.size() - 1)] - fine[0]).normalized();
  r.standoff = r.entry - o.standoff * r.axis;

  // The calyx: back_off short of the stone along the path.
  double total = 0.0;
  for (std::size_t i = 1; i < fine.size(); ++i) total += (fine[i] - fine[i - 1]).norm();
  const double calyx_s = std::max(o.spacing, total - o.calyx_back_off);

  add_approach(r, o);
  add_inside(r, fine, calyx_s, skin_normal, o);
  check_reach(r, ik, o);
  return r;
}

}  // namespace pcnl::plan
