// The tool frame a calibration file gives (specs/registration.md §5.4): tip, shaft axis and roll
// reference of the record in SI, the two directions normalised — what `calibrate use FILE` puts
// on the chain (kin::ChainParams::frame), for the offline tools that take a calibration file.
#pragma once

#include "src/kinematics/types.hpp"
#include "src/reg/calibration_file.hpp"

namespace pcnl::reg {

inline kin::ToolFrame calibrated_tool(const CalibrationRecord& rec) {
  const auto v = [](const std::array<double, 3>& a) { return kin::Vec3(a[0], a[1], a[2]); };
  kin::ToolFrame t;
  t.tip_in_flange = v(rec.tip_in_flange_mm) * 1e-3;
  t.axis_in_flange = v(rec.axis_in_flange).normalized();
  t.x_in_flange = v(rec.x_in_flange).normalized();
  return t;
}

/// `params` with the calibrated tool as its frame.
inline kin::ChainParams with_tool(kin::ChainParams params, const kin::ToolFrame& tool) {
  params.has_frame = true;
  params.frame = tool;
  return params;
}

}  // namespace pcnl::reg
