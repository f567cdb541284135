// Physical ranges of every numeric key of the shipped config files (docs/config-ranges.md): for
// each key, a value just below its range, just above it, NaN, ±inf and 1e308 are refused with
// "file:line:col: key: expected a value in [a, b] unit, found v" at the value itself; the bounds
// load (a key tied to another: its own range admits them); the shipped files load (field.toml and
// the scenarios included). Files named by a key that cannot be read are reported at that key.
#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "src/anatomy/label_table.hpp"
#include "src/bend/bend_config.hpp"
#include "src/config/box_config.hpp"
#include "src/config/robot_config.hpp"
#include "src/config/toml_table.hpp"
#include "src/field/field_config.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/setup_config.hpp"
#include "src/safety/safety_config.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::config {
namespace {

using Loader = std::function<void(const std::string& text, const std::string& name)>;

struct RangeCase {
  const char* file;    ///< shipped file, relative to the repo
  const char* from;    ///< its exact text holding the value
  const char* to;      ///< the same text with "{}" where the value goes
  const char* key;     ///< dotted key the message names
  double lo, hi;       ///< the documented range
  const char* unit;    ///< "" for none
  bool whole = false;  ///< an integer key
  /// Why the bounds themselves may not load (a tie to another key), or null.
  const char* tie = nullptr;
};

constexpr const char* kClearance = "tied to the entries and targets (on the skin, under it, clear of obstacles)";
constexpr const char* kInfluence = "tied: planner.influence_mm at least the largest margin + 1 mm";
constexpr const char* kMinMax = "tied: max at least min + 1 mm";

void load(const std::string& file, const std::string& text) {
  if (file == "config/meca500.toml") parse_robot_config(text, file);
  else if (file == "config/safety.toml") safety::parse_safety_limits(text, file);
  else if (file == "config/bending.toml") bend::parse_bend_config(text, file);
  else if (file == "config/field.toml") field::parse_field_config(text, file);
  else if (file == "config/scenarios/phantom.toml") plan::parse_scenario(text, file);
  else if (file == "config/registration.toml") reg::parse_setup_config(text, file);
  else if (file == "config/anatomy/labels.example.toml") anatomy::parse_label_table(text, file);
  else parse_box_config(text, file);
}

std::string error_of(const std::string& file, const std::string& text) {
  try {
    load(file, text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

const RangeCase kCases[] = {
    // safety.toml
    {"config/safety.toml", "haptic_max_age_ms   = 10", "haptic_max_age_ms   = {}", "heartbeat.haptic_max_age_ms", 1, 100, "ms"},
    {"config/safety.toml", "arm_max_age_ms      = 20", "arm_max_age_ms      = {}", "heartbeat.arm_max_age_ms", 1, 100, "ms"},
    {"config/safety.toml", "can_node_max_age_ms = 30", "can_node_max_age_ms = {}", "heartbeat.can_node_max_age_ms", 10, 100,
     "ms"},
    {"config/safety.toml", "divergence_deg   = 2.0", "divergence_deg   = {}", "joints.divergence_deg", 0.1, 10, "deg"},
    {"config/safety.toml", "limit_margin_deg = 1.0", "limit_margin_deg = {}", "joints.limit_margin_deg", 0, 30, "deg"},
    {"config/safety.toml", "[45, 45, 45, 90, 90, 120]", "[{}, 45, 45, 90, 90, 120]", "joints.speed_max_deg_s[1]", 1, 150,
     "deg/s"},
    {"config/safety.toml", "[45, 45, 45, 90, 90, 120]", "[45, 45, {}, 90, 90, 120]", "joints.speed_max_deg_s[3]", 1, 180,
     "deg/s"},
    {"config/safety.toml", "[45, 45, 45, 90, 90, 120]", "[45, 45, 45, {}, 90, 120]", "joints.speed_max_deg_s[4]", 1, 300,
     "deg/s"},
    {"config/safety.toml", "[45, 45, 45, 90, 90, 120]", "[45, 45, 45, 90, 90, {}]", "joints.speed_max_deg_s[6]", 1, 500, "deg/s"},
    {"config/safety.toml", "max_deviation_mm = 2.0", "max_deviation_mm = {}", "rcm.max_deviation_mm", 0.1, 10, "mm"},
    {"config/safety.toml", "min_mm = [  50,", "min_mm = [  {},", "workspace.min_mm[1]", -800, 800, "mm"},
    {"config/safety.toml", "max_mm = [ 420,  250, 450]", "max_mm = [ 420,  250, {}]", "workspace.max_mm[3]", -800, 800, "mm"},
    {"config/safety.toml", "max_iterations = 32", "max_iterations = {}", "forbidden_query.max_iterations", 4, 1000, "iterations",
     true},
    {"config/safety.toml", "tip_radius_mm  = 1.0", "tip_radius_mm  = {}", "forbidden_query.tip_radius_mm", 0, 20, "mm"},
    {"config/safety.toml", "to_mm = [0, 0, 200]", "to_mm = [0, 0, {}]", "forbidden[1].to_mm[3]", -800, 800, "mm"},
    {"config/safety.toml", "radius_mm = 60", "radius_mm = {}", "forbidden[1].radius_mm", 0.5, 800, "mm"},
    {"config/safety.toml", "center_mm = [250, 0, -30]", "center_mm = [{}, 0, -30]", "forbidden[2].center_mm[1]", -800, 800, "mm"},
    {"config/safety.toml", "half_extents_mm = [300, 400, 25]", "half_extents_mm = [300, {}, 25]",
     "forbidden[2].half_extents_mm[2]", 0.5, 800, "mm"},
    {"config/safety.toml", "rpy_deg = [0, 0, 0]", "rpy_deg = [0, 0, {}]", "forbidden[2].rpy_deg[3]", -360, 360, "deg"},
    {"config/safety.toml", "guidance_max_n = 3.0", "guidance_max_n = {}", "force.guidance_max_n", 0.1, 9, "N"},
    {"config/safety.toml", "budget_us = 800", "budget_us = {}", "tick.budget_us", 50, 1000, "us"},
    // meca500.toml: the datasheet geometry and joint limits
    {"config/meca500.toml", "alpha_deg        = [  0,  -90,", "alpha_deg        = [  0,  {},", "dh.alpha_deg[2]", -90.5, -89.5,
     "deg"},
    {"config/meca500.toml", "a_mm             = [  0,    0,  135,", "a_mm             = [  0,    0,  {},", "dh.a_mm[3]", 133, 137,
     "mm"},
    {"config/meca500.toml", "a_mm             = [  0,    0,  135,   38,", "a_mm             = [  0,    0,  135,   {},",
     "dh.a_mm[4]", 36, 40, "mm"},
    {"config/meca500.toml", "d_mm             = [135,", "d_mm             = [{},", "dh.d_mm[1]", 133, 137, "mm"},
    {"config/meca500.toml", "0,   70]   # d(i)", "0,   {}]   # d(i)", "dh.d_mm[6]", 68, 72, "mm"},
    {"config/meca500.toml", "theta_offset_deg = [  0,  -90,", "theta_offset_deg = [  0,  {},", "dh.theta_offset_deg[2]", -91, -89,
     "deg"},
    {"config/meca500.toml", "0,    0,    0]   # θ(i)", "0,    0,    {}]   # θ(i)", "dh.theta_offset_deg[6]", -180, 180, "deg"},
    {"config/meca500.toml", "length_mm = 150", "length_mm = {}", "tool.length_mm", 20, 400, "mm"},
    {"config/meca500.toml", "tip_in_flange_mm = [0, 150, 0]", "tip_in_flange_mm = [0, {}, 0]", "tool.frame.tip_in_flange_mm[2]",
     -500, 500, "mm"},
    {"config/meca500.toml", "axis_in_flange   = [0, 1, 0]", "axis_in_flange   = [0, {}, 0]", "tool.frame.axis_in_flange[2]", -1,
     1, ""},
    {"config/meca500.toml", "[tool.tip]          # column t: α(6) and a(6) of the tool step, d = L\nalpha_deg = -90",
     "[tool.tip]\nalpha_deg = {}", "tool.tip.alpha_deg", -180, 180, "deg"},
    {"config/meca500.toml", "a_mm = 0            # [-50, 50] mm", "a_mm = {}", "tool.tip.a_mm", -50, 50, "mm"},
    {"config/meca500.toml", "lower_deg = [-175,", "lower_deg = [{},", "limits.default.lower_deg[1]", -175, 175, "deg"},
    {"config/meca500.toml", "upper_deg = [ 175,   90,", "upper_deg = [ 175,   {},", "limits.default.upper_deg[2]", -70, 90,
     "deg"},
    {"config/meca500.toml", "115, -180]", "115, {}]", "limits.default.lower_deg[6]", -36000, 36000, "deg"},
    {"config/meca500.toml", "max_iterations = 60", "max_iterations = {}", "ik.max_iterations", 1, 10000, "iterations", true},
    {"config/meca500.toml", "polish_iterations = 20", "polish_iterations = {}", "ik.polish_iterations", 0, 1000, "iterations",
     true},
    {"config/meca500.toml", "cold_attempts = 64", "cold_attempts = {}", "ik.cold_attempts", 1, 256, "attempts", true},
    {"config/meca500.toml", "tolerance_m = 1e-7", "tolerance_m = {}", "ik.tolerance_m", 1e-12, 1e-3, "m"},
    {"config/meca500.toml", "degraded_tolerance_m = 1e-4", "degraded_tolerance_m = {}", "ik.degraded_tolerance_m", 1e-7, 0.1,
     "m"},
    {"config/meca500.toml", "gain = 1.0", "gain = {}", "ik.gain", 0.01, 1, ""},
    {"config/meca500.toml", "damping_m2 = 1e-6", "damping_m2 = {}", "ik.damping_m2", 1e-12, 1, "m^2"},
    {"config/meca500.toml", "damping_min_m2 = 1e-12", "damping_min_m2 = {}", "ik.damping_min_m2", 1e-15, 1, "m^2"},
    {"config/meca500.toml", "damping_max_m2 = 0.1", "damping_max_m2 = {}", "ik.damping_max_m2", 1e-6, 1e3, "m^2"},
    {"config/meca500.toml", "max_joint_step_deg = 20", "max_joint_step_deg = {}", "ik.max_joint_step_deg", 0.01, 90, "deg"},
    {"config/meca500.toml", "depth_tolerance_m = 1e-6", "depth_tolerance_m = {}", "ik.depth_tolerance_m", 0, 1e-2, "m"},
    // bending.toml (the first tool and layer stand for every [[tool]] and [[tissue.layer]])
    {"config/bending.toml", "elements = 40", "elements = {}", "model.elements", 1, 160, "elements", true},
    {"config/bending.toml", "length_mm = 150", "length_mm = {}", "tool[1].length_mm", 10, 1000, "mm"},
    {"config/bending.toml", "outer_diameter_mm = 1.27", "outer_diameter_mm = {}", "tool[1].outer_diameter_mm", 0.1, 20, "mm"},
    {"config/bending.toml", "youngs_modulus_gpa = 200", "youngs_modulus_gpa = {}", "tool[1].youngs_modulus_gpa", 1, 1000, "GPa"},
    {"config/bending.toml", "yield_stress_mpa = 1100", "yield_stress_mpa = {}", "tool[1].yield_stress_mpa", 10, 10000, "MPa"},
    {"config/bending.toml", "bevel_force_n = 0.15", "bevel_force_n = {}", "tool[1].bevel_force_n", 0, 5, "N"},
    {"config/bending.toml", "entry_stiffness_n_per_mm = 0.5", "entry_stiffness_n_per_mm = {}", "tissue.entry_stiffness_n_per_mm",
     0, 1000, "N/mm"},
    {"config/bending.toml", "thickness_mm = 3", "thickness_mm = {}", "tissue.layer[1].thickness_mm", 0.1, 1000, "mm"},
    {"config/bending.toml", "stiffness_n_per_m2 = 5.0e4", "stiffness_n_per_m2 = {}", "tissue.layer[1].stiffness_n_per_m2", 0, 1e7,
     "N/m^2"},
    {"config/bending.toml", "max_pivot_angle_deg = 25", "max_pivot_angle_deg = {}", "compensation.max_pivot_angle_deg", 1, 60,
     "deg"},
    {"config/bending.toml", "max_depth_mm = 140", "max_depth_mm = {}", "compensation.max_depth_mm", 5, 1000, "mm"},
    {"config/bending.toml", "max_offset_mm = 3", "max_offset_mm = {}", "compensation.max_offset_mm", 0, 20, "mm"},
    {"config/bending.toml", "max_iterations = 20", "max_iterations = {}", "compensation.max_iterations", 1, 1000, "iterations",
     true},
    {"config/bending.toml", "offset_weight = 0.05", "offset_weight = {}", "compensation.offset_weight", 0, 100, "mm/mm"},
    {"config/bending.toml", "smoothness_weight = 0.01", "smoothness_weight = {}", "compensation.smoothness_weight", 0, 100,
     "mm/mm"},
    {"config/bending.toml", "max_entry_energy_mj = 0.5", "max_entry_energy_mj = {}", "compensation.max_entry_energy_mj", 0, 1000,
     "mJ"},
    // sim.toml (box.toml reads the same keys)
    {"config/sim.toml", "period_ms    = 1.0", "period_ms    = {}", "loop.period_ms", 0.25, 20, "ms"},
    {"config/sim.toml", "priority     = 80", "priority     = {}", "loop.priority", 0, 99, "", true},
    {"config/sim.toml", "cpu          = 1", "cpu          = {}", "loop.cpu", -1, 1023, "", true},
    {"config/sim.toml", "tick_budget_ms = 100", "tick_budget_ms = {}", "loop.tick_budget_ms", 0, 100, "ms"},
    {"config/sim.toml", "stall_tolerance_ms = 100", "stall_tolerance_ms = {}", "loop.stall_tolerance_ms", 0, 500, "ms"},
    {"config/sim.toml", "port    = 10000", "port    = {}", "arm.port", 1, 65535, "", true},
    {"config/sim.toml", "node_id   = 16", "node_id   = {}", "safety_node.node_id", 1, 127, "", true},
    {"config/sim.toml", "host_id   = 1", "host_id   = {}", "safety_node.host_id", 1, 127, "", true},
    {"config/sim.toml", "seed                = 1", "seed                = {}", "sim.phantom.seed", 0, 1e9, "", true},
    {"config/sim.toml", "max_deg             = 10", "max_deg             = {}", "sim.phantom.max_deg", 0, 30, "deg"},
    {"config/sim.toml", "max_mm              = 20", "max_mm              = {}", "sim.phantom.max_mm", 0, 50, "mm"},
    {"config/sim.toml", "tool_error_mm       = 3", "tool_error_mm       = {}", "sim.phantom.tool_error_mm", 0, 10, "mm"},
    {"config/sim.toml", "tool_axis_error_deg = 1", "tool_axis_error_deg = {}", "sim.phantom.tool_axis_error_deg", 0, 3, "deg"},
    {"config/sim.toml", "touch_error_rms_mm  = 0.3", "touch_error_rms_mm  = {}", "sim.phantom.touch_error_rms_mm", 0, 5, "mm"},
    {"config/sim.toml", "repeatability_um    = 1.4", "repeatability_um    = {}", "sim.phantom.repeatability_um", 0, 100, "um"},
    {"config/sim.toml", "divot_mm            = [140, -140, 20]", "divot_mm            = [140, -140, {}]",
     "sim.phantom.divot_mm[3]", -800, 800, "mm"},
    {"config/sim.toml", "scale           = 0.5", "scale           = {}", "teleop.scale", 0.05, 5, ""},
    {"config/sim.toml", "device_to_base  = [[1, 0, 0]", "device_to_base  = [[{}, 0, 0]", "teleop.device_to_base[1][1]", -1, 1,
     ""},
    {"config/sim.toml", "clutch_button   = 0", "clutch_button   = {}", "teleop.clutch_button", 0, 7, "", true},
    {"config/sim.toml", "handle_home_mm  = [0, 0, 125]", "handle_home_mm  = [{}, 0, 125]", "teleop.handle_home_mm[1]", -60, 60,
     "mm"},
    {"config/sim.toml", "handle_home_mm  = [0, 0, 125]", "handle_home_mm  = [0, 0, {}]", "teleop.handle_home_mm[3]", 65, 185,
     "mm"},
    {"config/sim.toml", "align_stiffness_n_m = 150", "align_stiffness_n_m = {}", "teleop.align_stiffness_n_m", 0, 2000, "N/m"},
    {"config/sim.toml", "align_tolerance_mm  = 3", "align_tolerance_mm  = {}", "teleop.align_tolerance_mm", 0.1, 50, "mm"},
    {"config/sim.toml", "align_speed_mm_s    = 10", "align_speed_mm_s    = {}", "teleop.align_speed_mm_s", 0.1, 500, "mm/s"},
    {"config/sim.toml", "path_stiffness_n_m  = 200", "path_stiffness_n_m  = {}", "teleop.path_stiffness_n_m", 0, 2000, "N/m"},
    {"config/sim.toml", "standoff_mm          = 20", "standoff_mm          = {}", "phases.standoff_mm", 2, 100, "mm"},
    {"config/sim.toml", "approach_speed_deg_s = 20", "approach_speed_deg_s = {}", "phases.approach_speed_deg_s", 1, 40, "deg/s"},
    {"config/sim.toml", "insert_speed_mm_s    = 10", "insert_speed_mm_s    = {}", "phases.insert_speed_mm_s", 0.5, 30, "mm/s"},
    {"config/sim.toml", "retract_speed_mm_s   = 15", "retract_speed_mm_s   = {}", "phases.retract_speed_mm_s", 0.5, 30, "mm/s"},
    {"config/sim.toml", "calyx_back_off_mm    = 12", "calyx_back_off_mm    = {}", "phases.calyx_back_off_mm", 0, 50, "mm"},
    {"config/sim.toml", "goal_radius_mm       = 2", "goal_radius_mm       = {}", "phases.goal_radius_mm", 0.2, 10, "mm"},
    {"config/sim.toml", "settle_mm            = 0.5", "settle_mm            = {}", "phases.settle_mm", 0.05, 5, "mm"},
    {"config/sim.toml", "seed      = 1", "seed      = {}", "operator.seed", 0, 1e9, "", true},
    {"config/sim.toml", "pace_mm_s = 6", "pace_mm_s = {}", "operator.pace_mm_s", 0.5, 50, "mm/s"},
    {"config/sim.toml", "idle_timeout_s = 60", "idle_timeout_s = {}", "control.idle_timeout_s", 1, 86400, "s"},
    {"config/sim.toml", "keep_mb = 1000", "keep_mb = {}", "log.keep_mb", 64, 1e7, "MB"},
    // field.toml
    {"config/field.toml", "resample_spacing_mm = 1.0", "resample_spacing_mm = {}", "field.resample_spacing_mm", 0.05, 20, "mm"},
    {"config/field.toml", "sigma_factor        = 1.2", "sigma_factor        = {}", "field.sigma_factor", 0.25, 5, ""},
    {"config/field.toml", "push_n              = 1.0", "push_n              = {}", "field.push_n", 0, 10, "N"},
    {"config/field.toml", "damping_n_s_m       = 5.0", "damping_n_s_m       = {}", "field.damping_n_s_m", 0, 200, "N s/m"},
    {"config/field.toml", "cutoff_weight       = 1e-13", "cutoff_weight       = {}", "field.cutoff_weight", 0, 1e-3, ""},
    {"config/field.toml", "outside_n_m   = 400", "outside_n_m   = {}", "stiffness.outside_n_m", 0, 5000, "N/m"},
    {"config/field.toml", "inside_n_m    = 800", "inside_n_m    = {}", "stiffness.inside_n_m", 0, 5000, "N/m"},
    {"config/field.toml", "transition_mm = 10", "transition_mm = {}", "stiffness.transition_mm", 0.1, 100, "mm"},
    {"config/field.toml", "center_mm     = [200, 0, 140]", "center_mm     = [{}, 0, 140]", "stiffness.center_mm[1]", -2000, 2000,
     "mm"},
    {"config/field.toml", "radius_mm     = 60", "radius_mm     = {}", "stiffness.radius_mm", 1, 1000, "mm"},
    {"config/field.toml", "normal        = [0, 0, 1]", "normal        = [0, 0, {}]", "stiffness.normal[3]", -1, 1, ""},
    {"config/field.toml", "margin_mm  = 20", "margin_mm  = {}", "grid.margin_mm", 0, 500, "mm"},
    {"config/field.toml", "resolution = 128", "resolution = {}", "grid.resolution", 2, 1024, "nodes", true},
    {"config/field.toml", "max_force_n = 8.0", "max_force_n = {}", "render.max_force_n", 0, 9, "N"},
    {"config/field.toml", "workspace_min_mm = [-500, -500, -200]", "workspace_min_mm = [{}, -500, -200]",
     "demonstrations.workspace_min_mm[1]", -2000, 2000, "mm", false, kMinMax},
    {"config/field.toml", "workspace_max_mm = [500, 500, 600]", "workspace_max_mm = [500, 500, {}]",
     "demonstrations.workspace_max_mm[3]", -2000, 2000, "mm", false, kMinMax},
    {"config/field.toml", "max_step_mm      = 5", "max_step_mm      = {}", "demonstrations.max_step_mm", 0.01, 100, "mm"},
    {"config/field.toml", "max_points       = 1000000", "max_points       = {}", "demonstrations.max_points", 1000, 1e7, "points",
     true},
    {"config/field.toml", "route_margin_mm = 5", "route_margin_mm = {}", "load.route_margin_mm", 0, 100, "mm"},
    {"config/field.toml", "force_factor    = 3", "force_factor    = {}", "load.force_factor", 1, 100, ""},
    // scenarios/phantom.toml (the default scenario of sim.toml and box.toml); structures have the
    // shared region reader's ranges, as safety.toml's forbidden regions
    {"config/scenarios/phantom.toml", "radius_mm = 0.64", "radius_mm = {}", "tool.radius_mm", 0.05, 10, "mm", false, kClearance},
    {"config/scenarios/phantom.toml", "min_bend_radius_mm = 150", "min_bend_radius_mm = {}", "tool.min_bend_radius_mm", 10, 1e7,
     "mm"},
    {"config/scenarios/phantom.toml", "center_mm = [200, 0, 140]", "center_mm = [200, 0, {}]", "skin.center_mm[3]", -1000, 1000,
     "mm", false, kClearance},
    {"config/scenarios/phantom.toml", "normal = [0, 0, 1]", "normal = [0, 0, {}]", "skin.normal[3]", -1, 1, "", false,
     kClearance},
    {"config/scenarios/phantom.toml", "u_axis = [1, 0, 0]", "u_axis = [{}, 0, 0]", "skin.u_axis[1]", -1, 1, ""},
    {"config/scenarios/phantom.toml", "half_size_mm = [32, 36]", "half_size_mm = [{}, 36]", "skin.half_size_mm[1]", 0.5, 200,
     "mm", false, kClearance},
    {"config/scenarios/phantom.toml", "stiffness_n_per_mm = 0.4", "stiffness_n_per_mm = {}", "skin.stiffness_n_per_mm", 1e-6, 100,
     "N/mm"},
    {"config/scenarios/phantom.toml", "max_stretch_mm = 6", "max_stretch_mm = {}", "skin.max_stretch_mm", 0.1, 50, "mm"},
    {"config/scenarios/phantom.toml", "max_entry_angle_deg = 40", "max_entry_angle_deg = {}", "skin.max_entry_angle_deg", 1, 89,
     "deg"},
    {"config/scenarios/phantom.toml", "bone = 5", "bone = {}", "margins_mm.bone", 0, 50, "mm", false, kInfluence},
    {"config/scenarios/phantom.toml", "organ = 3", "organ = {}", "margins_mm.organ", 0, 50, "mm", false, kInfluence},
    {"config/scenarios/phantom.toml", "vessel = 3", "vessel = {}", "margins_mm.vessel", 0, 50, "mm", false, kInfluence},
    {"config/scenarios/phantom.toml", "tissue_surface = 1", "tissue_surface = {}", "margins_mm.tissue_surface", 0, 50, "mm",
     false, kInfluence},
    {"config/scenarios/phantom.toml", "control_points = 3", "control_points = {}", "planner.control_points", 3, 5, "points",
     true},
    {"config/scenarios/phantom.toml", "corridor_radius_mm = 30", "corridor_radius_mm = {}", "planner.corridor_radius_mm", 1, 200,
     "mm"},
    {"config/scenarios/phantom.toml", "samples = 100", "samples = {}", "planner.samples", 20, 400, "samples", true},
    // registration.toml [setup] (src/reg/setup_config.cpp; its other tables have their own tests)
    {"config/registration.toml", "teleop_scale = 0.2", "teleop_scale = {}", "setup.teleop_scale", 0.05, 1, ""},
    {"config/registration.toml", "max_tip_speed_mm_s = 10", "max_tip_speed_mm_s = {}", "setup.max_tip_speed_mm_s", 1, 20, "mm/s"},
    {"config/registration.toml", "max_pivot_rate_deg_s = 10", "max_pivot_rate_deg_s = {}", "setup.max_pivot_rate_deg_s", 1, 20,
     "deg/s"},
    {"config/registration.toml", "pivot_button = 1", "pivot_button = {}", "setup.pivot_button", 0, 7, "", true},
    {"config/scenarios/phantom.toml", "influence_mm = 15", "influence_mm = {}", "planner.influence_mm", 1, 100, "mm", false,
     kInfluence},
    {"config/scenarios/phantom.toml", "population = 200", "population = {}", "planner.population", 8, 10000, "", true},
    {"config/scenarios/phantom.toml", "generations = 250", "generations = {}", "planner.generations", 0, 100000, "", true},
    {"config/scenarios/phantom.toml", "seed = 1", "seed = {}", "planner.seed", 0, 2147483647, "", true},
    {"config/scenarios/phantom.toml", "position_mm = [200, 0, 140]", "position_mm = [{}, 0, 140]", "entry[1].position_mm[1]",
     -1000, 1000, "mm", false, kClearance},
    {"config/scenarios/phantom.toml", "position_mm = [196, -34, 58]", "position_mm = [196, -34, {}]", "target[1].position_mm[3]",
     -1000, 1000, "mm", false, kClearance},
    {"config/scenarios/phantom.toml", "approach_axis = [0.3, 0.0, -1.0]", "approach_axis = [{}, 0.0, -1.0]",
     "target[3].approach_axis[1]", -1, 1, ""},
    {"config/scenarios/phantom.toml", "max_approach_deg = 30", "max_approach_deg = {}", "target[3].max_approach_deg", 1, 90,
     "deg"},
    {"config/scenarios/phantom.toml", "center_mm = [240, 0, 2.5]", "center_mm = [{}, 0, 2.5]", "structure[1].center_mm[1]", -800,
     800, "mm"},
    {"config/scenarios/phantom.toml", "half_extents_mm = [90, 80, 2.5]", "half_extents_mm = [90, 80, {}]",
     "structure[1].half_extents_mm[3]", 0.5, 800, "mm", false, kClearance},
    {"config/scenarios/phantom.toml", "from_mm = [150, -16, 126]", "from_mm = [150, -16, {}]", "structure[7].from_mm[3]", -800,
     800, "mm"},
    {"config/scenarios/phantom.toml", "radius_mm = 5", "radius_mm = {}", "structure[7].radius_mm", 0.5, 800, "mm", false,
     kClearance},
    {"config/scenarios/phantom.toml", "semi_axes_mm = [34, 58, 28]", "semi_axes_mm = [{}, 58, 28]",
     "structure[8].semi_axes_mm[1]", 0.5, 800, "mm"},
    {"config/scenarios/phantom.toml", "position_mm = [205, 77.5, 140]", "position_mm = [205, {}, 140]",
     "fiducial[3].position_mm[2]", -1000, 1000, "mm"},
    {"config/scenarios/phantom.toml", "position_mm = [200, 92, 5]\nrole = \"fit\"\napproach = [0, 0, 1]",
     "position_mm = [200, 92, 5]\nrole = \"fit\"\napproach = [{}, 0, 1]", "fiducial[5].approach[1]", -1, 1, ""},
    {"config/scenarios/phantom.toml", "rpy_deg = [0, 0, -20]", "rpy_deg = [0, 0, {}]", "structure[8].rpy_deg[3]", -360, 360,
     "deg"},
    {"config/scenarios/phantom.toml", "margin_mm = 2", "margin_mm = {}", "structure[9].margin_mm", 0, 50, "mm", false,
     kClearance},
    // anatomy/labels.example.toml: a label table (pcnl-anatomy import --labels)
    {"config/anatomy/labels.example.toml", "roi_margin_mm = 20", "roi_margin_mm = {}", "imaging.roi_margin_mm", 0, 200, "mm"},
    {"config/anatomy/labels.example.toml", "clamp_mm = 40", "clamp_mm = {}", "imaging.clamp_mm", 5, 63, "mm"},
    {"config/anatomy/labels.example.toml", "ignore = [6]", "ignore = [{}]", "imaging.ignore[1]", 0, 65535, "", true},
    {"config/anatomy/labels.example.toml", "bone = 5", "bone = {}", "margins_mm.bone", 0, 50, "mm"},
    {"config/anatomy/labels.example.toml", "bowel = 3", "bowel = {}", "margins_mm.bowel", 0, 50, "mm"},
    {"config/anatomy/labels.example.toml", "collecting_system = 2", "collecting_system = {}", "margins_mm.collecting_system", 0,
     50, "mm"},
    {"config/anatomy/labels.example.toml", "margin_mm = 6", "margin_mm = {}", "structure[14].margin_mm", 0, 50, "mm"},
    {"config/anatomy/labels.example.toml", "label = 1\n", "label = {}\n", "structure[1].label", 0, 65535, "", true},
};

std::string range_of(const RangeCase& c) {
  std::string s = "[" + format_number(c.lo) + ", " + format_number(c.hi) + "]";
  return *c.unit ? s + " " + c.unit : s;
}

/// The value written into the file and the text the message must quote for it.
struct Probe {
  std::string toml, found;
};

std::vector<Probe> probes(const RangeCase& c) {
  const double step = c.whole ? 1.0 : std::max((c.hi - c.lo) * 0.01, std::abs(c.lo) * 0.01);
  const double below = c.lo - step, above = c.hi + step;
  std::vector<Probe> p = {{format_number(below), format_number(below)},
                          {format_number(above), format_number(above)},
                          {"nan", "nan"},
                          {"inf", "inf"},
                          {"-inf", "-inf"},
                          {"1e308", "1e+308"}};
  if (c.whole) p.push_back({format_number(c.lo + 0.5), format_number(c.lo + 0.5)});  // not whole
  return p;
}

class EveryNumericKey : public ::testing::TestWithParam<RangeCase> {};

TEST_P(EveryNumericKey, GIVEN_a_value_outside_its_range_WHEN_loading_THEN_the_message_names_key_range_and_value) {
  const RangeCase& c = GetParam();
  const std::string shipped = testing::repo_text(c.file);
  const auto at = shipped.find(c.from);
  ASSERT_NE(at, std::string::npos) << c.from;
  for (const Probe& p : probes(c)) {
    std::string to = c.to;
    const auto hole = to.find("{}");
    to.replace(hole, 2, p.toml);
    std::string text = shipped;
    text.replace(at, std::string(c.from).size(), to);
    const auto value_at = at + hole;
    const auto line_start = text.rfind('\n', value_at - 1);
    const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(value_at), '\n'));
    const int column = static_cast<int>(value_at - (line_start == std::string::npos ? 0 : line_start + 1)) + 1;
    const std::string expected = std::string(c.file) + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + c.key +
                                 ": expected " + (c.whole ? "a whole number" : "a value") + " in " + range_of(c) + ", found ";
    const std::string msg = error_of(c.file, text);
    EXPECT_EQ(msg.substr(0, expected.size()), expected) << "value " << p.toml << ", got: " << msg;
    const std::string found = msg.size() > expected.size() ? msg.substr(expected.size()) : "";
    EXPECT_TRUE(found == p.found || (p.found == "nan" && found == "-nan")) << "value " << p.toml << ", got: " << msg;
  }
}

/// The shipped file with the key's value set to `v`, as the file's text.
std::string with_value(const RangeCase& c, double v) {
  std::string to = c.to;
  to.replace(to.find("{}"), 2, c.whole ? std::to_string(static_cast<long long>(v)) : format_number(v));
  std::string text = testing::repo_text(c.file);
  text.replace(text.find(c.from), std::string(c.from).size(), to);
  return text;
}

/// Why the bounds of `c` may not load (a tie to another key), or null when they must.
const char* tie_of(const RangeCase& c) {
  if (c.tie) return c.tie;
  const std::string key = c.key;
  for (const char* tied : {"workspace", "limits", "ik.damping", "ik.tolerance_m", "ik.degraded_tolerance_m", "_id", "tool.tip",
                           "device_to_base", "outer_diameter", "tool.length_mm", "tool.frame"}) {
    if (key.find(tied) != std::string::npos)
      return "tied to another key (min < max, lower < upper, ordered tolerances, distinct ids, the shaft line, a rotation, "
             "the tool frame near its design)";
  }
  return nullptr;
}

TEST_P(EveryNumericKey, GIVEN_the_range_bounds_WHEN_loading_THEN_the_file_loads) {
  // A key tied to others (min < max, a scenario's margins and the targets' clearance, ...) may
  // not load at its bounds, but its own range check must let them through.
  const RangeCase& c = GetParam();
  const char* tie = tie_of(c);
  const std::string own = std::string(c.key) + ": expected a " + (c.whole ? "whole number" : "value") + " in";
  for (const double v : {c.lo, c.hi}) {
    const std::string msg = error_of(c.file, with_value(c, v));
    if (tie) {
      EXPECT_EQ(msg.find(own), std::string::npos) << c.key << " = " << v << " (" << tie << "): " << msg;
    } else {
      EXPECT_EQ(msg, "(no error)") << c.key << " = " << v;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(ShippedFiles, EveryNumericKey, ::testing::ValuesIn(kCases), [](const auto& p) {
  std::string n = p.param.key;
  for (char& ch : n) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  return n + "_" + std::to_string(p.index);
});

TEST(ConfigRanges, GIVEN_the_shipped_files_WHEN_loading_THEN_each_loads) {
  EXPECT_NO_THROW(load_robot_config(testing::repo_path("config/meca500.toml")));
  EXPECT_NO_THROW(safety::load_safety_limits(testing::repo_path("config/safety.toml")));
  EXPECT_NO_THROW(load_box_config(testing::repo_path("config/sim.toml")));
  EXPECT_NO_THROW(load_box_config(testing::repo_path("config/box.toml")));
  EXPECT_NO_THROW(bend::load_bend_config(testing::repo_path("config/bending.toml")));
  EXPECT_NO_THROW(field::load_field_config(testing::repo_path("config/field.toml")));
  EXPECT_NO_THROW(plan::load_scenario(testing::repo_path("config/scenarios/phantom.toml")));
  EXPECT_NO_THROW(anatomy::load_label_table(testing::repo_path("config/anatomy/labels.example.toml")));
  EXPECT_NO_THROW(plan::load_scenario(testing::repo_path("config/scenarios/patient.toml")));
}

TEST(ConfigRanges, GIVEN_a_zero_direction_in_field_or_scenario_WHEN_loading_THEN_the_key_says_it_must_not_be_zero) {
  // Each component is in its range [-1, 1], but [0, 0, 0] is no direction.
  const std::string field_text = testing::repo_text("config/field.toml");
  const std::string f =
      error_of("config/field.toml", testing::replaced(field_text, "normal        = [0, 0, 1]", "normal        = [0, 0, 0]"));
  EXPECT_NE(f.find("config/field.toml:20:17: stiffness.normal: expected a non-zero direction, found [0, 0, 0]"),
            std::string::npos)
      << f;
  const std::string scenario = testing::repo_text("config/scenarios/phantom.toml");
  const std::string s = error_of("config/scenarios/phantom.toml",
                                 testing::replaced(scenario, "approach_axis = [0.3, 0.0, -1.0]", "approach_axis = [0, 0, 0]"));
  EXPECT_NE(s.find("target[3].approach_axis: expected a non-zero direction, found [0, 0, 0]"), std::string::npos) << s;
}

/// A sim.toml copied beside the shipped files (so its relative names resolve) with one edit.
class NamedFile : public ::testing::Test {
 protected:
  std::string write(const std::string& from, const std::string& to) {
    std::string text = testing::repo_text("config/sim.toml");
    text.replace(text.find(from), from.size(), to);
    path_ = testing::repo_path("config") + "/.test-ranges-" + std::to_string(::getpid()) + ".toml";
    std::ofstream(path_) << text;
    return path_;
  }
  std::string error_of_file(const std::string& from, const std::string& to) {
    try {
      load_box_config(write(from, to));
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "(no error)";
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
};

TEST_F(NamedFile, GIVEN_a_missing_field_file_WHEN_loading_THEN_the_field_key_and_its_line_are_named) {
  const std::string msg = error_of_file("field    = \"\"", "field    = \"nonesuch.field\"");
  EXPECT_NE(msg.find(".toml:16:12: box.field: cannot open the file: No such file or directory ('"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nonesuch.field')"), std::string::npos) << msg;
}

TEST_F(NamedFile, GIVEN_a_directory_WHEN_loading_THEN_it_is_named_as_one_not_as_a_library_error) {
  const std::string msg = error_of_file("robot    = \"meca500.toml\"", "robot    = \"scenarios\"");
  EXPECT_NE(msg.find(":10:12: box.robot: cannot open the file: it is a directory"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("basic_filebuf"), std::string::npos) << msg;
}

TEST_F(NamedFile, GIVEN_a_NUL_in_the_name_WHEN_loading_THEN_the_key_says_so) {
  const std::string msg = error_of_file("field    = \"\"", "field    = \"\\u0000\"");
  EXPECT_NE(msg.find(":16:12: box.field: cannot open the file: the name holds a NUL character ('"), std::string::npos) << msg;
  EXPECT_NE(msg.find("\\0')"), std::string::npos) << msg;
}

TEST(ConfigFiles, GIVEN_a_directory_as_the_config_WHEN_loading_THEN_the_message_says_so) {
  try {
    load_robot_config(testing::repo_path("config/scenarios"));
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("scenarios: cannot open the file: it is a directory"), std::string::npos) << e.what();
  }
}

TEST(BoxConfigRules, GIVEN_every_device_real_WHEN_a_tick_budget_override_is_set_THEN_it_is_refused) {
  std::string text = testing::repo_text("config/box.toml");
  text.replace(text.find("cpu          = 1"), 16, "cpu          = 1\ntick_budget_ms = 5");
  try {
    parse_box_config(text, "box.toml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("loop.tick_budget_ms: expected 0 with every device real"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace pcnl::config
