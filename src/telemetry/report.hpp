// The per-phase report of a run, from its telemetry: for each phase of the procedure that the
// log contains (incision, puncture, navigation, retraction), how long it took, how far the tip
// travelled, how well it tracked (tip error), how well the RCM held, how far the tip strayed
// from the planned path, the guidance force, and the interlock trips; with the closest approach
// to the stone when its position is given. Interlocks and states are printed by name.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "src/telemetry/record.hpp"

namespace pcnl::telemetry {

struct PhaseFigures {
  bool present = false;
  double start_s = 0, seconds = 0;               ///< from the log's first record
  double travel = 0;                             ///< [m] tip path length
  double tip_error_mean = 0, tip_error_max = 0;  ///< [m] while tracking a target
  double rcm_max = 0, rcm_rms = 0;               ///< [m] while the tool is inside
  double path_dev_mean = 0, path_dev_max = 0;    ///< [m] on the route (the approach left out)
  double force_max = 0;                          ///< [N] guidance rendered
  double depth_max = 0;                          ///< [m]
  int trips = 0;                                 ///< newly latched interlocks
  std::uint32_t tripped = 0;                     ///< their mask
};

struct RunReport {
  std::array<PhaseFigures, 5> phase{};  ///< index as TickRecord::phase (0: outside the procedure)
  PhaseFigures approach{};              ///< the move to the stand-off pose (within incision): time and travel
  double seconds = 0;
  std::size_t records = 0;
  bool has_stone = false;
  double stone_closest = 0;    ///< [m] closest tip approach to the stone
  double stone_closest_t = 0;  ///< [s] when
  bool retracted = false;      ///< the run ended with the tool outside after a retraction
  int trips = 0;
  std::uint32_t tripped = 0;     ///< every interlock that latched during the run
  std::uint32_t last_state = 0;  ///< the state id of the last record
  double tick_max_us = 0;
};

RunReport run_report(const std::vector<TickRecord>& r, const double* stone_xyz = nullptr);
/// The report as an aligned table (what `pcnl-log report` prints); `names` gives the path of
/// a state id (fsm::state_path_of_id).
std::string format_report(const RunReport& rep, StateNames names);

}  // namespace pcnl::telemetry
