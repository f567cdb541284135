// The access-path problem of specs/path-planning.md as an NSGA-II problem.
//
// The path is a clamped cubic B-spline from the entry E to the target G. Decision variables:
// optionally the entry as (u, v) on the skin patch, then for each of m free interior control
// points (3..5) its position along EG (within half a spacing of uniform) and its two lateral
// offsets (within the corridor radius). All zeros of the offsets is the straight segment EG.
//
// Objectives (minimised):
//   0 smoothness  ∫κ² ds [1/m]: the tool's elastic energy over EI/2;
//   1 proximity   ∫ φ(c(s)) ds [m], c the clearance between the tool's surface and the nearest
//                 obstacle, φ(c) = (d_i / c − 1)² for c < d_i (the influence distance), else 0:
//                 time spent near obstacles weighs, not only the single closest point;
//   2 entry strain ½·k_s·δ² [J], δ the largest distance, along the path, between E and where a
//                 straight tool tangent to the path at its tip crosses the skin plane (the skin
//                 is stretched that far);
//   3 length       ∫|C′| du [m].
// Constraints (≤ 0 is satisfied; scaled so 1 is a millimetre, a degree, or 100 % of κ_max):
//   0 clearance ≥ the structure's margin on every sample, plus half the largest gap between
//     samples (clearance is 1-Lipschitz along the path, so the margin then holds everywhere);  1 κ ≤ κ_max;  2 δ ≤ max stretch;
//   3 entry angle ≤ max;  4 the path stays under the skin;  5 arrival angle into a calyx.
// Integrals use composite 4-point Gauss–Legendre on `samples` nodes; the B-spline's basis at the
// nodes is computed once, so an evaluation is small matrix products plus distance queries with
// a bounding-sphere cull. metrics() re-checks one path densely for the report, and metrics_of()
// a path file's control points at load (path_file.cpp).
//
// Imaged anatomy (specs/imaging-anatomy.md §4.6; a scenario with `sdf` and `safety_field` ≥ 0;
// it may have convex structures too, and every figure is then the minimum over both):
//   - ψ = min over obstacle classes of (φ_c − m_c) [mm], margins folded in, is queried through
//     anatomy::SdfLookup in the scenario's frame (image frame unless `scenario_from_image` says
//     otherwise: p_scn = R·(10⁻³ p_LPS) + t, SI). Imaged structures have no region: they are not
//     in the convex list.
//   - constraint 0 on ψ: L = c_lo(ψ) − r at the quadrature nodes and at u = 0 and 1 (E and G),
//     the certified minimum m of path_bound.hpp (Lipschitz bound with the hodograph's speed bound,
//     arcs below 0 bisected ≤ 6 levels unless a sample already misses); g0 = −m [mm], or the
//     convex g0 if that is larger. A sample outside the SDF's node hull (inside = false) is not
//     clear: L = −kOutsideMm, a violation larger than any depth inside an obstacle can give (ψ ≥
//     −64 mm − margin), so a path leaving the ROI ranks below every path crossing an obstacle.
//     The scenario's entry patch and targets lie inside the ROI (the importer crops it so).
//   - objective 1 on ψ: c = d_nom(ψ) − r, the nominal clearance of the tool beyond the margin;
//     so for an imaged obstacle the influence distance counts from the structure grown by its
//     margin (the surface the constraint keeps the tool outside), for a convex one from the
//     structure itself, as before; they agree for a zero margin. Outside the ROI c = 0.
//   - the target is treated as in the convex version: no exception near it; G is a sample like
//     any other, so a target closer to an obstacle than its margin admits no feasible path (the
//     scenario loader refuses such targets).
//   - metrics: the certified slack on the dense samples (min_margin_slack = min(convex, m)); the
//     closest approach keeps its meaning, tool surface to the nearest obstacle without margin:
//     min over the obstacle class fields (role obstacle) of d_nom − r; closest_structure is the
//     first structure whose `field` is the class field that gave it (−1 if none).
#pragma once

#include <array>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "src/anatomy/sdf_lookup.hpp"
#include "src/opt/nsga2.hpp"
#include "src/plan/path_bound.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/rigid.hpp"

namespace pcnl::plan {

inline constexpr int kPathObjectives = 4;
inline constexpr int kPathConstraints = 6;
const char* constraint_name(int k);  ///< "clearance", "curvature", ...
/// [mm] L of a sample outside the SDF's node hull (not clear; see above).
inline constexpr double kOutsideMm = 100.0;

struct PathMetrics {
  double bending_energy = 0;    ///< ∫κ² ds [1/m]
  double max_curvature = 0;     ///< [1/m]
  double proximity = 0;         ///< objective 1 [m]
  double closest_approach = 0;  ///< [m] tool surface to the nearest obstacle
  int closest_structure = -1;   ///< index into Scenario::structures
  double min_margin_slack = 0;  ///< [m] smallest (clearance − margin) over obstacles (ψ: certified)
  int outside_samples = 0;      ///< dense samples outside the SDF's node hull (each one violates)
  double entry_stretch = 0;     ///< δ [m]
  double entry_strain = 0;      ///< ½·k_s·δ² [J]
  double entry_angle = 0;       ///< [rad] first direction vs the inward normal
  double approach_angle = 0;    ///< [rad] arrival vs the calyx axis (0 without one)
  double length = 0;            ///< [m]
  double violation = 0;         ///< Σ max(0, g)
  bool feasible = false;
  std::array<double, kPathConstraints> constraints{};  ///< g, ≤ 0 satisfied (units as above)
};

class PathProblem {
 public:
  /// entry < 0: the planner chooses the entry on the skin patch. `scenario_from_image`
  /// (T_scenario←image, SI) places the SDF's image frame in the scenario's frame: identity for a
  /// scenario in the image frame (as loaded), a registration for a copy moved to the base frame.
  /// Throws std::invalid_argument for bad indices or settings or a safety_field that is not a
  /// floor-rounded field of role safety, anatomy::SdfError for a safety_field out of range or a
  /// transform that is not rigid.
  PathProblem(const Scenario& s, int entry, int target, const PlannerSettings& settings,
              const reg::Rigid& scenario_from_image = {});

