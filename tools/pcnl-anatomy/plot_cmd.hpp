// `pcnl-anatomy plot SCENARIO [--path PATH.toml] [--target NAME] [--view supine|prone]
// [--half-width-mm W] --out PNG` (specs/imaging-anatomy.md §6): axial, coronal and sagittal
// slices through the target, and with a path the plane through its entry, target and closest
// approach; labels by nearest-voxel lookup at each pixel centre (never interpolated), coloured
// by the .seg.nrrd's SegmentN_Color or a class palette and named in the legend; planes
// axis-aligned in LPS at the finest spacing, pixels spanning centre ± ½; the path projected,
// solid within ±2 mm of a plane; entry, target and closest approach marked ("bone: 6.30 mm ≥
// margin 5 + tool 0.64 + grid 1.39"). The edge letters are computed by the script from the
// plotted axis vectors (tools/pcnl-anatomy/plot_slices.py).
#pragma once

#include <string>

#include "tools/common/cli.hpp"

namespace pcnl::anatomy_tool {

extern const char* const kPlotUsage;

/// Runs the subcommand; 0 drawn, 1 refused input or a failed plot, 2 usage (cli::UsageError).
int plot_cmd(const std::string& scenario, const cli::Args& a);

}  // namespace pcnl::anatomy_tool
