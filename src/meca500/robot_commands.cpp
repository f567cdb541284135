// The emulated Meca500's command table (specs/meca500-protocol.md §3–§7): one row per command
// name with its precondition, its argument rule and a small handler. `RobotModel::command`
// parses the frame, finds the row, checks the precondition and then the arguments in that
// order (as the robot does), then runs the handler, which sees only arguments that kept the
// rule: every malformed argument (not a number, NaN or infinite, out of range, fractional where
// an integer is due, the wrong count) is a [1003] naming the argument, what was expected and
// what was found. Replies are the robot's, byte for byte. The motion model the handlers drive
// (queue, integration, monitoring) is robot_model.cpp.
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "src/meca500/robot_model.hpp"

namespace pcnl::meca500 {

namespace {

void append_six(std::string& s, const double* v) {
  for (int i = 0; i < 6; ++i) {
    if (i) s.push_back(',');
    append_fixed(s, v[i]);
  }
}

std::string quoted_frame(std::string_view frame) { return " - Command: '" + std::string(frame.substr(0, 80)) + "'"; }

bool flag_argument(const Command& c) { return c.argc > 0 && c.args[0] != 0.0; }

// ---- argument rules, as the table writes them
constexpr double kUnbounded = std::numeric_limits<double>::infinity();
constexpr double kUint32Max = 4294967295.0;
constexpr ArgRule none() { return {}; }
constexpr ArgRule reals(int n, double lo = -kUnbounded, double hi = kUnbounded) { return {ArgRule::Kind::real, n, n, lo, hi}; }
constexpr ArgRule integers(int n, double lo, double hi) { return {ArgRule::Kind::integer, n, n, lo, hi}; }
constexpr ArgRule flag_args(int min, int max) { return {ArgRule::Kind::integer, min, max, 0, 1}; }
constexpr ArgRule text() { return {ArgRule::Kind::text, 0, kMaxArgs, 0, 0}; }

std::string bound(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string count_text(int n) { return std::to_string(n) + (n == 1 ? " argument" : " arguments"); }

/// Why argument i (0-based) breaks the rule; empty when it keeps it.
std::string argument_problem(const Command& c, const ArgRule& r, int i) {
  const std::size_t k = static_cast<std::size_t>(i);
  const std::string head = "argument " + std::to_string(i + 1) + ": ";
  const std::string found = "'" + std::string(c.arg_text(i).substr(0, 32)) + "'";
  switch (c.arg_status[k]) {
    case ArgStatus::number: break;
    case ArgStatus::empty: return head + "empty, expected a number";
    case ArgStatus::not_a_number: return head + "expected a number, found " + found;
    case ArgStatus::non_finite: return head + "expected a finite number, found " + found;
    case ArgStatus::overflow: return head + "expected a number within range, found " + found;
  }
  const double x = c.args[k];
  const bool whole = std::floor(x) == x;
  const bool integer = r.kind == ArgRule::Kind::integer;
  if ((integer && !whole) || !(x >= r.lo && x <= r.hi)) {
    const std::string want = integer
                                 ? (r.lo == 0 && r.hi == 1 ? "0 or 1" : "an integer from " + bound(r.lo) + " to " + bound(r.hi))
                                 : "a number from " + bound(r.lo) + " to " + bound(r.hi);
    return head + "expected " + want + ", found " + found;
  }
  return {};
}

/// Whether the arguments of `c` keep the rule; if not, `why` says how (the success path does
/// not allocate: the simulated arm runs it inside the control tick).
bool arguments_keep(const Command& c, const ArgRule& r, std::string& why) {
  if (r.kind == ArgRule::Kind::text) return true;
  if (c.too_many || c.argc < r.min || c.argc > r.max) {
    const std::string want = r.min == r.max ? count_text(r.min) : std::to_string(r.min) + " to " + count_text(r.max);
    why = "expected " + want + ", found " + (c.too_many ? "more than " + count_text(kMaxArgs) : std::to_string(c.argc));
    return false;
  }
  for (int i = 0; i < c.argc; ++i) {
    const double x = c.args[static_cast<std::size_t>(i)];
    const bool fine = c.arg_status[static_cast<std::size_t>(i)] == ArgStatus::number && x >= r.lo && x <= r.hi &&
                      (r.kind != ArgRule::Kind::integer || std::floor(x) == x);
    if (fine) continue;
    why = argument_problem(c, r, i);
    return false;
  }
  return true;
}

}  // namespace

// ------------------------------------------------------------------------------ handlers

void RobotModel::set_ctrl_port_monitoring(const Call& k) {
  monitoring_ = flag_argument(k.c);
  reply(k.out, 2096, "Monitoring on control port enabled/disabled");
  status(k.out);
  next_cycle_us_ = k.now_us;
  if (monitoring_) monitoring_cycle(k.now_us, k.out);
}

void RobotModel::activate(const Call& k) {
  if (flags_.error) return reply(k.out, 1011, "The robot is already in error.");
  if (!flags_.activated) {
    flags_.activated = true;
    restore_defaults();
  }
  reply(k.out, 2000, "Motors activated.");
  status_if_changed(k.out);
}

void RobotModel::deactivate(const Call& k) {
  flags_ = StatusFlags{false, false, flags_.sim, false, false, true, true};
  flush_queue();
  motion_ = Motion::none;
  qd_ = {};
  reply(k.out, 2004, "Motors deactivated.");
  status_if_changed(k.out);
}

void RobotModel::home(const Call& k) {
  if (flags_.homed) return reply(k.out, 2003, "Homing already done.");
  motion_ = Motion::homing;
  homing_end_us_ = k.now_us + static_cast<std::int64_t>(cfg_.homing_time * 1e6);
  flags_.eob = flags_.eom = false;
  status_if_changed(k.out);
}

void RobotModel::clear_motion(const Call& k) {
  flush_queue();
  if (motion_ != Motion::homing) motion_ = Motion::none;
  qd_ = {};
  flags_.paused = true;
  flags_.eob = flags_.eom = true;
  reply(k.out, 2044, "The motion was cleared.");
  status(k.out);
}

void RobotModel::set_sim(const Call& k, bool on) {
  if (flags_.activated) return reply(k.out, 1027, "Simulation mode can only be changed while the robot is deactivated.");
  flags_.sim = on;
  reply(k.out, on ? 2045 : 2046, on ? "The simulation mode is enabled." : "The simulation mode is disabled.");
  status_if_changed(k.out);
}

void RobotModel::get_joints_at(const Call& k, int code) {
  std::string p = std::to_string(clock_us(k.now_us)) + ",";
  append_six(p, q_.data());
  reply(k.out, code, p);
}

void RobotModel::get_pose_at(const Call& k, int code) {
  double pose[6];
  flange_pose(q_, pose);
  std::string p = std::to_string(clock_us(k.now_us)) + ",";
  append_six(p, pose);
  reply(k.out, code, p);
}

void RobotModel::get_number(const Call& k, int code, double v) {
  std::string p;
  append_fixed(p, v);
  reply(k.out, code, p);
}

Joints6 RobotModel::queue_end_target() const {
  // Where the queue will be: approximated with the last queued joint target.
  for (int i = queue_count_ - 1; i >= 0; --i) {
    const Entry& q = queue_[(queue_head_ + i) % kQueueCapacity];
    if (q.kind == Kind::move_joints) return q.v;
  }
  return motion_ == Motion::joints ? to_ : q_;
}

void RobotModel::queue_move(const Call& k, Kind kind, bool relative) {
  Entry e{kind, {}, 0};
  for (int i = 0; i < 6; ++i) e.v[i] = k.c.args[i];
  if (relative) {
    const Joints6 base = queue_end_target();
    for (int i = 0; i < 6; ++i) e.v[i] += base[i];
  }
  if (kind == Kind::move_joints) {
    for (int i = 0; i < 6; ++i) {
      if (e.v[i] < cfg_.lower[i] || e.v[i] > cfg_.upper[i]) {
        char msg[96];
        std::snprintf(msg, sizeof msg, "A joint angle is out of limits (joint %d).", i + 1);
        return enter_error(1007, msg, k.out);
      }
    }
  }
  queue_push(e, k.out);
  status_if_changed(k.out);
}

void RobotModel::joint_space_only(RobotModel& m, const Call& k) {
  m.reply(k.out, 1040, "Command failed: not supported by this emulator (joint-space only).");
}

void RobotModel::queue_parameter(const Call& k, Kind kind) {
  queue_push(Entry{kind, {}, k.c.args[0]}, k.out);  // the table checked the range
  status_if_changed(k.out);
}

void RobotModel::set_real_time_monitoring(const Call& k) {
  // Codes of optional real-time messages, or "all"; this emulator has 2210 among them.
  bool joint_pos = false;
  for (int i = 0; i < k.c.argc; ++i) {
    const std::string_view a = k.c.arg_text(i);
    const double x = k.c.args[static_cast<std::size_t>(i)];
    const bool code =
        k.c.arg_status[static_cast<std::size_t>(i)] == ArgStatus::number && std::floor(x) == x && x >= 2000 && x <= 2999;
    if (!code && a != "all" && a != "All" && a != "ALL") {
      return reply(k.out, 1003,
                   "Argument error (argument " + std::to_string(i + 1) + ": expected a real-time message code or all, found '" +
                       std::string(a.substr(0, 32)) + "')." + quoted_frame(k.frame));
    }
    joint_pos = joint_pos || !code || x == 2210;
  }
  rt_joint_pos_ = joint_pos;
  reply(k.out, 2117, rt_joint_pos_ ? "2210" : "");
}

// ------------------------------------------------------------------------------ the table

// Handlers are captureless lambdas: the initializer of a static member may use the private
// members, and each row reads as what the robot does for that name. Ranges are the spec's
// (§6.2, §8.4); the Cartesian rows are checked too before they answer [1040].
const RobotModel::CommandSpec RobotModel::kCommands[] = {
    // -- connection, monitoring and silent settings: no precondition
    {"synccmdqueue", Need::nothing, integers(1, 0, kUint32Max), Path::immediate,
     [](RobotModel& m, const Call& k) {
       char b[24];
       // Checked whole and within 0 to 2^32 - 1 before the conversion.
       std::snprintf(b, sizeof b, "%llu", static_cast<unsigned long long>(k.c.args[0]));
       m.reply(k.out, 2097, b);
     }},
    {"setrtc", Need::nothing, integers(1, 0, kUint32Max), Path::immediate, [](RobotModel&, const Call&) {}},
    {"enablejsonmode", Need::nothing, flag_args(0, 1), Path::immediate, [](RobotModel&, const Call&) {}},
    {"setvariablesmonitoring", Need::nothing, flag_args(1, 1), Path::immediate, [](RobotModel&, const Call&) {}},
    {"setdictmonitoring", Need::nothing, flag_args(1, 2), Path::immediate, [](RobotModel&, const Call&) {}},
    {"connectionwatchdog", Need::nothing, reals(1, 0, 3600), Path::immediate, [](RobotModel&, const Call&) {}},
    {"setctrlportmonitoring", Need::nothing, flag_args(1, 1), Path::immediate,
     [](RobotModel& m, const Call& k) { m.set_ctrl_port_monitoring(k); }},
    {"setmonitoringinterval", Need::nothing, reals(1, 0.001, 1.0), Path::immediate,
     [](RobotModel& m, const Call& k) { m.cfg_.monitoring_interval = k.c.args[0]; }},
    {"setrealtimemonitoring", Need::nothing, text(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.set_real_time_monitoring(k); }},
    {"logtrace", Need::nothing, text(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2012, std::string(k.c.raw_args.substr(0, 200))); }},

