// A simulated operator's hand on the Falcon's grip, for training studies and tests: it follows
// a reference path with a configurable skill — lag (a first-order follower), tremor (8–12 Hz),
// noise, slow drift — and reacts to the force the device renders (compliance). Pure and
// deterministic for a seed; the caller moves the simulated Falcon's grip to position().
#pragma once

#include <cmath>
#include <random>

#include "src/falcon/kinematics.hpp"

namespace pcnl::hal::falcon {

struct HandSkill {
  double bandwidth = 4.0;  ///< [1/s] how fast the hand closes on the reference
  double tremor = 0.0004;  ///< [m] amplitude of the physiological tremor
  double tremor_hz = 9.0;
  double noise = 0.0002;      ///< [m/√s] random walk of the hand
  double drift = 0.002;       ///< [m/s] slow bias toward +x (a novice's habit)
  double compliance = 0.004;  ///< [m/N] how far the rendered force pushes the hand
};

class OperatorHand {
 public:
  OperatorHand(HandSkill skill, pcnl::falcon::Vec3 start, unsigned seed = 1) : k_(skill), p_(start), base_(start), rng_(seed) {}

  /// Advances by dt [s] toward `reference`, pushed by `force` [N] (device frame).
  void step(double dt, const pcnl::falcon::Vec3& reference, const pcnl::falcon::Vec3& force) {
    t_ += dt;
    std::normal_distribution<double> n(0.0, 1.0);
    const pcnl::falcon::Vec3 target = reference + k_.compliance * force + pcnl::falcon::Vec3(k_.drift * t_, 0, 0);
    base_ += (target - base_) * std::min(1.0, k_.bandwidth * dt);
    base_ += k_.noise * std::sqrt(dt) * pcnl::falcon::Vec3(n(rng_), n(rng_), n(rng_));
    const double w = 2 * M_PI * k_.tremor_hz * t_;
    p_ = base_ + k_.tremor * pcnl::falcon::Vec3(std::sin(w), std::sin(1.3 * w + 1.0), 0.5 * std::sin(0.7 * w + 2.0));
  }
  const pcnl::falcon::Vec3& position() const { return p_; }
  void reset(const pcnl::falcon::Vec3& p) { p_ = base_ = p, t_ = 0; }

 private:
  HandSkill k_;
  pcnl::falcon::Vec3 p_, base_;
  double t_ = 0;
  std::mt19937_64 rng_;
};

}  // namespace pcnl::hal::falcon
