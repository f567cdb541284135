// The simulated paired-point registration of pcnl-register montecarlo and the unit tests:
// fiducial layouts in mm (the check-value layout of specs/registration.md §3.4 among them), seeded
// random true poses T_base←image, simulated touches y_k = T·x_k + ε with isotropic ε of 3-D RMS
// `fle` (per-axis σ = fle/√3), as the spec's touch oracle draws them, and the points and the
// correlation of the Monte Carlo. Not used by the controller.
#pragma once

#include <cmath>
#include <initializer_list>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "src/reg/paired_point.hpp"

namespace pcnl::reg::sim {

constexpr double kMm = 1e-3;

/// Points from mm triples.
inline reg::Points points_mm(std::initializer_list<std::array<double, 3>> p) {
  reg::Points out(3, static_cast<Eigen::Index>(p.size()));
  Eigen::Index k = 0;
  for (const auto& a : p) out.col(k++) = reg::Vec3(a[0], a[1], a[2]) * kMm;
  return out;
}

inline reg::Vec3 mm3(double x, double y, double z) { return reg::Vec3(x, y, z) * kMm; }

/// §3.4's check-value layout: (±60, ±50, 0) and (0, ±70, −40) mm, N = 6.
inline reg::Points check_layout() {
  return points_mm({{60, 50, 0}, {-60, 50, 0}, {-60, -50, 0}, {60, -50, 0}, {0, 70, -40}, {0, -70, -40}});
}

/// N = 4, nearly coplanar: the rectangle of the check layout, ±3 mm out of its plane.
inline reg::Points coplanar_layout() { return points_mm({{60, 50, 3}, {-60, 50, -3}, {-60, -50, 3}, {60, -50, -3}}); }

/// N = 8: the check layout and two fiducials on the x axis above its plane.
inline reg::Points eight_layout() {
  return points_mm(
      {{60, 50, 0}, {-60, 50, 0}, {-60, -50, 0}, {60, -50, 0}, {0, 70, -40}, {0, -70, -40}, {80, 0, 20}, {-80, 0, 20}});
}

/// A rotation uniform over SO(3) (a normalised Gaussian quaternion) and a translation within
/// ±300 mm per axis: the image origin is anywhere, as a scanner's is.
inline reg::RigidTransform random_pose(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  const Eigen::Quaterniond q = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  return {q.toRotationMatrix(), reg::Vec3(u(rng), u(rng), u(rng))};
}

/// The touches of `image` under the true pose, with isotropic noise of 3-D RMS `fle` [m].
inline reg::FiducialSet touched(const reg::Points& image, const reg::RigidTransform& truth, double fle, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, fle / std::sqrt(3.0));
  reg::FiducialSet f;
  f.image = image;
  f.robot.resize(3, image.cols());
  for (Eigen::Index k = 0; k < image.cols(); ++k) f.robot.col(k) = truth(image.col(k)) + reg::Vec3(g(rng), g(rng), g(rng));
  return f;
}

/// |T̂·r − T·r| [m]: the registration's error at r (image frame).
inline double error_at(const reg::RigidTransform& estimate, const reg::RigidTransform& truth, const reg::Vec3& r) {
  return (estimate(r) - truth(r)).norm();
}

/// A point where the Monte Carlo compares observed and predicted TRE (image frame).
struct CheckPoint {
  const char* name;
  reg::Vec3 r;  ///< [m]
};
constexpr int kCheckPointCount = 3;
/// §3.4's target and two off-centre points, for the Fitzpatrick check of §6.
inline const std::array<CheckPoint, kCheckPointCount>& check_points() {
  static const std::array<CheckPoint, kCheckPointCount> p = {CheckPoint{"target (0,0,-80)", mm3(0, 0, -80)},
                                                             CheckPoint{"off-centre (70,-60,-50)", mm3(70, -60, -50)},
                                                             CheckPoint{"off-centre (-90,40,30)", mm3(-90, 40, 30)}};
  return p;
}

/// Pearson's correlation coefficient of two equally long samples.
inline double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace pcnl::reg::sim
