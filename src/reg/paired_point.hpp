// Paired-point rigid registration image → base (specs/registration.md §3): the closed-form
// least-squares fit of the touched fiducials y_k (base) to their image positions x_k (LPS),
// T_base←image = (R, t) with R proper (Umeyama's reflection fix), and everything that says
// whether to trust it: the configuration of the fiducials (count, spacing, spread, collinear,
// nearly coplanar), the distance consistency of each pair before solving (a swapped label),
// the mirror diagnostic, the FRE per fiducial and the FLE it estimates, leave-one-out, the
// predicted TRE of Fitzpatrick, West & Maurer (1998, eq. 46) at any point, and the
// verification error of a check fiducial left out of the fit. Pure and bounded: at most
// kMaxFiducials points in fixed-capacity Eigen matrices, no heap, no I/O; refusals and
// warnings are fixed-size texts a person acts on, lengths in mm.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include <Eigen/Core>

#include "src/kinematics/types.hpp"
#include "src/reg/registration_limits.hpp"

namespace pcnl::reg {

using kin::Mat3;
using kin::Vec3;

inline constexpr int kMaxFiducials = 16;
/// Points as columns [m], at most kMaxFiducials of them (stack storage).
using Points = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxFiducials>;
using Names = std::array<std::string_view, kMaxFiducials>;  ///< labels; an empty one reads "F<k+1>"

inline constexpr std::size_t kReasonBytes = 320;
using Text = std::array<char, kReasonBytes>;  ///< NUL-ended UTF-8
using Label = std::array<char, 48>;           ///< a fiducial's name, NUL-ended

/// p_base = rotation·p_image + translation.
struct RigidTransform {
  Mat3 rotation = Mat3::Identity();
  Vec3 translation = Vec3::Zero();  ///< [m]
  Vec3 operator()(const Vec3& p) const { return rotation * p + translation; }
};

/// The fit fiducials: image positions and the touched (robot) positions, paired by column.
struct FiducialSet {
  Points image;  ///< x_k [m] image frame (LPS)
  Points robot;  ///< y_k [m] base frame
  Names names{};
  int size() const { return static_cast<int>(image.cols()); }
};

/// Points where the predicted TRE must stay below the limit (image frame): targets, entries.
struct TargetSet {
  Points points;  ///< [m] image frame
  Names names{};  ///< an empty one reads "target <k+1>"
};

/// Principal axes of the fit fiducials' image positions (§3.4): C = (1/N)Σ(x_k − x̄)(x_k − x̄)ᵀ =
/// V·diag(λ)·Vᵀ with λ1 ≥ λ2 ≥ λ3 ≥ 0.
struct FiducialGeometry {
  int n = 0;
  Vec3 centroid = Vec3::Zero();  ///< x̄ [m]
  Mat3 axes = Mat3::Identity();  ///< V, columns v1, v2, v3
  Vec3 lambda = Vec3::Zero();    ///< [m²] descending
};

FiducialGeometry fiducial_geometry(const Points& x) noexcept;

/// Eq. 46: TRE(r) ≈ FLE·√((1/N)(1 + (1/3)Σ d_k²/f_k²)) [m], r in the image frame, fle [m] the
/// RMS 3-D localisation error. +inf when an f_k is zero (collinear fiducials).
double predicted_tre(const FiducialGeometry& g, const Vec3& r, double fle) noexcept;

/// Fitzpatrick, West & Maurer eq. 10: the expected RMS FRE √(1 − 2/N)·FLE [m] of N fiducials.
double expected_fre(int n, double fle) noexcept;
/// Its inverse, the FLE a measured FRE estimates: FRE·√(N/(N − 2)) [m].
double estimated_fle(int n, double fre) noexcept;

/// The closed-form fit (Eigen::umeyama without scaling: R = V·D·Uᵀ, always proper). At least 3
/// columns in each, equal counts.
RigidTransform fit_rigid(const Points& x, const Points& y) noexcept;

/// r_k = |T·x_k − y_k| into `r` (x.cols() values); returns FRE = √((1/N)Σ r_k²) [m].
double fiducial_residuals(const RigidTransform& t, const Points& x, const Points& y, double* r) noexcept;

enum class RegStatus : std::uint8_t { accepted, warning, refused };

/// Which check decided (refused or warned); `none` when accepted without remark.
enum class RegCheck : std::uint8_t {
  none,
  too_few,        ///< fewer than min_fiducials (never fewer than 4)
  too_many,       ///< more than kMaxFiducials, or image and robot counts differ
  not_finite,     ///< a NaN or infinite coordinate
  duplicate,      ///< two fiducials closer than 10 mm in the image
  too_small,      ///< √λ1 < 20 mm
  collinear,      ///< λ2 < 0.01·λ1 or √λ2 < 5 mm
  coplanar,       ///< λ3 < 0.01·λ1 (a warning)
  distances,      ///< pair distances differ between image and robot (a swapped label)
  not_rotation,   ///< the fit is not a proper rotation (a numerical failure)
  mirrored,       ///< the improper fit is far better: a flip in one of the point sets
  leave_one_out,  ///< one fiducial far from where the others put it
  fre_rms,        ///< FRE above max_fre_rms
  fre_point,      ///< one residual above max_fre_point
  predicted_tre,  ///< eq. 46 above max_predicted_tre at a target
};

const char* reg_check_name(RegCheck c) noexcept;  ///< "collinear", "leave_one_out", …

/// Pair-distance consistency before the fit (§3.5): a pair is inconsistent when its image and
/// robot distances differ by more than max(1.5 mm, 4·FLE). The fiducial in most flagged pairs is
/// named; two alike in ≥ 2 pairs each are a swapped pair; any other tie (one flagged pair
/// alone: either end may be off) is `ambiguous`, and register_points settles it by
/// leave-one-out.
struct DistanceCheck {
  int inconsistent = 0;                    ///< pairs flagged
  std::array<int, kMaxFiducials> pairs{};  ///< flagged pairs each fiducial is in
  int named = -1;                          ///< the fiducial in most flagged pairs, −1 when none
  int named_other = -1;                    ///< the other of two swapped labels, else −1
  bool ambiguous = false;                  ///< more than one in as many pairs, and no swap
  int pair_i = -1, pair_j = -1;            ///< the worst flagged pair of `named`
  double image_distance = 0.0;             ///< [m] of that pair
  double robot_distance = 0.0;             ///< [m]
};

DistanceCheck check_distances(const Points& x, const Points& y, double fle) noexcept;

/// Leave-one-out (§3.5, N ≥ 5): e_k = |T̂₋ₖ·x_k − y_k|, expected √(TRE²₋ₖ(x_k) + FLE₋ₖ²) with
/// FLE₋ₖ = max(fle_assumed, the FLE the fit without k estimates) — the fiducial left out cannot
/// inflate its own expectation. Flagged when e_k > loo_factor·expected and e_k > loo_min.
struct LeaveOneOut {
  bool ran = false;                              ///< N ≥ 5
  std::array<double, kMaxFiducials> error{};     ///< e_k [m]
  std::array<double, kMaxFiducials> expected{};  ///< √⟨e_k²⟩ [m]
  int flagged = 0;
  int named = -1;  ///< the flagged fiducial with the largest e_k / expected, −1 when none
};

LeaveOneOut leave_one_out(const Points& x, const Points& y, const RegistrationLimits& lim) noexcept;

/// The outcome of register_points. R and t are set whenever the fit ran (a refusal after it
/// keeps them for display); `check` names the deciding check, `reason` says why in mm.
struct PairedPointResult {
  RegStatus status = RegStatus::refused;
  RegCheck check = RegCheck::none;
  Text reason{};  ///< refusal or warning (empty when accepted without remark)
  bool fitted = false;
  RigidTransform base_from_image;
  int n = 0;
  std::array<double, kMaxFiducials> fre_point{};  ///< r_k [m]
  double fre_rms = 0.0;                           ///< [m]
  double fre_max = 0.0;                           ///< [m]
  double fre_mirrored = -1.0;                     ///< [m] FRE of the improper fit when the proper one needed D ≠ I, else −1
  double fle_estimated = 0.0;                     ///< [m] FRE·√(N/(N − 2))
  double fle = 0.0;                               ///< [m] max(fle_assumed, fle_estimated): what the predictions use
  FiducialGeometry geometry;
  double tre_centroid = 0.0;                       ///< [m] FLE/√N
  std::array<double, kMaxFiducials> target_tre{};  ///< [m] eq. 46 at each target
  double target_tre_max = 0.0;                     ///< [m]
  DistanceCheck distances;
  LeaveOneOut loo;
  int outlier = -1;        ///< the fiducial named by distances or leave-one-out (index), else −1
  int outlier_other = -1;  ///< the other of two swapped labels, else −1
  Label outlier_name{};    ///< its label ("F3"), empty when none
  bool coplanar = false;   ///< λ3 < 0.01·λ1
};

/// Runs §3.5's configuration and distance checks, the fit, the mirror diagnostic, FRE and
/// FLE, leave-one-out, §3.6's limits and the predicted TRE at each target, in that order; the
/// first refusal decides. Statuses: accepted; warning (nearly coplanar, nothing refused);
/// refused (the reason names the fiducial or the figure and what to do). No heap.
PairedPointResult register_points(const FiducialSet& f, const TargetSet& targets, const RegistrationLimits& lim) noexcept;

/// The verification touch of a check fiducial c (§3.7).
struct CheckResult {
  RegStatus status = RegStatus::refused;  ///< refused above max_check_error; warning above 3× expected
  double error = 0.0;                     ///< e_c = |T̂·x_c − y_c| [m]
  double expected = 0.0;                  ///< √(TRE²(x_c) + FLE²) [m]
  double ratio = 0.0;                     ///< error / expected
  Text reason{};                          ///< always set: the figures, and why when not accepted
};

CheckResult verify_check(const PairedPointResult& reg, const Vec3& x_c, const Vec3& y_c, std::string_view name,
                         const RegistrationLimits& lim) noexcept;

/// Layout advice the tool prints with a refusal or warning of the configuration.
inline constexpr const char* kLayoutAdvice =
    "layout: ≥ 6 fit fiducials, around the target in projection, not in one plane, centroid as near the target as the "
    "anatomy allows";

}  // namespace pcnl::reg
