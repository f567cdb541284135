// config/field.toml: the guidance field's build parameters, grid defaults and rendering clamp,
// what a demonstration may contain ([demonstrations]) and what pcnld checks of a field when it
// loads one ([load]: coverage of the route with a margin, forces along it against the clamp).
// Every number has a physical range (docs/config-ranges.md, beside each key in the file), checked
// at load: "file:line:col: key: expected a value in [a, b] unit, found v".
#pragma once

#include <string>

#include "src/config/toml_table.hpp"
#include "src/field/field.hpp"
#include "src/field/field_lookup.hpp"

namespace pcnl::field {

/// The ranges of the keys pcnl-field build can also take on its command line.
inline constexpr config::Range kResampleSpacingMm{0.05, 20, "mm"};  ///< field.resample_spacing_mm
inline constexpr config::Range kSigmaFactor{0.25, 5, ""};           ///< field.sigma_factor
inline constexpr config::Range kPushN{0, 10, "N"};                  ///< field.push_n
inline constexpr config::Range kResolution{2, 1024, "nodes"};       ///< grid.resolution (kMaxDim)

struct FieldConfig {
  std::string file;
  FieldParams params;
  double margin = 0.02;    ///< [m] around the demonstrations when no box is given
  int resolution = 128;    ///< nodes along the longest box edge
  double max_force = 8.0;  ///< [N] device clamp
  OutsidePolicy outside = OutsidePolicy::zero_force;
  DemoLimits demo;  ///< spacing is params.resample_spacing
  /// pcnld: every navigation-route point at least this far inside the field's grid [m].
  double route_margin = 0.005;
  /// pcnld: the largest |F| along the route at most this × safety guidance_max_n.
  double force_factor = 3.0;
};

/// Throws config::ConfigError naming file, key and line.
FieldConfig load_field_config(const std::string& path);
FieldConfig parse_field_config(const std::string& text, const std::string& name);

}  // namespace pcnl::field
