// The figures of a pivot calibration (residuals, leave-one-out, covariance) and the acceptance of
// specs/registration.md §2.2–§2.3 with the refusal texts. A refusal names what to do next; only
// the refusal's text allocates.
#include <algorithm>
#include <cmath>
#include <limits>

#include "src/config/format_text.hpp"
#include "src/reg/pivot.hpp"

namespace pcnl::reg {

namespace {

constexpr double kMm = 1e3;  // m → mm, for the messages
constexpr double kInf = std::numeric_limits<double>::infinity();

using config::format_text;

const FlangePose& at(const PivotPoses& p, int i) { return p.pose[static_cast<std::size_t>(i)]; }

double residual_of(const FlangePose& pose, const Vec3& tip, const Vec3& divot) {
  return (pose.rotation * tip + pose.translation - divot).norm();
}

bool finite_pose(const FlangePose& p) { return p.rotation.allFinite() && p.translation.allFinite(); }

/// Residuals, σ̂ and the tip covariance of the fit in `r` (tip, divot and geometry set).
void fill_figures(const PivotPoses& poses, PivotResult& r) {
  const int n = poses.count;
  double sum2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double e = residual_of(at(poses, i), r.tip, r.divot);
    r.residual[static_cast<std::size_t>(i)] = e;
    sum2 += e * e;
    if (e > r.residual_max) r.residual_max = e, r.residual_max_pose = i;
  }
  r.residual_rms = std::sqrt(sum2 / n);
  r.sigma = std::sqrt(sum2 / (3 * n - 6));
  // Cov(t̂) ≈ σ̂²·(N·(I − R̄ᵀR̄))⁻¹: the eigenvectors of I − R̄ᵀR̄, variances σ̂²/(N·λ_k).
  Vec3 var;
  for (int k = 0; k < 3; ++k) {
    const double l = r.geometry.lambda[k];
    var[k] = l > 1e-15 ? r.sigma * r.sigma / (n * l) : kInf;
  }
  r.covariance =
      var.allFinite() ? Mat3(r.geometry.axes * var.asDiagonal() * r.geometry.axes.transpose()) : Mat3(Mat3::Constant(kInf));
  for (int k = 0; k < 3; ++k) {  // λ ascending → σ descending
    r.tip_sigma[k] = std::sqrt(var[k]);
    Vec3 axis = r.geometry.axes.col(k);
    int big = 0;
    axis.cwiseAbs().maxCoeff(&big);
    r.tip_sigma_axes.col(k) = axis[big] < 0 ? Vec3(-axis) : axis;
  }
}

/// Leave-one-out: d_i of each pose against the fit without it; names the worst pose beyond
/// factor·RMS₋ᵢ and the floor.
void fill_leave_one_out(const PivotPoses& poses, const CalibrationLimits& lim, PivotResult& r) {
  const int n = poses.count;
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    Vec3 t, p;
    if (!solve_pivot(poses, i, t, p)) continue;  // the others alone are degenerate: no verdict
    double sum2 = 0.0;
    for (int j = 0; j < n; ++j) {
      if (j != i) sum2 += std::pow(residual_of(at(poses, j), t, p), 2);
    }
    const double rms = std::sqrt(sum2 / (n - 1));
    const double d = residual_of(at(poses, i), t, p);
    r.loo[static_cast<std::size_t>(i)] = d;
    r.loo_rms[static_cast<std::size_t>(i)] = rms;
    if (d > lim.outlier_factor * rms && d > lim.outlier_min && d > worst) worst = d, r.outlier = i;
  }
}

std::string direction_name(const Vec3& v) {
  int k = 0;
  const double big = v.cwiseAbs().maxCoeff(&k);
  if (big > std::cos(kin::deg_to_rad(20))) return format_text("flange %s%c", v[k] < 0 ? "−" : "", "xyz"[k]);
  return format_text("flange (%.2f, %.2f, %.2f)", v.x(), v.y(), v.z());
}

