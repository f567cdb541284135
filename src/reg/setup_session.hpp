// The Setup state's working memory (specs/registration.md §5): the pivot poses of the tool
// calibration with their joints, the fiducial touches (name → robot point and joints), the still
// detector that decides when a pose or a touch may be recorded (§5.3: FK tip speed < 0.2 mm/s over
// 300 ms, joints averaged over the window, ≥ 10 samples), and the results (PivotResult,
// PairedPointResult, CheckResult), with the guard texts of §5.2 ("why not yet") for every
// operation that is refused.
//
// Pure and bounded: no I/O, no clock (times come in with the samples), fixed capacity (32 pivot
// poses, 24 fiducials, a ring of kStillCapacity samples). feed() runs in the 1 kHz tick: O(1), no
// heap, no exceptions. The other calls run between ticks on the loop thread and allocate nothing
// either; the one solve that builds strings (calibrate_pivot) runs off the loop, on a copy of the
// poses, and its result is moved in by install_calibration (a move of its strings, no allocation).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "src/kinematics/types.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/pivot.hpp"

namespace pcnl::reg {

/// Fiducials a session knows (fit and check together).
inline constexpr int kMaxSessionFiducials = 24;
/// Samples the still detector keeps: 300 ms at up to 3.4 kHz.
inline constexpr int kStillCapacity = 1024;

/// The two-point axis's measured advance Δ (specs/registration.md §2.2 B), [m].
inline constexpr double kMinAxisAdvance = 20e-3;
inline constexpr double kMaxAxisAdvance = 50e-3;

/// §5.3 recording rule, SI.
struct StillRule {
  double max_speed = 0.2e-3;  ///< [m/s] FK tip speed over the window
  double window = 0.3;        ///< [s]
  int min_samples = 10;
};

struct StillVerdict {
  bool still = false;
  kin::Joints q_mean = kin::Joints::Zero();  ///< [rad] averaged over the window
  double speed = 0.0;                        ///< [m/s] the tip's over the window
  double span = 0.0;                         ///< [s] the window held
  int samples = 0;
  Text why{};  ///< when not still: what is missing, in mm/s and ms
};

/// One measured-joints sample per tick into a fixed ring; evaluate() looks back one window.
class StillDetector {
 public:
  /// In the tick: O(1), no heap.
  void feed(std::int64_t t_ns, const kin::Joints& q, const kin::Vec3& tip) noexcept;
  void reset() noexcept { count_ = 0; }
  /// Between ticks: bounded by kStillCapacity.
  StillVerdict evaluate(const StillRule& rule) const noexcept;

 private:
  struct Sample {
    std::int64_t t_ns;
    kin::Joints q;
    kin::Vec3 tip;
  };
  std::array<Sample, kStillCapacity> ring_{};
  int head_ = 0;   ///< next write
  int count_ = 0;  ///< valid samples, ≤ kStillCapacity
};

enum class FiducialRole : std::uint8_t { fit, check };

/// What a session knows of one fiducial: its name, image position and role (from the scenario).
struct SessionFiducial {
  Label name{};
  Vec3 image = Vec3::Zero();  ///< [m] image frame (LPS) or base, as the scenario says
  FiducialRole role = FiducialRole::fit;
};

struct FiducialTouch {
  bool touched = false;
  Vec3 robot = Vec3::Zero();             ///< [m] base: the calibrated tip at the averaged joints
  kin::Joints q = kin::Joints::Zero();   ///< [rad] averaged still joints
  double check_error = -1.0;             ///< [m] a check fiducial's verification error, −1 until verified
};

/// The answer of every session operation: ok, or refused with why (NUL-ended, mm/deg).
struct SessionReply {
  bool ok = false;
  Text text{};
};

class SetupSession {
 public:
  SetupSession() = default;

  // ---------------------------------------------------------------- configuration (between ticks)
  void set_limits(const CalibrationLimits& cal, const RegistrationLimits& reg, const StillRule& still) noexcept;
  /// The scenario's fiducials (at most kMaxSessionFiducials; the rest ignored, count returned).
  int set_fiducials(const SessionFiducial* f, int n) noexcept;
  int fiducial_count() const { return n_fid_; }
  const SessionFiducial& fiducial(int k) const { return fid_[static_cast<std::size_t>(k)]; }
  /// Index of a fiducial by name, −1 when unknown.
  int find(std::string_view name) const noexcept;
  /// "F1, F2, …" into out (for "unknown fiducial" texts).
  void fiducial_names(char* out, std::size_t n) const noexcept;

  // ---------------------------------------------------------------- the tick
  void feed(std::int64_t t_ns, const kin::Joints& q, const kin::Vec3& tip) noexcept { still_.feed(t_ns, q, tip); }
  StillVerdict still() const noexcept { return still_.evaluate(rule_); }
  void reset_still() noexcept { still_.reset(); }

