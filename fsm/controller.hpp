// The controller of the box: the procedure runner with the phase controllers plugged in, the
// telemetry record of every tick, the console's commands and status, and the recording of
// demonstrations. One object, driven from the loop thread:
//
//   tick(now)     one control tick (the runner's: devices, interlocks, machine, outputs), then
//                 one TickRecord into the telemetry sink, a flush request on every phase change
//                 and every new fault, and a demonstration sample while recording. Never blocks,
//                 allocates or throws; measures its own duration on the injected tick clock
//                 for the overrun interlock (the box picks the clock: hal/box.hpp).
//   cue()         what the console shows the surgeon now (task and tip), for the world.
//   command(c)    a console command between ticks: the reply text into a fixed buffer
//                 ("ok …", "refused: …", "error: …"; status is "ok {json}").
//   events        each tick's changes go to the sink as events (fsm/controller_events.cpp):
//                 every new trip with its TripInfo, devices up/down with the reason, the latch
//                 cleared, state changes, the entry into Fault; log_command() adds a command
//                 with who sent it and the reply. Fixed-size records, no allocation.
// The daemon queues socket commands into its loop; tests call both directly on virtual time.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string_view>

#include "fsm/phase_controllers.hpp"
#include "fsm/procedure_runner.hpp"
#include "hal/clock.hpp"
#include "hal/spsc_ring.hpp"
#include "hal/world.hpp"
#include "src/control/command.hpp"
#include "src/reg/setup_session.hpp"
#include "src/telemetry/event.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::fsm {

/// Where the tick's records go (hal::TelemetryLog on the box; a vector in tests).
class TelemetrySink {
 public:
  virtual ~TelemetrySink() = default;
  virtual bool record(const telemetry::TickRecord& r) noexcept = 0;
  virtual void request_flush() noexcept = 0;
  /// An event of the tick or of a command (src/telemetry/event.hpp); false when it was dropped.
  virtual bool event(const telemetry::EventRecord&) noexcept { return true; }
};

struct DemoSample {
  std::int64_t t_ns = 0;
  kin::Vec3 tip = kin::Vec3::Zero();
};

/// A console reply: the status with every device's error text and all 16 interlocks latched fits.
using Reply = std::array<char, 8192>;

struct DeviceInfo {
  const char* read = "";  ///< "up" or "down", as the machine saw it
  double age_ms = 0;      ///< of the newest sample, NaN before the first
};

class Controller {
 public:
  Controller(RunnerDevices devices, const kin::ChainParams& chain, const kin::JointLimits& joint_limits, const kin::IkParams& ik,
             const safety::SafetyLimits& limits, const config::TeleopConfig& teleop, const config::PhaseConfig& phases,
             double period, const hal::Clock& tick_clock, TelemetrySink* sink);

  /// Before start(): the route to follow (prepared off the loop; null with a candidate ≥ 0: an
  /// image-frame plan, offered now, its route installed with the registration) and its candidate index, the
  /// guidance field (null: none), the registered entry point.
  void set_route(const plan::AccessRoute* route, int candidate) noexcept;
  void set_field(const field::FieldLookup* field) noexcept { phases_.set_field(field); }
  /// load-plan's switch, between ticks on the loop thread: in Standby the route (prepared off
  /// the loop, outliving its use) and its candidate replace the current ones, the plan is offered
  /// anew (select-path again) and its entry registered; true. Elsewhere nothing changes, false,
  /// and `why` says so ("refused: load-plan: …"). Never allocates.
  bool replace_route(const plan::AccessRoute* route, int candidate, Reply& why) noexcept;
  /// Whether the procedure is in Standby (where a plan may be loaded); if not, `why` says so
  /// ("refused: load-plan: only in Standby, and the procedure is in …").
  bool standby_or_refuse(Reply& why) const noexcept;
  /// After a verification, between ticks in Setup: the route prepared again in the base frame
  /// with the calibrated tool replaces the current one, and its entry is the registered one.
  void install_registered_route(const plan::AccessRoute* route, int candidate) noexcept;
  void start();

