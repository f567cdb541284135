// The numerics of the pivot calibration: geometry of the rotations, the QR solve and its closed
// form. Fixed capacity throughout: A is at most 96×6, every decomposition is sized by it.
#include "src/reg/pivot.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

namespace pcnl::reg {

namespace {

constexpr int kMaxRows = 3 * kMaxPivotPoses;
using PivotMatrix = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::ColMajor, kMaxRows, 6>;
using PivotVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxRows, 1>;

const FlangePose& at(const PivotPoses& p, int i) { return p.pose[static_cast<std::size_t>(i)]; }

Mat3 mean_rotation(const PivotPoses& poses) {
  Mat3 sum = Mat3::Zero();
  for (int i = 0; i < poses.count; ++i) sum += at(poses, i).rotation;
  return sum / std::max(poses.count, 1);
}

/// ∠ of the relative rotation R_iᵀR_j: from its trace, clamped against rounding.
double relative_angle(const Mat3& a, const Mat3& b) {
  const double c = std::clamp(0.5 * ((a.transpose() * b).trace() - 1.0), -1.0, 1.0);
  return std::acos(c);
}

}  // namespace

DesignTool design_tool(const kin::ToolMount& m) {
  DesignTool d;
  d.axis = Vec3(0.0, -std::sin(m.alpha), std::cos(m.alpha));
  d.line_point = Vec3(m.a, 0.0, 0.0);
  d.tip = d.line_point + m.length * d.axis;
  return d;
}

DesignTool advanced(const DesignTool& d, double advance) {
  DesignTool a = d;
  a.tip += advance * d.axis;
  return a;
}

PivotGeometry pivot_geometry(const PivotPoses& poses) noexcept {
  PivotGeometry g;
  if (poses.count < 1) return g;
  const Mat3 mean = mean_rotation(poses);
  // s_k² are the eigenvalues of R̄ᵀR̄, so λ_k = 1 − s_k²: one symmetric eigen-solve gives both.
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(Mat3::Identity() - mean.transpose() * mean);
  g.lambda = eig.eigenvalues();
  g.axes = eig.eigenvectors();
  for (int k = 0; k < 3; ++k) g.s[k] = std::sqrt(std::clamp(1.0 - g.lambda[k], 0.0, 1.0));
  g.conditioning = std::sqrt(std::max(0.0, 1.0 - g.s[0]));
  for (int i = 0; i < poses.count; ++i) {
    for (int j = i + 1; j < poses.count; ++j) {
      g.spread = std::max(g.spread, relative_angle(at(poses, i).rotation, at(poses, j).rotation));
    }
  }
  return g;
}

bool solve_pivot(const PivotPoses& poses, int skip, Vec3& tip, Vec3& divot) noexcept {
  const int n = poses.count - (skip >= 0 && skip < poses.count ? 1 : 0);
  if (n < 3) return false;
  PivotMatrix a(3 * n, 6);
  PivotVector b(3 * n);
  int row = 0;
  for (int i = 0; i < poses.count; ++i) {
    if (i == skip) continue;
    a.block<3, 3>(row, 0) = at(poses, i).rotation;
    a.block<3, 3>(row, 3) = -Mat3::Identity();
    b.segment<3>(row) = -at(poses, i).translation;
    row += 3;
  }
  const Eigen::ColPivHouseholderQR<PivotMatrix> qr(a);
  if (qr.rank() < 6) return false;
  const Eigen::Matrix<double, 6, 1> x = qr.solve(b);
  tip = x.head<3>();
  divot = x.tail<3>();
  return tip.allFinite() && divot.allFinite();
}

bool solve_pivot_closed_form(const PivotPoses& poses, Vec3& tip, Vec3& divot) noexcept {
  const int n = poses.count;
  if (n < 3) return false;
  const Mat3 mean = mean_rotation(poses);
  Vec3 p_mean = Vec3::Zero();
  for (int i = 0; i < n; ++i) p_mean += at(poses, i).translation;
  p_mean /= n;
  Vec3 rhs = Vec3::Zero();
  for (int i = 0; i < n; ++i) rhs -= (at(poses, i).rotation - mean).transpose() * (at(poses, i).translation - p_mean);
  const Eigen::FullPivLU<Mat3> lu(n * (Mat3::Identity() - mean.transpose() * mean));
  if (!lu.isInvertible()) return false;
  tip = lu.solve(rhs);
  divot = mean * tip + p_mean;
  return tip.allFinite() && divot.allFinite();
}

double sigma_across(const Mat3& cov, const Vec3& u) {
  const Mat3 p = Mat3::Identity() - u * u.transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(p * cov * p);
  return std::sqrt(std::max(0.0, eig.eigenvalues()[2]));
}

Vec3 roll_reference(const Vec3& u) {
  const Vec3 x = std::abs(u.dot(Vec3::UnitX())) > std::cos(kin::deg_to_rad(20)) ? Vec3::UnitY() : Vec3::UnitX();
  return (x - x.dot(u) * u).normalized();
}

}  // namespace pcnl::reg
