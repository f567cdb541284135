// The emulated Meca500's motion model: state flags and their [2007] reports, the motion queue,
// joint and velocity motion integrated in fixed 1 ms steps, homing, events, the monitoring
// stream, and the flange pose of spec §8.1. The commands that drive it are a table
// (robot_commands.cpp).
#include "src/meca500/robot_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace pcnl::meca500 {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

/// As append_fixed: no −0, no non-finite values on the wire.
double clean(double v) { return std::isfinite(v) && std::abs(v) >= 5e-7 ? v : 0.0; }

}  // namespace

void flange_pose(const Joints6& qd, double pose[6]) {
  // Modified DH (Craig), spec §8.1: alpha(i-1), a(i-1), d(i), theta offset; mm and degrees.
  static const double dh[6][4] = {{0, 0, 135, 0},    {-90, 0, 0, -90}, {0, 135, 0, 0},
                                  {-90, 38, 120, 0}, {90, 0, 0, 0},    {-90, 0, 70, 180}};
  double T[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
  for (int i = 0; i < 6; ++i) {
    const double ca = std::cos(dh[i][0] * kDeg), sa = std::sin(dh[i][0] * kDeg);
    const double th = (qd[i] + dh[i][3]) * kDeg, ct = std::cos(th), st = std::sin(th);
    const double a = dh[i][1], d = dh[i][2];
    const double A[4][4] = {{ct, -st, 0, a}, {st * ca, ct * ca, -sa, -sa * d}, {st * sa, ct * sa, ca, ca * d}, {0, 0, 0, 1}};
    double R[4][4];
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        R[r][c] = 0;
        for (int k = 0; k < 4; ++k) R[r][c] += T[r][k] * A[k][c];
      }
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T[r][c] = R[r][c];
  }
  pose[0] = T[0][3], pose[1] = T[1][3], pose[2] = T[2][3];
  // R = Rx(α)·Ry(β)·Rz(γ): R02 = sin β, R12 = −sin α cos β, R22 = cos α cos β, R01 = −cos β sin γ, R00 = cos β cos γ.
  const double sb = std::clamp(T[0][2], -1.0, 1.0);
  const double b = std::asin(sb);
  double a, g;
  if (std::abs(sb) > 1.0 - 1e-12) {  // gimbal lock: only α ± γ is defined; put it all in α
    g = 0.0;
    a = std::atan2(T[2][1], T[1][1]);
  } else {
    a = std::atan2(-T[1][2], T[2][2]);
    g = std::atan2(-T[0][1], T[0][0]);
  }
  pose[3] = a / kDeg, pose[4] = b / kDeg, pose[5] = g / kDeg;
}

RobotModel::RobotModel(RobotConfig cfg) : cfg_(std::move(cfg)) {}

void RobotModel::reply(std::string& out, int code, std::string_view text) { append_reply(out, code, text); }

void RobotModel::status(std::string& out) {
  const StatusFlags& f = flags_;
  char b[32];
  std::snprintf(b, sizeof b, "%d,%d,%d,%d,%d,%d,%d", f.activated, f.homed, f.sim, f.error, f.paused, f.eob, f.eom);
  append_reply(out, 2007, b);
  sent_ = flags_;
  sent_valid_ = true;
}

void RobotModel::status_if_changed(std::string& out) {
  // Unsolicited [2007]s go where monitoring goes: the control port only once it is enabled.
  if (monitoring_ && (!sent_valid_ || !(sent_ == flags_))) status(out);
}

void RobotModel::restore_defaults() {
  vel_timeout_ = 0.05, joint_vel_ = 25, joint_acc_ = 80, blending_ = 100, joint_vel_limit_ = 100;
}

void RobotModel::flush_queue() { queue_head_ = queue_count_ = 0; }

void RobotModel::enter_error(int code, std::string_view text, std::string& out) {
  reply(out, code, text);
  flags_.error = true;
  flags_.paused = true;
  flush_queue();
  motion_ = Motion::none;
  qd_ = {};
  flags_.eob = flags_.eom = true;
  status(out);
}

bool RobotModel::precondition(std::string& out, bool need_homed) {
  if (flags_.error) return reply(out, 1011, "The robot is already in error."), false;
  if (!flags_.activated) return reply(out, 1005, "The robot is not activated."), false;
  if (need_homed && !flags_.homed) return reply(out, 1006, "The robot is not homed."), false;
  return true;
}

