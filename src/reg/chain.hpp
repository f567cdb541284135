// The chain check of specs/registration.md §5.4 ("Chain") and the Standby row of §5.2: before
// the procedure may start, the calibration, the registration, the scenario and the path must
// belong together and be fresh. Pure (no clock: the caller passes now as UTC seconds; no I/O):
// the first link that does not hold decides, and the reason names both values of what does not
// match, in the order below —
//
//   no calibration · calibration for another tool id · for another robot serial · calibration
//   dated in the future · older than cal_max_age_days · no registration · the registration's
//   calibration_hash ≠ the calibration's hash · registration created before its calibration ·
//   registration dated in the future · older than max_age_min (since its verification, or its
//   creation while unverified: verifying again renews it) · not verified · suspect after a fault
//   (e-stop, collision: verify again) · the registration's scenario_hash ≠ the scenario's · the
//   path's scenario hash ≠ the registration's.
#pragma once

#include <cstdint>
#include <string>

#include "src/reg/calibration_file.hpp"
#include "src/reg/registration_file.hpp"

namespace pcnl::reg {

struct ChainInputs {
  const CalibrationRecord* cal = nullptr;  ///< the calibration in use (null: none)
  const RegistrationRecord* reg = nullptr;  ///< the registration in use (null: none)
  std::uint64_t scenario_hash = 0;          ///< of the loaded scenario
  std::uint64_t path_scenario_hash = 0;     ///< the loaded path's scenario_hash; 0: no path loaded (not checked here)
  std::string tool_id, robot_serial;        ///< what is mounted / connected now
  std::int64_t now_s = 0;                   ///< now, UTC seconds since the epoch
  double max_age_min = 240;                 ///< [min] [registration] max_age_min
  double cal_max_age_days = 30;             ///< [d] [calibration] max_age_days
  bool suspect = false;                     ///< an e-stop or collision since the last verification
};

enum class ChainCheck : std::uint8_t {
  none,
  no_calibration,
  calibration_tool,
  calibration_robot,
  calibration_future,
  calibration_age,
  no_registration,
  calibration_hash,
  registration_before_calibration,
  registration_future,
  registration_age,
  not_verified,
  suspect,
  scenario_hash,
  path_hash,
};

const char* chain_check_name(ChainCheck c) noexcept;  ///< "calibration_hash", …

struct ChainVerdict {
  bool ok = false;
  ChainCheck check = ChainCheck::none;  ///< the link that refused (none when ok)
  std::string reason;                   ///< why, naming both values; "" when ok
};

ChainVerdict check_chain(const ChainInputs& in);

}  // namespace pcnl::reg
