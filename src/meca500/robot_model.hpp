// A Meca500 as its TCP text API shows it (specs/meca500-protocol.md): the state flags, the
// connect-time queries, activation and homing, the motion queue with joint limits and speeds,
// MoveJointsVel with its timeout, checkpoints and end-of-block, SyncCmdQueue, the Get queries,
// the monitoring stream, errors and their reset. Time is whatever the caller says (µs), so the
// same model runs the `meca500-sim` emulator in real time and the in-process simulated arm
// in virtual time. Fault injection: enter an error, stick a joint, freeze monitoring. The
// commands are one table of name, precondition, argument rule and handler
// (robot_commands.cpp); the motion model they drive is robot_model.cpp; the values both ends of
// the wire share (Joints6, StatusFlags) are the codec's.
//
// Choices where the spec is uncertain: a MoveJoints beyond the limits is refused with [1007]
// and puts the robot in error; MoveJointsVel beyond the maximum speed is clamped, not refused;
// homing is lost on deactivation; parse-level errors ([1001], [1002], [3003]) leave the state
// alone; a malformed argument ([1003]) puts the robot in error for a queued command only (an
// immediate command or query is refused and nothing changes); NaN and infinity are malformed
// everywhere; the queue holds 256 commands, then [1000]; SetMonitoringInterval and
// SetRealTimeMonitoring answer nothing and [2117] respectively; the queue is kept when the
// client drops (motion pauses).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "src/meca500/codec.hpp"

namespace pcnl::meca500 {

/// What a command's arguments must be: how many (min to max), and each one's kind and range.
/// Anything else is a malformed argument: [1003] quoting the frame, and for a queued command
/// the error state as for any motion error (spec §7.3). No value is converted to an integer
/// before it has been checked to be a whole number within the range.
struct ArgRule {
  enum class Kind : std::uint8_t {
    none,     ///< no arguments (`Name` or `Name()`)
    real,     ///< finite numbers in [lo, hi]
    integer,  ///< whole numbers in [lo, hi] (flags: 0 to 1)
    text      ///< free text, read by the handler (LogTrace, SetRealTimeMonitoring)
  };
  Kind kind = Kind::none;
  int min = 0, max = 0;  ///< the argument count
  double lo = 0, hi = 0;
};

struct RobotConfig {
  std::string model = "Meca500 R3";
  std::string version = "9.1.0";  ///< greeting version; keep in the 9.x band (spec §5)
  std::string serial = "m500-emul";
  double monitoring_interval = 0.016666;               ///< [s]
  double homing_time = 0.5;                            ///< [s]
  Joints6 lower{-175, -70, -135, -170, -115, -36000};  ///< [deg]
  Joints6 upper{175, 90, 70, 170, 115, 36000};
  Joints6 max_speed{150, 150, 180, 300, 300, 500};  ///< [deg/s] R3
  double max_acc_factor = 10.0;                     ///< max joint acceleration = factor × max speed [1/s]
};

class RobotModel {
 public:
  static constexpr int kQueueCapacity = 256;

  explicit RobotModel(RobotConfig cfg = {});

  /// A client connected at `now_us`: the greeting (and a fresh µs clock for its timestamps).
  void connect(std::int64_t now_us, std::string& out);
  /// The client went away: motion pauses, monitoring stops.
  void disconnect(std::int64_t now_us);
  /// One command frame (without its terminator): looked up in the command table
  /// (robot_commands.cpp); a name not in it gets [1001].
  void command(std::string_view frame, std::int64_t now_us, std::string& out);
  /// The lower-case names of every command the table answers, in table order.
  static std::span<const std::string_view> command_names();
  /// The argument rule of a command of the table (lower-case name); nullptr for other names.
  static const ArgRule* argument_rule(std::string_view lower_name);
  /// Whether a command of the table goes through the motion queue (an argument error then puts
  /// the robot in error); false for other names.
  static bool is_queued(std::string_view lower_name);
  /// Integrates motion up to now_us; appends events and the monitoring cycles that fell due.
  void advance(std::int64_t now_us, std::string& out);

  // ---- what the simulated backend and tests look at
  const StatusFlags& flags() const { return flags_; }
  const Joints6& joints() const { return q_; }     ///< [deg]
  const Joints6& velocity() const { return qd_; }  ///< [deg/s]
  int queued() const { return queue_count_; }
  bool monitoring() const { return monitoring_; }
  const RobotConfig& config() const { return cfg_; }
  std::int64_t clock_us(std::int64_t now_us) const { return now_us - epoch_us_; }

