#include "src/reg/paired_point.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace pcnl::reg {

namespace {

constexpr double kMm = 1e-3;
constexpr int kMinFiducials = 4;             // 3 points fix T and leave no redundancy
constexpr double kMinSpacing = 10e-3;        // [m] closer pairs are the same fiducial twice
constexpr double kMinSpread = 20e-3;         // [m] √λ1
constexpr double kMinSecondSpread = 5e-3;    // [m] √λ2
constexpr double kFlatRatio = 0.01;          // λ2/λ1 (collinear), λ3/λ1 (nearly coplanar)
constexpr double kDistanceFloor = 1.5e-3;    // [m] pair-distance tolerance, at least …
constexpr double kDistanceFleFactor = 4.0;   // … 4·FLE
constexpr double kMirrorFactor = 1.0 / 3.0;  // improper fit's FRE below a third of the proper one
constexpr double kCheckRatioWarn = 3.0;      // verification error above 3× its expectation
constexpr double kRotationTolerance = 1e-12;

void vsay(Text& t, const char* fmt, std::va_list ap) noexcept { std::vsnprintf(t.data(), t.size(), fmt, ap); }

__attribute__((format(printf, 2, 3))) void say(Text& t, const char* fmt, ...) noexcept {
  std::va_list ap;
  va_start(ap, fmt);
  vsay(t, fmt, ap);
  va_end(ap);
}

/// Sets the refusal and returns false, so a check reads `return refuse(r, …);`.
__attribute__((format(printf, 3, 4))) bool refuse(PairedPointResult& r, RegCheck c, const char* fmt, ...) noexcept {
  r.status = RegStatus::refused;
  r.check = c;
  std::va_list ap;
  va_start(ap, fmt);
  vsay(r.reason, fmt, ap);
  va_end(ap);
  return false;
}

/// names[k], or "<prefix><k+1>" when it is empty ("F3" for a fiducial, "target 2").
Label label(const Names& names, int k, const char* prefix = "F") noexcept {
  Label l{};
  const std::string_view n = names[static_cast<std::size_t>(k)];
  if (n.empty()) {
    std::snprintf(l.data(), l.size(), "%s%d", prefix, k + 1);
  } else {
    std::snprintf(l.data(), l.size(), "%.*s", static_cast<int>(std::min(n.size(), l.size() - 1)), n.data());
  }
  return l;
}

double mm(double m) noexcept { return m / kMm; }

/// x without column k.
Points without(const Points& x, int k) noexcept {
  const int n = static_cast<int>(x.cols());
  Points out(3, n - 1);
  for (int i = 0, j = 0; i < n; ++i) {
    if (i != k) out.col(j++) = x.col(i);
  }
  return out;
}

/// The pair of fiducial k whose image and robot distances differ most, into d (pair_i = k).
void worst_pair(const Points& x, const Points& y, int k, DistanceCheck& d) noexcept {
  double worst = -1.0;
  for (int j = 0; j < x.cols(); ++j) {
    if (j == k) continue;
    const double dx = (x.col(k) - x.col(j)).norm(), dy = (y.col(k) - y.col(j)).norm();
    if (std::abs(dx - dy) > worst)
      worst = std::abs(dx - dy), d.pair_i = k, d.pair_j = j, d.image_distance = dx, d.robot_distance = dy;
  }
}

void name_outlier(PairedPointResult& r, const Names& names, int k, int other) noexcept {
  r.outlier = k;
  r.outlier_other = other;
  r.outlier_name = label(names, k);
}

// ------------------------------------------------------------------ the checks, in order

bool check_input(const FiducialSet& f, const RegistrationLimits& lim, PairedPointResult& r) noexcept {
  const int need = std::max(kMinFiducials, lim.min_fiducials);
  if (f.image.cols() != f.robot.cols()) {
    return refuse(r, RegCheck::too_many, "%d fiducials in the image but %d touched: every fit fiducial needs both",
                  static_cast<int>(f.image.cols()), static_cast<int>(f.robot.cols()));
  }
  if (r.n < need) return refuse(r, RegCheck::too_few, "need ≥ %d fit fiducials (have %d)", need, r.n);
  if (r.n > kMaxFiducials) return refuse(r, RegCheck::too_many, "at most %d fit fiducials (have %d)", kMaxFiducials, r.n);
  for (int k = 0; k < r.n; ++k) {
    const bool image = f.image.col(k).allFinite(), robot = f.robot.col(k).allFinite();
    if (!image || !robot) {
      return refuse(r, RegCheck::not_finite, "%s: %s position is not a finite number", label(f.names, k).data(),
                    image ? "the touched" : "the image");
    }
  }
  return true;
}

/// Duplicates, spread and collinearity of the image positions (error-free, so exact limits).
bool check_configuration(const FiducialSet& f, PairedPointResult& r) noexcept {
  for (int i = 0; i < r.n; ++i) {
    for (int j = i + 1; j < r.n; ++j) {
      const double d = (f.image.col(i) - f.image.col(j)).norm();
      if (d < kMinSpacing) {
        return refuse(r, RegCheck::duplicate,
                      "%s and %s are %.1f mm apart in the image (need ≥ %.0f mm): the same fiducial twice?",
                      label(f.names, i).data(), label(f.names, j).data(), mm(d), mm(kMinSpacing));
      }
    }
  }
  const Vec3& l = r.geometry.lambda;
  if (std::sqrt(l(0)) < kMinSpread) {
    return refuse(r, RegCheck::too_small,
                  "fiducials spread only %.1f mm RMS along their longest axis (need ≥ %.0f mm): place them farther apart",
                  mm(std::sqrt(l(0))), mm(kMinSpread));
  }
  if (l(1) < kFlatRatio * l(0) || std::sqrt(l(1)) < kMinSecondSpread) {
    return refuse(r, RegCheck::collinear,
                  "fiducials nearly on one line (%.1f mm RMS across it, λ2/λ1 = %.3f; need ≥ %.0f mm and ≥ %.2f): the "
                  "rotation about the line is free — add fiducials off the line",
                  mm(std::sqrt(l(1))), l(1) / l(0), mm(kMinSecondSpread), kFlatRatio);
  }
  r.coplanar = l(2) < kFlatRatio * l(0);
  return true;
}

/// An ambiguous tie (one flagged pair: either end may be off) settled by leave-one-out: the
/// tied fiducial the others place worst. Unsettled (N < 5) it stays ambiguous.
void settle_tie(const FiducialSet& f, const RegistrationLimits& lim, PairedPointResult& r) noexcept {
  DistanceCheck& d = r.distances;
  r.loo = leave_one_out(f.image, f.robot, lim);
  if (!r.loo.ran) return;
  const int most = d.pairs[static_cast<std::size_t>(d.named)];
  double worst = -1.0;
  for (int k = 0; k < r.n; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    if (d.pairs[i] == most && r.loo.error[i] / r.loo.expected[i] > worst) worst = r.loo.error[i] / r.loo.expected[i], d.named = k;
  }
  d.ambiguous = false;
  worst_pair(f.image, f.robot, d.named, d);
}

bool refuse_distances(const FiducialSet& f, const RegistrationLimits& lim, PairedPointResult& r) noexcept {
  DistanceCheck& d = r.distances;
  if (d.ambiguous) settle_tie(f, lim, r);
  const Label a = label(f.names, d.pair_i), b = label(f.names, d.pair_j), n = label(f.names, d.named);
  const int pairs = d.pairs[static_cast<std::size_t>(d.named)];
  char tail[200];
  if (d.named_other >= 0) {
    std::snprintf(tail, sizeof tail, "swapped labels? %s and %s each disagree in %d pairs", n.data(),
                  label(f.names, d.named_other).data(), pairs);
  } else if (d.ambiguous) {
    std::snprintf(tail, sizeof tail,
                  "no one fiducial explains the %d inconsistent pairs — re-touch %s and %s or check their labels", d.inconsistent,
                  a.data(), b.data());
  } else if (r.loo.ran) {
    std::snprintf(tail, sizeof tail,
                  "%s disagrees in %d of %d pairs and lies %.1f mm from where the others put it — re-touch it or check its label",
                  n.data(), pairs, r.n - 1, mm(r.loo.error[static_cast<std::size_t>(d.named)]));
  } else {
    std::snprintf(tail, sizeof tail, "%s disagrees in %d of %d pairs — re-touch it or check its label", n.data(), pairs, r.n - 1);
  }
  if (!d.ambiguous) name_outlier(r, f.names, d.named, d.named_other);
  return refuse(r, RegCheck::distances, "%s–%s is %.1f mm in the image but %.1f mm on the robot: %s", a.data(), b.data(),
                mm(d.image_distance), mm(d.robot_distance), tail);
}

/// The fit, its rotation check, the mirror diagnostic, FRE and FLE.
bool fit(const FiducialSet& f, const RegistrationLimits& lim, PairedPointResult& r) noexcept {
  r.base_from_image = fit_rigid(f.image, f.robot);
  r.fitted = true;
  const Mat3& R = r.base_from_image.rotation;
  const double det = R.determinant();
  const double ortho = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (!(std::abs(det - 1.0) < kRotationTolerance * 10 && ortho < kRotationTolerance)) {
    return refuse(r, RegCheck::not_rotation,
                  "the fit is not a proper rotation (det R = %.15g, max|RᵀR − I| = %.3g): numerical failure", det, ortho);
  }
  r.fre_rms = fiducial_residuals(r.base_from_image, f.image, f.robot, r.fre_point.data());
  r.fre_max = *std::max_element(r.fre_point.begin(), r.fre_point.begin() + r.n);
  r.fle_estimated = estimated_fle(r.n, r.fre_rms);
  r.fle = std::max(lim.fle_assumed, r.fle_estimated);
  r.tre_centroid = predicted_tre(r.geometry, r.geometry.centroid, r.fle);

  // Mirror diagnostic: the improper fit R = V·Uᵀ (D = I). When the proper fit had to flip the
  // last direction and the fiducials span 3-D, an improper fit far better means one point set
  // is mirrored (a nearly coplanar set fits its own mirror image equally well: no signal).
  const Vec3 xm = f.image.rowwise().mean(), ym = f.robot.rowwise().mean();
  const Mat3 H = (f.image.colwise() - xm) * (f.robot.colwise() - ym).transpose();
  const Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 improper = svd.matrixV() * svd.matrixU().transpose();
  if (improper.determinant() < 0) {
    const RigidTransform m{improper, ym - improper * xm};
    std::array<double, kMaxFiducials> rk{};
    r.fre_mirrored = fiducial_residuals(m, f.image, f.robot, rk.data());
    if (!r.coplanar && r.fre_mirrored < kMirrorFactor * r.fre_rms) {
      return refuse(r, RegCheck::mirrored,
                    "touched points look mirrored relative to the image (left–right flip or handedness?): FRE %.2f mm, "
                    "%.2f mm for the mirror image",
                    mm(r.fre_rms), mm(r.fre_mirrored));
    }
  }
  return true;
}

bool check_loo(const FiducialSet& f, const RegistrationLimits& lim, PairedPointResult& r) noexcept {
  r.loo = leave_one_out(f.image, f.robot, lim);
  const int k = r.loo.named;
  if (k < 0) return true;
  name_outlier(r, f.names, k, -1);
  const std::size_t i = static_cast<std::size_t>(k);
  const Label n = label(f.names, k);
  return refuse(r, RegCheck::leave_one_out,
                "%s is %.1f mm from where the other fiducials put it (expected %.2f mm, limit %.1f): re-touch it or drop "
                "it (register drop %s)",
                n.data(), mm(r.loo.error[i]), mm(r.loo.expected[i]),
                mm(std::max(lim.loo_factor * r.loo.expected[i], lim.loo_min)), n.data());
}

bool check_fre(const FiducialSet& f, const RegistrationLimits& lim, PairedPointResult& r) noexcept {
  const int worst = static_cast<int>(std::max_element(r.fre_point.begin(), r.fre_point.begin() + r.n) - r.fre_point.begin());
  const Label w = label(f.names, worst);
  if (r.fre_rms > lim.max_fre_rms) {
    return refuse(r, RegCheck::fre_rms,
                  "FRE %.2f mm RMS > %.1f: the touches or the image points are worse than assumed (FLE ≈ %.2f mm) — "
                  "re-touch, worst %s at %.2f mm",
                  mm(r.fre_rms), mm(lim.max_fre_rms), mm(r.fle_estimated), w.data(), mm(r.fre_max));
  }
  if (r.fre_max > lim.max_fre_point) {
    return refuse(r, RegCheck::fre_point, "%s residual %.2f mm > %.1f: re-touch it or drop it (register drop %s)", w.data(),
                  mm(r.fre_max), mm(lim.max_fre_point), w.data());
  }
  return true;
}

bool check_targets(const TargetSet& targets, const RegistrationLimits& lim, PairedPointResult& r) noexcept {
  const int m = std::min(static_cast<int>(targets.points.cols()), kMaxFiducials);
  int worst = -1;
  for (int k = 0; k < m; ++k) {
    const double tre = predicted_tre(r.geometry, targets.points.col(k), r.fle);
    r.target_tre[static_cast<std::size_t>(k)] = tre;
    if (worst < 0 || !(tre <= r.target_tre_max)) worst = k, r.target_tre_max = tre;
  }
  if (worst < 0 || r.target_tre_max <= lim.max_predicted_tre) return true;
  return refuse(r, RegCheck::predicted_tre,
                "predicted TRE %.2f mm at %s > %.1f (FLE %.2f mm, %d fiducials): add fit fiducials around it, nearer to "
                "it, not in one plane",
                mm(r.target_tre_max), label(targets.names, worst, "target ").data(), mm(lim.max_predicted_tre), mm(r.fle), r.n);
}

}  // namespace

