#include "src/reg/setup_session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace pcnl::reg {

namespace {

__attribute__((format(printf, 2, 3))) void say(Text& t, const char* fmt, ...) noexcept {
  std::va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(t.data(), t.size(), fmt, ap);
  va_end(ap);
}

SessionReply ok_reply() noexcept {
  SessionReply r;
  r.ok = true;
  return r;
}

__attribute__((format(printf, 1, 2))) SessionReply refused(const char* fmt, ...) noexcept {
  SessionReply r;
  std::va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(r.text.data(), r.text.size(), fmt, ap);
  va_end(ap);
  return r;
}

double mm(double m) { return m * 1e3; }

}  // namespace

// ======================================================================== still detector

void StillDetector::feed(std::int64_t t_ns, const kin::Joints& q, const kin::Vec3& tip) noexcept {
  ring_[static_cast<std::size_t>(head_)] = Sample{t_ns, q, tip};
  head_ = (head_ + 1) % kStillCapacity;
  if (count_ < kStillCapacity) ++count_;
}

// The window is the newest samples back to `window` before the newest; the tip's speed over it
// is its largest excursion from the window's mean tip, both ways, over the window's span: a tip
// that creeps or shakes reads fast, noise of a few µm reads still.
StillVerdict StillDetector::evaluate(const StillRule& rule) const noexcept {
  StillVerdict v;
  if (count_ == 0) {
    say(v.why, "not still: no joint samples yet");
    return v;
  }
  const auto at = [this](int back) -> const Sample& {  // back = 0: the newest
    return ring_[static_cast<std::size_t>((head_ - 1 - back + 2 * kStillCapacity) % kStillCapacity)];
  };
  const std::int64_t newest = at(0).t_ns;
  const std::int64_t window_ns = static_cast<std::int64_t>(rule.window * 1e9);
  int n = 0;
  kin::Joints q_sum = kin::Joints::Zero();
  kin::Vec3 tip_sum = kin::Vec3::Zero();
  std::int64_t oldest = newest;
  for (int k = 0; k < count_; ++k) {
    const Sample& s = at(k);
    if (newest - s.t_ns > window_ns) break;
    q_sum += s.q;
    tip_sum += s.tip;
    oldest = s.t_ns;
    ++n;
  }
  v.samples = n;
  v.span = static_cast<double>(newest - oldest) * 1e-9;
  v.q_mean = q_sum / n;
  const kin::Vec3 mean = tip_sum / n;
  double excursion = 0.0;
  for (int k = 0; k < n; ++k) excursion = std::max(excursion, (at(k).tip - mean).norm());
  v.speed = v.span > 0 ? 2.0 * excursion / v.span : 0.0;
  // The window must be (nearly) full: the newest sample may be up to one tick short of it.
  const bool full = v.span >= 0.95 * rule.window;
  if (!full) {
    say(v.why, "not still yet: held for %.0f ms (need %.0f ms)", v.span * 1e3, rule.window * 1e3);
  } else if (n < rule.min_samples) {
    say(v.why, "not still: %d joint samples in the last %.0f ms (need ≥ %d)", n, rule.window * 1e3, rule.min_samples);
  } else if (!(v.speed < rule.max_speed)) {
    say(v.why, "not still: the tip moves %.3f mm/s over the last %.0f ms (need < %.2f)", mm(v.speed), rule.window * 1e3,
        mm(rule.max_speed));
  } else {
    v.still = true;
  }
  return v;
}

// ======================================================================== configuration

void SetupSession::set_limits(const CalibrationLimits& cal, const RegistrationLimits& reg, const StillRule& still) noexcept {
  cal_lim_ = cal;
  reg_lim_ = reg;
  rule_ = still;
}

int SetupSession::set_fiducials(const SessionFiducial* f, int n) noexcept {
  n_fid_ = std::min(n, kMaxSessionFiducials);
  for (int k = 0; k < n_fid_; ++k) {
    fid_[static_cast<std::size_t>(k)] = f[k];
    fid_[static_cast<std::size_t>(k)].name.back() = 0;
    touch_[static_cast<std::size_t>(k)] = FiducialTouch{};
  }
  unsolve();
  return n_fid_;
}

