// The composition root: the whole box made from its config, in one place, for the daemon, the
// controller tests and the benchmarks alike. From a config::BoxConfig and a few options it
// loads and checks the robot, its joint-limit set, the safety limits (with the box's
// allowances: src/safety/box_rules.hpp), the bending model and tool, the scenario and the
// planned path; prepares the access route (timed here); loads the guidance field and refuses one that does
// not cover the navigation route or whose forces along it are beyond the clamp (field.toml [load]
// beside the box config); builds the
// devices, the world and the box's time through the HAL factory (hal/box.hpp); opens the
// telemetry log; makes the controller; and offers the bring-up with a per-device report, the
// loop's iteration and the shutdown sequence, so that no caller writes them again. It neither
// knows nor asks whether the box is simulated: the HAL's clock, pacer and world answer for it.
// Report lines go to the options' callback (the tool prints them); errors throw
// config::ConfigError or std::runtime_error naming the file, key and value.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fsm/controller.hpp"
#include "fsm/setup_job.hpp"
#include "hal/box.hpp"
#include "hal/telemetry/log_writer.hpp"
#include "src/bend/bend_config.hpp"
#include "src/config/box_config.hpp"
#include "src/config/robot_config.hpp"
#include "src/field/field_config.hpp"
#include "src/field/field_lookup.hpp"
#include "src/plan/access.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/safety/safety_config.hpp"
#include "src/telemetry/event.hpp"

namespace pcnl::fsm {

struct SystemOptions {
  /// The telemetry log, exactly this file; "" → a new run log in [log] dir, named by the run's
  /// UTC start, with the `latest` link and retention by [log] keep_mb (hal/telemetry/log_files.hpp).
  std::string log_file;
  PunctureMode puncture = PunctureMode::autonomous;
  /// A path planned in-process (tests), used instead of box.path. Not re-checked (load_path_file
  /// re-checks a file): a test can hand in a path that the load check would refuse.
  const plan::PlannedPath* planned = nullptr;
  /// One line per step of loading, building and bring-up ("path #7 …", "arm up (0.52 s)").
  std::function<void(const std::string&)> report;
  /// Every event of the log as it is written, on the log's writer thread (pcnld's journal).
  hal::TelemetryLog::Listener journal;
};

/// A planned path made ready to follow: its path file re-checked against box.scenario, the
/// access route prepared along it, the guidance field checked along its navigation route.
struct LoadedPlan {
  std::string file;  ///< the path file ("" for a path planned in-process)
  int candidate = -1;
  std::string entry, target;
  std::uint64_t hash = 0;  ///< FNV-1a 64 of the file's bytes (telemetry::file_hash), for the log
  std::unique_ptr<plan::AccessRoute> route;
  std::vector<kin::Vec3> tips;     ///< the route's planned tips [m]
  hal::RouteReference reference;   ///< tips and the navigation route, for the simulated operator
  std::vector<std::string> lines;  ///< what preparing it found ("path #7 …: route of …")
  plan::PlannedPath path;          ///< the checked path, in the scenario's frame (re-prepared after registration)
  /// The registration it was prepared after (its file hash; 0: the scenario's own frame, unregistered).
  std::uint64_t registration_hash = 0;
};

/// The log's event for a plan that load-plan installed (its file and hash).
telemetry::EventRecord plan_loaded_event(const LoadedPlan& p);

class System {
 public:
  /// Loads, checks and builds everything; the devices are not up yet.
  System(config::BoxConfig cfg, SystemOptions options);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  /// Probes (configures) the arm, the haptic device and the safety node, one report line each
  /// ("arm found (0.01 s)", "haptic did not come up: …"), every one of them whatever the others
  /// answered; then, only when all three answered, activates them (homing), again one line
  /// each; then starts the controller. False when any device failed, after reporting each and
  /// releasing those that came up (deactivated, cleaned up), with one line naming the failed.
  bool bring_up();
  /// Installs the fatal path (fsm/fatal_path.hpp) on this box's devices, log and controller:
  /// an assertion or a fatal signal from then on ends with the devices in their safe state.
  void install_fatal_path();
  /// Prepares the calling thread for the loop (real-time scheduling where the box's time has
  /// deadlines; `requested` false declines it); returns the lines to show.
  std::vector<std::string> prepare_loop_thread(bool requested);
  /// Just before the first iteration: anchors the pacer and the run's start time.
  void begin_loop() noexcept;
  /// The world's half of an iteration: waits for the pacer, steps the world with the
  /// controller's cue; returns the tick's time [ns]. Never blocks beyond the pacer.
  std::int64_t advance() noexcept;
  /// The controller's half: one tick at now_ns.
  void tick(std::int64_t now_ns) noexcept { ctrl_->tick(now_ns); }
  /// advance() then tick(); returns the tick's time.
  std::int64_t iterate() noexcept;
  /// After a bring_up(): holds the procedure if the arm moves or the haptic device renders
  /// force (a still box keeps its state), runs 20 ticks (the arm stops, the haptic device renders
  /// nothing), deactivates the devices; always: closes the log. Once; idempotent.
  void shutdown();