// ------------------------------------------------------------------ geometry and the fit

FiducialGeometry fiducial_geometry(const Points& x) noexcept {
  FiducialGeometry g;
  g.n = static_cast<int>(x.cols());
  if (g.n == 0) return g;
  g.centroid = x.rowwise().mean();
  const Mat3 c = (x.colwise() - g.centroid) * (x.colwise() - g.centroid).transpose() / g.n;
  const Eigen::SelfAdjointEigenSolver<Mat3> es(c);  // ascending
  for (int k = 0; k < 3; ++k) {
    g.lambda(k) = std::max(0.0, es.eigenvalues()(2 - k));
    g.axes.col(k) = es.eigenvectors().col(2 - k);
  }
  return g;
}

double predicted_tre(const FiducialGeometry& g, const Vec3& r, double fle) noexcept {
  const Vec3 c = g.axes.transpose() * (r - g.centroid);
  const Vec3& l = g.lambda;
  const std::array<double, 3> f2 = {l(1) + l(2), l(0) + l(2), l(0) + l(1)};
  double sum = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double d2 = c.squaredNorm() - c(k) * c(k);
    if (f2[static_cast<std::size_t>(k)] <= 0.0) return std::numeric_limits<double>::infinity();
    sum += d2 / f2[static_cast<std::size_t>(k)];
  }
  return fle * std::sqrt((1.0 + sum / 3.0) / g.n);
}