int SetupSession::find(std::string_view name) const noexcept {
  for (int k = 0; k < n_fid_; ++k) {
    if (name == std::string_view(fid_[static_cast<std::size_t>(k)].name.data())) return k;
  }
  return -1;
}

void SetupSession::fiducial_names(char* out, std::size_t n) const noexcept {
  if (n == 0) return;
  out[0] = 0;
  std::size_t len = 0;
  for (int k = 0; k < n_fid_ && len + 1 < n; ++k) {
    const SessionFiducial& f = fid_[static_cast<std::size_t>(k)];
    const int w = std::snprintf(out + len, n - len, "%s%s (%s)", k ? ", " : "", f.name.data(),
                                f.role == FiducialRole::fit ? "fit" : "check");
    if (w > 0) len = std::min(n - 1, len + static_cast<std::size_t>(w));
  }
}

// ======================================================================== tool calibration

SessionReply SetupSession::add_pose(const StillVerdict& s, const FlangePose& flange, std::int64_t t_ns) noexcept {
  PivotPoses& set = axis_active_ ? axis_poses_ : poses_;
  const char* which = axis_active_ ? "axis pose" : "pose";
  if (!s.still) return refused("calibrate add: %s", s.why.data());
  if (set.count >= kMaxPivotPoses) return refused("calibrate add: %d %ss already (the most a solve takes): drop one first", kMaxPivotPoses, which);
  const int k = set.count;
  set.add(flange);
  (axis_active_ ? axis_q_ : pose_q_)[static_cast<std::size_t>(k)] = s.q_mean;
  (axis_active_ ? axis_t_ : pose_t_)[static_cast<std::size_t>(k)] = t_ns;
  SessionReply r = ok_reply();
  say(r.text, "%s %d recorded (still %.0f ms, %d samples, tip %.3f mm/s); %d %s%s held", which, k + 1, s.span * 1e3, s.samples,
      mm(s.speed), k + 1, which, k ? "s" : "");
  return r;
}

SessionReply SetupSession::drop_pose(int one_based) noexcept {
  PivotPoses& set = axis_active_ ? axis_poses_ : poses_;
  auto& q = axis_active_ ? axis_q_ : pose_q_;
  auto& t = axis_active_ ? axis_t_ : pose_t_;
  const char* which = axis_active_ ? "axis pose" : "pose";
  if (one_based < 1 || one_based > set.count)
    return set.count ? refused("calibrate drop %d: expected a%s %s from 1 to %d", one_based, axis_active_ ? "n" : "", which, set.count)
                     : refused("calibrate drop %d: no %ss held", one_based, which);
  for (int k = one_based - 1; k + 1 < set.count; ++k) {
    const auto i = static_cast<std::size_t>(k);
    set.pose[i] = set.pose[i + 1];
    q[i] = q[i + 1];
    t[i] = t[i + 1];
  }
  --set.count;
  SessionReply r = ok_reply();
  say(r.text, "%s %d dropped; %d held", which, one_based, set.count);
  return r;
}

void SetupSession::clear_poses() noexcept {
  poses_.count = 0;
  stop_axis();
}

SessionReply SetupSession::can_solve_calibration() const noexcept {
  if (poses_.count < cal_lim_.min_poses)
    return refused("calibrate solve: need ≥ %d poses (have %d): seat the tip in the divot, tilt the tool, calibrate add",
                   cal_lim_.min_poses, poses_.count);
  return ok_reply();
}

void SetupSession::install_calibration(PivotResult&& r, const kin::ToolFrame& tool) noexcept {
  stop_axis();
  axis_calibrated_ = false;
  pivot_ = std::move(r);
  calibrated_ = pivot_.accepted();
  if (calibrated_) tool_ = tool;
  // Touches made with another tool are not this tool's: the registration starts over.
  for (int k = 0; k < n_fid_; ++k) touch_[static_cast<std::size_t>(k)] = FiducialTouch{};
  unsolve();
}

void SetupSession::invalidate_calibration() noexcept {
  calibrated_ = false;
  axis_calibrated_ = false;
  stop_axis();
  for (int k = 0; k < n_fid_; ++k) touch_[static_cast<std::size_t>(k)] = FiducialTouch{};
  unsolve();
}