  /// `load-plan FILE`, first half, on any thread but the loop's (the console's service thread,
  /// a script's worker): the path file re-checked against box.scenario (load_path_file), its
  /// access route prepared, the field checked along it. Reads only what the constructor loaded;
  /// throws config::ConfigError or std::runtime_error naming the file, key and value.
  std::unique_ptr<LoadedPlan> prepare_plan(const std::string& file) const;
  /// Second half, on the loop thread between ticks: in Standby the plan replaces the current
  /// one (the controller's route and candidate, the anatomy guard's mode, the simulated
  /// operator's reference), `out` says "ok load-plan: …", and `plan` then holds the plan it
  /// replaced, to be destroyed off the loop. Elsewhere `out` says why not and nothing changes.
  /// Never allocates, blocks or throws.
  void install_plan(std::unique_ptr<LoadedPlan>& plan, Reply& out) noexcept;
  /// The plan being followed (null: none loaded).
  const LoadedPlan* plan() const { return plan_.get(); }

  // ---------------------------------------------------------------- Setup's off-loop commands
  /// Loop thread, between ticks: whether `c` may run now, and its snapshot into `job`; false
  /// with the reply in `out` when refused. Never allocates.
  bool begin_setup_job(const control::Command& c, SetupJob& job, Reply& out) noexcept;
  /// Any other thread: the solve, the files, the geometry; the reply into job.reply.
  void run_setup_job(SetupJob& job) const;
  /// Loop thread, between ticks: the results installed (or why not) into `out`. Never allocates.
  void finish_setup_job(SetupJob& job, Reply& out) noexcept;
  /// The scenario as loaded (its frame, fiducials), null without one.
  const plan::Scenario* scenario() const { return scenario_.get(); }
  /// The calibration and registration in force (null: none).
  const reg::CalibrationRecord* calibration_record() const { return cal_rec_.get(); }
  const reg::RegistrationRecord* registration_record() const { return reg_rec_.get(); }

  /// An event from a thread other than the tick's (src/telemetry/event.hpp), stamped now.
  void post_event(telemetry::EventRecord e);
  /// Closes the telemetry log now (a test reads it back mid-run); idempotent.
  void close_log() { log_.close(); }
  /// Whether the log is a run log in [log] dir (no --log file): the one a clean close marks.
  bool run_log() const { return run_log_; }
  /// "loop at 1000 Hz on real time; log out/pcnld-20261218T070512Z.log"
  std::string loop_line() const;
  /// "stopped in Standby after 1200 ticks (1.2 s); tick max …; log … (1200 records, 0 dropped)"
  std::string summary() const;

  Controller& controller() { return *ctrl_; }
  const Controller& controller() const { return *ctrl_; }
  hal::World& world() { return *box_.world; }
  const hal::Box& box() const { return box_; }
  const config::BoxConfig& config() const { return cfg_; }
  const config::RobotConfig& robot() const { return robot_; }
  const safety::SafetyLimits& safety() const { return safety_; }
  const plan::AccessRoute* route() const { return plan_ ? plan_->route.get() : nullptr; }
  const std::string& log_file() const { return log_file_; }
  const hal::TelemetryLog& log() const { return log_; }