void RobotModel::queue_push(const Entry& e, std::string& out) {
  if (queue_count_ == kQueueCapacity) return reply(out, 1000, "Command buffer is full.");
  queue_[(queue_head_ + queue_count_) % kQueueCapacity] = e;
  ++queue_count_;
  flags_.eob = false;
}

void RobotModel::connect(std::int64_t now_us, std::string& out) {
  epoch_us_ = now_us;
  last_us_ = now_us;
  monitoring_ = false;
  sent_valid_ = false;
  reply(out, 3000, "Connected to " + cfg_.model + " v" + cfg_.version);
}

void RobotModel::disconnect(std::int64_t now_us) {
  std::string sink;
  advance(now_us, sink);
  // A dropped control connection pauses motion (spec §1.4); the queue is kept.
  if (motion_ != Motion::none || queue_count_ > 0) {
    flags_.paused = true;
    qd_ = {};
    if (motion_ == Motion::vel) motion_ = Motion::none;
  }
  monitoring_ = false;
}

void RobotModel::inject_error(std::int64_t now_us, std::string& out) {
  advance(now_us, out);
  enter_error(3005, "Motion error (injected).", out);
}

// ------------------------------------------------------------------------------ motion

void RobotModel::start_next(std::int64_t now_us, std::string& out) {
  // Parameters and checkpoints run as soon as they reach the head with no motion active; a
  // MoveJointsVel at the head replaces an active velocity command.
  for (int guard = 0; queue_count_ > 0 && guard < kQueueCapacity; ++guard) {
    Entry& e = queue_[queue_head_];
    if (motion_ == Motion::vel && e.kind != Kind::move_vel) {
      if (now_us < vel_deadline_us_) return;
    } else if (motion_ != Motion::none && motion_ != Motion::vel) {
      return;
    }
    queue_head_ = (queue_head_ + 1) % kQueueCapacity;
    --queue_count_;
    switch (e.kind) {
      case Kind::checkpoint:
        last_checkpoint_ = static_cast<int>(e.x);
        {
          char id[16];
          const int n = std::snprintf(id, sizeof id, "%d", last_checkpoint_);
          reply(out, 3030, std::string_view(id, static_cast<std::size_t>(n)));
        }
        break;
      case Kind::set_vel_timeout: vel_timeout_ = e.x; break;
      case Kind::set_joint_vel: joint_vel_ = e.x; break;
      case Kind::set_joint_acc: joint_acc_ = e.x; break;
      case Kind::set_blending: blending_ = e.x; break;
      case Kind::set_joint_vel_limit: joint_vel_limit_ = e.x; break;
      case Kind::delay:
        motion_ = Motion::delay;
        delay_end_us_ = now_us + static_cast<std::int64_t>(e.x * 1e6);
        return;
      case Kind::move_vel:
        motion_ = Motion::vel;
        for (int i = 0; i < 6; ++i) {
          const double m = cfg_.max_speed[i] * joint_vel_limit_ / 100.0;
          vel_target_[i] = std::clamp(e.v[i], -m, m);
        }
        vel_deadline_us_ = now_us + static_cast<std::int64_t>(vel_timeout_ * 1e6);
        break;
      case Kind::move_joints: {
        from_ = q_;
        to_ = e.v;
        // Synchronised joint interpolation along s ∈ [0, 1] with a trapezoidal profile.
        double T = 0, amin = 1e300;
        for (int i = 0; i < 6; ++i) {
          const double d = std::abs(to_[i] - from_[i]);
          const double v = cfg_.max_speed[i] * joint_vel_ / 100.0 * joint_vel_limit_ / 100.0;
          const double a = cfg_.max_speed[i] * cfg_.max_acc_factor * joint_acc_ / 100.0;
          T = std::max(T, d / v);
          if (d > 0) amin = std::min(amin, a / d);
        }
        if (T <= 0) break;  // already there
        motion_ = Motion::joints;
        progress_ = 0;
        progress_rate_ = 0;
        rate_max_ = 1.0 / T;
        acc_ = amin;
        return;
      }
    }
  }
}