double expected_fre(int n, double fle) noexcept { return fle * std::sqrt(1.0 - 2.0 / n); }
double estimated_fle(int n, double fre) noexcept { return fre * std::sqrt(static_cast<double>(n) / (n - 2)); }

RigidTransform fit_rigid(const Points& x, const Points& y) noexcept {
  const Eigen::Matrix4d T = Eigen::umeyama(x, y, false);
  return {T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>()};
}

double fiducial_residuals(const RigidTransform& t, const Points& x, const Points& y, double* r) noexcept {
  const int n = static_cast<int>(x.cols());
  double sum = 0.0;
  for (int k = 0; k < n; ++k) {
    r[k] = (t(x.col(k)) - y.col(k)).norm();
    sum += r[k] * r[k];
  }
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

DistanceCheck check_distances(const Points& x, const Points& y, double fle) noexcept {
  DistanceCheck d;
  const int n = static_cast<int>(x.cols());
  const double tol = std::max(kDistanceFloor, kDistanceFleFactor * fle);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (std::abs((x.col(i) - x.col(j)).norm() - (y.col(i) - y.col(j)).norm()) > tol) {
        ++d.inconsistent, ++d.pairs[static_cast<std::size_t>(i)], ++d.pairs[static_cast<std::size_t>(j)];
      }
    }
  }
  if (d.inconsistent == 0) return d;
  d.named = static_cast<int>(std::max_element(d.pairs.begin(), d.pairs.begin() + n) - d.pairs.begin());
  const int most = d.pairs[static_cast<std::size_t>(d.named)];
  const int tied = static_cast<int>(std::count(d.pairs.begin(), d.pairs.begin() + n, most));
  if (tied == 2 && most >= 2) {  // two labels swapped: each disagrees with (nearly) all the others
    for (int k = d.named + 1; k < n; ++k) {
      if (d.pairs[static_cast<std::size_t>(k)] == most) d.named_other = k;
    }
  }
  d.ambiguous = tied > 1 && d.named_other < 0;
  worst_pair(x, y, d.named, d);
  return d;
}

