// Tool calibration of specs/registration.md §2: the pivot ("4-point TCP") solve for the tip in
// the flange, and the two-point method for the shaft axis. The tip stays seated in a divot while
// the flange takes N ≤ 32 still poses (R_i, p_i); the least-squares system [R_i −I]·[t; p] = −p_i
// is solved by column-pivoting QR on fixed-capacity Eigen matrices (no heap), with the closed form
// N·(I − R̄ᵀR̄)·t = −Σ(R_i − R̄)ᵀ(p_i − p̄) beside it as the tests' independent oracle.
//
// The result carries every figure the operator and the file need: residuals (RMS, max, per-axis
// σ̂), each pose's leave-one-out deviation (a pose that slipped is named, never dropped silently),
// the conditioning ς = √(1 − s_1) of the rotations, their spread θ_max, the tip covariance and its
// 1σ along its principal axes, and the distance from the design tip; the acceptance of §2.3
// turns them into `accepted` or `refused` with a reason a person acts on.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "src/kinematics/types.hpp"
#include "src/reg/rigid.hpp"

namespace pcnl::reg {

inline constexpr int kMaxPivotPoses = 32;

/// T_base←flange of one still pose (FK of the averaged measured joints; or meca_pose() of the
/// pose the robot reports, turned by R_flange←FRF).
using FlangePose = Rigid;

/// The poses of one pivot calibration, fixed capacity.
struct PivotPoses {
  std::array<FlangePose, kMaxPivotPoses> pose{};
  int count = 0;
  /// False (nothing added) when full.
  bool add(const FlangePose& p) {
    if (count >= kMaxPivotPoses) return false;
    pose[static_cast<std::size_t>(count++)] = p;
    return true;
  }
};

/// The acceptance of §2.3 and §2.2 (`[calibration]` of config/registration.toml), SI.
struct CalibrationLimits {
  int min_poses = 4;
  double min_spread = kin::deg_to_rad(30);            ///< [rad] largest rotation between two poses
  double min_conditioning = 0.2;                      ///< ς
  double max_residual_rms = 0.5e-3;                   ///< [m]
  double max_residual = 1.0e-3;                       ///< [m] any pose
  double max_tip_sigma = 0.3e-3;                      ///< [m] 1σ along the worst principal axis
  double outlier_factor = 3.0;                        ///< a pose is named when d_i > factor·RMS₋ᵢ …
  double outlier_min = 0.5e-3;                        ///< [m] … and d_i > this
  double design_tolerance = 10e-3;                    ///< [m] calibrated tip from the design tip
  double design_line_tolerance = 1e-3;                ///< [m] axis_method "design": tip from the design line
  double design_axis_tolerance = kin::deg_to_rad(3);  ///< [rad] two-point axis from the design axis
  double min_axis_baseline = 20e-3;                   ///< [m] two-point: |t_far − t_near|
  double axis_baseline_tolerance = 0.5e-3;            ///< [m] two-point: baseline vs the measured advance
  double max_axis_sigma = kin::deg_to_rad(0.3);       ///< [rad] two-point: σ_u
  double max_age_days = 30;                           ///< a calibration file older is refused
};

/// The design calibration of a ToolMount {α_t, a_t, L}: tip t = [a_t, −sin α_t·L, cos α_t·L],
/// axis u = [0, −sin α_t, cos α_t], the design line through [a_t, 0, 0] along u.
struct DesignTool {
  Vec3 tip = Vec3::Zero();  ///< [m] flange
  Vec3 axis = Vec3::UnitZ();
  Vec3 line_point = Vec3::Zero();  ///< [m] flange
};
DesignTool design_tool(const kin::ToolMount& m);
/// The design of the two-point method's second point: the tip advanced by `advance` [m] along u.
DesignTool advanced(const DesignTool& d, double advance);

/// What the rotations alone say about the solve.
struct PivotGeometry {
  Vec3 s = Vec3::Zero();         ///< singular values of R̄ = (1/N)ΣR_i, descending
  Vec3 lambda = Vec3::Zero();    ///< eigenvalues of I − R̄ᵀR̄, ascending
  Mat3 axes = Mat3::Identity();  ///< their eigenvectors (columns, flange frame)
  double conditioning = 0.0;     ///< ς = σ_min(A)/√N = √(1 − s_1) ∈ [0, 1]
  double spread = 0.0;           ///< [rad] θ_max = max_ij ∠(R_iᵀR_j)
};
PivotGeometry pivot_geometry(const PivotPoses& poses) noexcept;

/// The least-squares pivot by column-pivoting QR, without pose `skip` (−1: all). False when
/// fewer than 3 poses remain or A has rank < 6.
bool solve_pivot(const PivotPoses& poses, int skip, Vec3& tip, Vec3& divot) noexcept;
/// The closed form (test oracle): N·(I − R̄ᵀR̄)·t = −Σ(R_i − R̄)ᵀ(p_i − p̄), p = R̄·t + p̄.
bool solve_pivot_closed_form(const PivotPoses& poses, Vec3& tip, Vec3& divot) noexcept;

enum class CalStatus : std::uint8_t { accepted, refused };
/// The first check that refused (none when accepted), in the order they run.
enum class PivotCheck : std::uint8_t { none, poses, finite, spread, conditioning, solve, residual, outlier, tip_sigma, design };

struct PivotResult {
  CalStatus status = CalStatus::refused;
  PivotCheck failed = PivotCheck::none;
  std::string reason;   ///< why refused; empty when accepted
  std::string warning;  ///< accepted, but a pose stands apart (named by leave-one-out); else empty
  int poses = 0;
  PivotGeometry geometry;
  Vec3 tip = Vec3::Zero();                        ///< [m] t̂, tip in the flange
  Vec3 divot = Vec3::Zero();                      ///< [m] p̂, divot in the base
  std::array<double, kMaxPivotPoses> residual{};  ///< [m] |e_i| = |R_i·t̂ + p_i − p̂|
  double residual_rms = 0.0;                      ///< [m] √((1/N)Σ|e_i|²)
  double residual_max = 0.0;                      ///< [m]
  int residual_max_pose = -1;                     ///< 0-based
  double sigma = 0.0;                             ///< [m] per-axis noise σ̂, σ̂² = Σ|e_i|²/(3N − 6)
  std::array<double, kMaxPivotPoses> loo{};       ///< [m] d_i = |R_i·t̂₋ᵢ + p_i − p̂₋ᵢ|
  std::array<double, kMaxPivotPoses> loo_rms{};   ///< [m] RMS₋ᵢ, the residual RMS of the fit without i
  /// 0-based pose named by leave-one-out (d_i > factor·RMS₋ᵢ and d_i > outlier_min), else −1: in the
  /// residual refusal's text, refused beyond max_residual, else the warning (never dropped).
  int outlier = -1;
  Mat3 covariance = Mat3::Zero();          ///< [m²] Cov(t̂) ≈ σ̂²·(N·(I − R̄ᵀR̄))⁻¹
  Vec3 tip_sigma = Vec3::Zero();           ///< [m] 1σ along the principal axes, descending
  Mat3 tip_sigma_axes = Mat3::Identity();  ///< those axes (columns, flange frame)
  double design_distance = 0.0;            ///< [m] |t̂ − t_design|
  double design_line_distance = 0.0;       ///< [m] t̂ from the design line

