// The controller's Setup commands (specs/registration.md §5, §7), between ticks on the loop
// thread: `setup`, `calibrate add|drop|clear|start|show|invalidate`, `register touch|drop|solve|show`,
// `register verify` (the check here; the geometry is prepared off the loop by fsm::System),
// `register goto N` (a provisional fit of ≥ 3 fit touches predicts N; the tool moves to a 5 mm
// stand-off on its approach), `jog tip|tilt`, and the simulation's `sim touch`. The handle moves
// the tool too (fsm/phase_controllers.hpp, "Setup teleop"): a console move while the handle is
// engaged is refused, and a move under way ignores the handle — the two never drive together;
// recording (calibrate add, register touch, verify) waits until the handle rests (§5.3). The session (src/reg/setup_session.hpp) holds
// the records and says why not; the machine moves only when a solve or a check passed. The
// solves that build text (calibrate solve) and the files (save, use) run off the loop:
// fsm/system_setup.cpp. Every touch, solve and verification is an event of the log. Nothing here
// allocates: the replies are formatted into the fixed Reply.
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string_view>

#include <Eigen/Geometry>

#include "fsm/controller.hpp"
#include "fsm/json_writer.hpp"
#include "fsm/states.hpp"

namespace pcnl::fsm {

namespace {

using PM = ProcedureMachine;
using telemetry::SetupAction;

constexpr double kJogMaxStep = 5e-3;                     // [m] jog tip: each axis at most
constexpr double kJogMaxTilt = 5.0 * M_PI / 180.0;       // [rad] jog tilt: each angle at most
constexpr double kSetupShaft = 0.03;                     // [m] the shaft point behind the tip for a jog's IK
constexpr double kGotoStandoff = 5e-3;                   // [m] register goto stops this far out along the approach

/// The words of a command's text (at most 4), as views into it.
struct Words {
  std::string_view w[4];
  int n = 0;
};
Words words_of(const char* text) noexcept {
  Words r;
  const std::string_view s(text);
  std::size_t at = 0;
  while (at < s.size() && r.n < 4) {
    while (at < s.size() && s[at] == ' ') ++at;
    const std::size_t b = at;
    while (at < s.size() && s[at] != ' ') ++at;
    if (at > b) r.w[r.n++] = s.substr(b, at - b);
  }
  return r;
}

/// The text after the first word ("touch front left rim" → "front left rim").
std::string_view rest_of(const char* text) noexcept {
  const std::string_view s(text);
  const std::size_t sp = s.find(' ');
  return sp == std::string_view::npos ? std::string_view() : s.substr(sp + 1);
}

/// A number as typed (the whole word), NaN when it is not one.
double number(std::string_view w) noexcept {
  char b[40];
  if (w.empty() || w.size() >= sizeof b) return std::nan("");
  std::memcpy(b, w.data(), w.size());
  b[w.size()] = 0;
  char* end = nullptr;
  const double v = std::strtod(b, &end);
  return *end == 0 && std::isfinite(v) ? v : std::nan("");
}

void say(Reply& out, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
void say(Reply& out, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(out.data(), out.size(), fmt, ap);
  va_end(ap);
}

double mm(double m) { return m * 1e3; }

/// [deg] the installed tool's axis from the design axis when a calibrated frame carries an axis
/// of its own (a two-point file: `calibrate use`), else 0 (design axis, or no calibration).
double file_axis_deg(const kin::ChainParams& chain, const kin::ChainParams& design) noexcept {
  if (!chain.has_frame) return 0.0;
  const kin::Vec3 u = chain.tool_frame().axis_in_flange, d = reg::design_tool(design.tool).axis;
  if ((u - d).norm() <= 1e-9) return 0.0;
  return std::atan2(u.cross(d).norm(), u.dot(d)) * 180.0 / M_PI;
}

}  // namespace

void Controller::configure_setup(const reg::CalibrationLimits& cal, const reg::RegistrationLimits& reg,
                                 const reg::StillRule& still, const reg::SessionFiducial* fiducials, int n,
                                 const reg::TargetSet& targets, const kin::ChainParams& design) noexcept {
  session_.set_limits(cal, reg, still);
  session_.set_fiducials(fiducials, n);
  targets_ = targets;
  design_ = design;
}

void Controller::forward(const kin::Joints& q, kin::ChainState& out) const noexcept { runner_.chain().forward(q, 0.0, out); }

void Controller::configure_setup_motion(const reg::SetupConfig& cfg, const kin::Vec3* approaches, int n) noexcept {
  phases_.set_setup_config(cfg);
  approaches_ = approaches ? std::clamp(n, 0, reg::kMaxSessionFiducials) : 0;
  for (int k = 0; k < approaches_; ++k) {
    const kin::Vec3& a = approaches[k];
    approach_[static_cast<std::size_t>(k)] = a.norm() > 1e-9 ? kin::Vec3(a.normalized()) : kin::Vec3::Zero();
  }
}

bool Controller::setup_teleop_allowed() const noexcept {
  const ProcedureMachine& m = runner_.machine();
  return m.is_in(&PM::cal_collecting) || m.is_in(&PM::reg_touching) || m.is_in(&PM::ver_touching) ||
         (m.is_in(&PM::cal_solved) && session_.axis_collecting());
}

void Controller::setup_before_tick() noexcept { phases_.allow_setup_teleop(setup_teleop_allowed()); }

void Controller::setup_after_tick(std::int64_t now_ns) noexcept {
  if (phases_.pivot_toggles() != pivot_toggles_seen_) {
    pivot_toggles_seen_ = phases_.pivot_toggles();
    const bool on = phases_.pivot_mode();
    setup_event(SetupAction::pivot_mode, on ? 1 : 0, 0.0, 0,
                on ? "pivot mode on: the tip holds, the handle swings the shaft about it"
                   : "pivot mode off: the handle moves the tip");
  }
  if (!runner_.machine().is_in(&PM::setup)) return;
  // §5.3: no recording while the handle commands motion; the window starts once it rests.
  if (phases_.setup_teleop_engaged()) session_.reset_still();
  else session_.feed(now_ns, runner_.snapshot().q_measured, runner_.snapshot().tip_measured);
}

bool Controller::handle_busy(const char* what, Reply& out) const noexcept {
  if (!phases_.setup_teleop_engaged()) return false;
  say(out, "refused: %s: the handle is moving the tool; let it rest (0.3 s) or hold the clutch, then move from the console", what);
  return true;
}

void Controller::install_tool(const kin::ToolFrame& tool, bool calibrated) noexcept {
  chain_ = design_;
  chain_.has_frame = calibrated;
  if (calibrated) chain_.frame = tool;
  runner_.set_chain(chain_);
  phases_.set_chain(chain_);
}

void Controller::setup_event(SetupAction a, int index, double value, std::uint64_t hash, const char* text) noexcept {
  telemetry::EventRecord e;
  e.kind = telemetry::EventKind::setup;
  e.subject = static_cast<std::uint8_t>(a);
  e.index = index;
  e.value = value;
  e.hash = hash;
  e.say("%s", text);
  emit(e);
}

void Controller::setup_command(const control::Command& c, Reply& out) noexcept {
  switch (c.kind) {
    case control::CommandKind::setup: {
      const CommandResult r = runner_.command_signal(kSetup);
      if (!r.accepted) return say(out, "refused: %s", r.message());
      session_.reset_still();
      const RunnerStatus st = runner_.status();
      return say(out, "ok setup: %s (%s)", st.path.data(), st.why_not[0] ? st.why_not.data() : "step when ready");
    }
    case control::CommandKind::calibrate: return calibrate_command(c, out);
    case control::CommandKind::reg: return register_command(c, out);
    case control::CommandKind::jog: return jog_command(c, out);
    default: return say(out, "error: not a setup command");
  }
}

// ---------------------------------------------------------------------------- calibrate

void Controller::calibrate_command(const control::Command& c, Reply& out) noexcept {
  const Words w = words_of(c.text.data());
  const std::string_view verb = w.n ? w.w[0] : std::string_view();
  const ProcedureMachine& m = runner_.machine();
  if (verb == "show") {
    char j[2048];
    setup_json(j, sizeof j);
    if (w.n > 1 && w.w[1] == "--json") return say(out, "ok %s", j);
    char t[1024];
    setup_text(t, sizeof t);
    return say(out, "ok calibrate show: %s", t);
  }
  if (verb == "invalidate") {  // the tool was re-mounted: in Standby or Setup
    if (!m.is_in(&PM::standby) && !m.is_in(&PM::setup))
      return say(out, "refused: calibrate invalidate: only in Standby or Setup");
    session_.invalidate_calibration();
    install_tool(kin::ToolFrame{}, false);
    runner_.command_signal(kCalReopen);
    say(out, "ok calibrate invalidate: the tool calibration and the registration made with it are gone; the design tool is in use");
    setup_event(SetupAction::invalidate, -1, 0.0, 0, out.data() + 3);
    return;
  }
  if (!m.is_in(&PM::tool_calibration)) {
    if (verb == "use" && m.is_in(&PM::setup)) return say(out, "error: calibrate use: files are read by pcnld's console (fsm::System)");
    return say(out, "refused: calibrate %.*s: only in Setup/ToolCalibration (the procedure is in %s)",
               static_cast<int>(verb.size()), verb.data(), runner_.status().path.data());
  }
  const bool solved = m.is_in(&PM::cal_solved);
  if (verb == "axis") return calibrate_axis_command(c, out);
  // While the second point is collected the tip's calibration holds: the machine stays in Solved.
  const bool reopen = solved && !session_.axis_collecting();
  if (verb == "add") {
    if (phases_.setup_teleop_engaged())
      return say(out, "refused: calibrate add: the handle is commanding motion (§5.3: record only when still, without a teleop command); let it rest");
    const reg::StillVerdict s = session_.still();
    kin::ChainState fk;
    forward(s.q_mean, fk);
    const reg::SessionReply r = session_.add_pose(s, reg::FlangePose{fk.flange_rotation, fk.flange_position}, now_ns_);
    if (!r.ok) return say(out, "refused: %s", r.text.data());
    const bool axis = session_.axis_collecting();
    if (reopen) runner_.command_signal(kCalReopen);
    say(out, "ok calibrate add: %s", r.text.data());
    setup_event(axis ? SetupAction::axis_pose : SetupAction::pose, (axis ? session_.axis_pose_count() : session_.pose_count()) - 1,
                s.speed, 0, out.data() + 3);
    return;
  }
  if (verb == "drop") {
    const double k = number(w.w[1]);
    if (!(k >= 1 && k <= 32 && k == std::floor(k)))
      return say(out, "error: calibrate drop: expected a pose number from 1 to 32, found '%.*s'", static_cast<int>(w.w[1].size()),
                 w.w[1].data());
    const reg::SessionReply r = session_.drop_pose(static_cast<int>(k));
    if (!r.ok) return say(out, "refused: %s", r.text.data());
    if (reopen) runner_.command_signal(kCalReopen);
    say(out, "ok calibrate drop: %s", r.text.data());
    setup_event(SetupAction::pose_dropped, static_cast<int>(k) - 1, 0.0, 0, out.data() + 3);
    return;
  }
  if (verb == "clear" || verb == "start") {
    session_.clear_poses();
    session_.reset_still();
    if (solved) runner_.command_signal(kCalReopen);
    return say(out, "ok calibrate %.*s: no poses held; seat the tip in the divot and calibrate add per pose",
               static_cast<int>(verb.size()), verb.data());
  }
  if (verb == "solve" || verb == "save" || verb == "use")
    return say(out, "error: calibrate %.*s: run off the loop by pcnld's console (fsm::System)", static_cast<int>(verb.size()),
               verb.data());
  say(out, "error: calibrate: unknown '%.*s'", static_cast<int>(verb.size()), verb.data());
}

// `calibrate axis start ADVANCE_MM | add | solve` (§2.2 B, §7): the second pose set with the
// needle slid through its clamp; the solve runs off the loop (fsm/system_setup.cpp).
void Controller::calibrate_axis_command(const control::Command& cmd, Reply& out) noexcept {
  const Words w = words_of(cmd.text.data());
  const std::string_view sub = w.n > 1 ? w.w[1] : std::string_view();
  if (sub == "start") {
    if (!runner_.machine().is_in(&PM::cal_solved))
      return say(out, "refused: calibrate axis start: no accepted tip calibration yet (calibrate solve first: the axis's first point is that tip)");
    const double adv = number(w.w[2]);
    if (std::isnan(adv))
      return say(out, "error: calibrate axis start: expected the measured advance in mm (%.0f to %.0f), found '%.*s'",
                 mm(reg::kMinAxisAdvance), mm(reg::kMaxAxisAdvance), static_cast<int>(w.w[2].size()), w.w[2].data());
    const reg::SessionReply r = session_.start_axis(adv * 1e-3);
    if (!r.ok) return say(out, "refused: %s", r.text.data());
    say(out, "ok calibrate axis start: %s", r.text.data());
    setup_event(SetupAction::axis_start, -1, adv * 1e-3, 0, out.data() + 3);
    return;
  }
  if (sub == "add") {
    if (!session_.axis_collecting())
      return say(out, "refused: calibrate axis add: no second point started (calibrate axis start ADVANCE_MM first)");
    control::Command c;
    c.kind = control::CommandKind::calibrate;
    std::snprintf(c.text.data(), c.text.size(), "add");
    return calibrate_command(c, out);
  }
  if (sub == "solve") return say(out, "error: calibrate axis solve: run off the loop by pcnld's console (fsm::System)");
  say(out, "error: calibrate axis: expected start ADVANCE_MM, add or solve, found '%.*s'", static_cast<int>(sub.size()), sub.data());
}

// ---------------------------------------------------------------------------- register

void Controller::register_command(const control::Command& c, Reply& out) noexcept {
  const Words w = words_of(c.text.data());
  const std::string_view verb = w.n ? w.w[0] : std::string_view();
  const ProcedureMachine& m = runner_.machine();
  if (verb == "show") {
    char j[2048];
    setup_json(j, sizeof j);
    if (w.n > 1 && w.w[1] == "--json") return say(out, "ok %s", j);
    char t[1024];
    setup_text(t, sizeof t);
    return say(out, "ok register show: %s", t);
  }
  const std::string_view name = rest_of(c.text.data());
  const int k = name.empty() ? -1 : session_.find(name);
  char names[256];
  if ((verb == "touch" || verb == "drop" || verb == "goto") && k < 0) {
    session_.fiducial_names(names, sizeof names);
    return say(out, "refused: register %.*s %.*s: fiducial unknown; the scenario has %s", static_cast<int>(verb.size()), verb.data(),
               static_cast<int>(name.size()), name.data(), names[0] ? names : "none");
  }
  if (verb == "touch" || verb == "drop" || verb == "solve") {
    if (!m.is_in(&PM::registration))
      return say(out, "refused: register %.*s: only in Setup/Registration (the procedure is in %s)", static_cast<int>(verb.size()),
                 verb.data(), runner_.status().path.data());
  }
  if (verb == "goto") return register_goto(k, name, out);
  const bool solved = m.is_in(&PM::reg_solved);
  if (verb == "touch") {
    if (phases_.setup_teleop_engaged())
      return say(out, "refused: register touch: the handle is commanding motion (§5.3: record only when still, without a teleop command); let it rest");
    const reg::StillVerdict s = session_.still();
    kin::ChainState fk;
    forward(s.q_mean, fk);
    const reg::SessionReply r = session_.touch(k, s, fk.tip);
    if (!r.ok) return say(out, "refused: %s", r.text.data());
    if (solved) runner_.command_signal(kRegReopen);
    say(out, "ok register touch: %s", r.text.data());
    setup_event(SetupAction::touch, k, 0.0, 0, out.data() + 3);
    return;
  }
  if (verb == "drop") {
    const reg::SessionReply r = session_.drop_touch(k);
    if (!r.ok) return say(out, "refused: %s", r.text.data());
    if (solved) runner_.command_signal(kRegReopen);
    say(out, "ok register drop: %s", r.text.data());
    setup_event(SetupAction::touch_dropped, k, 0.0, 0, out.data() + 3);
    return;
  }
  if (verb == "solve") {
    const reg::SessionReply r = session_.solve_registration(targets_);
    if (!r.ok) {
      say(out, "refused: %s", r.text.data());
      setup_event(SetupAction::registration, -1, session_.registration().fre_rms, 0, out.data());
      return;
    }
    runner_.command_signal(kRegSolved);
    say(out, "ok register solve: %s", r.text.data());
    setup_event(SetupAction::registration, -1, session_.registration().fre_rms, 0, out.data() + 3);
    return;
  }
  if (verb == "verify" || verb == "save" || verb == "use")
    return say(out, "error: register %.*s: run by pcnld's console (fsm::System)", static_cast<int>(verb.size()), verb.data());
  say(out, "error: register: unknown '%.*s'", static_cast<int>(verb.size()), verb.data());
}

// `register goto N` (§5.3 "assisted"): a provisional fit of the fit touches so far predicts N's
// robot position; the tool moves (setup speed, re-seating lift) to kGotoStandoff out along N's
// approach (the scenario's, through the fit's rotation; else the tool axis at the nearest touch)
// and stops there: the operator completes the touch.
void Controller::register_goto(int k, std::string_view name, Reply& out) noexcept {
  const ProcedureMachine& m = runner_.machine();
  const int nm = static_cast<int>(name.size());
  if (!m.is_in(&PM::reg_touching) && !m.is_in(&PM::ver_touching))
    return say(out, "refused: register goto %.*s: only in Setup/Registration/Touching or Setup/Verification/Touching (the procedure is in %s)",
               nm, name.data(), runner_.status().path.data());
  const reg::FiducialSet fit = session_.fit_set();
  if (fit.size() < 3)
    return say(out, "refused: register goto %.*s: a provisional fit needs 3 fit touches (have %d): touch 3 fit fiducials first", nm,
               name.data(), fit.size());
  if (phases_.setup_moving()) return say(out, "refused: register goto: the tool is still moving to the last goal");
  if (handle_busy("register goto", out)) return;
  const reg::RigidTransform t = reg::fit_rigid(fit.image, fit.robot);
  const kin::Vec3 p = t(session_.fiducial(k).image);
  // The touch nearest the prediction: its joints seed the IK, its shaft the approach when the
  // scenario gives none.
  int near = -1;
  double best = 1e300;
  for (int i = 0; i < session_.fiducial_count(); ++i) {
    const reg::FiducialTouch& f = session_.touch_of(i);
    if (f.touched && (f.robot - p).norm() < best) best = (f.robot - p).norm(), near = i;
  }
  kin::Vec3 away = k < approaches_ ? kin::Vec3(t.rotation * approach_[static_cast<std::size_t>(k)]) : kin::Vec3::Zero();
  const bool scenario_approach = away.norm() > 0.5;
  if (!scenario_approach && near >= 0) {
    kin::ChainState fk;
    runner_.chain().forward(session_.touch_of(near).q, kSetupShaft, fk);
    away = -fk.shaft_direction;
  }
  const kin::Vec3 stand = p + kGotoStandoff * away;
  const kin::TwoPointTarget target{stand, stand + kSetupShaft * away, kSetupShaft};
  const kin::Joints q0 = runner_.snapshot().q_measured;
  kin::IkResult ik = phases_.ik().solve(target, q0);
  if (!ik.usable() && near >= 0) ik = phases_.ik().solve(target, session_.touch_of(near).q);
  if (!ik.usable()) ik = phases_.ik().solve_cold(target);
  if (!ik.usable())
    return say(out, "refused: register goto %.*s: no joint solution for its stand-off at (%.2f, %.2f, %.2f) mm (%.2f mm off): out of reach or at a joint limit",
               nm, name.data(), mm(stand.x()), mm(stand.y()), mm(stand.z()), mm(ik.tip_error));
  const double secs = phases_.set_setup_goal(q0, ik.q, true);
  session_.reset_still();
  say(out,
      "ok register goto %.*s: moving %.1f s at setup speed to %.0f mm out along its %s from its predicted position (%.2f, %.2f, %.2f) mm "
      "(a provisional fit of %d touches); complete the touch (jog tip, the handle), then register %s %.*s",
      nm, name.data(), secs, mm(kGotoStandoff), scenario_approach ? "approach" : "tool axis at the nearest touch", mm(p.x()), mm(p.y()),
      mm(p.z()), fit.size(), m.is_in(&PM::ver_touching) ? "verify" : "touch", nm, name.data());
}

// ---------------------------------------------------------------------------- jog

void Controller::jog_command(const control::Command& c, Reply& out) noexcept {
  const Words w = words_of(c.text.data());
  const ProcedureMachine& m = runner_.machine();
  if (!m.is_in(&PM::setup)) return say(out, "refused: jog: only in Setup (the procedure is in %s)", runner_.status().path.data());
  if (phases_.setup_moving()) return say(out, "refused: jog: the tool is still moving to the last goal");
  if (handle_busy("jog", out)) return;
  const bool tip = w.w[0] == "tip";
  double v[3] = {0, 0, 0};
  for (int i = 0; i < (tip ? 3 : 2); ++i) {
    v[i] = number(w.w[i + 1]);
    if (std::isnan(v[i]))
      return say(out, "error: jog %s: expected a number (%s), found '%.*s'", tip ? "tip" : "tilt", tip ? "mm" : "deg",
                 static_cast<int>(w.w[i + 1].size()), w.w[i + 1].data());
    const double lim = tip ? kJogMaxStep * 1e3 : kJogMaxTilt * 180.0 / M_PI;
    if (std::abs(v[i]) > lim)
      return say(out, "refused: jog %s: %g %s is more than one jog (at most %g %s each)", tip ? "tip" : "tilt", v[i],
                 tip ? "mm" : "deg", lim, tip ? "mm" : "deg");
  }
  const kin::Joints q0 = runner_.snapshot().q_measured;
  kin::ChainState fk;
  runner_.chain().forward(q0, kSetupShaft, fk);
  kin::Vec3 u = fk.shaft_direction;
  kin::Vec3 p = fk.tip;
  if (tip) {
    p += 1e-3 * kin::Vec3(v[0], v[1], v[2]);
  } else {  // about the base x and y axes through the tip
    const kin::Mat3 r = (Eigen::AngleAxisd(v[0] * M_PI / 180.0, kin::Vec3::UnitX()) *
                         Eigen::AngleAxisd(v[1] * M_PI / 180.0, kin::Vec3::UnitY()))
                            .toRotationMatrix();
    u = r * u;
  }
  const kin::TwoPointTarget t{p, p - kSetupShaft * u, kSetupShaft};
  const kin::IkResult ik = phases_.ik().solve(t, q0);
  if (!ik.usable())
    return say(out, "refused: jog: no joint solution for that tip (%.2f mm off): out of reach or at a joint limit",
               mm(ik.tip_error));
  const double secs = phases_.set_setup_goal(q0, ik.q);
  session_.reset_still();
  say(out, "ok jog %s: moving %.1f s at setup speed to tip (%.2f, %.2f, %.2f) mm", tip ? "tip" : "tilt", secs, mm(p.x()),
      mm(p.y()), mm(p.z()));
}

// ---------------------------------------------------------------------------- the simulation

void Controller::sim_touch(hal::World& world, const char* args, Reply& out) noexcept {
  // "touch NAME [K]": NAME may hold spaces; a last word that is a whole number is the pose K.
  const std::string_view all = rest_of(args);
  std::string_view target = all;
  const std::size_t last = all.rfind(' ');
  int variant = 0;
  bool has_k = false;
  if (last != std::string_view::npos) {
    const double k = number(all.substr(last + 1));
    if (!std::isnan(k)) {
      if (!(k >= 0 && k <= 199 && k == std::floor(k)))
        return say(out, "error: sim touch: expected a pose index from 0 to 199, found '%.*s'",
                   static_cast<int>(all.size() - last - 1), all.data() + last + 1);
      variant = static_cast<int>(k);
      has_k = true;
      target = all.substr(0, last);
    }
  }
  if (target.empty()) return say(out, "error: sim touch: expected a fiducial's name or divot K (a pivot pose)");
  const ProcedureMachine& m = runner_.machine();
  if (!m.is_in(&PM::setup))
    return say(out, "refused: sim touch: only in Setup (the procedure is in %s)", runner_.status().path.data());
  if (handle_busy("sim touch", out)) return;
  kin::Joints q = kin::Joints::Zero();
  switch (world.touch_pose(target, variant, q)) {
    case hal::WorldStatus::ok: break;
    case hal::WorldStatus::not_supported:
      return say(out,
                 "error: sim touch %.*s: refused: no simulated phantom on this box (real devices: move the tool with jog), "
                 "or no pose within the joint limits reaches it",
                 static_cast<int>(all.size()), all.data());
    case hal::WorldStatus::unknown:
      return say(out, "error: sim touch %.*s: the simulated phantom has no such divot or fiducial (or pose %d)",
                 static_cast<int>(target.size()), target.data(), variant);
  }
  const double secs = phases_.set_setup_goal(runner_.snapshot().q_measured, q, true);
  session_.reset_still();
  say(out, "ok sim touch %.*s: the tool moves there at setup speed (%.1f s%s); record when still", static_cast<int>(all.size()),
      all.data(), secs, has_k ? ", a pivot pose" : "");
}

bool Controller::setup_goto(const kin::Joints& q, Reply& out) noexcept {
  if (!runner_.machine().is_in(&PM::setup)) {
    say(out, "refused: goto: only in Setup (the procedure is in %s)", runner_.status().path.data());
    return false;
  }
  if (handle_busy("goto", out)) return false;
  const double secs = phases_.set_setup_goal(runner_.snapshot().q_measured, q, true);
  session_.reset_still();
  say(out, "ok goto: moving %.1f s at setup speed", secs);
  return true;
}

// The estimates against the simulated phantom's truth (specs/registration.md §6): what a test or
// the run's report compares; on a real box there is no truth to tell.
void Controller::sim_truth(const hal::World& world, Reply& out) const noexcept {
  hal::PhantomTruth t;
  if (!world.truth(t)) return say(out, "error: sim truth: refused: no simulated phantom on this box");
  const reg::SetupSession& s = session_;
  int w = std::snprintf(out.data(), out.size(), "ok sim truth:");
  auto put = [&](const char* fmt, auto... a) {
    if (w < 0 || static_cast<std::size_t>(w) >= out.size()) return;
    const int k = std::snprintf(out.data() + w, out.size() - static_cast<std::size_t>(w), fmt, a...);
    if (k > 0) w += k;
  };
  const kin::ToolFrame used = chain_.tool_frame();
  const bool two_point = s.axis_calibrated() || file_axis_deg(chain_, design_) > 0;
  const double axis_deg = std::acos(std::clamp(used.axis_in_flange.dot(t.tool.axis_in_flange), -1.0, 1.0)) * 180.0 / M_PI;
  put(" tool_tip_error_mm %.3f tool_axis_error_deg %.3f (%s)", mm((used.tip_in_flange - t.tool.tip_in_flange).norm()), axis_deg,
      !chain_.has_frame ? "design tool" : two_point ? "calibrated tip, two-point axis" : "calibrated tip, design axis");
  if (s.registration_solved()) {
    const reg::RigidTransform& e = s.registration().base_from_image;
    const double rot = Eigen::AngleAxisd(e.rotation.transpose() * t.base_from_image.rotation).angle() * 180.0 / M_PI;
    const kin::Vec3 c = s.registration().geometry.centroid;
    put(" rotation_error_deg %.3f centroid_error_mm %.3f", rot, mm((e(c) - t.base_from_image(c)).norm()));
    for (int k = 0; k < targets_.points.cols(); ++k) {
      const kin::Vec3 x = targets_.points.col(k);
      const std::string_view n = targets_.names[static_cast<std::size_t>(k)];
      put(" target_error_mm[%.*s] %.3f", static_cast<int>(n.size()), n.data(), mm((e(x) - t.base_from_image(x)).norm()));
    }
  }
  // The true tip now: the real tool at the measured joints, against the true targets.
  kin::ChainState fk;
  runner_.chain().forward(runner_.snapshot().q_measured, 0.0, fk);
  const kin::Vec3 tip = fk.flange_rotation * t.tool.tip_in_flange + fk.flange_position;
  put(" true_tip_mm (%.2f, %.2f, %.2f)", mm(tip.x()), mm(tip.y()), mm(tip.z()));
  for (int k = 0; k < targets_.points.cols(); ++k) {
    const std::string_view n = targets_.names[static_cast<std::size_t>(k)];
    put(" true_tip_to_mm[%.*s] %.3f", static_cast<int>(n.size()), n.data(),
        mm((tip - t.base_from_image(kin::Vec3(targets_.points.col(k)))).norm()));
  }
}

// ---------------------------------------------------------------------------- what the console shows

// The axis of the tool in use: solved here (two-point, with σ), from a file (`calibrate use`:
// the file's axis is installed in the chain; one off the design axis is the file's two-point
// axis, and its angle to the design is the file's axis_vs_design_deg), or the design one.
std::size_t Controller::axis_text(char* out, std::size_t size) const noexcept {
  const reg::SetupSession& s = session_;
  const double file_deg = file_axis_deg(chain_, design_);
  int w = 0;
  if (s.axis_calibrated())
    w = std::snprintf(out, size, "two-point axis %.3f° from the design, σ %.3f°", s.axis().angle_to_design * 180.0 / M_PI,
                      s.axis().sigma * 180.0 / M_PI);
  else if (file_deg > 0) w = std::snprintf(out, size, "two-point axis %.3f° from the design (calibration file)", file_deg);
  else w = std::snprintf(out, size, "design axis");
  return w < 0 ? 0 : std::min(size - 1, static_cast<std::size_t>(w));
}

std::size_t Controller::setup_text(char* out, std::size_t size) const noexcept {
  const reg::SetupSession& s = session_;
  const reg::PivotResult& p = s.calibration();
  const reg::PairedPointResult& r = s.registration();
  int w = 0;
  if (s.calibrated())
    w = std::snprintf(out, size, "calibration %d poses, %.3f mm RMS (max %.3f), tip σ %.3f mm", p.poses, mm(p.residual_rms),
                      mm(p.residual_max), mm(p.tip_sigma[0]));
  else w = std::snprintf(out, size, "calibration: %d poses held, not solved", s.pose_count());
  auto put = [&](const char* fmt, auto... a) {
    if (w < 0 || static_cast<std::size_t>(w) >= size) return;
    const int k = std::snprintf(out + w, size - static_cast<std::size_t>(w), fmt, a...);
    if (k > 0) w += k;
  };
  if (s.axis_collecting())
    put("; axis: %d poses held with the needle slid %.2f mm, not solved", s.axis_pose_count(), mm(s.axis_advance()));
  else if (s.calibrated()) {
    char a[160];
    axis_text(a, sizeof a);
    put("; %s", a);
  }
  int fits = 0;
  for (int k = 0; k < s.fiducial_count(); ++k) fits += s.fiducial(k).role == reg::FiducialRole::fit;
  if (s.registration_solved())
    put("; registration %d/%d fit, FRE %.3f mm RMS (max %.3f), predicted TRE %.2f mm at the target", s.fit_touched(), fits,
        mm(r.fre_rms), mm(r.fre_max), mm(r.target_tre_max));
  else put("; registration %d/%d fit touched, not solved", s.fit_touched(), fits);
  if (s.verified()) put("; verified: check %.3f mm (expected %.3f)", mm(s.check().error), mm(s.check().expected));
  const reg::StillVerdict still = s.still();
  put("; %s", still.still ? "still: may record" : still.why.data());
  return w < 0 ? 0 : std::min(size - 1, static_cast<std::size_t>(w));
}

std::size_t Controller::setup_json(char* out, std::size_t size) const noexcept {
  const reg::SetupSession& s = session_;
  const reg::PivotResult& p = s.calibration();
  const reg::PairedPointResult& r = s.registration();
  JsonWriter w{out, size};
  if (size > 0) out[0] = '\0';
  w.put("{\"poses\":%d,\"calibrated\":%s,\"residual_rms_mm\":%.4f,\"residual_max_mm\":%.4f,\"tip_in_flange_mm\":[%.4f,%.4f,%.4f],",
        s.pose_count(), s.calibrated() ? "true" : "false", mm(p.residual_rms), mm(p.residual_max), mm(s.tool().tip_in_flange.x()),
        mm(s.tool().tip_in_flange.y()), mm(s.tool().tip_in_flange.z()));
  w.put("\"fit_touched\":%d,\"solved\":%s,\"fre_rms_mm\":%.4f,\"fre_max_mm\":%.4f,\"predicted_tre_mm\":%.4f,", s.fit_touched(),
        s.registration_solved() ? "true" : "false", mm(r.fre_rms), mm(r.fre_max), mm(r.target_tre_max));
  w.put("\"verified\":%s,\"check_error_mm\":%.4f,\"still\":%s,\"handle_driving\":%s,\"pivot_mode\":%s,",
        s.verified() ? "true" : "false", mm(s.check().error), setup_still() ? "true" : "false",
        phases_.setup_teleop_engaged() ? "true" : "false", phases_.pivot_mode() ? "true" : "false");
  // The predicted TRE along the selected path (null until evaluated, off the tick).
  const reg::PathTre& tre = runner_.machine().path_tre();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  w.put("\"path_tre_max_mm\":");
  w.num(tre.evaluated ? tre.max * 1e3 : nan, "%.4f");
  w.put(",\"path_tre_at_mm\":");
  w.num(tre.evaluated ? tre.at_s * 1e3 : nan, "%.1f");
  w.put(",\"guard\":");
  w.str(runner_.status().why_not.data());  // escaped: a guard text may quote a name
  w.put("}");
  return w.len;
}

}  // namespace pcnl::fsm