std::string slip_text(const PivotResult& r) {
  if (r.outlier < 0) return "no single pose stands out — re-seat the tip and record the poses again";
  return format_text("pose %d is off by %.1f mm — drop it or re-seat the tip", r.outlier + 1,
                     r.loo[static_cast<std::size_t>(r.outlier)] * kMm);
}

bool refuse(PivotResult& r, PivotCheck check, std::string why) {
  r.failed = check;
  r.reason = std::move(why);
  return false;
}

/// The checks on the rotations, before any solve.
bool check_input(const PivotPoses& poses, const CalibrationLimits& lim, PivotResult& r) {
  if (poses.count < lim.min_poses) {
    return refuse(r, PivotCheck::poses, format_text("need ≥ %d poses (have %d)", lim.min_poses, poses.count));
  }
  for (int i = 0; i < poses.count; ++i) {
    if (!finite_pose(at(poses, i))) {
      return refuse(
          r, PivotCheck::finite,
          format_text("pose %d is not a number (NaN or infinity in its joints or flange pose): drop it and record it again",
                      i + 1));
    }
  }
  r.geometry = pivot_geometry(poses);
  const double spread_deg = kin::rad_to_deg(r.geometry.spread), need_deg = kin::rad_to_deg(lim.min_spread);
  if (!(r.geometry.spread >= lim.min_spread)) {
    return refuse(r, PivotCheck::spread,
                  format_text("poses too similar: largest rotation between poses %.3g° (need ≥ %.3g°)", spread_deg, need_deg));
  }
  if (!(r.geometry.conditioning >= lim.min_conditioning)) {
    return refuse(r, PivotCheck::conditioning,
                  format_text("rotations share one axis (ς = %.2f < %.2g): tilt the tool in a second direction",
                              r.geometry.conditioning, lim.min_conditioning));
  }
  return true;
}

/// The checks on the fit: residuals, the named slip, the tip's uncertainty.
bool check_fit(const CalibrationLimits& lim, PivotResult& r) {
  if (!(r.residual_rms <= lim.max_residual_rms)) {
    return refuse(r, PivotCheck::residual,
                  format_text("residual %.2g mm RMS > %.2g: ", r.residual_rms * kMm, lim.max_residual_rms * kMm) + slip_text(r));
  }
  if (!(r.residual_max <= lim.max_residual)) {
    return refuse(r, PivotCheck::residual,
                  format_text("residual %.2g mm at pose %d > %.2g: ", r.residual_max * kMm, r.residual_max_pose + 1,
                              lim.max_residual * kMm) +
                      slip_text(r));
  }
  if (r.outlier >= 0 && r.loo[static_cast<std::size_t>(r.outlier)] > lim.max_residual) {
    // The fit absorbs part of a slip: judge the pose against the fit of the others.
    const auto i = static_cast<std::size_t>(r.outlier);
    return refuse(
        r, PivotCheck::outlier,
        format_text("pose %d is off by %.1f mm (> %.2g; %.1f× the other poses' RMS %.2g mm) — drop it or re-seat the tip",
                    r.outlier + 1, r.loo[i] * kMm, lim.max_residual * kMm, r.loo[i] / std::max(r.loo_rms[i], 1e-12),
                    r.loo_rms[i] * kMm));
  }
  if (!(r.tip_sigma[0] <= lim.max_tip_sigma)) {
    return refuse(r, PivotCheck::tip_sigma,
                  format_text("tip uncertain along %s (%.2g mm > %.2g): tilt about axes ⟂ to it",
                              direction_name(r.tip_sigma_axes.col(0)).c_str(), r.tip_sigma[0] * kMm, lim.max_tip_sigma * kMm));
  }
  return true;
}