  // ---------------------------------------------------------------- Setup (specs/registration.md §5)
  /// Before start(): the acceptance limits, the scenario's fiducials and targets (its frame), the
  /// design chain (what `calibrate invalidate` returns to). Allocates nothing after construction.
  void configure_setup(const reg::CalibrationLimits& cal, const reg::RegistrationLimits& reg, const reg::StillRule& still,
                       const reg::SessionFiducial* fiducials, int n, const reg::TargetSet& targets,
                       const kin::ChainParams& design) noexcept;
  /// Before start(): [setup] of registration.toml (the setup teleop's scale, speeds, pivot
  /// button), and each fiducial's approach (unit, scenario frame, the direction the tip comes
  /// from; in the order of configure_setup's fiducials; null: none, `register goto` then uses the
  /// tool axis of the last touch).
  void configure_setup_motion(const reg::SetupConfig& cfg, const kin::Vec3* approaches, int n) noexcept;
  /// A base-frame scenario on a simulated box (or [setup] allow_base_frame_scenario): its route
  /// is registered as it is, without Setup (specs/registration.md §5.4). Before start().
  void set_base_frame_skip(bool skip) noexcept { base_frame_skip_ = skip; }
  bool base_frame_skip() const { return base_frame_skip_; }
  const reg::SetupSession& session() const { return session_; }
  reg::SetupSession& session() { return session_; }
  const reg::TargetSet& setup_targets() const { return targets_; }
  /// Setup's figures as one JSON object ("points held, residual/FRE, predicted TRE, guard") into
  /// out; returns its length. Also status's "setup" member.
  std::size_t setup_json(char* out, std::size_t size) const noexcept;
  /// In Setup: no setup move under way, the handle not commanding motion and the tool still
  /// long enough to record (§5.3).
  bool setup_still() const noexcept {
    return runner_.machine().is_in(&ProcedureMachine::setup) && !phases_.setup_moving() && !phases_.setup_teleop_engaged() &&
           session_.still().still;
  }
  /// Whether the handle may drive the tool now: Setup's Collecting/Touching sub-states (and the
  /// two-point axis's second pose set, collected in ToolCalibration/Solved).
  bool setup_teleop_allowed() const noexcept;
  /// The status line's setup text: "calibration 8 poses, 0.21 mm RMS; registration 6/6 fit, FRE …".
  std::size_t setup_text(char* out, std::size_t size) const noexcept;
  /// Between ticks: the tool frame in use from the next tick on (the runner's FK, the
  /// controllers' IK); `calibrated` false: the design frame again.
  void install_tool(const kin::ToolFrame& tool, bool calibrated) noexcept;
  const kin::ChainParams& chain_params() const { return chain_; }
  /// `sim touch NAME [K]` between ticks: the world's oracle joints for the divot's pose K or the
  /// fiducial NAME, and a setup move there; the reply says how long it takes. Setup only.
  void sim_touch(hal::World& world, const char* args, Reply& out) noexcept;
  /// In Setup, between ticks: move to joints `q` at setup speed (what `sim touch` and a test's
  /// aim do); false with the reply when refused.
  bool setup_goto(const kin::Joints& q, Reply& out) noexcept;
  /// `sim truth`: the calibration and registration against the simulated phantom's truth (tool
  /// tip and axis error, rotation, error at the centroid and at each target, the true tip to each
  /// target now), "key value" pairs in mm and deg.
  void sim_truth(const hal::World& world, Reply& out) const noexcept;
  /// A setup event (src/telemetry/event.hpp) with the reply text; between ticks or from the
  /// loop's install of an off-loop job.
  void setup_event(telemetry::SetupAction a, int index, double value, std::uint64_t hash, const char* text) noexcept;

  /// One control tick at now_ns.
  TickReport tick(std::int64_t now_ns) noexcept;
  /// A console command between ticks; the reply goes into `out`.
  void command(const control::Command& c, Reply& out) noexcept;
  /// Between ticks, on the loop thread: the event of a console command (`who`: "uid 1000 pid
  /// 4242", "script") with its reply.
  void log_command(const char* who, const control::Command& c, const char* reply) noexcept;
  /// The status line's JSON (the reply to `status` without "ok "): besides the latched names,
  /// latched_detail gives each latched interlock's value_si, limit_si, index and text (what it
  /// measured when it tripped, in the units people read), last, entry by entry while they fit in
  /// `size` (latched_detail_omitted counts the rest), so the text stays valid JSON however many
  /// are latched (a Reply holds all of them).
  void status_json(char* out, std::size_t size) const noexcept;

