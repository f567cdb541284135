// The control box's config (config/box.toml on the box, config/sim.toml on a host): which
// backend drives each device (real or simulated, chosen here and nowhere else), the other
// config files the controller loads, the loop's real-time settings, the teleoperation mapping,
// the phase controllers' speeds and tolerances, the simulated operator, the control socket and
// the log. Paths in the file are relative to the file itself. Errors: config::ConfigError
// (file:line:col: key: expected …, found …); unknown keys are errors.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "src/kinematics/types.hpp"

namespace pcnl::config {

enum class ArmBackend : std::uint8_t { sim, tcp };
enum class HapticBackend : std::uint8_t { sim, falcon };
enum class NodeBackend : std::uint8_t { sim, socketcan };

struct LoopConfig {
  double period = 0.001;      ///< [s]
  bool virtual_time = false;  ///< no sleeping: time advances one period per tick (sim only)
  bool lock_memory = true;
  int priority = 80;  ///< SCHED_FIFO; 0 leaves the scheduler alone
  int cpu = -1;       ///< pin the loop thread; -1: no pinning
  /// [s] overrides safety.toml's tick budget (0: keep it) — for hosts without real-time
  /// guarantees (a shared VM stalls for milliseconds); never on the box.
  double tick_budget = 0.0;
  /// [s] simulated boxes only: every device deadline (the heartbeat interlocks' ages, the
  /// simulated CAN node's host watches and the node backend's heartbeat timeout) is at least
  /// this long, so that a shared host's stall of the whole loop is not a device fault (0: the
  /// real deadlines). Refused when every device is real.
  double stall_tolerance = 0.0;
};

struct ArmConfig {
  ArmBackend backend = ArmBackend::sim;
  std::string host = "192.168.0.100";
  int port = 10000;
};

struct HapticConfig {
  HapticBackend backend = HapticBackend::sim;
  std::string firmware;  ///< the user's nVent image (real Falcon only)
  int index = 0;         ///< which Falcon when several are plugged in
};

struct NodeConfig {
  NodeBackend backend = NodeBackend::sim;
  std::string interface = "can0";
  int node_id = 16;
  int host_id = 1;
};

/// The teleoperation mapping: tip displacement = scale · R · handle displacement, where R
/// turns the device frame into the base frame; holding the clutch button decouples the two.
struct TeleopConfig {
  double scale = 0.5;
  kin::Mat3 device_to_base = kin::Mat3::Identity();
  int clutch_button = 0;                           ///< bit of HapticSample::buttons
  kin::Vec3 handle_home = kin::Vec3(0, 0, 0.125);  ///< [m] device frame, where alignment centres the handle
  double align_stiffness = 150;                    ///< [N/m] pulls the handle home while aligning
  double align_tolerance = 0.003;                  ///< [m]
  double align_speed = 0.01;                       ///< [m/s] the handle must be this still to engage
  double path_stiffness = 200;                     ///< [N/m] guided teleop puncture: pull toward the planned path
};

struct PhaseConfig {
  double standoff = 0.020;        ///< [m] stand-off above the entry point, on the entry axis
  double approach_speed = 0.17;   ///< [rad/s] largest joint speed of the approach
  double insert_speed = 0.010;    ///< [m/s] autonomous insertion along the path
  double retract_speed = 0.010;   ///< [m/s]
  double calyx_back_off = 0.012;  ///< [m] the puncture stops this far before the target, along the path
  double goal_radius = 0.002;     ///< [m] the stone is reached within this
  double settle = 0.0005;         ///< [m] measured tip to the end of a move: goal reached
  bool compensate = true;         ///< bending compensation along the path
  std::string tool = "needle";    ///< the bending.toml tool
};

struct OperatorConfig {
  std::string skill = "novice";  ///< "expert" or "novice"
  unsigned seed = 1;
  double pace = 0.006;  ///< [m/s] how fast the operator advances along the task
};

/// The simulated phantom ([sim.phantom], specs/registration.md §6): the seeded truth a simulated
/// box hides from the controller — where the image lies in the base frame, how far the real
/// tool differs from its design — and the simulated operator's touch error. SI.
struct PhantomConfig {
  std::uint64_t seed = 1;
  double max_rotation = 10.0 * 3.14159265358979323846 / 180.0;    ///< [rad] T_base←image turned by U[0, this] about a random axis
  double max_translation = 0.020;                                  ///< [m] … and moved uniformly in a ball of this radius
  double tool_error = 0.003;                                       ///< [m] the true tip this far from the design tip
  double tool_axis_error = 1.0 * 3.14159265358979323846 / 180.0;  ///< [rad] the true shaft axis this far from the design's
  double touch_error_rms = 0.3e-3;                                 ///< [m] 3-D RMS of the tip's seating error per touch
  double repeatability = 1.4e-6;                                   ///< [m] per-axis σ of the reported flange position
  kin::Vec3 divot = kin::Vec3(0.140, -0.140, 0.020);                ///< [m] base frame: the calibration divot on the table
  /// The nominal placement of the image frame on the table, before the random turn and shift:
  /// p_base = placement_rotation·p_image + placement_translation (identity: an image-frame
  /// scenario laid out in the robot's frame, as config/scenarios/phantom.toml). A CT's LPS frame
  /// (patient prone: posterior up) needs a real turn: `image_x_in_base`, `image_y_in_base`.
  kin::Mat3 placement_rotation = kin::Mat3::Identity();
  kin::Vec3 placement_translation = kin::Vec3::Zero();  ///< [m]
};

struct BoxConfig {
  std::string file;
  std::string name;                                           ///< "simulated box", "OR 3 box"
  std::string robot, safety, bending, scenario, field, path;  ///< resolved paths ("" = none)
  std::string limits = "default";                             ///< joint-limit set of robot
  LoopConfig loop;
  ArmConfig arm;
  HapticConfig haptic;
  NodeConfig node;
  TeleopConfig teleop;
  PhaseConfig phases;
  OperatorConfig op;
  PhantomConfig phantom;  ///< [sim.phantom]: used by a simulated box only
  std::string socket = "/run/pcnl/pcnld.sock";
  std::string socket_group;  ///< "" = the process's group
  /// [s] control.idle_timeout_s: a console client that sends nothing this long is closed.
  double socket_idle_timeout = 60;
  std::string log_dir = "out";
  /// [B] [log] keep_mb (MB = 10^6 B): the run logs in log_dir together at most this at a start,
  /// oldest removed first (hal/telemetry/log_files.hpp).
  double log_keep = 4000e6;
  bool any_simulated() const {
    return arm.backend == ArmBackend::sim || haptic.backend == HapticBackend::sim || node.backend == NodeBackend::sim;
  }
  /// Whether a missing real-time right is a failure (pcnld --check): with any real device; a box
  /// of simulated devices runs on a shared host that has none.
  bool realtime_required() const {
    return arm.backend != ArmBackend::sim || haptic.backend != HapticBackend::sim || node.backend != NodeBackend::sim;
  }
};

/// Loads and checks the file. Rules that tie keys together hold after loading: virtual time
/// needs every device simulated, the stall tolerance needs a simulated device, and on virtual
/// time the stall tolerance is 0 (simulated time never stalls: the real deadlines); a tick
/// budget override needs a simulated device. Every number lies in its physical range
/// (docs/config-ranges.md): "file:line:col: key: expected a value in [a, b] unit, found v".
/// load_box_config also requires every file the [box] table (and haptic.firmware) names to be
/// readable, reporting a missing one, a directory or a NUL in the name at the naming key;
/// parse_box_config (text, for tests) does not look at the disk.
BoxConfig load_box_config(const std::string& path);
BoxConfig parse_box_config(const std::string& text, const std::string& name);

/// The command-line overrides of a loaded config (pcnld's flags), by flag name: "path",
/// "field", "arm" (HOST:PORT: the Meca500 over TCP), "virtual-time" (no value), "operator"
/// (expert or novice), "seed", "socket". Returns "" or the message naming the flag and value
/// ("--arm nohost: expected HOST:PORT"; a --path or --field file that cannot be read: "--field x:
/// cannot open the file: it is a directory"); a bad value changes nothing.
std::string override_box_config(BoxConfig& c, const std::string& flag, const std::string& value);
inline constexpr const char* kOverrideValues[] = {"path", "field", "arm", "operator", "seed", "socket"};
inline constexpr const char* kOverrideFlags[] = {"virtual-time"};
/// After the overrides: the rules of load_box_config() again; "" or the message.
std::string check_box_overrides(BoxConfig& c);

}  // namespace pcnl::config