// ======================================================================== the two-point axis

SessionReply SetupSession::start_axis(double advance) noexcept {
  if (!calibrated_)
    return refused("calibrate axis start: no accepted tip calibration yet (calibrate solve first: the axis's first point is that tip)");
  if (!(advance >= kMinAxisAdvance && advance <= kMaxAxisAdvance))
    return refused("calibrate axis start: the advance %.3g mm is outside %.0f to %.0f mm (the needle slid through its clamp, measured)",
                   mm(advance), mm(kMinAxisAdvance), mm(kMaxAxisAdvance));
  axis_active_ = true;
  axis_advance_ = advance;
  axis_poses_.count = 0;
  still_.reset();
  SessionReply r = ok_reply();
  say(r.text, "the second point: the needle slid %.2f mm; no axis poses held; seat the tip in the divot and calibrate add per pose",
      mm(advance));
  return r;
}

void SetupSession::stop_axis() noexcept {
  axis_active_ = false;
  axis_poses_.count = 0;
}

SessionReply SetupSession::can_solve_axis() const noexcept {
  if (!calibrated_) return refused("calibrate axis solve: no accepted tip calibration yet (calibrate solve first)");
  if (!axis_active_) return refused("calibrate axis solve: no second point started (calibrate axis start ADVANCE_MM first)");
  if (axis_poses_.count < cal_lim_.min_poses)
    return refused("calibrate axis solve: need ≥ %d axis poses (have %d): seat the advanced tip in the divot, tilt the tool, calibrate add",
                   cal_lim_.min_poses, axis_poses_.count);
  return ok_reply();
}

void SetupSession::install_axis(PivotResult&& far, const AxisResult& axis, const kin::ToolFrame& tool) noexcept {
  axis_pivot_ = std::move(far);
  axis_.status = axis.status;
  axis_.axis = axis.axis;
  axis_.roll_reference = axis.roll_reference;
  axis_.baseline = axis.baseline;
  axis_.sigma = axis.sigma;
  axis_.angle_to_design = axis.angle_to_design;  // the reason (empty when accepted) is not copied: no allocation
  axis_calibrated_ = axis.accepted() && calibrated_;
  if (!axis_calibrated_) return;  // refused: the axis poses stay, to add to or drop from
  axis_active_ = false;
  tool_ = tool;
  for (int k = 0; k < n_fid_; ++k) touch_[static_cast<std::size_t>(k)] = FiducialTouch{};
  unsolve();
}

void SetupSession::unsolve() noexcept {
  reg_solved_ = false;
  verified_ = false;
  checked_ = -1;
  reg_ = PairedPointResult{};
  check_ = CheckResult{};
}

// ======================================================================== registration

SessionReply SetupSession::touch(int k, const StillVerdict& s, const Vec3& robot_tip) noexcept {
  if (!calibrated_) return refused("register touch: no accepted tool calibration (calibrate solve, or calibrate use FILE)");
  if (k < 0 || k >= n_fid_) {
    char names[256];
    fiducial_names(names, sizeof names);
    return refused("register touch: fiducial unknown; the scenario has %s", names[0] ? names : "none");
  }
  const SessionFiducial& f = fid_[static_cast<std::size_t>(k)];
  FiducialTouch& t = touch_[static_cast<std::size_t>(k)];
  if (f.role == FiducialRole::check)
    return refused("register touch %s: a check fiducial, left out of the fit: register verify %s", f.name.data(), f.name.data());
  if (t.touched) return refused("register touch %s: already touched (register drop %s first)", f.name.data(), f.name.data());
  if (!s.still) return refused("register touch %s: %s", f.name.data(), s.why.data());
  t.touched = true;
  t.robot = robot_tip;
  t.q = s.q_mean;
  t.check_error = -1.0;
  unsolve();
  SessionReply r = ok_reply();
  say(r.text, "%s touched at (%.2f, %.2f, %.2f) mm base; %d fit fiducial%s held (need ≥ %d)", f.name.data(), mm(robot_tip.x()),
      mm(robot_tip.y()), mm(robot_tip.z()), fit_touched(), fit_touched() == 1 ? "" : "s", reg_lim_.min_fiducials);
  return r;
}