 private:
  class Sink;
  void note(const std::string& line) const;
  void load_limits();
  void prepare_route(const plan::PlannedPath* planned);
  std::unique_ptr<LoadedPlan> make_plan(const plan::PlannedPath& path, const std::string& file) const;
  void check_field_along(const LoadedPlan& p, std::vector<std::string>& lines) const;
  void load_field();
  void open_log(const std::string& file);
  void log_loaded_files();
  void configure_setup();
  void configure_setup_motion();  ///< [setup] of registration.toml (fsm/system.cpp)
  std::unique_ptr<LoadedPlan> make_plan(const plan::PlannedPath& path, const std::string& file, const plan::Scenario& scenario,
                                        const kin::ChainParams& chain) const;
  void run_calibration_solve(SetupJob& job) const;
  void run_axis_solve(SetupJob& job) const;
  void install_calibrated_tool(SetupJob& job, int arg) noexcept;
  std::unique_ptr<reg::CalibrationRecord> calibration_record(const SetupJob& job, const reg::PivotResult& tip, const char* axis_method,
                                                             double axis_vs_design) const;
  void run_calibration_use(SetupJob& job) const;
  void run_registration_verify(SetupJob& job) const;
  void run_registration_use(SetupJob& job) const;
  void run_save(SetupJob& job) const;
  /// The geometry after a registration: the plan (if one is loaded) and the anatomy in the base
  /// frame, with the tool `tool`; into job (throws ConfigError naming what does not fit).
  void prepare_registered_geometry(SetupJob& job, const reg::Rigid& base_from_image, const kin::ToolFrame& tool,
                                   std::uint64_t registration_hash) const;
  std::string default_file(const char* stem) const;
  /// Between ticks: eq. 46 along the loaded plan's path (entry → stone, base frame) under the
  /// registration in force, into the runner for Standby's step guard (fsm/system_setup.cpp).
  void update_path_tre() noexcept;
  /// `path` (scenario frame) taken into the base frame by `t` and prepared with `tool`.
  /// An image-frame plan before registration: the checked path, no route yet.
  std::unique_ptr<LoadedPlan> unprepared_plan(const plan::PlannedPath& path, const std::string& file) const;
  std::unique_ptr<LoadedPlan> make_registered_plan(const plan::PlannedPath& path, const std::string& file, const reg::Rigid& t,
                                                   const kin::ToolFrame& tool, bool calibrated) const;

  config::BoxConfig cfg_;
  SystemOptions opt_;
  config::RobotConfig robot_;
  const kin::JointLimits* limits_ = nullptr;
  safety::SafetyLimits safety_;
  bend::BendConfig bend_;
  const bend::ToolParams* tool_ = nullptr;
  std::unique_ptr<LoadedPlan> plan_;
  std::unique_ptr<safety::Anatomy> anatomy_;  ///< the scenario's structures, guarded in the tick
  std::unique_ptr<plan::Scenario> scenario_;  ///< box.scenario, that plans are checked against
  field::FieldGrid grid_;
  field::FieldConfig field_cfg_;  ///< [load] of field.toml beside the box config
  std::string field_cfg_file_;
  std::unique_ptr<field::FieldLookup> lookup_;
  hal::Box box_;
  std::string log_file_;
  hal::TelemetryLog log_;
  std::unique_ptr<Sink> sink_;
  std::unique_ptr<Controller> ctrl_;
  std::int64_t t_start_ = 0;
  bool started_ = false, shut_ = false, run_log_ = false;

  // Setup (specs/registration.md): the acceptance, the records in force and the geometry the
  // next prepared plan uses (read by prepare_plan off the loop: under geometry_mutex_).
  reg::CalibrationLimits cal_limits_;
  reg::RegistrationLimits reg_limits_;
  std::vector<reg::SessionFiducial> fiducials_;
  reg::TargetSet targets_;
  std::vector<std::string> target_names_;
  std::unique_ptr<reg::CalibrationRecord> cal_rec_;
  std::unique_ptr<reg::RegistrationRecord> reg_rec_;
  mutable std::mutex geometry_mutex_;
  bool geometry_registered_ = false;
  reg::Rigid geometry_from_scenario_;  ///< applied to a plan prepared now (identity until registered)
  kin::ToolFrame tool_in_use_{};
  bool tool_calibrated_ = false;
  std::uint64_t registration_hash_ = 0;
};

}  // namespace pcnl::fsm