  int variables() const { return nv_; }
  /// Bounds, the evaluation, and the straight segment as a seed.
  opt::Problem problem() const;
  std::vector<double> straight() const;

  /// E, P1..Pm, G [m].
  std::vector<Vec3> control_points(const double* x) const;
  const Vec3& target_point() const { return goal_; }

  /// Thread-safe; no allocation after a thread's first call.
  void evaluate(const double* x, double* f, double* g) const;

  /// The same quantities with `dense` uniform samples (closest approach by exact distances to
  /// every obstacle), for the surgeon's table.
  PathMetrics metrics(const double* x, int dense = 2000) const;
  /// The same from the control points E, P1..Pm, G themselves (a loaded path file is re-checked
  /// with this: the very code that computed its stored figures). E and G are taken as given.
  /// Cull::bounded skips a structure's exact distance at a sample where its lower bound already
  /// shows it cannot change any figure (beyond the influence distance, no closer than the closest
  /// approach so far, no less slack than the least so far): the result is identical to
  /// Cull::none's, which computes every distance (the reference the tests compare with).
  enum class Cull { bounded, none };
  PathMetrics metrics_of(const std::vector<Vec3>& ctrl, int dense = 2000, Cull cull = Cull::bounded) const;

  /// ψ's certified minimum m [mm] as evaluate() computes it for x (value, bisection evaluations,
  /// deepest level), for reports and benchmarks (allocates); value +∞ without imaged anatomy.
  CertifiedMinimum imaged_certificate(const double* x) const;

  const Scenario& scenario() const { return s_; }
  bool free_entry() const { return entry_ < 0; }

 private:
  struct Obstacle {
    const safety::ConvexRegion* region;
    int structure;  ///< index into Scenario::structures
    Vec3 center;
    double cull;    ///< beyond this distance from center no sample can matter
    double margin;  ///< [m]
    bool ellipsoid;
    Eigen::Matrix3d to_unit;  ///< ellipsoid: diag(1/a)·Rᵀ, maps it onto the unit sphere
    double a_min;             ///< ellipsoid: its smallest semi-axis
  };
  static constexpr int kMaxCtrl = 7;
  using Ctrl = Eigen::Matrix<double, kMaxCtrl, 3>;
  Vec3 decode(const double* x, Ctrl& P) const;  ///< returns E
  /// Clearance of the tool at p to obstacle k (exact when it can matter, else a lower bound).
  double clearance(const Obstacle& o, const Vec3& p) const;
  /// A lower bound on that clearance: the bounding sphere's, and the ellipsoid's own.
  double clearance_bound(const Obstacle& o, const Vec3& p) const;
  double stretch_at(const Vec3& E, const Vec3& c, const Vec3& d) const;
  /// [mm] L = c_lo(ψ) − r of a ψ sample (at p), −kOutsideMm outside the ROI.
  double lower_of(const anatomy::SdfSample& q) const;
  double psi_lower(const Vec3& p) const;
  /// [m] the proximity's clearance d_nom(ψ) − r of a ψ sample, 0 outside the ROI (not clear).
  double proximity_of(const anatomy::SdfSample& q) const;
  /// The certified minimum over ψ's samples cs (u = 0 … 1) of the path with control points
  /// ctrl[0 … n−1] (bisection evaluates the spline itself).
  CertifiedMinimum certify(const Vec3* ctrl, int n, const std::vector<CurveSample>& cs) const;

  struct ClassField {
    anatomy::SdfLookup lookup;
    int structure;  ///< the first structure held by the field, −1 if none
  };

  const Scenario& s_;
  PlannerSettings set_;
  int entry_, target_, m_, nv_, nctrl_;
  Vec3 goal_;
  std::vector<Obstacle> obstacles_;
  // Basis at the quadrature nodes: row s is (N_j(u_s)) for each derivative order.
  Eigen::MatrixXd B0_, B1_, B2_;
  Eigen::VectorXd w_;  ///< Gauss–Legendre weights in u
  std::vector<double> u_;  ///< the quadrature nodes, ascending
  std::optional<anatomy::SdfLookup> psi_;  ///< ψ, when the scenario has imaged anatomy
  std::vector<ClassField> classes_;        ///< the obstacle class fields (metrics only)
};

}  // namespace pcnl::plan