  bool accepted() const { return status == CalStatus::accepted; }
};

enum class AxisMethod : std::uint8_t { two_point, design };

/// The pivot calibration with the acceptance of §2.3 (the design line of §2.2 A as well when
/// `axis` is design). Allocation-free when it accepts without a warning (only text allocates).
/// A named pose refuses when its deviation from the fit of the others exceeds max_residual (the
/// fit absorbs part of a slip, so its own residual understates it); below that it is a warning:
/// at 0.3 mm seating noise the spec's naming rule alone names a pose in about 1 of 9 clean
/// 8-pose calibrations.
PivotResult calibrate_pivot(const PivotPoses& poses, const CalibrationLimits& limits, const DesignTool& design, AxisMethod axis);

/// The shaft axis by the two-point method (§2.2 B) from the tip calibrations before and after
/// sliding the needle by `advance` [m] (or fitting an extension cap of that length).
struct AxisResult {
  CalStatus status = CalStatus::refused;
  std::string reason;
  Vec3 axis = Vec3::UnitZ();            ///< u, unit, flange, toward insertion
  Vec3 roll_reference = Vec3::UnitX();  ///< x ⟂ u
  double baseline = 0.0;                ///< [m] |t_far − t_near|
  double sigma = 0.0;                   ///< [rad] σ_u ≈ √(σ_1² + σ_2²)/baseline
  double angle_to_design = 0.0;         ///< [rad] ∠(u, u_design)

  bool accepted() const { return status == CalStatus::accepted; }
};
AxisResult calibrate_axis(const PivotResult& near, const PivotResult& far, double advance, const DesignTool& design,
                          const CalibrationLimits& limits);

/// The roll reference x for shaft axis u: flange x projected onto the plane ⟂ u, or flange y
/// when x lies within 20° of u.
Vec3 roll_reference(const Vec3& u);

/// The 1σ of a tip estimate with covariance `cov` [m²] in the worst direction ⟂ u [m].
double sigma_across(const Mat3& cov, const Vec3& u);

}  // namespace pcnl::reg