  // ---- fault injection
  /// Enters the error state with a motion error ([3005]).
  void inject_error(std::int64_t now_us, std::string& out);
  /// Joint j (0..5) stops following commands (-1: none).
  void stick_joint(int j) { stuck_ = j; }
  /// Stops (or restarts) the monitoring stream while the link stays up.
  void freeze_monitoring(bool on) { frozen_ = on; }

 private:
  enum class Kind : std::uint8_t {
    move_joints,
    move_vel,
    checkpoint,
    delay,
    set_vel_timeout,
    set_joint_vel,
    set_joint_acc,
    set_blending,
    set_joint_vel_limit
  };
  struct Entry {
    Kind kind;
    Joints6 v;
    double x;
  };

  // ---- the command table (robot_commands.cpp)
  /// What must hold before a command's arguments are looked at: [1011] in error, [1005] not
  /// activated, [1006] not homed.
  enum class Need : std::uint8_t { nothing, activated, homed };
  /// Whether the command goes through the motion queue (an argument error is then a motion
  /// error: es = 1, queue flushed) or is answered at once (an argument error changes nothing).
  enum class Path : std::uint8_t { immediate, queued };
  /// One command being handled: the parsed command, its frame (quoted in errors), the time.
  struct Call {
    const Command& c;
    std::string_view frame;
    std::int64_t now_us;
    std::string& out;
  };
  /// One row: the name, the precondition, the argument rule, the path, the handler (which runs
  /// only on arguments that passed the rule).
  struct CommandSpec {
    std::string_view name;
    Need need;
    ArgRule args;
    Path path;
    void (*run)(RobotModel&, const Call&);
  };
  static const CommandSpec kCommands[];
  static const CommandSpec* find_command(std::string_view name);
  void set_ctrl_port_monitoring(const Call& k);
  void activate(const Call& k);
  void deactivate(const Call& k);
  void home(const Call& k);
  void clear_motion(const Call& k);
  void set_sim(const Call& k, bool on);
  void get_joints_at(const Call& k, int code);
  void get_pose_at(const Call& k, int code);
  void get_number(const Call& k, int code, double v);
  void queue_move(const Call& k, Kind kind, bool relative);
  void queue_parameter(const Call& k, Kind kind);
  void set_real_time_monitoring(const Call& k);
  static void joint_space_only(RobotModel& m, const Call& k);
  Joints6 queue_end_target() const;

  // ---- the motion model (robot_model.cpp)
  void reply(std::string& out, int code, std::string_view text);
  void status(std::string& out);  // [2007] with the current flags
  void status_if_changed(std::string& out);
  void enter_error(int code, std::string_view text, std::string& out);
  bool precondition(std::string& out, bool need_homed);
  void queue_push(const Entry& e, std::string& out);
  void flush_queue();
  void restore_defaults();
  void step(double dt, std::int64_t now_us, std::string& out);
  void start_next(std::int64_t now_us, std::string& out);
  void monitoring_cycle(std::int64_t now_us, std::string& out);

  RobotConfig cfg_;
  StatusFlags flags_, sent_{};
  bool sent_valid_ = false;
  Joints6 q_{}, qd_{};
  // queue
  std::array<Entry, kQueueCapacity> queue_{};
  int queue_head_ = 0, queue_count_ = 0;
  // active motion
  enum class Motion : std::uint8_t { none, joints, vel, delay, homing } motion_ = Motion::none;
  Joints6 from_{}, to_{};
  double progress_ = 0, progress_rate_ = 0, rate_max_ = 0, acc_ = 0;  // joint move along s ∈ [0,1]
  Joints6 vel_target_{};
  std::int64_t vel_deadline_us_ = 0, delay_end_us_ = 0, homing_end_us_ = 0;
  // queue parameters
  double vel_timeout_ = 0.05, joint_vel_ = 25, joint_acc_ = 80, blending_ = 100, joint_vel_limit_ = 100;
  bool eob_events_ = true, eom_events_ = false;
  int last_checkpoint_ = 0;
  // connection
  std::int64_t epoch_us_ = 0, last_us_ = 0, next_cycle_us_ = 0;
  bool monitoring_ = false, frozen_ = false, rt_joint_pos_ = false;
  int stuck_ = -1;
};

/// Flange pose [mm, deg] (Euler mobile XYZ) of joints [deg]: the modified-DH table of spec §8.1.
void flange_pose(const Joints6& q, double pose[6]);

}  // namespace pcnl::meca500
