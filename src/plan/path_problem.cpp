#include "src/plan/path_problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "src/plan/bspline.hpp"
#include "src/plan/path_bound.hpp"

namespace pcnl::plan {

namespace {

constexpr double kMm = 1e-3;
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kStretchCap = 0.1;     // [m] a tangent (nearly) parallel to the skin
constexpr double kMinClearance = 1e-4;  // [m] φ's pole is clipped here
constexpr double kCullSlack = 1e-6;     // [m] metrics_of's bound, kept this far below the exact
// 4-point Gauss–Legendre on [-1, 1].
constexpr double kGx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526};
constexpr double kGw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538};

const char* kConstraints[kPathConstraints] = {"clearance",   "curvature",      "entry stretch",
                                              "entry angle", "under the skin", "calyx approach"};

double bounding_radius(const safety::ConvexRegion& r, const Vec3& c) {
  using safety::Shape;
  switch (r.shape) {
    case Shape::sphere: return r.radius;
    case Shape::box: return r.half_extents.norm();
    case Shape::capsule: return 0.5 * (r.p1 - r.p0).norm() + r.radius;
    case Shape::cylinder: return std::hypot(0.5 * (r.p1 - r.p0).norm(), r.radius);
    case Shape::ellipsoid: return r.half_extents.maxCoeff();
    case Shape::hull: {
      double m = 0;
      for (int i = 0; i < r.hull_count; ++i) m = std::max(m, (Vec3(r.hull[i][0], r.hull[i][1], r.hull[i][2]) - c).norm());
      return m;
    }
  }
  return 1.0;
}

Vec3 middle(const safety::ConvexRegion& r) {
  using safety::Shape;
  return r.shape == Shape::capsule || r.shape == Shape::cylinder ? Vec3(0.5 * (r.p0 + r.p1)) : r.center;
}

double angle(const Vec3& a, const Vec3& b) {
  const double na = a.norm(), nb = b.norm();
  if (na < 1e-15 || nb < 1e-15) return 0.0;
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// Accumulates the objectives and constraints over weighted samples (C, C′, C″).
struct Sweep {
  const PathProblem& pp;
  const Scenario& s;
  Vec3 E;
  double f[kPathObjectives] = {0, 0, 0, 0};
  double kappa_max = 0, stretch = 0, slack = 1e300, above = -1e300, closest = 1e300;
  int closest_k = -1;

  /// `imaged`: the tool's clearance beyond ψ's margins [m], in the proximity only (not a structure).
  void add(const Vec3& C, const Vec3& D1, const Vec3& D2, double w, const std::vector<double>& clearances,
           double imaged = HUGE_VAL) {
    const double speed = D1.norm();
    const double kappa = speed > 1e-15 ? D1.cross(D2).norm() / (speed * speed * speed) : 0.0;
    const double ds = w * speed;
    f[0] += kappa * kappa * ds;
    f[3] += ds;
    kappa_max = std::max(kappa_max, kappa);
    double cmin = std::min(1e300, imaged);
    for (std::size_t k = 0; k < clearances.size(); ++k) {
      const double c = clearances[k];
      if (c < cmin) cmin = c;
      if (c < closest) closest = c, closest_k = static_cast<int>(k);
    }
    const double di = s.planner.influence;
    if (cmin < di) {
      const double q = di / std::max(cmin, kMinClearance) - 1.0;
      f[1] += q * q * ds;
    }
    // The skin plane through E, parallel to the patch: the patch itself for a convex scenario
    // (its entries lie on it), the tangent plane at the entry for a patch fitted on an imaged,
    // curved skin (E on the skin may lie a few mm off the fitted plane).
    above = std::max(above, (C - E).dot(s.skin.normal));
    // The straight tool tangent to the path at C: where it crosses the skin plane.
    const Vec3& n = s.skin.normal;
    const double dn = D1.dot(n);
    double delta = kStretchCap;
    if (dn < -std::cos(85 * kDeg) * speed) {
      const Vec3 X = C - ((C - E).dot(n) / dn) * D1;
      delta = std::min((X - E).norm(), kStretchCap);
    }
    stretch = std::max(stretch, delta);
  }
};

}  // namespace

const char* constraint_name(int k) { return k >= 0 && k < kPathConstraints ? kConstraints[k] : "?"; }