LeaveOneOut leave_one_out(const Points& x, const Points& y, const RegistrationLimits& lim) noexcept {
  LeaveOneOut o;
  const int n = static_cast<int>(x.cols());
  if (n < 5) return o;
  o.ran = true;
  double worst_ratio = 0.0;
  std::array<double, kMaxFiducials> r{};
  for (int k = 0; k < n; ++k) {
    const Points xk = without(x, k), yk = without(y, k);
    const RigidTransform t = fit_rigid(xk, yk);
    const double fre = fiducial_residuals(t, xk, yk, r.data());
    const double fle = std::max(lim.fle_assumed, estimated_fle(n - 1, fre));
    const double tre = predicted_tre(fiducial_geometry(xk), x.col(k), fle);
    const std::size_t i = static_cast<std::size_t>(k);
    o.error[i] = (t(x.col(k)) - y.col(k)).norm();
    o.expected[i] = std::sqrt(tre * tre + fle * fle);
    if (o.error[i] > lim.loo_factor * o.expected[i] && o.error[i] > lim.loo_min) {
      ++o.flagged;
      if (o.error[i] / o.expected[i] > worst_ratio) worst_ratio = o.error[i] / o.expected[i], o.named = k;
    }
  }
  return o;
}

const char* reg_check_name(RegCheck c) noexcept {
  switch (c) {
    case RegCheck::none: return "none";
    case RegCheck::too_few: return "too_few";
    case RegCheck::too_many: return "too_many";
    case RegCheck::not_finite: return "not_finite";
    case RegCheck::duplicate: return "duplicate";
    case RegCheck::too_small: return "too_small";
    case RegCheck::collinear: return "collinear";
    case RegCheck::coplanar: return "coplanar";
    case RegCheck::distances: return "distances";
    case RegCheck::not_rotation: return "not_rotation";
    case RegCheck::mirrored: return "mirrored";
    case RegCheck::leave_one_out: return "leave_one_out";
    case RegCheck::fre_rms: return "fre_rms";
    case RegCheck::fre_point: return "fre_point";
    case RegCheck::predicted_tre: return "predicted_tre";
  }
  return "?";
}

