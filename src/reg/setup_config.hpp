// The [setup] table of config/registration.toml (specs/registration.md §5.3, §5.4): how Setup
// moves the tool by the Falcon — the teleop map's scale, the tip's speed limit, pivot mode's turn
// rate and the handle button that toggles it — and whether a base-frame scenario may skip the
// registration on real devices. Every number inside its physical range (docs/config-ranges.md),
// converted to SI. The other tables of the file belong to their own loaders and are not read here.
#pragma once

#include <string>

namespace pcnl::reg {

struct SetupConfig {
  double teleop_scale = 0.2;             ///< tip displacement per handle displacement in Setup
  double max_tip_speed = 0.010;          ///< [m/s] Setup's tip speed: teleop, jog, goto
  double max_pivot_rate = 0.17453292519943295;  ///< [rad/s] (10°/s) pivot mode's and a move's turn rate
  int pivot_button = 1;                  ///< bit of HapticSample::buttons that toggles pivot mode
  /// A base-frame scenario is used without registration on real devices (pcnld says so at start).
  bool allow_base_frame_scenario = false;
};

/// The [setup] table; a file without one gives the spec's defaults (the table came after the
/// file's first version); inside it every key is required. Throws config::ConfigError
/// (file:line:col: setup.key: expected a value in [a, b] unit, found v).
SetupConfig load_setup_config(const std::string& path);
SetupConfig parse_setup_config(const std::string& text, const std::string& name);

}  // namespace pcnl::reg