SessionReply SetupSession::drop_touch(int k) noexcept {
  if (k < 0 || k >= n_fid_) return refused("register drop: fiducial unknown");
  FiducialTouch& t = touch_[static_cast<std::size_t>(k)];
  const SessionFiducial& f = fid_[static_cast<std::size_t>(k)];
  if (!t.touched) return refused("register drop %s: not touched", f.name.data());
  t = FiducialTouch{};
  unsolve();
  SessionReply r = ok_reply();
  say(r.text, "%s dropped; %d fit fiducials held", f.name.data(), fit_touched());
  return r;
}

int SetupSession::fit_touched() const noexcept {
  int n = 0;
  for (int k = 0; k < n_fid_; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (touch_[i].touched && fid_[i].role == FiducialRole::fit) ++n;
  }
  return n;
}

FiducialSet SetupSession::fit_set() const noexcept {
  const int n = std::min(fit_touched(), kMaxFiducials);
  FiducialSet s;
  s.image.resize(3, n);
  s.robot.resize(3, n);
  int j = 0;
  for (int k = 0; k < n_fid_ && j < n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (!touch_[i].touched || fid_[i].role != FiducialRole::fit) continue;
    s.image.col(j) = fid_[i].image;
    s.robot.col(j) = touch_[i].robot;
    s.names[static_cast<std::size_t>(j)] = std::string_view(fid_[i].name.data());
    ++j;
  }
  return s;
}

SessionReply SetupSession::solve_registration(const TargetSet& targets) noexcept {
  if (!calibrated_) return refused("register solve: no accepted tool calibration");
  const int n = fit_touched();
  if (n < reg_lim_.min_fiducials)
    return refused("register solve: need ≥ %d fit fiducials touched (have %d)", reg_lim_.min_fiducials, n);
  if (n > kMaxFiducials) return refused("register solve: %d fit fiducials touched, the solver takes at most %d", n, kMaxFiducials);
  reg_ = register_points(fit_set(), targets, reg_lim_);
  reg_solved_ = reg_.status != RegStatus::refused;
  verified_ = false;
  checked_ = -1;
  if (!reg_solved_) return refused("register solve: %s", reg_.reason.data());
  SessionReply r = ok_reply();
  say(r.text, "FRE %.2f mm RMS (max %.2f) over %d fit fiducials, FLE est. %.2f mm, predicted TRE %.2f mm at the target%s%s",
      mm(reg_.fre_rms), mm(reg_.fre_max), reg_.n, mm(reg_.fle_estimated), mm(reg_.target_tre_max),
      reg_.reason[0] ? "; warning: " : "", reg_.reason.data());
  return r;
}

void SetupSession::install_registration(const PairedPointResult& r, const CheckResult& check) noexcept {
  reg_ = r;
  reg_solved_ = true;
  check_ = check;
  verified_ = true;
}

// ======================================================================== verification

SessionReply SetupSession::verify(int k, const StillVerdict& s, const Vec3& robot_tip) noexcept {
  if (!reg_solved_) return refused("register verify: not solved (register solve first)");
  if (k < 0 || k >= n_fid_) return refused("register verify: fiducial unknown");
  const SessionFiducial& f = fid_[static_cast<std::size_t>(k)];
  if (f.role != FiducialRole::check)
    return refused("register verify %s: a fit fiducial; verification needs a check fiducial left out of the fit", f.name.data());
  if (!s.still) return refused("register verify %s: %s", f.name.data(), s.why.data());
  const CheckResult c = verify_check(reg_, f.image, robot_tip, std::string_view(f.name.data()), reg_lim_);
  if (c.status == RegStatus::refused) return refused("register verify: %s", c.reason.data());
  check_ = c;
  checked_ = k;
  verified_ = true;
  FiducialTouch& t = touch_[static_cast<std::size_t>(k)];
  t.touched = true;
  t.robot = robot_tip;
  t.q = s.q_mean;
  t.check_error = c.error;
  SessionReply r = ok_reply();
  say(r.text, "%s", c.reason.data());
  return r;
}

void SetupSession::mark_suspect() noexcept {
  verified_ = false;
  checked_ = -1;
}

}  // namespace pcnl::reg
