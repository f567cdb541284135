// The Setup commands that do not run on the loop (specs/registration.md §5, §7): the pivot solve
// (reg::calibrate_pivot builds text), the files (calibrate save|use, register save|use) and the
// verification's consequence — the scenario's geometry taken into the base frame once, the route
// prepared again with the calibrated tool. Each runs in three steps, as load-plan does
// (fsm::System::prepare_plan / install_plan): begin on the loop thread between ticks (checks the
// state, copies what it needs from the session into the job: fixed arrays, no allocation), run
// on another thread (the console's service thread, a script's worker), finish on the loop thread
// between ticks (moves the results in: pointers swapped, strings moved; the results replaced stay
// in the job and are destroyed off the loop).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "src/control/command.hpp"
#include "src/reg/calibration_file.hpp"
#include "src/reg/registration_file.hpp"
#include "src/reg/setup_session.hpp"
#include "src/safety/anatomy.hpp"

namespace pcnl::fsm {

struct LoadedPlan;

struct SetupJob {
  enum class Kind : std::uint8_t { none, cal_solve, cal_axis_solve, cal_save, cal_use, reg_verify, reg_save, reg_use };
  Kind kind = Kind::none;
  control::Command command;
  std::string file;  ///< save, use: as typed (absolute); "" for save: the default name beside the log

  // ---- the snapshot (begin, on the loop)
  reg::PivotPoses poses{};
  std::array<kin::Joints, reg::kMaxPivotPoses> pose_q{};
  std::array<std::int64_t, reg::kMaxPivotPoses> pose_t{};
  reg::PivotPoses axis_poses{};  ///< cal_axis_solve: the second point's (the tip's in `poses`)
  std::array<kin::Joints, reg::kMaxPivotPoses> axis_q{};
  std::array<std::int64_t, reg::kMaxPivotPoses> axis_t{};
  double advance = 0.0;  ///< [m] the measured slide
  reg::PairedPointResult registration{};
  std::array<reg::FiducialTouch, reg::kMaxSessionFiducials> touches{};
  int check_index = -1;
  reg::CheckResult check{};
  kin::ToolFrame tool{};  ///< the calibrated tool in use (verify, register use)

  // ---- the results (run, off the loop)
  bool ok = false;
  std::string reply;  ///< "ok …", "refused: …", "error: …"
  reg::PivotResult pivot;
  reg::PivotResult axis_pivot;  ///< cal_axis_solve: the far tip's
  reg::AxisResult axis;
  std::unique_ptr<reg::CalibrationRecord> calibration;
  std::unique_ptr<reg::RegistrationRecord> record;
  std::unique_ptr<LoadedPlan> plan;              ///< the route in the base frame, after the registration
  std::unique_ptr<safety::Anatomy> anatomy;      ///< the scenario's structures in the base frame
  reg::Rigid base_from_image;                    ///< applied to the geometry (identity: a base-frame scenario)
  std::uint64_t file_hash = 0;                   ///< the file written or read (its own hash)

  SetupJob();
  ~SetupJob();
};

/// Whether a console command runs as a SetupJob.
bool is_setup_job(const control::Command& c) noexcept;

}  // namespace pcnl::fsm
