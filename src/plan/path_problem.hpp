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
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "src/opt/nsga2.hpp"
#include "src/plan/scenario.hpp"

namespace pcnl::plan {

inline constexpr int kPathObjectives = 4;
inline constexpr int kPathConstraints = 6;
const char* constraint_name(int k);  ///< "clearance", "curvature", ...

struct PathMetrics {
  double bending_energy = 0;    ///< ∫κ² ds [1/m]
  double max_curvature = 0;     ///< [1/m]
  double proximity = 0;         ///< objective 1 [m]
  double closest_approach = 0;  ///< [m] tool surface to the nearest obstacle
  int closest_structure = -1;   ///< index into Scenario::structures
  double min_margin_slack = 0;  ///< [m] smallest (clearance − margin) over obstacles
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
  /// entry < 0: the planner chooses the entry on the skin patch.
  PathProblem(const Scenario& s, int entry, int target, const PlannerSettings& settings);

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

  const Scenario& s_;
  PlannerSettings set_;
  int entry_, target_, m_, nv_, nctrl_;
  Vec3 goal_;
  std::vector<Obstacle> obstacles_;
  // Basis at the quadrature nodes: row s is (N_j(u_s)) for each derivative order.
  Eigen::MatrixXd B0_, B1_, B2_;
  Eigen::VectorXd w_;  ///< Gauss–Legendre weights in u
};

}  // namespace pcnl::plan