PathProblem::PathProblem(const Scenario& s, int entry, int target, const PlannerSettings& settings,
                         const reg::Rigid& scenario_from_image)
    : s_(s), set_(settings), entry_(entry), target_(target), m_(settings.control_points) {
  if (target < 0 || target >= static_cast<int>(s.targets.size())) throw std::invalid_argument("path problem: no such target");
  if (entry >= static_cast<int>(s.entries.size())) throw std::invalid_argument("path problem: no such entry");
  if (m_ < 3 || m_ > 5) throw std::invalid_argument("path problem: 3 to 5 free control points");
  if (set_.samples < 4 || set_.samples % 4 != 0) throw std::invalid_argument("path problem: samples must be a multiple of 4");
  goal_ = s.targets[static_cast<std::size_t>(target)].position;
  nctrl_ = m_ + 2;
  nv_ = (entry < 0 ? 2 : 0) + 3 * m_;
  for (std::size_t k = 0; k < s.structures.size(); ++k) {
    const Structure& st = s.structures[k];
    if (!st.obstacle || st.imaged) continue;  // imaged: in ψ, no region
    const Vec3 c = middle(st.region);
    Obstacle o{
        &st.region, static_cast<int>(k),         c,  bounding_radius(st.region, c) + s.tool.radius + set_.influence, st.margin,
        false,      Eigen::Matrix3d::Identity(), 0.0};
    if (st.region.shape == safety::Shape::ellipsoid) {
      o.ellipsoid = true;
      o.to_unit = st.region.half_extents.cwiseInverse().asDiagonal() * st.region.rotation.transpose();
      o.a_min = st.region.half_extents.minCoeff();
    }
    obstacles_.push_back(o);
  }
  if (s.sdf && s.safety_field >= 0) {
    const kin::Mat3& R = scenario_from_image.rotation;
    const Vec3& t = scenario_from_image.translation;
    psi_.emplace(*s.sdf, s.safety_field, R, t);  // refuses an index out of range
    const anatomy::SdfField& psi = s.sdf->fields[static_cast<std::size_t>(s.safety_field)];
    if (psi.role != anatomy::FieldRole::safety || psi.rounding != anatomy::Rounding::floor) {
      throw std::invalid_argument("path problem: field " + psi.name +
                                  " is not a floor-rounded safety field (its values would not bound the clearance)");
    }
    for (std::size_t f = 0; f < s.sdf->fields.size(); ++f) {
      if (s.sdf->fields[f].role != anatomy::FieldRole::obstacle) continue;
      int holder = -1;
      for (std::size_t k = 0; k < s.structures.size() && holder < 0; ++k) {
        if (s.structures[k].imaged && s.structures[k].field == static_cast<int>(f)) holder = static_cast<int>(k);
      }
      classes_.push_back({anatomy::SdfLookup(*s.sdf, static_cast<int>(f), R, t), holder});
    }
  }
  // The basis functions at the quadrature nodes, from the B-spline itself (linearity).
  const int ns = set_.samples, groups = ns / 4;
  B0_.resize(ns, nctrl_), B1_.resize(ns, nctrl_), B2_.resize(ns, nctrl_), w_.resize(ns);
  std::vector<double>& u = u_;
  u.resize(static_cast<std::size_t>(ns));
  for (int g = 0; g < groups; ++g) {
    for (int i = 0; i < 4; ++i) {
      const double a = static_cast<double>(g) / groups, b = static_cast<double>(g + 1) / groups;
      u[static_cast<std::size_t>(4 * g + i)] = 0.5 * (a + b) + 0.5 * (b - a) * kGx[i];
      w_[4 * g + i] = 0.5 * (b - a) * kGw[i];
    }
  }
  for (int j = 0; j < nctrl_; ++j) {
    std::vector<Vec3> unit(static_cast<std::size_t>(nctrl_), Vec3::Zero());
    unit[static_cast<std::size_t>(j)] = Vec3::UnitX();
    const BSpline basis(unit);
    for (int k = 0; k < ns; ++k) {
      B0_(k, j) = basis.point(u[static_cast<std::size_t>(k)]).x();
      B1_(k, j) = basis.d1(u[static_cast<std::size_t>(k)]).x();
      B2_(k, j) = basis.d2(u[static_cast<std::size_t>(k)]).x();
    }
  }
}

