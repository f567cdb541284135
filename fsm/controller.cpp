#include "fsm/controller.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <limits>

#include "fsm/json_writer.hpp"
#include "fsm/states.hpp"

namespace pcnl::fsm {

namespace {

using PM = ProcedureMachine;

void copy3(std::array<double, 3>& out, const kin::Vec3& v) {
  for (int i = 0; i < 3; ++i) out[static_cast<std::size_t>(i)] = v[i];
}

// Each latched interlock with what it measured when it tripped: SI figures for programs, the
// text in the units people read (safety::describe). Last in the object and entry by entry: an
// entry that would not fit with the closing brackets is left out and counted
// ("latched_detail_omitted"), so the reply stays valid JSON however much is latched.
void latched_detail(JsonWriter& w, const safety::InterlockLatch& latch) {
  w.put(",\"latched_detail\":[");
  bool first = true;
  int omitted = 0;
  for (int i = 0; i < safety::kInterlockCount; ++i) {
    if (!(latch.latched() & (safety::InterlockMask{1} << i))) continue;
    const auto k = static_cast<safety::Interlock>(i);
    const safety::TripInfo& t = latch.info(k);
    const std::string_view n = safety::name(k);
    char b[48], text[160], entry[512];
    std::snprintf(b, sizeof b, "%.*s", static_cast<int>(n.size()), n.data());
    safety::describe(k, t, text, sizeof text);
    JsonWriter e{entry, sizeof entry};
    e.put("%s{\"interlock\":", first ? "" : ",");
    e.str(b);
    e.put(",\"value_si\":");
    e.num(t.value, "%.6g");
    e.put(",\"limit_si\":");
    e.num(t.limit, "%.6g");
    e.put(",\"index\":%d,\"text\":", t.index);
    e.str(text);
    e.put("}");
    constexpr std::size_t kClosing = 48;  // "],"latched_detail_omitted":16}" and the NUL
    if (w.len + e.len + kClosing >= w.size) {
      ++omitted;
      continue;
    }
    w.put("%s", entry);
    first = false;
  }
  w.put("],\"latched_detail_omitted\":%d", omitted);
}

}  // namespace

Controller::Controller(RunnerDevices devices, const kin::ChainParams& chain, const kin::JointLimits& joint_limits,
                       const kin::IkParams& ik, const safety::SafetyLimits& limits, const config::TeleopConfig& teleop,
                       const config::PhaseConfig& phases, double period, const hal::Clock& tick_clock, TelemetrySink* sink)
    : devices_(devices),
      phases_(chain, joint_limits, ik, teleop, phases, period),
      runner_(devices, chain, joint_limits, limits, phases_),
      limits_(limits),
      tick_clock_(tick_clock),
      sink_(sink),
      period_(period),
      demo_(std::make_unique<hal::SpscRing<DemoSample, 16384>>()),
      design_(chain),
      chain_(chain) {
  phases_.set_force_limit(0.9 * limits.guidance_force_max);
}

void Controller::set_route(const plan::AccessRoute* route, int candidate) noexcept {
  route_ = route;
  candidate_ = candidate;
  phases_.set_route(route);
}

bool Controller::standby_or_refuse(Reply& why) const noexcept {
  if (runner_.machine().is_in(&ProcedureMachine::standby)) return true;
  const RunnerStatus st = runner_.status();
  std::snprintf(why.data(), why.size(), "refused: load-plan: only in Standby, and the procedure is in %s%s", st.path.data(),
                runner_.machine().tool_inside() ? " with the tool inside" : "");
  return false;
}

bool Controller::replace_route(const plan::AccessRoute* route, int candidate, Reply& why) noexcept {
  if (!standby_or_refuse(why)) return false;
  if (!route) {
    std::snprintf(why.data(), why.size(), "error: load-plan: no route was prepared");
    return false;
  }
  route_ = route;
  candidate_ = candidate;
  phases_.set_route(route);
  runner_.load_plan(candidate_ + 1, candidate_);
  // A route prepared after a verified registration is in the base frame already: its entry
  // replaces the registered one (System::install_plan checked the hashes); otherwise it is a
  // base-frame scenario's route, used as it is.
  const ProcedureMachine& m = runner_.machine();
  if (m.registered() && !m.registration_skipped()) runner_.set_registration({route_->entry, true});
  else if (base_frame_skip_) runner_.set_registration({route_->entry, false});
  return true;
}

void Controller::install_registered_route(const plan::AccessRoute* route, int candidate) noexcept {
  if (!route) return;
  route_ = route;
  candidate_ = candidate;
  phases_.set_route(route);
  runner_.set_registration({route_->entry, true});
}

void Controller::start() {
  runner_.start();
  if (route_) {
    runner_.load_plan(candidate_ + 1, candidate_);
    if (base_frame_skip_) runner_.set_registration({route_->entry, false});
  } else if (candidate_ >= 0) {
    // An image-frame plan: the path is checked and offered; its route comes with the
    // registration (install_registered_route), which Standby needs before any step.
    runner_.load_plan(candidate_ + 1, candidate_);
  }
}

std::uint8_t Controller::phase() const noexcept {
  const StateInfo* s = state_info(runner_.machine().state());
  return static_cast<std::uint8_t>(s ? s->phase : telemetry::Phase::none);
}

TickReport Controller::tick(std::int64_t now_ns) noexcept {
  const std::int64_t t0 = tick_clock_.now_ns();
  if (ticks_ == 0) start_ns_ = now_ns;
  now_ns_ = now_ns;
  setup_before_tick();
  const TickReport r = runner_.tick(now_ns, last_duration_);
  const ProcedureMachine& m = runner_.machine();
  setup_after_tick(now_ns);
  if (m.suspect() && !was_suspect_) session_.mark_suspect();  // an e-stop or collision: verify again
  was_suspect_ = m.suspect();
  if (!moves(r.mode) && r.mode != MotionMode::align) {
    phases_.observe(runner_.snapshot().tip_measured, route_ ? route_->entry : kin::Vec3::Zero());
  }
  fill_record(r, now_ns);
  const safety::InterlockMask latched = runner_.machine().latch().latched();
  if (sink_) {
    if (!sink_->record(rec_)) ++dropped_;
    emit_events(latched);
    if (rec_.state != last_state_ || (latched & ~last_latched_) != 0) sink_->request_flush();
  }
  last_latched_ = latched;
  last_state_ = rec_.state;
  if (recording_ && !demo_->push(DemoSample{now_ns, live().tip})) ++dropped_;
  ++ticks_;
  const double took = static_cast<double>(tick_clock_.now_ns() - t0) * 1e-9;
  last_duration_ = took;
  if (took > max_duration_) max_duration_ = took;
  if (took > limits_.tick_budget) ++overruns_;
  return r;
}

hal::OperatorCue Controller::cue() const noexcept {
  hal::OperatorCue c;
  const PhaseLive& l = phases_.live();
  c.tip = l.tip;
  const MotionMode mode = runner_.machine().motion_mode();
  if (l.aligning || mode == MotionMode::align) c.task = hal::OperatorCue::Task::centre_handle;
  else if (route_ && mode == MotionMode::insert_teleop) c.task = hal::OperatorCue::Task::insert;
  else if (route_ && mode == MotionMode::teleop) c.task = hal::OperatorCue::Task::navigate;
  return c;
}

void Controller::fill_record(const TickReport& r, std::int64_t now_ns) noexcept {
  const ProcedureMachine& m = runner_.machine();
  const safety::Snapshot& s = runner_.snapshot();
  const PhaseLive& l = phases_.live();
  telemetry::TickRecord& t = rec_;
  t.t_ns = now_ns;
  t.tick = ticks_;
  t.state = state_id(m.state());
  t.interlocks = m.latch().latched();
  t.tick_ns = static_cast<std::uint32_t>(std::min(4.0e9, last_duration_ * 1e9));
  std::uint16_t f = 0;
  if (s.pedal_enable) f |= telemetry::kPedal;
  if (!s.estop_ok) f |= telemetry::kEstop;
  if (l.clutch) f |= telemetry::kClutch;
  if (recording_) f |= telemetry::kRecording;
  if (m.is_in(&PM::fault)) f |= telemetry::kFault;
  if (m.tool_inside()) f |= telemetry::kInside;
  if (l.autonomous && moves(r.mode)) f |= telemetry::kAutonomous;
  if (l.guidance && fsm::renders_force(r.mode)) f |= telemetry::kGuidance;
  t.flags = f;
  t.phase = phase();
  t.ik_status = l.solved ? static_cast<std::uint8_t>(l.ik) : std::uint8_t{0};
  for (int i = 0; i < 6; ++i) {
    t.q_measured[static_cast<std::size_t>(i)] = s.q_measured[i];
    t.q_command[static_cast<std::size_t>(i)] = s.q_commanded[i];
  }
  copy3(t.tip, l.tip);
  const bool tracking = moves(r.mode) && s.has_target;
  copy3(t.tip_target, tracking ? l.planned : l.tip);
  copy3(t.device, s.device_position);
  copy3(t.force, r.force_sent ? l.force : kin::Vec3::Zero());
  t.rcm_deviation = s.rcm_deviation;
  t.tip_error = tracking ? (l.tip - l.planned).norm() : 0.0;
  t.path_deviation = l.path_deviation;
  t.depth = l.depth;
}

DeviceInfo Controller::device_info(int d) const noexcept {
  const safety::Snapshot& s = runner_.snapshot();
  const auto id = static_cast<hal::DeviceId>(d);
  DeviceInfo i;
  std::int64_t stamp = d == 0 ? s.haptic_stamp_ns : d == 1 ? s.arm_stamp_ns : s.node_stamp_ns;
  // A sample stamped after the tick read its clock (the device thread ran between) is fresh: 0.
  i.age_ms = stamp > 0 ? std::max(0.0, static_cast<double>(now_ns_ - stamp) * 1e-6) : std::nan("");
  i.read = runner_.machine().device_up(id) ? "up" : "down";
  return i;
}

void Controller::status_json(char* out, std::size_t size) const noexcept {
  JsonWriter w{out, size};
  const RunnerStatus st = runner_.status();
  const ProcedureMachine& m = runner_.machine();
  const safety::Snapshot& s = runner_.snapshot();
  const PhaseLive& l = phases_.live();
  w.put("{\"state\":");
  w.str(st.path.data());
  w.put(",\"mode\":");
  w.str(to_string(st.mode));
  w.put(",\"phase\":");
  w.str(telemetry::phase_name(phase()));
  w.put(",\"why_not\":");
  w.str(st.why_not.data());
  w.put(",\"next_step\":");
  w.str(m.next_step_text());
  w.put(",\"latched\":[");
  bool first = true;
  for (int i = 0; i < safety::kInterlockCount; ++i) {
    if (!(st.latched & (safety::InterlockMask{1} << i))) continue;
    const std::string_view n = safety::name(static_cast<safety::Interlock>(i));
    char b[48];
    std::snprintf(b, sizeof b, "%.*s", static_cast<int>(n.size()), n.data());
    if (!first) w.put(",");
    w.str(b);
    first = false;
  }
  w.put("]");
  w.put(",\"trips\":%u,\"t_s\":", st.trips);
  w.num(static_cast<double>(now_ns_ - start_ns_) * 1e-9);
  w.put(",\"ticks\":%llu,\"puncture_mode\":", static_cast<unsigned long long>(ticks_));
  w.str(m.puncture_mode() == PunctureMode::autonomous ? "autonomous" : "teleop");
  w.put(",\"selected_path\":%d,\"recording\":%s,\"completed\":%u,\"devices\":{", m.selected_plan(), recording_ ? "true" : "false",
        m.completed_procedures());
  const char* names[] = {"haptic", "arm", "safety_node"};
  const hal::Device* devs[] = {&devices_.haptic, &devices_.arm, &devices_.node};
  for (int d = 0; d < 3; ++d) {
    const DeviceInfo i = device_info(d);
    w.put("%s\"%s\":{\"lifecycle\":", d ? "," : "", names[d]);
    w.str(hal::to_string(devs[d]->lifecycle()));
    w.put(",\"read\":");
    w.str(i.read);
    w.put(",\"age_ms\":");
    w.num(i.age_ms, "%.1f");
    w.put(",\"error\":");  // the last failure's reason, while it matters: not once the device is up again
    w.str(runner_.machine().device_up(static_cast<hal::DeviceId>(d)) ? "" : devs[d]->last_error());
    w.put(",\"recovery\":");
    w.str(devs[d]->recovery_text());
    if (d == 0) w.put(",\"clutch\":%s", l.clutch ? "true" : "false");
    if (d == 2) w.put(",\"estop_ok\":%s,\"pedal\":%s", s.estop_ok ? "true" : "false", s.pedal_enable ? "true" : "false");
    w.put("}");
  }
  w.put("},\"live\":{\"tip_error_mm\":");
  w.num(rec_.tip_error * 1e3);
  w.put(",\"rcm_deviation_mm\":");
  w.num(s.rcm_deviation * 1e3);
  w.put(",\"guidance_force_n\":");
  w.num(kin::Vec3(rec_.force[0], rec_.force[1], rec_.force[2]).norm());
  // Depth along the entry axis and deviation from the route only on the route (null elsewhere:
  // in Standby they measure the arm's home pose against the route, hundreds of mm).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  w.put(",\"depth_mm\":");
  w.num(m.on_route() ? l.depth * 1e3 : nan, "%.2f");
  w.put(",\"path_deviation_mm\":");
  w.num(m.on_route() ? l.path_deviation * 1e3 : nan);
  w.put(",\"at_stone\":%s},\"loop\":{\"overruns\":%llu,\"tick_us_max\":", l.at_stone ? "true" : "false",
        static_cast<unsigned long long>(overruns_));
  w.num(max_duration_ * 1e6, "%.1f");
  w.put(",\"log_dropped\":%llu,\"events_dropped\":%llu}", static_cast<unsigned long long>(dropped_),
        static_cast<unsigned long long>(events_dropped_));
  char setup[1024];
  setup_json(setup, sizeof setup);
  w.put(",\"setup\":%s", setup);
  latched_detail(w, m.latch());
  w.put("}");
}

void Controller::command(const control::Command& c, Reply& out) noexcept {
  CommandResult r;
  const char* what = control::name(c.kind);
  switch (c.kind) {
    case control::CommandKind::status: {
      std::memcpy(out.data(), "ok ", 3);
      status_json(out.data() + 3, out.size() - 3);
      return;
    }
    case control::CommandKind::step: r = runner_.step(); break;
    case control::CommandKind::hold: r = runner_.hold(); break;
    case control::CommandKind::resume: r = runner_.resume(); break;
    case control::CommandKind::abort: r = runner_.abort(); break;
    case control::CommandKind::estop: r = runner_.estop(); break;
    case control::CommandKind::reset: r = runner_.reset(); break;
    case control::CommandKind::activate:
      r = runner_.activate();
      if (r.accepted) {
        std::snprintf(out.data(), out.size(), "ok activate: %s (status shows when it is up)", r.message());
        return;
      }
      break;
    case control::CommandKind::select_path:
      if (!route_) {
        std::snprintf(out.data(), out.size(), "refused: select-path: no path is loaded (load-plan FILE, a pcnl-plan path file)");
        return;
      }
      if (c.arg != candidate_) {
        std::snprintf(out.data(), out.size(),
                      "refused: select-path %d: the loaded path file holds candidate %d only: select-path %d (pcnl-plan "
                      "choose writes another candidate's path file)",
                      c.arg, candidate_, candidate_);
        return;
      }
      r = runner_.select_plan(c.arg);
      break;
    case control::CommandKind::record_start:
      if (recording_) {
        std::snprintf(out.data(), out.size(), "refused: record start: already recording");
        return;
      }
      recording_ = true;
      epoch_.fetch_add(1, std::memory_order_release);
      std::snprintf(out.data(), out.size(), "ok record start: recording the tool tip as a demonstration");
      return;
    case control::CommandKind::record_stop:
      if (!recording_) {
        std::snprintf(out.data(), out.size(), "refused: record stop: not recording");
        return;
      }
      recording_ = false;
      epoch_.fetch_add(1, std::memory_order_release);
      std::snprintf(out.data(), out.size(), "ok record stop");
      return;
    case control::CommandKind::load_plan:  // prepared off the loop, installed by fsm::System::install_plan
      std::snprintf(out.data(), out.size(), "refused: load-plan: plans are loaded by pcnld's console (fsm::System)");
      return;
    case control::CommandKind::setup:
    case control::CommandKind::calibrate:
    case control::CommandKind::reg:
    case control::CommandKind::jog: return setup_command(c, out);
    case control::CommandKind::sim:  // the console acts on the world itself (tools/pcnld/console.cpp)
      std::snprintf(out.data(), out.size(), "refused: sim: the simulated devices are acted on by pcnld's console");
      return;
  }
  if (r.accepted) {
    const RunnerStatus st = runner_.status();
    std::snprintf(out.data(), out.size(), "ok %s: %s", what, st.path.data());
  } else {
    std::snprintf(out.data(), out.size(), "refused: %s", r.message());
  }
}

}  // namespace pcnl::fsm