    // -- Get queries: no precondition, no arguments
    {"getstatusrobot", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.status(k.out); }},
    {"getrttargetjointpos", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.get_joints_at(k, 2200); }},
    {"getrtjointpos", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.get_joints_at(k, 2210); }},
    {"getrttargetcartpos", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.get_pose_at(k, 2201); }},
    {"getrtcartpos", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.get_pose_at(k, 2211); }},
    {"getjoints", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) {
       std::string p;
       append_six(p, m.q_.data());
       m.reply(k.out, 2026, p);
     }},
    {"getpose", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) {
       double pose[6];
       flange_pose(m.q_, pose);
       std::string p;
       append_six(p, pose);
       m.reply(k.out, 2027, p);
     }},
    {"getfwversion", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2081, "v" + m.cfg_.version); }},
    {"getfwversionfull", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2082, m.cfg_.version + ".0-emulator"); }},
    {"getrobotserial", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.reply(k.out, 2083, m.cfg_.serial); }},
    {"getproducttype", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2084, m.cfg_.model.substr(0, m.cfg_.model.find(' '))); }},
    {"getrobotname", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.reply(k.out, 2095, m.cfg_.model); }},
    {"getcmdpendingcount", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2080, std::to_string(m.queue_count_)); }},
    {"getmonitoringinterval", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.get_number(k, 2116, m.cfg_.monitoring_interval); }},
    {"getrealtimemonitoring", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2117, m.rt_joint_pos_ ? "2210" : ""); }},
    {"getcheckpoint", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2157, std::to_string(m.last_checkpoint_)); }},
    {"getjointlimitscfg", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.reply(k.out, 2094, "0"); }},
    {"getconf", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.reply(k.out, 2029, "1,1,1"); }},
    {"getconfturn", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.reply(k.out, 2036, "0"); }},
    {"getwrf", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2013, "0.000000,0.000000,0.000000,0.000000,0.000000,0.000000"); }},
    {"gettrf", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2014, "0.000000,0.000000,0.000000,0.000000,0.000000,0.000000"); }},
    {"getblending", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.get_number(k, 2150, m.blending_); }},
    {"getveltimeout", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.get_number(k, 2151, m.vel_timeout_); }},
    {"getjointvel", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.get_number(k, 2152, m.joint_vel_); }},
    {"getjointacc", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.get_number(k, 2153, m.joint_acc_); }},
    {"getjointvellimit", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) { m.get_number(k, 2169, m.joint_vel_limit_); }},

    // -- state commands: an immediate reply, then [2007]
    {"activaterobot", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.activate(k); }},
    {"deactivaterobot", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.deactivate(k); }},
    {"home", Need::activated, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.home(k); }},
    {"reseterror", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) {
       if (!m.flags_.error) return m.reply(k.out, 2006, "There was no error to reset.");
       m.flags_.error = false;  // pm stays 1 until ResumeMotion
       m.reply(k.out, 2005, "The error was reset.");
       m.status_if_changed(k.out);
     }},
    {"pausemotion", Need::activated, none(), Path::immediate,
     [](RobotModel& m, const Call& k) {
       m.flags_.paused = true;
       m.qd_ = {};
       m.reply(k.out, 2042, "Motion paused.");
       m.status_if_changed(k.out);
     }},
    {"resumemotion", Need::activated, none(), Path::immediate,
     [](RobotModel& m, const Call& k) {
       m.flags_.paused = false;
       m.reply(k.out, 2043, "Motion resumed.");
       m.status_if_changed(k.out);
     }},
    {"clearmotion", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.clear_motion(k); }},
    {"seteob", Need::nothing, flag_args(1, 1), Path::immediate,
     [](RobotModel& m, const Call& k) {
       m.eob_events_ = flag_argument(k.c);
       m.reply(k.out, m.eob_events_ ? 2054 : 2055, m.eob_events_ ? "End of block is enabled." : "End of block is disabled.");
     }},
    {"seteom", Need::nothing, flag_args(1, 1), Path::immediate,
     [](RobotModel& m, const Call& k) {
       m.eom_events_ = flag_argument(k.c);
       m.reply(k.out, m.eom_events_ ? 2052 : 2053,
               m.eom_events_ ? "End of movement is enabled." : "End of movement is disabled.");
     }},
    // newer clients may name a simulation mode (0 to 3, spec §3)
    {"activatesim", Need::nothing, {ArgRule::Kind::integer, 0, 1, 0, 3}, Path::immediate,
     [](RobotModel& m, const Call& k) { m.set_sim(k, true); }},
    {"deactivatesim", Need::nothing, none(), Path::immediate, [](RobotModel& m, const Call& k) { m.set_sim(k, false); }},
    {"brakeson", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) {
       if (m.flags_.activated) return m.reply(k.out, 1026, "The robot must be deactivated.");
       m.reply(k.out, 2010, "All brakes set.");
     }},
    {"brakesoff", Need::nothing, none(), Path::immediate,
     [](RobotModel& m, const Call& k) {
       if (m.flags_.activated) return m.reply(k.out, 1026, "The robot must be deactivated.");
       m.reply(k.out, 2008, "All brakes released.");
     }},

    // -- queued commands: silent on success; joint limits are the handler's ([1007]), speeds
    //    beyond the maximum are clamped
    {"movejoints", Need::homed, reals(6), Path::queued, [](RobotModel& m, const Call& k) { m.queue_move(k, Kind::move_joints, false); }},
    {"movejointsrel", Need::homed, reals(6), Path::queued,
     [](RobotModel& m, const Call& k) { m.queue_move(k, Kind::move_joints, true); }},
    {"movejointsvel", Need::homed, reals(6), Path::queued, [](RobotModel& m, const Call& k) { m.queue_move(k, Kind::move_vel, false); }},
    {"setcheckpoint", Need::activated, integers(1, 1, 8191), Path::queued,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::checkpoint); }},
    {"delay", Need::activated, reals(1, 0, 3600), Path::queued, [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::delay); }},
    {"setveltimeout", Need::activated, reals(1, 0.001, 1), Path::queued,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_vel_timeout); }},
    {"setjointvel", Need::activated, reals(1, 0.001, 100), Path::queued,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_joint_vel); }},
    {"setjointacc", Need::activated, reals(1, 0.001, 150), Path::queued,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_joint_acc); }},
    {"setblending", Need::activated, reals(1, 0, 100), Path::queued,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_blending); }},
    {"setjointvellimit", Need::activated, reals(1, 0.001, 150), Path::queued,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_joint_vel_limit); }},

    // -- Cartesian commands: known, but this emulator is joint-space only; their arguments are
    //    checked first (generous bounds where the spec gives none), and neither answer changes
    //    the state
    {"movepose", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"movelin", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"movelinreltrf", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"movelinrelwrf", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"movelinveltrf", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"movelinvelwrf", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"setcartlinvel", Need::nothing, reals(1, 0.001, 5000), Path::immediate, &RobotModel::joint_space_only},
    {"setcartangvel", Need::nothing, reals(1, 0.001, 1000), Path::immediate, &RobotModel::joint_space_only},
    {"setcartacc", Need::nothing, reals(1, 0.001, 600), Path::immediate, &RobotModel::joint_space_only},
    {"settrf", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"setwrf", Need::nothing, reals(6), Path::immediate, &RobotModel::joint_space_only},
    {"setconf", Need::nothing, integers(3, -1, 1), Path::immediate, &RobotModel::joint_space_only},
    {"setautoconf", Need::nothing, flag_args(1, 1), Path::immediate, &RobotModel::joint_space_only},
    {"setconfturn", Need::nothing, integers(1, -100, 100), Path::immediate, &RobotModel::joint_space_only},
    {"setautoconfturn", Need::nothing, flag_args(1, 1), Path::immediate, &RobotModel::joint_space_only},
};

