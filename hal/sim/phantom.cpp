#include "hal/sim/phantom.hpp"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace pcnl::hal::sim {

namespace {

using kin::Mat3;
using kin::Vec3;

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (int i = 0; i < 16; ++i) {
    const Vec3 v(g(rng), g(rng), g(rng));
    if (v.norm() > 1e-6) return v.normalized();
  }
  return Vec3::UnitZ();
}

/// A unit vector ⟂ u: the base (or flange) x projected off u, y when x is near u.
Vec3 perpendicular(const Vec3& u) {
  const Vec3 ref = std::abs(u.x()) > 0.9 ? Vec3::UnitY() : Vec3::UnitX();
  return (ref - ref.dot(u) * u).normalized();
}

}  // namespace

PhantomTruth draw_phantom(const config::PhantomConfig& cfg, const kin::ToolFrame& design, const Vec3& centre) {
  std::mt19937_64 rng(cfg.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  PhantomTruth t;
  const Vec3 axis = random_unit(rng);
  const double angle = cfg.max_rotation * u01(rng);
  const Mat3 r = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  const Vec3 shift = random_unit(rng) * cfg.max_translation * std::cbrt(u01(rng));
  // Placed nominally (p_n = P·p + t_P), then turned about the placed centre and shifted:
  // p_base = R·(p_n − c_n) + c_n + shift (nominal: P = I, t_P = 0).
  const Mat3& pr = cfg.placement_rotation;
  const Vec3 cn = pr * centre + cfg.placement_translation;
  t.base_from_image = reg::Rigid{r * pr, r * (cfg.placement_translation - cn) + cn + shift};
  // The real tool: the tip off by tool_error in a random direction, the axis turned about a
  // random direction ⟂ to it.
  t.tool = design;
  t.tool.tip_in_flange = design.tip_in_flange + cfg.tool_error * random_unit(rng);
  const Vec3 u = design.axis_in_flange.normalized();
  const Vec3 p = perpendicular(u);
  const double phi = 2.0 * M_PI * u01(rng);
  const Vec3 turn_axis = Eigen::AngleAxisd(phi, u) * p;
  t.tool.axis_in_flange = (Eigen::AngleAxisd(cfg.tool_axis_error, turn_axis) * u).normalized();
  const Vec3 x = design.x_in_flange - design.x_in_flange.dot(t.tool.axis_in_flange) * t.tool.axis_in_flange;
  t.tool.x_in_flange = x.norm() > 1e-6 ? x.normalized() : perpendicular(t.tool.axis_in_flange);
  t.divot = cfg.divot;
  return t;
}

bool touch_joints(const PhantomTruth& truth, const OracleRobot& robot, const Vec3& point_base, const Vec3& approach_base,
                  double tilt_a, double tilt_b, std::mt19937_64& rng, double touch_error_rms, kin::Joints& q) {
  if (!point_base.allFinite() || !approach_base.allFinite() || approach_base.norm() < 1e-9) return false;
  kin::ChainParams chain = robot.chain;
  chain.has_frame = true;
  chain.frame = truth.tool;
  kin::IkParams ik = robot.ik;
  ik.tolerance = 1e-11;
  ik.degraded_tolerance = 1e-11;
  ik.max_iterations = std::max(ik.max_iterations, 200);
  ik.polish_iterations = std::max(ik.polish_iterations, 50);
  const kin::RcmIk solver(chain, robot.limits, ik);

  const Vec3 a = approach_base.normalized();
  const Vec3 e1 = perpendicular(a), e2 = a.cross(e1);
  const Vec3 tilted = Eigen::AngleAxisd(tilt_b, e2) * (Eigen::AngleAxisd(tilt_a, e1) * a);
  std::normal_distribution<double> g(0.0, 1.0);
  const double sigma = touch_error_rms / std::sqrt(3.0);
  const Vec3 tip = point_base + sigma * Vec3(g(rng), g(rng), g(rng));
  const double depth = 0.5 * chain.tool.length;
  const kin::IkResult r = solver.solve_cold({tip, tip + depth * tilted, depth});
  if (r.status != kin::IkStatus::converged || !robot.limits.contains(r.q)) return false;

  kin::Joints reported = r.q;
  if (robot.repeatability > 0) {
    // The arm reports the flange δ off where it is: both task points move by δ.
    const Vec3 d = robot.repeatability * Vec3(g(rng), g(rng), g(rng));
    kin::ChainState s;
    solver.chain().forward(r.q, depth, s);
    kin::Jacobian j;
    kin::Chain::jacobian(s, j);
    kin::TaskVec dx;
    dx << d, d;
    const Eigen::JacobiSVD<kin::Jacobian> svd(j, Eigen::ComputeFullU | Eigen::ComputeFullV);
    reported += svd.solve(dx);
  }
  q = reported;
  return true;
}

void pivot_tilt(int k, int n, double& tilt_a, double& tilt_b, double cone) {
  const double phi = 2.0 * M_PI * k / std::max(n, 1);
  tilt_a = cone * std::cos(phi);
  tilt_b = cone * std::sin(phi);
}

bool pivot_joints(const PhantomTruth& truth, const OracleRobot& robot, int k, int n, std::mt19937_64& rng, double touch_error_rms,
                  kin::Joints& q, double advance) {
  if (n < 1 || k < 0 || k >= n) return false;
  double a = 0, b = 0;
  pivot_tilt(k, n, a, b);
  PhantomTruth slid = truth;
  slid.tool.tip_in_flange += advance * truth.tool.axis_in_flange;
  return touch_joints(slid, robot, truth.divot, Vec3::UnitZ(), a, b, rng, touch_error_rms, q);
}

}  // namespace pcnl::hal::sim