  // ---------------------------------------------------------------- tool calibration
  /// Records a pivot pose at the averaged still joints; `flange` is FK of those joints: into the
  /// axis set while axis_collecting(), else the tip's. Refused when not still or full.
  SessionReply add_pose(const StillVerdict& s, const FlangePose& flange, std::int64_t t_ns) noexcept;
  SessionReply drop_pose(int one_based) noexcept;  ///< from the set add_pose records into
  void clear_poses() noexcept;
  int pose_count() const { return poses_.count; }
  const PivotPoses& poses() const { return poses_; }
  const kin::Joints& pose_joints(int k) const { return pose_q_[static_cast<std::size_t>(k)]; }
  std::int64_t pose_time(int k) const { return pose_t_[static_cast<std::size_t>(k)]; }
  /// Whether a solve may start (enough poses), with the §5.2 text when not.
  SessionReply can_solve_calibration() const noexcept;
  /// Moves an off-loop result in (no allocation: its strings are moved). Accepted → the tool
  /// frame below is the calibrated one.
  void install_calibration(PivotResult&& r, const kin::ToolFrame& tool) noexcept;
  /// The tool recalibrated or re-mounted (`calibrate invalidate`): the calibration and every touch
  /// made with it are gone; poses stay (they may be solved again).
  void invalidate_calibration() noexcept;
  bool calibrated() const { return calibrated_; }
  const PivotResult& calibration() const { return pivot_; }
  const kin::ToolFrame& tool() const { return tool_; }

  // ---------------------------------------------------------------- the two-point axis (§2.2 B)
  /// The needle slid `advance` [m] through its clamp after an accepted tip calibration: the second
  /// pose set starts empty and add_pose records into it. Refused: no tip calibration, advance
  /// outside [20, 50] mm.
  SessionReply start_axis(double advance) noexcept;
  /// Back to the tip's pose set (calibrate start|clear, a new tip calibration, invalidate).
  void stop_axis() noexcept;
  bool axis_collecting() const { return axis_active_; }
  double axis_advance() const { return axis_advance_; }
  int axis_pose_count() const { return axis_poses_.count; }
  const PivotPoses& axis_poses() const { return axis_poses_; }
  const kin::Joints& axis_pose_joints(int k) const { return axis_q_[static_cast<std::size_t>(k)]; }
  std::int64_t axis_pose_time(int k) const { return axis_t_[static_cast<std::size_t>(k)]; }
  /// Whether `calibrate axis solve` may start, with the §5.2 text when not.
  SessionReply can_solve_axis() const noexcept;
  /// Moves an accepted two-point solve in: the far tip's pivot and the axis; the tool frame
  /// becomes `tool` (the near tip, the two-point axis, its roll reference). Touches start over.
  void install_axis(PivotResult&& far, const AxisResult& axis, const kin::ToolFrame& tool) noexcept;
  /// Whether the tool in use carries a two-point axis (else the design axis).
  bool axis_calibrated() const { return axis_calibrated_; }
  const AxisResult& axis() const { return axis_; }
  const PivotResult& axis_pivot() const { return axis_pivot_; }

  // ---------------------------------------------------------------- registration
  /// Records the touch of fiducial `k` at the calibrated tip. Refused: no accepted calibration,
  /// unknown index, already touched, not still.
  SessionReply touch(int k, const StillVerdict& s, const Vec3& robot_tip) noexcept;
  SessionReply drop_touch(int k) noexcept;
  const FiducialTouch& touch_of(int k) const { return touch_[static_cast<std::size_t>(k)]; }
  int fit_touched() const noexcept;
  /// The fit fiducials touched, as register_points takes them (names point into this session).
  FiducialSet fit_set() const noexcept;
  /// register_points on the fit touches against `targets`; accepted or warning → solved.
  SessionReply solve_registration(const TargetSet& targets) noexcept;
  bool registration_solved() const { return reg_solved_; }
  const PairedPointResult& registration() const { return reg_; }
  /// Installs a registration from a file (`register use`): solved and verified, with the
  /// verification's figures the file recorded.
  void install_registration(const PairedPointResult& r, const CheckResult& check) noexcept;

  // ---------------------------------------------------------------- verification
  /// The check fiducial `k` touched now: verify_check; recorded (with its error) when accepted
  /// or warned. Refused: not solved, not a check fiducial, not still, error above the limit.
  SessionReply verify(int k, const StillVerdict& s, const Vec3& robot_tip) noexcept;
  bool verified() const { return verified_; }
  const CheckResult& check() const { return check_; }
  int checked_fiducial() const { return checked_; }
  /// After an e-stop or collision: the registration must be verified again (one touch).
  void mark_suspect() noexcept;

  const CalibrationLimits& calibration_limits() const { return cal_lim_; }
  const RegistrationLimits& registration_limits() const { return reg_lim_; }

 private:
  void unsolve() noexcept;

  CalibrationLimits cal_lim_{};
  RegistrationLimits reg_lim_{};
  StillRule rule_{};
  StillDetector still_;

  PivotPoses poses_{};
  std::array<kin::Joints, kMaxPivotPoses> pose_q_{};
  std::array<std::int64_t, kMaxPivotPoses> pose_t_{};
  PivotResult pivot_{};
  bool calibrated_ = false;
  kin::ToolFrame tool_{};

  PivotPoses axis_poses_{};
  std::array<kin::Joints, kMaxPivotPoses> axis_q_{};
  std::array<std::int64_t, kMaxPivotPoses> axis_t_{};
  bool axis_active_ = false;
  double axis_advance_ = 0.0;  ///< [m]
  bool axis_calibrated_ = false;
  PivotResult axis_pivot_{};
  AxisResult axis_{};

  std::array<SessionFiducial, kMaxSessionFiducials> fid_{};
  int n_fid_ = 0;
  std::array<FiducialTouch, kMaxSessionFiducials> touch_{};
  PairedPointResult reg_{};
  bool reg_solved_ = false;
  CheckResult check_{};
  int checked_ = -1;
  bool verified_ = false;
};

}  // namespace pcnl::reg
