// Expert demonstrations for the guidance field (specs/haptic-field.md, thesis eq. 2.19): the CSV
// format they are recorded in, its strict reader, and arc-length resampling.
//
// CSV: a header line `t_s,x_m,y_m,z_m`, then one sample per line — time [s], strictly
// increasing, and the tool-tip position [m] in the robot base frame. Blank lines and lines
// starting with '#' are skipped. The reader also checks the samples against DemoLimits
// (config/field.toml [demonstrations]): every sample inside the workspace box, consecutive
// samples no further apart than the largest step, and the points resampling would make within
// the memory budget, counted while reading, before anything is resampled. A file written in
// millimetres under the metre header fails the box check with a message saying so. Every error
// names the file, line and column and what was expected (config::ConfigError); nothing is
// returned from a file with an error.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/kinematics/types.hpp"

namespace pcnl::field {

struct Demonstration {
  std::string source;             ///< file name, for messages
  std::vector<double> t;          ///< [s] per sample (empty after resampling)
  std::vector<kin::Vec3> points;  ///< [m] base frame; the last one is the goal
};

inline constexpr const char* kDemoHeader = "t_s,x_m,y_m,z_m";

/// What a demonstration may contain. The defaults are config/field.toml's.
struct DemoLimits {
  kin::Vec3 box_min = kin::Vec3(-0.5, -0.5, -0.2);  ///< [m] workspace box, base frame
  kin::Vec3 box_max = kin::Vec3(0.5, 0.5, 0.6);     ///< [m]
  double max_step = 0.005;                          ///< [m] between consecutive samples
  double spacing = 1e-3;                            ///< [m] the resampling the budget counts
  /// Resampled points allowed (about 80 bytes each with its kernel point: 1e6 ≈ 80 MB).
  std::size_t max_points = 1'000'000;
  std::string budget_key = "demonstrations.max_points";  ///< named in the budget's message
};

/// Reads one demonstration; throws config::ConfigError.
Demonstration read_demonstration(const std::string& path, const DemoLimits& limits = {});
Demonstration parse_demonstration(const std::string& text, const std::string& name, const DemoLimits& limits = {});

/// The most points resample(d, spacing) returns: floor(arc length / spacing) + 2.
std::size_t resampled_points_bound(double arc_length, double spacing);
/// Writes the CSV format (for recording and tests).
std::string format_demonstration(const Demonstration& d);

/// Points at equal arc-length spacing `spacing` [m] along the polyline, from its first point to
/// its last (which is kept exactly, so the last interval is between spacing/2 and
/// 3·spacing/2). Repeated samples
/// (the expert holding still) contribute nothing. Needs a path longer than zero.
Demonstration resample(const Demonstration& d, double spacing);

/// Path length [m].
double arc_length(const std::vector<kin::Vec3>& points);

/// A 64-bit FNV-1a hash of the points' bytes, in order (the field file records it).
std::uint64_t hash_points(const std::vector<Demonstration>& demos);

}  // namespace pcnl::field