opt::Problem PathProblem::problem() const {
  opt::Problem p;
  p.variables = nv_, p.objectives = kPathObjectives, p.constraints = kPathConstraints;
  if (entry_ < 0) p.lower = {-s_.skin.half_u, -s_.skin.half_v}, p.upper = {s_.skin.half_u, s_.skin.half_v};
  const double along = 0.45 / (m_ + 1), r = set_.corridor_radius;
  for (int i = 0; i < m_; ++i) {
    p.lower.insert(p.lower.end(), {-along, -r, -r});
    p.upper.insert(p.upper.end(), {along, r, r});
  }
  p.evaluate = [this](const double* x, double* f, double* g) { evaluate(x, f, g); };
  return p;
}

std::vector<double> PathProblem::straight() const { return std::vector<double>(static_cast<std::size_t>(nv_), 0.0); }

Vec3 PathProblem::decode(const double* x, Ctrl& P) const {
  Vec3 E;
  int k = 0;
  if (entry_ < 0) {
    E = s_.skin.center + x[0] * s_.skin.u_axis + x[1] * s_.skin.v_axis;
    k = 2;
  } else {
    E = s_.entries[static_cast<std::size_t>(entry_)].position;
  }
  const Vec3 axis = goal_ - E;
  const Vec3 a = axis.normalized();
  Vec3 e1 = a.cross(s_.skin.normal);
  if (e1.norm() < 1e-6) e1 = a.cross(Vec3::UnitX());
  e1.normalize();
  const Vec3 e2 = a.cross(e1);
  P.row(0) = E.transpose();
  for (int i = 1; i <= m_; ++i) {
    const double t = static_cast<double>(i) / (m_ + 1) + x[k];
    P.row(i) = (E + t * axis + x[k + 1] * e1 + x[k + 2] * e2).transpose();
    k += 3;
  }
  P.row(m_ + 1) = goal_.transpose();
  return E;
}

std::vector<Vec3> PathProblem::control_points(const double* x) const {
  Ctrl P;
  decode(x, P);
  std::vector<Vec3> out;
  for (int i = 0; i < nctrl_; ++i) out.push_back(P.row(i).transpose());
  return out;
}

double PathProblem::clearance(const Obstacle& o, const Vec3& p) const {
  const double dc = (p - o.center).norm();
  const double lower = dc - (o.cull - set_.influence);  // − bounding radius − tool radius
  if (dc >= o.cull) return lower;                       // ≥ influence: beyond any margin and φ
  if (o.ellipsoid) {
    // For q on the ellipsoid |A⁻¹(q − c)| = 1, so |p − q| ≥ a_min·(|A⁻¹(p − c)| − 1): a much
    // tighter bound than the bounding sphere's for an elongated organ.
    const double e = o.a_min * ((o.to_unit * (p - o.center)).norm() - 1.0) - s_.tool.radius;
    if (e >= set_.influence) return e;
  }
  return safety::distance(*o.region, p) - s_.tool.radius;
}

double PathProblem::clearance_bound(const Obstacle& o, const Vec3& p) const {
  const double sphere = (p - o.center).norm() - (o.cull - set_.influence);
  if (!o.ellipsoid) return sphere;
  return std::max(sphere, o.a_min * ((o.to_unit * (p - o.center)).norm() - 1.0) - s_.tool.radius);
}

double PathProblem::lower_of(const anatomy::SdfSample& q) const {
  return q.inside ? q.c_lo - s_.tool.radius / kMm : -kOutsideMm;
}

double PathProblem::psi_lower(const Vec3& p) const { return lower_of(psi_->sample(p)); }

double PathProblem::proximity_of(const anatomy::SdfSample& q) const {
  return q.inside ? q.d_nom * kMm - s_.tool.radius : 0.0;
}

CertifiedMinimum PathProblem::certify(const Vec3* ctrl, int n, const std::vector<CurveSample>& cs) const {
  const double speed = hodograph_bound(ctrl, n) / kMm;  // [mm per unit u]
  return certified_minimum(cs.data(), static_cast<int>(cs.size()), speed,
                           [&](double u) { return psi_lower(curve_point(ctrl, n, u)); });
}