void RobotModel::step(double dt, std::int64_t now_us, std::string& out) {
  if (motion_ == Motion::homing) {
    if (now_us >= homing_end_us_) {
      motion_ = Motion::none;
      flags_.homed = true;
      reply(out, 2002, "Homing done.");
    }
    return;
  }
  if (flags_.paused || flags_.error || !flags_.activated) {
    qd_ = {};
    return;
  }
  start_next(now_us, out);
  if (motion_ == Motion::delay && now_us >= delay_end_us_) motion_ = Motion::none;
  if (motion_ == Motion::joints) {
    const double remaining = 1.0 - progress_;
    const double stop_dist = progress_rate_ * progress_rate_ / (2.0 * acc_);
    progress_rate_ = remaining <= stop_dist ? std::max(progress_rate_ - acc_ * dt, acc_ * dt)
                                            : std::min(progress_rate_ + acc_ * dt, rate_max_);
    progress_ = std::min(1.0, progress_ + progress_rate_ * dt);
    for (int i = 0; i < 6; ++i) {
      if (i == stuck_) continue;
      const double next = from_[i] + (to_[i] - from_[i]) * progress_;
      qd_[i] = (next - q_[i]) / dt;
      q_[i] = next;
    }
    if (progress_ >= 1.0) {
      motion_ = Motion::none;
      qd_ = {};
      start_next(now_us, out);
    }
  } else if (motion_ == Motion::vel) {
    const bool expired = now_us >= vel_deadline_us_;
    bool moving = false;
    for (int i = 0; i < 6; ++i) {
      const double target = expired ? 0.0 : vel_target_[i];
      const double a = cfg_.max_speed[i] * cfg_.max_acc_factor * joint_acc_ / 100.0;
      qd_[i] = qd_[i] < target ? std::min(target, qd_[i] + a * dt) : std::max(target, qd_[i] - a * dt);
      if (i == stuck_) qd_[i] = 0;
      double next = q_[i] + qd_[i] * dt;
      // Velocity mode stops just short of the limits instead of raising an error.
      const double margin = 0.01;
      if (next > cfg_.upper[i] - margin || next < cfg_.lower[i] + margin) {
        next = std::clamp(next, cfg_.lower[i] + margin, cfg_.upper[i] - margin);
        qd_[i] = 0;
      }
      q_[i] = next;
      moving = moving || qd_[i] != 0.0;
    }
    if (expired && !moving) {
      motion_ = Motion::none;
      start_next(now_us, out);
    }
  } else {
    qd_ = {};
  }
}

void RobotModel::advance(std::int64_t now_us, std::string& out) {
  // Fixed 1 ms integration steps (or the remainder), so that motion is the same in real and
  // virtual time.
  for (int guard = 0; last_us_ < now_us && guard < 100000; ++guard) {
    const std::int64_t t = std::min(now_us, last_us_ + 1000);
    const double dt = static_cast<double>(t - last_us_) * 1e-6;
    last_us_ = t;
    const auto in_motion = [this] {
      if (motion_ == Motion::homing) return true;
      return (motion_ == Motion::joints || motion_ == Motion::vel) && !flags_.paused && !flags_.error;
    };
    const bool was_moving = in_motion();
    step(dt, t, out);
    const bool moving = in_motion();
    flags_.eom = !moving;
    const bool eob = !moving && queue_count_ == 0 && motion_ == Motion::none;
    if (eob && !flags_.eob && eob_events_ && was_moving) reply(out, 3012, "End of block.");
    if (!moving && was_moving && eom_events_) reply(out, 3004, "End of movement.");
    flags_.eob = eob;
    status_if_changed(out);
    if (monitoring_ && !frozen_ && t >= next_cycle_us_) monitoring_cycle(t, out);
  }
  last_us_ = std::max(last_us_, now_us);
}

void RobotModel::monitoring_cycle(std::int64_t now_us, std::string& out) {
  // Fixed buffers only: the simulated arm runs this inside the control tick.
  next_cycle_us_ = now_us + static_cast<std::int64_t>(cfg_.monitoring_interval * 1e6);
  const long long t = static_cast<long long>(clock_us(now_us));
  double pose[6];
  flange_pose(q_, pose);
  char b[256];
  auto six = [&](const char* head, const double* v) {
    const int n = std::snprintf(b, sizeof b, "%s%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", head, clean(v[0]), clean(v[1]), clean(v[2]),
                                clean(v[3]), clean(v[4]), clean(v[5]));
    return std::string_view(b, static_cast<std::size_t>(n));
  };
  char th[32];
  std::snprintf(th, sizeof th, "%lld,", t);
  reply(out, 2026, six("", q_.data()));
  reply(out, 2027, six("", pose));
  reply(out, 2200, six(th, q_.data()));
  reply(out, 2201, six(th, pose));
  if (rt_joint_pos_) reply(out, 2210, six(th, q_.data()));
  std::snprintf(th, sizeof th, "%lld", t);
  reply(out, 2230, th);
}

}  // namespace pcnl::meca500