bool check_design(const CalibrationLimits& lim, const DesignTool& design, AxisMethod axis, PivotResult& r) {
  r.design_distance = (r.tip - design.tip).norm();
  const Vec3 off = r.tip - design.line_point;
  r.design_line_distance = (off - off.dot(design.axis) * design.axis).norm();
  if (!(r.design_distance <= lim.design_tolerance)) {
    return refuse(r, PivotCheck::design,
                  format_text("tip %.3g mm from the design tip (tolerance %.3g): wrong tool, cap or divot?",
                              r.design_distance * kMm, lim.design_tolerance * kMm));
  }
  if (axis == AxisMethod::design && !(r.design_line_distance <= lim.design_line_tolerance)) {
    return refuse(r, PivotCheck::design,
                  format_text("tip %.2g mm off the design shaft line (tolerance %.2g): the mount differs from the config — "
                              "calibrate the axis (two-point) or fix the mount",
                              r.design_line_distance * kMm, lim.design_line_tolerance * kMm));
  }
  return true;
}

}  // namespace

PivotResult calibrate_pivot(const PivotPoses& poses, const CalibrationLimits& lim, const DesignTool& design, AxisMethod axis) {
  PivotResult r;
  r.poses = poses.count;
  if (!check_input(poses, lim, r)) return r;
  if (!solve_pivot(poses, -1, r.tip, r.divot)) {
    refuse(r, PivotCheck::solve, "the pivot system is singular: tilt the tool in two directions and record again");
    return r;
  }
  fill_figures(poses, r);
  fill_leave_one_out(poses, lim, r);
  if (!check_fit(lim, r) || !check_design(lim, design, axis, r)) return r;
  r.status = CalStatus::accepted;
  if (r.outlier >= 0) {  // within the limits, yet apart from the others: say so, drop nothing
    const auto i = static_cast<std::size_t>(r.outlier);
    r.warning = format_text("pose %d deviates by %.2g mm from the fit of the others (%.1f× their RMS %.2g mm): check its seating",
                            r.outlier + 1, r.loo[i] * kMm, r.loo[i] / std::max(r.loo_rms[i], 1e-12), r.loo_rms[i] * kMm);
  }
  return r;
}

AxisResult calibrate_axis(const PivotResult& near, const PivotResult& far, double advance, const DesignTool& design,
                          const CalibrationLimits& lim) {
  AxisResult a;
  if (!near.accepted() || !far.accepted()) {
    a.reason = "the " + std::string(near.accepted() ? "second" : "first") + " tip calibration was refused (" +
               (near.accepted() ? far.reason : near.reason) + ")";
    return a;
  }
  const Vec3 v = far.tip - near.tip;
  a.baseline = v.norm();
  if (!(a.baseline >= lim.min_axis_baseline)) {
    a.reason = format_text("the tip moved %.3g mm between the calibrations (need ≥ %.3g mm): advance the needle further",
                           a.baseline * kMm, lim.min_axis_baseline * kMm);
    return a;
  }
  if (!(std::abs(a.baseline - advance) <= lim.axis_baseline_tolerance)) {
    a.reason = format_text(
        "the tip moved %.2f mm but the advance was %.2f mm (tolerance %.2g): the point did not move along the axis "
        "— re-clamp and calibrate again",
        a.baseline * kMm, advance * kMm, lim.axis_baseline_tolerance * kMm);
    return a;
  }
  a.axis = v / a.baseline;
  a.roll_reference = roll_reference(a.axis);
  a.sigma = std::hypot(sigma_across(near.covariance, a.axis), sigma_across(far.covariance, a.axis)) / a.baseline;
  a.angle_to_design = std::acos(std::clamp(a.axis.dot(design.axis), -1.0, 1.0));
  if (!(a.sigma <= lim.max_axis_sigma)) {
    a.reason = format_text("axis uncertain (σ %.2g° > %.2g°): more poses, wider tilts or a longer advance",
                           kin::rad_to_deg(a.sigma), kin::rad_to_deg(lim.max_axis_sigma));
    return a;
  }
  if (!(a.angle_to_design <= lim.design_axis_tolerance)) {
    a.reason = format_text("axis %.2g° from the design axis: bent shaft or wrong mount", kin::rad_to_deg(a.angle_to_design));
    return a;
  }
  a.status = CalStatus::accepted;
  return a;
}

}  // namespace pcnl::reg
