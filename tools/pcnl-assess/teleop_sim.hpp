// One simulated training trial of thesis §2.4, at 1 kHz: an operator's hand on the Falcon
// (hal/falcon/operator_hand.hpp) teleoperates the tool tip from kStartDepth along the planned
// path (through the skin) to the scenario's stone, the arm keeping the shaft through the entry
// point; in the guided condition the guidance field, built from simulated expert
// demonstrations, pushes the hand.
//
// The loop, per tick (dt = 1 ms):
//   operator   intends the point r(s) = P(s) + o(s) of its mental path: P the planned path (by
//              arc length from the start to the goal), o its knowledge error (PathOffset), s a
//              minimum-jerk progress over its movement time T. It watches the tip with a delay
//              τ and corrects, in tip space, by a leaky integral c' = k_v·e⊥ − λ·c of the error
//              to its own intention across the direction of travel (it sees that the tip is off
//              its line; the pace along the line is its motor plan). From T on it homes in on
//              the visible stone: c' = k_v·(goal − seen tip), no leak.
//   hand       OperatorHand::step toward hand_anchor + (r + c − tip_start)/scale, pushed by the
//              last tick's rendered force (compliance): lag, tremor, noise, drift are its own.
//   mapping    tip target = tip_start + scale·(hand − hand_anchor), device frame = base frame
//              (rotation identity, scale 1).
//   arm        a warm RcmIk solve of the tip target through the entry point from the last
//              command (an unusable solve keeps it); the measured joints follow the command with
//              a first-order servo lag (kArmBandwidth), so the measured shaft leaves the entry
//              point by what the joint-space lag makes of the RCM manifold's curvature: the RCM
//              deviation is the measured shaft line's distance from the entry point.
//   field      guided: F = FieldLookup::force(measured tip, its velocity), clamped; else 0.
// The trial ends `kHold` after the tip first comes within the goal radius, or at T + kOvertime.
// Every tick fills a telemetry::TickRecord, and evaluate_trial scores the run against the
// planned path and the stone. Deterministic for a seed.
//
// The World is what all trials share, built once: the plan (NSGA-II with the scenario's
// settings, the knee of the front), the arm's IK, the expert's demonstrations (the expert
// operator, unguided, following P exactly), and the field built from them with
// config/field.toml's parameters.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hal/falcon/operator_hand.hpp"
#include "src/assess/metrics.hpp"
#include "src/field/field.hpp"
#include "src/field/field_config.hpp"
#include "src/field/field_lookup.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "src/plan/scenario.hpp"

namespace pcnl::assess::study {

using hal::falcon::HandSkill;

inline constexpr double kDt = 1e-3;            ///< [s] the control tick
inline constexpr double kStartDepth = 0.010;   ///< [m] the trial starts this far along the path (through the skin)
inline constexpr double kArmBandwidth = 60.0;  ///< [1/s] joint servo: q̇ = ω·(q_cmd − q)
inline constexpr double kHold = 0.3;           ///< [s] the trial ends this long after reaching the goal
inline constexpr double kOvertime = 10.0;      ///< [s] ... or this long after the movement time
inline constexpr double kScale = 1.0;          ///< tip displacement per hand displacement
inline constexpr int kModes = 3;               ///< sine modes of a PathOffset

/// A smooth offset along the path, o(s) = Σⱼ aⱼ·sin(jπs) for s in [0, 1] from the start to the
/// goal: zero at both ends (the operator knows where it starts and sees the stone).
struct PathOffset {
  std::array<kin::Vec3, kModes> a = zeros();  ///< [m] base frame

  /// Eigen leaves a default-constructed vector uninitialised, even in `{}`.
  static std::array<kin::Vec3, kModes> zeros() {
    std::array<kin::Vec3, kModes> z;
    z.fill(kin::Vec3::Zero());
    return z;
  }