  const ProcedureRunner& runner() const { return runner_; }
  ProcedureRunner& runner() { return runner_; }
  const PhaseLive& live() const { return phases_.live(); }
  /// What the console shows a surgeon now: the task the motion mode asks of the hand (centre
  /// the handle while aligning; follow the insertion route in a guided puncture; navigate to
  /// the stone) and the measured tip. Idle without a route.
  hal::OperatorCue cue() const noexcept;
  std::uint8_t phase() const noexcept;
  bool recording() const { return recording_; }
  double last_tick_seconds() const { return last_duration_; }
  double max_tick_seconds() const { return max_duration_; }
  std::uint64_t ticks() const { return ticks_; }
  std::uint64_t overruns() const { return overruns_; }
  const telemetry::TickRecord& last_record() const { return rec_; }
  std::uint64_t records_dropped() const { return dropped_; }
  std::uint64_t events_dropped() const { return events_dropped_; }

  /// Demonstration samples recorded since `record start`; drained by the daemon's service
  /// thread into the CSV file (an SPSC ring: the tick pushes, one consumer pops).
  hal::SpscRing<DemoSample, 16384>& demo_ring() { return *demo_; }
  /// Incremented on every `record start` and `record stop` (the consumer opens/closes files).
  std::uint32_t recording_epoch() const { return epoch_.load(std::memory_order_acquire); }

 private:
  void fill_record(const TickReport& r, std::int64_t now_ns) noexcept;
  DeviceInfo device_info(int d) const noexcept;
  void emit(telemetry::EventRecord& e) noexcept;
  void emit_events(safety::InterlockMask latched) noexcept;
  void emit_trips(safety::InterlockMask fresh) noexcept;
  void emit_devices() noexcept;
  void setup_command(const control::Command& c, Reply& out) noexcept;
  void calibrate_command(const control::Command& c, Reply& out) noexcept;
  void calibrate_axis_command(const control::Command& c, Reply& out) noexcept;
  void register_command(const control::Command& c, Reply& out) noexcept;
  void jog_command(const control::Command& c, Reply& out) noexcept;
  void register_goto(int k, std::string_view name, Reply& out) noexcept;
  /// The tick's Setup part (fsm/controller_setup.cpp), before and after the runner's tick: whether
  /// the handle may drive; the still detector fed (reset while the handle commands motion); a
  /// pivot-mode toggle logged. No heap.
  void setup_before_tick() noexcept;
  void setup_after_tick(std::int64_t now_ns) noexcept;
  /// A console move refused while the handle commands motion (the two never fight): true and
  /// the reply when refused.
  bool handle_busy(const char* what, Reply& out) const noexcept;
  /// The tool in use's axis text: "two-point axis 0.164° from the design (…)" or "design axis".
  std::size_t axis_text(char* out, std::size_t size) const noexcept;
  /// FK of joints q with the tool in use: the tip and the flange pose.
  void forward(const kin::Joints& q, kin::ChainState& out) const noexcept;

  RunnerDevices devices_;
  PhaseControllers phases_;
  ProcedureRunner runner_;
  const safety::SafetyLimits& limits_;
  const hal::Clock& tick_clock_;
  TelemetrySink* sink_;
  double period_;
  const plan::AccessRoute* route_ = nullptr;
  int candidate_ = -1;
  telemetry::TickRecord rec_{};
  std::uint64_t ticks_ = 0, overruns_ = 0, dropped_ = 0, events_dropped_ = 0;
  double last_duration_ = 0, max_duration_ = 0;
  std::uint32_t last_state_ = 0;
  safety::InterlockMask last_latched_ = 0;
  std::array<bool, hal::kDeviceCount> last_up_{};
  bool last_fault_ = false;
  bool recording_ = false;
  std::atomic<std::uint32_t> epoch_{0};
  std::unique_ptr<hal::SpscRing<DemoSample, 16384>> demo_;
  std::int64_t now_ns_ = 0, start_ns_ = 0;
  reg::SetupSession session_;
  reg::TargetSet targets_;
  kin::ChainParams design_, chain_;
  bool was_suspect_ = false;
  bool base_frame_skip_ = true;
  std::array<kin::Vec3, reg::kMaxSessionFiducials> approach_{};  ///< unit, scenario frame
  int approaches_ = 0;
  std::uint32_t pivot_toggles_seen_ = 0;
};

}  // namespace pcnl::fsm