CertifiedMinimum PathProblem::imaged_certificate(const double* x) const {
  if (!psi_) return {};
  Ctrl P;
  const Vec3 E = decode(x, P);
  std::vector<CurveSample> cs{{0.0, psi_lower(E)}};
  for (int k = 0; k < set_.samples; ++k) {
    cs.push_back({u_[static_cast<std::size_t>(k)], psi_lower((B0_.row(k) * P.topRows(nctrl_)).transpose())});
  }
  cs.push_back({1.0, psi_lower(goal_)});
  const std::vector<Vec3> ctrl = control_points(x);
  return certify(ctrl.data(), nctrl_, cs);
}

void PathProblem::evaluate(const double* x, double* f, double* g) const {
  Ctrl P;
  const Vec3 E = decode(x, P);
  Sweep sw{*this, s_, E};
  // Fixed buffers for the per-obstacle clearances and ψ's samples: no allocation in the loop.
  thread_local std::vector<double> cl;
  thread_local std::vector<CurveSample> cs;
  cl.resize(obstacles_.size());
  if (psi_) {
    cs.resize(static_cast<std::size_t>(set_.samples) + 2);
    cs.front() = {0.0, psi_lower(E)};
    cs.back() = {1.0, psi_lower(goal_)};
  }
  // Clearance changes at most as fast as the tip moves, so between samples h apart it can dip
  // by at most h/2 below the samples': the margin is required with that much to spare, which
  // makes the sparse check conservative (the dense metrics() then confirm it).
  Vec3 prev = E;
  double gap = 0;
  for (int k = 0; k < set_.samples; ++k) {
    Vec3 C = Vec3::Zero(), D1 = Vec3::Zero(), D2 = Vec3::Zero();
    for (int j = 0; j < nctrl_; ++j) {
      const Vec3 pj = P.row(j).transpose();
      C += B0_(k, j) * pj, D1 += B1_(k, j) * pj, D2 += B2_(k, j) * pj;
    }
    gap = std::max(gap, (C - prev).norm());
    prev = C;
    for (std::size_t o = 0; o < obstacles_.size(); ++o) {
      cl[o] = clearance(obstacles_[o], C);
      sw.slack = std::min(sw.slack, cl[o] - obstacles_[o].margin);
    }
    double imaged = HUGE_VAL;
    if (psi_) {
      const anatomy::SdfSample q = psi_->sample(C);
      cs[static_cast<std::size_t>(k) + 1] = {u_[static_cast<std::size_t>(k)], lower_of(q)};
      imaged = proximity_of(q);
    }
    sw.add(C, D1, D2, w_[k], cl, imaged);
  }
  gap = std::max(gap, (goal_ - prev).norm());
  sw.slack -= 0.5 * gap;
  if (psi_) {
    Vec3 pts[kMaxCtrl];
    for (int j = 0; j < nctrl_; ++j) pts[j] = P.row(j).transpose();
    sw.slack = std::min(sw.slack, certify(pts, nctrl_, cs).value * kMm);
  }
  f[0] = sw.f[0], f[1] = sw.f[1], f[3] = sw.f[3];
  f[2] = 0.5 * s_.skin.stiffness * sw.stretch * sw.stretch;
  const Vec3 first = (P.row(1) - P.row(0)).transpose(), last = (P.row(m_ + 1) - P.row(m_)).transpose();
  const Target& tg = s_.targets[static_cast<std::size_t>(target_)];
  g[0] = obstacles_.empty() && !psi_ ? -1.0 : -sw.slack / kMm;
  g[1] = sw.kappa_max / s_.tool.max_curvature - 1.0;
  g[2] = (sw.stretch - s_.skin.max_stretch) / kMm;
  g[3] = (angle(first, -s_.skin.normal) - s_.skin.max_entry_angle) / kDeg;
  g[4] = sw.above / kMm;
  g[5] = tg.has_approach ? (angle(last, tg.approach_axis) - tg.max_approach_angle) / kDeg : -1.0;
}

PathMetrics PathProblem::metrics(const double* x, int dense) const { return metrics_of(control_points(x), dense); }