  kin::Vec3 at(double s) const;
  /// sqrt(∫₀¹ |o(s)|² ds) [m].
  double rms() const;
};

/// What an operator brings to a trial.
struct Operator {
  HandSkill hand;              ///< lag, tremor, noise, drift, compliance
  double visual_gain = 1.5;    ///< [1/s] k_v of the visual correction
  double visual_leak = 1.0;    ///< [1/s] λ during the movement
  double visual_delay = 0.15;  ///< [s] τ
  double movement_time = 7.0;  ///< [s] T of the planned movement
  PathOffset knowledge;        ///< o: its mental path's offset from the planned one
};

/// The operator who demonstrates: fast, steady, no drift, knows the path.
Operator expert_operator();

struct WorldOptions {
  std::string scenario_file = "config/scenarios/phantom.toml";
  std::string robot_file = "config/meca500.toml";
  std::string field_file = "config/field.toml";
  int demonstrations = 3;
  std::uint64_t seed = 1;
  int threads = 0;  ///< planner and field build (0: every core)
};

/// The nearest point of the planned path.
struct Projection {
  kin::Vec3 point = kin::Vec3::Zero();
  kin::Vec3 tangent = kin::Vec3::UnitZ();  ///< unit, toward the goal
  double s = 0.0;                          ///< progress from the start (0) to the goal (1)
  double distance = 0.0;                   ///< [m]
};

struct TrialOutcome {
  bool guided = false;
  TrialMetrics metrics;
  PathOffset executed;              ///< the tip path's deviation from P across it, as modes
  PathOffset felt;                  ///< the rendered force across P divided by the field's stiffness (0 unguided)
  std::vector<kin::Vec3> tip_path;  ///< measured tips, every keep_every-th tick (if asked)
  int ik_unusable = 0;              ///< ticks whose solve was not usable (the command was held)
  int ticks = 0;
};

class World {
 public:
  /// Plans, demonstrates and builds the field; `log` gets one line per stage. Throws
  /// config::ConfigError for bad files and std::runtime_error when the scenario has no
  /// feasible path or the arm cannot follow it.
  explicit World(const WorldOptions& o, const std::function<void(const std::string&)>& log = {});
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const plan::Scenario& scenario() const { return scenario_; }
  const std::vector<kin::Vec3>& reference() const { return reference_; }  ///< the planned path, polyline
  const kin::Vec3& entry() const { return reference_.front(); }
  const kin::Vec3& goal() const { return reference_.back(); }
  const kin::Vec3& start() const { return start_; }
  const kin::RcmIk& ik() const { return *ik_; }
  const kin::Joints& start_joints() const { return q_start_; }
  const AssessOptions& assess_options() const { return assess_; }
  const field::FieldGrid& field() const { return grid_; }
  const field::FieldLookup* lookup() const { return lookup_.get(); }  ///< nullptr until built
  double stiffness_at(const kin::Vec3& x) const { return grid_.params.stiffness.at(x); }
  const std::vector<TrialOutcome>& demonstrations() const { return demos_; }
  double path_length() const { return arc_.back(); }

  /// The planned path at progress s in [0, 1] (arc length from the start to the goal).
  kin::Vec3 planned(double s) const;
  kin::Vec3 tangent(double s) const;
  Projection project(const kin::Vec3& p) const;
  /// The modes of the offset of a path (points in order) from P, across P.
  PathOffset offset_of(const std::vector<kin::Vec3>& points) const;

 private:
  double arc_at(double s) const { return start_arc_ + s * (arc_.back() - start_arc_); }
  std::size_t segment_at(double arc) const;

  plan::Scenario scenario_;
  std::vector<kin::Vec3> reference_;
  std::vector<double> arc_;  ///< cumulative arc length at each polyline vertex
  double start_arc_ = 0.0;
  kin::Vec3 start_ = kin::Vec3::Zero();
  std::unique_ptr<kin::RcmIk> ik_;
  kin::Joints q_start_ = kin::Joints::Zero();
  AssessOptions assess_;
  field::FieldConfig field_cfg_;
  field::FieldGrid grid_;
  std::unique_ptr<field::FieldLookup> lookup_;
  std::vector<TrialOutcome> demos_;
};

/// Runs one trial; `keep_every` > 0 keeps every keep_every-th measured tip in tip_path.
TrialOutcome run_trial(const World& w, const Operator& op, bool guided, std::uint64_t seed, int keep_every = 0);

}  // namespace pcnl::assess::study