// ------------------------------------------------------------------------------ dispatch

void RobotModel::command(std::string_view frame, std::int64_t now_us, std::string& out) {
  advance(now_us, out);
  Command c;
  const ParseStatus ps = parse_command(frame, c);
  if (ps == ParseStatus::empty) return;
  if (ps == ParseStatus::syntax) return reply(out, 1002, "Syntax error, symbol missing." + quoted_frame(frame));
  const CommandSpec* spec = find_command(c.name.data());
  if (spec == nullptr) return reply(out, 1001, "Empty command or command unrecognized." + quoted_frame(frame));
  if (spec->need != Need::nothing && !precondition(out, spec->need == Need::homed)) return;
  std::string why;
  if (!arguments_keep(c, spec->args, why)) {
    const std::string text = "Argument error (" + why + ")." + quoted_frame(frame);
    return spec->path == Path::queued ? enter_error(1003, text, out) : reply(out, 1003, text);
  }
  spec->run(*this, Call{c, frame, now_us, out});
}

const RobotModel::CommandSpec* RobotModel::find_command(std::string_view name) {
  for (const CommandSpec& s : kCommands) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

std::span<const std::string_view> RobotModel::command_names() {
  static const auto names = [] {
    std::array<std::string_view, std::size(kCommands)> n{};
    for (std::size_t i = 0; i < n.size(); ++i) n[i] = kCommands[i].name;
    return n;
  }();
  return names;
}

const ArgRule* RobotModel::argument_rule(std::string_view lower_name) {
  const CommandSpec* s = find_command(lower_name);
  return s != nullptr ? &s->args : nullptr;
}

bool RobotModel::is_queued(std::string_view lower_name) {
  const CommandSpec* s = find_command(lower_name);
  return s != nullptr && s->path == Path::queued;
}

}  // namespace pcnl::meca500