PathMetrics PathProblem::metrics_of(const std::vector<Vec3>& ctrl, int dense, Cull cull) const {
  if (ctrl.size() < 4) throw std::invalid_argument("path metrics: expected at least 4 control points");
  const BSpline c(ctrl);
  const Vec3 E = ctrl.front();
  Sweep sw{*this, s_, E};
  std::vector<double> cl(s_.structures.size(), 1e300);
  const int groups = std::max(1, dense / 4);
  std::vector<CurveSample> cs;  // ψ's samples, u = 0 and 1 included
  int outside = 0;
  auto psi_sample = [&](double u, const Vec3& p) {
    const anatomy::SdfSample q = psi_->sample(p);
    outside += q.inside ? 0 : 1;
    cs.push_back({u, lower_of(q)});
    return q;
  };
  if (psi_) psi_sample(0.0, E);
  for (int gi = 0; gi < groups; ++gi) {
    for (int i = 0; i < 4; ++i) {
      const double a = static_cast<double>(gi) / groups, b = static_cast<double>(gi + 1) / groups;
      const double u = 0.5 * (a + b) + 0.5 * (b - a) * kGx[i], w = 0.5 * (b - a) * kGw[i];
      const Vec3 C = c.point(u);
      for (const Obstacle& o : obstacles_) {
        double& ck = cl[static_cast<std::size_t>(o.structure)];
        // The bound, less a micrometre for the exact routines' rounding, stands in for the
        // distance where it is past every threshold the distance is compared with in Sweep::add.
        const double lb = cull == Cull::bounded ? clearance_bound(o, C) - kCullSlack : -HUGE_VAL;
        if (lb >= set_.influence && lb >= sw.closest && lb - o.margin >= sw.slack) {
          ck = lb;
          continue;
        }
        ck = safety::distance(*o.region, C) - s_.tool.radius;
        sw.slack = std::min(sw.slack, ck - o.margin);
      }
      double imaged = HUGE_VAL, nearest = HUGE_VAL;
      int nearest_k = -1;
      if (psi_) {
        const anatomy::SdfSample q = psi_sample(u, C);
        imaged = proximity_of(q);
        for (const ClassField& cf : classes_) {
          const anatomy::SdfSample d = cf.lookup.sample(C);
          const double clear = d.d_nom * kMm - s_.tool.radius;  // the tool's surface to the class, no margin
          if (d.inside && clear < nearest) nearest = clear, nearest_k = cf.structure;
        }
      }
      sw.add(C, c.d1(u), c.d2(u), w, cl, imaged);
      if (nearest < sw.closest) sw.closest = nearest, sw.closest_k = nearest_k;
    }
  }
  if (psi_) {
    psi_sample(1.0, ctrl.back());
    sw.slack = std::min(sw.slack, certify(ctrl.data(), static_cast<int>(ctrl.size()), cs).value * kMm);
  }
  const bool guarded = !obstacles_.empty() || psi_.has_value();
  PathMetrics m;
  m.bending_energy = sw.f[0];
  m.max_curvature = sw.kappa_max;
  m.proximity = sw.f[1];
  m.length = sw.f[3];
  m.closest_approach = sw.closest < 1e300 ? sw.closest : HUGE_VAL;
  m.closest_structure = sw.closest_k;
  m.min_margin_slack = sw.slack;
  m.outside_samples = outside;
  m.entry_stretch = sw.stretch;
  m.entry_strain = 0.5 * s_.skin.stiffness * sw.stretch * sw.stretch;
  m.entry_angle = angle(ctrl[1] - ctrl[0], -s_.skin.normal);
  const Target& tg = s_.targets[static_cast<std::size_t>(target_)];
  m.approach_angle = tg.has_approach ? angle(ctrl.back() - ctrl[ctrl.size() - 2], tg.approach_axis) : 0.0;
  m.constraints = {guarded ? -sw.slack / kMm : -1.0,
                   sw.kappa_max / s_.tool.max_curvature - 1.0,
                   (sw.stretch - s_.skin.max_stretch) / kMm,
                   (m.entry_angle - s_.skin.max_entry_angle) / kDeg,
                   sw.above / kMm,
                   tg.has_approach ? (m.approach_angle - tg.max_approach_angle) / kDeg : -1.0};
  for (double v : m.constraints) m.violation += std::max(0.0, v);
  m.feasible = m.violation == 0.0;
  return m;
}

}  // namespace pcnl::plan