// ------------------------------------------------------------------ the whole registration

PairedPointResult register_points(const FiducialSet& f, const TargetSet& targets, const RegistrationLimits& lim) noexcept {
  PairedPointResult r;
  r.n = f.size();
  if (!check_input(f, lim, r)) return r;
  r.geometry = fiducial_geometry(f.image);
  if (!check_configuration(f, r)) return r;
  r.distances = check_distances(f.image, f.robot, lim.fle_assumed);
  if (r.distances.inconsistent > 0) return refuse_distances(f, lim, r), r;
  if (!fit(f, lim, r) || !check_loo(f, lim, r) || !check_fre(f, lim, r) || !check_targets(targets, lim, r)) return r;
  if (r.coplanar) {
    const Vec3& l = r.geometry.lambda;
    r.status = RegStatus::warning;
    r.check = RegCheck::coplanar;
    say(r.reason,
        "fiducials nearly in one plane (%.1f mm RMS out of it, λ3/λ1 = %.4f < %.2f): the fit holds but TRE grows fast out "
        "of the plane (%.2f mm at the centroid)",
        mm(std::sqrt(l(2))), l(2) / l(0), kFlatRatio, mm(r.tre_centroid));
  } else {
    r.status = RegStatus::accepted;
    r.check = RegCheck::none;
  }
  return r;
}

CheckResult verify_check(const PairedPointResult& reg, const Vec3& x_c, const Vec3& y_c, std::string_view name,
                         const RegistrationLimits& lim) noexcept {
  CheckResult c;
  const int len = static_cast<int>(std::min<std::size_t>(name.size(), 40));
  if (!reg.fitted || reg.status == RegStatus::refused) {
    say(c.reason, "check fiducial %.*s: no accepted registration to verify (register solve first)", len, name.data());
    return c;
  }
  const double tre = predicted_tre(reg.geometry, x_c, reg.fle);
  c.error = (reg.base_from_image(x_c) - y_c).norm();
  c.expected = std::sqrt(tre * tre + reg.fle * reg.fle);
  c.ratio = c.error / c.expected;
  if (!(c.error <= lim.max_check_error)) {
    say(c.reason,
        "check fiducial %.*s is %.2f mm off > %.1f (expected %.2f mm, %.1f×): the registration does not hold here — "
        "re-touch it, then re-register",
        len, name.data(), mm(c.error), mm(lim.max_check_error), mm(c.expected), c.ratio);
  } else if (c.ratio > kCheckRatioWarn) {
    c.status = RegStatus::warning;
    say(c.reason,
        "check fiducial %.*s is %.2f mm off, %.1f× the expected %.2f mm: within the limit %.1f but suspect — re-touch it", len,
        name.data(), mm(c.error), c.ratio, mm(c.expected), mm(lim.max_check_error));
  } else {
    c.status = RegStatus::accepted;
    say(c.reason, "check fiducial %.*s is %.2f mm off (expected %.2f mm, %.1f×; limit %.1f)", len, name.data(), mm(c.error),
        mm(c.expected), c.ratio, mm(lim.max_check_error));
  }
  return c;
}

}  // namespace pcnl::reg
