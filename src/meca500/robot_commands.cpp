// The emulated Meca500's command table (specs/meca500-protocol.md §3–§7): one row per command
// name with its precondition, its argument rule and a small handler. `RobotModel::command`
// parses the frame, finds the row, checks the precondition and the argument count in that
// order (as the robot does), then runs the handler. Replies are the robot's, byte for byte.
// The motion model the handlers drive (queue, integration, monitoring) is robot_model.cpp.
#include <array>
#include <cstdio>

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

void RobotModel::queue_parameter(const Call& k, Kind kind, double lo, double hi) {
  const double x = k.c.args[0];
  if (x < lo || x > hi) return enter_error(1003, "Argument error (out of range).", k.out);
  queue_push(Entry{kind, {}, x}, k.out);
  status_if_changed(k.out);
}

// ------------------------------------------------------------------------------ the table

// Handlers are captureless lambdas: the initializer of a static member may use the private
// members, and each row reads as what the robot does for that name.
const RobotModel::CommandSpec RobotModel::kCommands[] = {
    // -- connection, monitoring and silent settings: no precondition
    {"synccmdqueue", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       m.reply(k.out, 2097, k.c.argc > 0 ? std::to_string(static_cast<long long>(k.c.args[0])) : "0");
     }},
    {"setrtc", Need::nothing, kAnyArgs, [](RobotModel&, const Call&) {}},
    {"enablejsonmode", Need::nothing, kAnyArgs, [](RobotModel&, const Call&) {}},
    {"setvariablesmonitoring", Need::nothing, kAnyArgs, [](RobotModel&, const Call&) {}},
    {"setdictmonitoring", Need::nothing, kAnyArgs, [](RobotModel&, const Call&) {}},
    {"connectionwatchdog", Need::nothing, kAnyArgs, [](RobotModel&, const Call&) {}},
    {"setctrlportmonitoring", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.set_ctrl_port_monitoring(k); }},
    {"setmonitoringinterval", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       // Refused without entering the error state (unlike the queued settings).
       const Command& c = k.c;
       if (!c.args_ok || c.argc != 1 || c.args[0] < 0.001 || c.args[0] > 1.0) return m.reply(k.out, 1003, "Argument error.");
       m.cfg_.monitoring_interval = c.args[0];
     }},
    {"setrealtimemonitoring", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       const std::string_view a = k.c.raw_args;
       m.rt_joint_pos_ = a.find("2210") != std::string_view::npos || a.find("all") != std::string_view::npos;
       m.reply(k.out, 2117, m.rt_joint_pos_ ? "2210" : "");
     }},
    {"logtrace", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2012, std::string(k.c.raw_args.substr(0, 200))); }},

    // -- Get queries: no precondition
    {"getstatusrobot", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.status(k.out); }},
    {"getrttargetjointpos", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_joints_at(k, 2200); }},
    {"getrtjointpos", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_joints_at(k, 2210); }},
    {"getrttargetcartpos", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_pose_at(k, 2201); }},
    {"getrtcartpos", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_pose_at(k, 2211); }},
    {"getjoints", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       std::string p;
       append_six(p, m.q_.data());
       m.reply(k.out, 2026, p);
     }},
    {"getpose", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       double pose[6];
       flange_pose(m.q_, pose);
       std::string p;
       append_six(p, pose);
       m.reply(k.out, 2027, p);
     }},
    {"getfwversion", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.reply(k.out, 2081, "v" + m.cfg_.version); }},
    {"getfwversionfull", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2082, m.cfg_.version + ".0-emulator"); }},
    {"getrobotserial", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.reply(k.out, 2083, m.cfg_.serial); }},
    {"getproducttype", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2084, m.cfg_.model.substr(0, m.cfg_.model.find(' '))); }},
    {"getrobotname", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.reply(k.out, 2095, m.cfg_.model); }},
    {"getcmdpendingcount", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2080, std::to_string(m.queue_count_)); }},
    {"getmonitoringinterval", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.get_number(k, 2116, m.cfg_.monitoring_interval); }},
    {"getrealtimemonitoring", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2117, m.rt_joint_pos_ ? "2210" : ""); }},
    {"getcheckpoint", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2157, std::to_string(m.last_checkpoint_)); }},
    {"getjointlimitscfg", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.reply(k.out, 2094, "0"); }},
    {"getconf", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.reply(k.out, 2029, "1,1,1"); }},
    {"getconfturn", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.reply(k.out, 2036, "0"); }},
    {"getwrf", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2013, "0.000000,0.000000,0.000000,0.000000,0.000000,0.000000"); }},
    {"gettrf", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.reply(k.out, 2014, "0.000000,0.000000,0.000000,0.000000,0.000000,0.000000"); }},
    {"getblending", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_number(k, 2150, m.blending_); }},
    {"getveltimeout", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_number(k, 2151, m.vel_timeout_); }},
    {"getjointvel", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_number(k, 2152, m.joint_vel_); }},
    {"getjointacc", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.get_number(k, 2153, m.joint_acc_); }},
    {"getjointvellimit", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) { m.get_number(k, 2169, m.joint_vel_limit_); }},

    // -- state commands: an immediate reply, then [2007]
    {"activaterobot", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.activate(k); }},
    {"deactivaterobot", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.deactivate(k); }},
    {"home", Need::activated, kAnyArgs, [](RobotModel& m, const Call& k) { m.home(k); }},
    {"reseterror", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       if (!m.flags_.error) return m.reply(k.out, 2006, "There was no error to reset.");
       m.flags_.error = false;  // pm stays 1 until ResumeMotion
       m.reply(k.out, 2005, "The error was reset.");
       m.status_if_changed(k.out);
     }},
    {"pausemotion", Need::activated, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       m.flags_.paused = true;
       m.qd_ = {};
       m.reply(k.out, 2042, "Motion paused.");
       m.status_if_changed(k.out);
     }},
    {"resumemotion", Need::activated, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       m.flags_.paused = false;
       m.reply(k.out, 2043, "Motion resumed.");
       m.status_if_changed(k.out);
     }},
    {"clearmotion", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.clear_motion(k); }},
    {"seteob", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       m.eob_events_ = flag_argument(k.c);
       m.reply(k.out, m.eob_events_ ? 2054 : 2055, m.eob_events_ ? "End of block is enabled." : "End of block is disabled.");
     }},
    {"seteom", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       m.eom_events_ = flag_argument(k.c);
       m.reply(k.out, m.eom_events_ ? 2052 : 2053,
               m.eom_events_ ? "End of movement is enabled." : "End of movement is disabled.");
     }},
    {"activatesim", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.set_sim(k, true); }},
    {"deactivatesim", Need::nothing, kAnyArgs, [](RobotModel& m, const Call& k) { m.set_sim(k, false); }},
    {"brakeson", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       if (m.flags_.activated) return m.reply(k.out, 1026, "The robot must be deactivated.");
       m.reply(k.out, 2010, "All brakes set.");
     }},
    {"brakesoff", Need::nothing, kAnyArgs,
     [](RobotModel& m, const Call& k) {
       if (m.flags_.activated) return m.reply(k.out, 1026, "The robot must be deactivated.");
       m.reply(k.out, 2008, "All brakes released.");
     }},

    // -- queued commands: silent on success
    {"movejoints", Need::homed, 6, [](RobotModel& m, const Call& k) { m.queue_move(k, Kind::move_joints, false); }},
    {"movejointsrel", Need::homed, 6, [](RobotModel& m, const Call& k) { m.queue_move(k, Kind::move_joints, true); }},
    {"movejointsvel", Need::homed, 6, [](RobotModel& m, const Call& k) { m.queue_move(k, Kind::move_vel, false); }},
    {"setcheckpoint", Need::activated, 1, [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::checkpoint, 1, 8191); }},
    {"delay", Need::activated, 1, [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::delay, 0, 3600); }},
    {"setveltimeout", Need::activated, 1,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_vel_timeout, 0.001, 1); }},
    {"setjointvel", Need::activated, 1,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_joint_vel, 0.001, 100); }},
    {"setjointacc", Need::activated, 1,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_joint_acc, 0.001, 150); }},
    {"setblending", Need::activated, 1, [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_blending, 0, 100); }},
    {"setjointvellimit", Need::activated, 1,
     [](RobotModel& m, const Call& k) { m.queue_parameter(k, Kind::set_joint_vel_limit, 0.001, 150); }},

    // -- Cartesian commands: known, but this emulator is joint-space only
    {"movepose", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"movelin", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"movelinreltrf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"movelinrelwrf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"movelinveltrf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"movelinvelwrf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setcartlinvel", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setcartangvel", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setcartacc", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"settrf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setwrf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setconf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setautoconf", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setconfturn", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
    {"setautoconfturn", Need::nothing, kAnyArgs, &RobotModel::joint_space_only},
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
  if (spec->arity != kAnyArgs && (!c.args_ok || c.argc != spec->arity)) {
    return enter_error(1003, "Argument error." + quoted_frame(frame), out);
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

}  // namespace pcnl::meca500
