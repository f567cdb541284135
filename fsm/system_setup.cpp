// The composition root's half of Setup (specs/registration.md §5): the acceptance limits and the
// scenario's fiducials given to the controller's session at construction, and the commands that
// run off the loop (fsm/setup_job.hpp): the pivot solve and its calibration file, the
// verification's registration file and geometry — the scenario's route, entry, anatomy and
// targets taken into the base frame once, after verification, and the route prepared again with
// the calibrated tool — and the files' save and use, each `use` checked along the chain
// (reg::check_chain: tool, robot, ages, hashes) before anything changes.
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "fsm/states.hpp"
#include "fsm/system.hpp"
#include "src/config/config_error.hpp"
#include "src/plan/anatomy_regions.hpp"
#include "src/reg/chain.hpp"
#include "src/reg/path_tre.hpp"
#include "src/reg/reg_config.hpp"
#include "src/reg/registration_limits.hpp"
#include "src/reg/utc_time.hpp"

namespace pcnl::fsm {

namespace {

using PM = ProcedureMachine;
using telemetry::SetupAction;

std::int64_t utc_now() { return static_cast<std::int64_t>(std::time(nullptr)); }

kin::Vec3 vec(const std::array<double, 3>& a, double scale = 1.0) { return kin::Vec3(a[0], a[1], a[2]) * scale; }

/// A region moved rigidly by t (every shape's points and axes).
safety::ConvexRegion moved(const safety::ConvexRegion& r, const reg::Rigid& t) {
  safety::ConvexRegion m = r;
  m.center = t(r.center);
  m.rotation = t.rotation * r.rotation;
  m.p0 = t(r.p0);
  m.p1 = t(r.p1);
  for (int k = 0; k < r.hull_count; ++k) {
    const kin::Vec3 p = t(vec(r.hull[static_cast<std::size_t>(k)]));
    m.hull[static_cast<std::size_t>(k)] = {p.x(), p.y(), p.z()};
  }
  return m;
}

}  // namespace

// The scenario's geometry in the base frame: every position by t, every direction by its rotation.
plan::Scenario registered_scenario(const plan::Scenario& s, const reg::Rigid& t) {
  plan::Scenario r = s;
  const kin::Mat3& R = t.rotation;
  r.skin.center = t(s.skin.center);
  r.skin.normal = R * s.skin.normal;
  r.skin.u_axis = R * s.skin.u_axis;
  r.skin.v_axis = R * s.skin.v_axis;
  for (plan::Entry& e : r.entries) e.position = t(e.position);
  for (plan::Target& g : r.targets) {
    g.position = t(g.position);
    g.approach_axis = R * g.approach_axis;
  }
  for (plan::Structure& st : r.structures) st.region = moved(st.region, t);
  for (plan::Fiducial& f : r.fiducials) {
    f.position = t(f.position);
    f.approach = R * f.approach;
  }
  return r;
}

SetupJob::SetupJob() = default;
SetupJob::~SetupJob() = default;

bool is_setup_job(const control::Command& c) noexcept {
  const std::string_view t(c.text.data());
  const auto verb = [&](std::string_view v) { return t == v || t.substr(0, v.size() + 1) == std::string(v) + " "; };
  if (c.kind == control::CommandKind::calibrate) return verb("solve") || verb("save") || verb("use") || verb("axis solve");
  if (c.kind == control::CommandKind::reg) return verb("verify") || verb("save") || verb("use");
  return false;
}

// ---------------------------------------------------------------------------- configuration

void System::configure_setup() {
  const std::string file = (std::filesystem::path(cfg_.file).parent_path() / "registration.toml").string();
  if (std::filesystem::exists(file)) {
    cal_limits_ = reg::load_calibration_limits(file);
    reg_limits_ = reg::load_registration_limits(file);
  }
  const bool image = scenario_ && scenario_->frame == plan::Frame::image;
  // A base-frame scenario is used as it is only on a simulated box (specs/registration.md §5.4):
  // its anatomy already is in the base frame, and nothing calibrates the sim's tool but Setup.
  const bool simulated = box_.world->act("") != hal::WorldStatus::not_supported;
  const bool skip = !image && simulated;
  ctrl_->set_base_frame_skip(skip);
  if (scenario_ && !image)
    note(skip ? "setup: the scenario is in the base frame on a simulated box: the procedure may start without registration"
              : "setup: the scenario is in the base frame on real devices: setup (calibration, registration, verification) first");
  if (image) {
    note("setup: the scenario is in the image frame: the procedure needs setup (tool calibration, registration, verification)");
    // Nothing of it is guarded until it is registered: its anatomy is not in the base frame yet.
    anatomy_.reset();
    ctrl_->runner().set_anatomy(nullptr);
  }
  if (!scenario_) return;
  for (const plan::Fiducial& f : scenario_->fiducials) {
    reg::SessionFiducial s;
    std::snprintf(s.name.data(), s.name.size(), "%s", f.name.c_str());
    s.image = f.position;
    s.role = f.role == plan::Fiducial::Role::fit ? reg::FiducialRole::fit : reg::FiducialRole::check;
    fiducials_.push_back(s);
  }
  const int n = std::min<int>(static_cast<int>(scenario_->targets.size()), reg::kMaxFiducials);
  targets_.points.resize(3, n);
  target_names_.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    targets_.points.col(k) = scenario_->targets[static_cast<std::size_t>(k)].position;
    target_names_.push_back(scenario_->targets[static_cast<std::size_t>(k)].name);
  }
  for (int k = 0; k < n; ++k) targets_.names[static_cast<std::size_t>(k)] = target_names_[static_cast<std::size_t>(k)];
  ctrl_->configure_setup(cal_limits_, reg_limits_, reg::StillRule{}, fiducials_.data(), static_cast<int>(fiducials_.size()), targets_,
                         robot_.chain);
  if (!fiducials_.empty())
    note("setup: " + std::to_string(fiducials_.size()) + " fiducials of " + cfg_.scenario + " (" +
         std::to_string(scenario_->fit_count()) + " fit)");
}

std::string System::default_file(const char* stem) const {
  std::tm tm{};
  const std::time_t now = std::time(nullptr);
  gmtime_r(&now, &tm);
  char b[64];
  std::strftime(b, sizeof b, "%Y%m%dT%H%M%SZ", &tm);
  const std::filesystem::path dir = std::filesystem::path(log_file_).parent_path();
  return (dir / (std::string(stem) + "-" + b + ".toml")).string();
}

std::unique_ptr<LoadedPlan> System::make_registered_plan(const plan::PlannedPath& path, const std::string& file,
                                                         const reg::Rigid& t, const kin::ToolFrame& tool, bool calibrated) const {
  plan::PlannedPath moved_path = path;
  for (kin::Vec3& c : moved_path.control) c = t(c);
  const plan::Scenario scen = registered_scenario(*scenario_, t);
  kin::ChainParams chain = robot_.chain;
  chain.has_frame = calibrated;
  if (calibrated) chain.frame = tool;
  std::unique_ptr<LoadedPlan> p = make_plan(moved_path, file, scen, chain);
  p->path = path;  // the scenario's, as checked
  return p;
}

// ---------------------------------------------------------------------------- begin (loop)

bool System::begin_setup_job(const control::Command& c, SetupJob& job, Reply& out) noexcept {
  const ProcedureMachine& m = ctrl_->runner().machine();
  const reg::SetupSession& s = ctrl_->session();
  const std::string_view text(c.text.data());
  const std::size_t space = text.find(' ');
  const std::string_view verb = text.substr(0, space);
  const std::string_view arg = space == std::string_view::npos ? std::string_view() : text.substr(space + 1);
  job.command = c;
  auto refuse = [&](const char* why) {
    std::snprintf(out.data(), out.size(), "refused: %s %.*s: %s", control::name(c.kind), static_cast<int>(verb.size()), verb.data(),
                  why);
    ctrl_->log_command("console", c, out.data());
    return false;
  };
  if (c.kind == control::CommandKind::calibrate) {
    const bool axis = verb == "axis";  // is_setup_job: "axis solve"
    if (axis || verb == "solve") {
      if (!m.is_in(&PM::tool_calibration)) return refuse("only in Setup/ToolCalibration");
      const reg::SessionReply r = axis ? s.can_solve_axis() : s.can_solve_calibration();
      if (!r.ok) {
        std::snprintf(out.data(), out.size(), "refused: %s", r.text.data());
        return false;
      }
      job.kind = axis ? SetupJob::Kind::cal_axis_solve : SetupJob::Kind::cal_solve;
      job.poses = s.poses();
      for (int k = 0; k < s.pose_count(); ++k) {
        job.pose_q[static_cast<std::size_t>(k)] = s.pose_joints(k);
        job.pose_t[static_cast<std::size_t>(k)] = s.pose_time(k);
      }
      if (!axis) return true;
      job.axis_poses = s.axis_poses();
      job.advance = s.axis_advance();
      for (int k = 0; k < s.axis_pose_count(); ++k) {
        job.axis_q[static_cast<std::size_t>(k)] = s.axis_pose_joints(k);
        job.axis_t[static_cast<std::size_t>(k)] = s.axis_pose_time(k);
      }
      job.tool = s.tool();
      return true;
    }
    if (verb == "use") {
      if (!m.is_in(&PM::setup)) return refuse("only in Setup");
      job.kind = SetupJob::Kind::cal_use;
    } else {
      if (!cal_rec_) return refuse("no calibration to save (calibrate solve first)");
      job.kind = SetupJob::Kind::cal_save;
    }
  } else {
    if (verb == "verify") {
      if (!m.is_in(&PM::verification)) return refuse("only in Setup/Verification (register solve, then step)");
      int k = -1;
      if (!arg.empty()) {
        k = s.find(arg);
        if (k < 0) return refuse("fiducial unknown");
      } else {
        for (int i = 0; i < s.fiducial_count() && k < 0; ++i)
          if (s.fiducial(i).role == reg::FiducialRole::check) k = i;
        if (k < 0) return refuse("the scenario has no check fiducial");
      }
      const reg::StillVerdict still = s.still();
      kin::ChainState fk;
      ctrl_->runner().chain().forward(still.q_mean, 0.0, fk);
      const reg::SessionReply r = ctrl_->session().verify(k, still, fk.tip);
      if (!r.ok) {
        std::snprintf(out.data(), out.size(), "refused: %s", r.text.data());
        ctrl_->setup_event(SetupAction::verify, k, s.check().error, 0, out.data());
        return false;
      }
      job.kind = SetupJob::Kind::reg_verify;
      job.check_index = k;
      job.check = s.check();
    } else if (verb == "use") {
      if (!m.is_in(&PM::setup)) return refuse("only in Setup");
      if (!s.calibrated()) return refuse("no accepted tool calibration (calibrate solve, or calibrate use FILE)");
      job.kind = SetupJob::Kind::reg_use;
    } else {
      if (!reg_rec_) return refuse("no registration to save (register verify first)");
      job.kind = SetupJob::Kind::reg_save;
    }
    job.registration = s.registration();
    for (int k = 0; k < s.fiducial_count(); ++k) job.touches[static_cast<std::size_t>(k)] = s.touch_of(k);
  }
  job.tool = s.tool();
  return true;
}

// ---------------------------------------------------------------------------- run (off the loop)

void System::run_setup_job(SetupJob& job) const {
  const std::string_view text(job.command.text.data());
  const std::size_t space = text.find(' ');
  const bool file_verb = job.kind == SetupJob::Kind::cal_save || job.kind == SetupJob::Kind::cal_use ||
                         job.kind == SetupJob::Kind::reg_save || job.kind == SetupJob::Kind::reg_use;
  if (file_verb && space != std::string_view::npos) job.file = std::string(text.substr(space + 1));
  try {
    switch (job.kind) {
      case SetupJob::Kind::cal_solve: run_calibration_solve(job); break;
      case SetupJob::Kind::cal_axis_solve: run_axis_solve(job); break;
      case SetupJob::Kind::cal_use: run_calibration_use(job); break;
      case SetupJob::Kind::reg_verify: run_registration_verify(job); break;
      case SetupJob::Kind::reg_use: run_registration_use(job); break;
      case SetupJob::Kind::cal_save:
      case SetupJob::Kind::reg_save: run_save(job); break;
      case SetupJob::Kind::none: job.reply = "error: no setup command"; break;
    }
  } catch (const std::exception& e) {
    job.ok = false;
    job.reply = std::string("error: ") + control::name(job.command.kind) + " " + job.command.text.data() + ": " + e.what() +
                " (nothing changed)";
  }
}

void System::run_calibration_solve(SetupJob& job) const {
  const reg::DesignTool design = reg::design_tool(robot_.chain.tool);
  // The tip's acceptance only (§2.3): the design-line check of axis_method "design" (§2.2 A) would
  // refuse a tool whose tip is off the mount's line, so the axis stays the design one until the
  // two-point axis calibration (§2.2 B, `calibrate axis …`, run_axis_solve) and the reply says how
  // far the tip lies off its line.
  job.pivot = reg::calibrate_pivot(job.poses, cal_limits_, design, reg::AxisMethod::two_point);
  const reg::PivotResult& p = job.pivot;
  const bool off_line = p.accepted() && p.design_line_distance > cal_limits_.design_line_tolerance;
  if (!p.accepted()) {
    job.reply = "refused: calibrate solve: " + p.reason;
    return;
  }
  job.tool.axis_in_flange = design.axis;
  job.tool.tip_in_flange = p.tip;
  job.tool.x_in_flange = reg::roll_reference(design.axis);
  auto rec = calibration_record(job, p, "design", 0.0);
  job.file = job.file.empty() ? default_file("calibration") : job.file;
  reg::write_calibration(job.file, *rec);
  rec->hash = reg::calibration_hash(*rec);
  job.file_hash = rec->hash;
  job.calibration = std::move(rec);
  char b[512];
  std::snprintf(b, sizeof b,
                "ok calibrate solve: tip (%.3f, %.3f, %.3f) mm in the flange, %d poses, residual %.3f mm RMS (max %.3f), spread "
                "%.0f°, ς %.2f, tip σ %.3f mm, %.2f mm from the design tip%s%s%s; written to %s",
                p.tip.x() * 1e3, p.tip.y() * 1e3, p.tip.z() * 1e3, p.poses, p.residual_rms * 1e3, p.residual_max * 1e3,
                kin::rad_to_deg(p.geometry.spread), p.geometry.conditioning, p.tip_sigma[0] * 1e3, p.design_distance * 1e3,
                p.warning.empty() ? "" : "; warning: ", p.warning.c_str(),
                off_line ? "; warning: the tip is off the design shaft line beyond design_line_tolerance_mm: the axis is the "
                           "design one until a two-point axis calibration (calibrate axis start ADVANCE_MM)"
                         : "",
                job.file.c_str());
  job.reply = b;
  job.ok = true;
}

// The calibration file of a tip solve (stage "tip" poses) and, with axis_method "two-point", of
// the second point's solve (stage "axis" poses); the tool frame is the job's.
std::unique_ptr<reg::CalibrationRecord> System::calibration_record(const SetupJob& job, const reg::PivotResult& tip,
                                                                   const char* axis_method, double axis_vs_design) const {
  auto rec = std::make_unique<reg::CalibrationRecord>();
  rec->created = reg::format_utc(utc_now());
  rec->tool = cfg_.phases.tool;
  rec->tool_id = cfg_.phases.tool;
  rec->robot = robot_.file;
  rec->robot_serial = "";
  rec->method = "pivot";
  rec->axis_method = axis_method;
  reg::set_result(*rec, tip, job.tool.axis_in_flange, job.tool.x_in_flange, axis_vs_design);
  rec->quality.length_mm = robot_.chain.tool.length * 1e3;
  const bool two_point = std::string_view(axis_method) == "two-point";
  for (int stage = 0; stage < (two_point ? 2 : 1); ++stage) {
    const int n = stage ? job.axis_poses.count : job.poses.count;
    for (int k = 0; k < n; ++k) {
      const kin::Joints& q = (stage ? job.axis_q : job.pose_q)[static_cast<std::size_t>(k)];
      reg::CalibrationPoseRecord r;
      for (int j = 0; j < 6; ++j) r.joints_deg[static_cast<std::size_t>(j)] = kin::rad_to_deg(q[j]);
      r.stage = stage ? "axis" : "tip";
      r.time = rec->created;
      rec->poses.push_back(r);
    }
  }
  return rec;
}

// The two-point axis (§2.2 B): the tip's poses solved again (they are the ones `calibrate solve`
// accepted), the second point's against the design tip advanced by Δ, then calibrate_axis. The
// tool in use becomes the near tip, the two-point axis and its roll reference.
void System::run_axis_solve(SetupJob& job) const {
  const reg::DesignTool design = reg::design_tool(robot_.chain.tool);
  job.pivot = reg::calibrate_pivot(job.poses, cal_limits_, design, reg::AxisMethod::two_point);
  job.axis_pivot = reg::calibrate_pivot(job.axis_poses, cal_limits_, reg::advanced(design, job.advance), reg::AxisMethod::two_point);
  job.axis = reg::calibrate_axis(job.pivot, job.axis_pivot, job.advance, design, cal_limits_);
  const reg::PivotResult& near = job.pivot;
  const reg::PivotResult& far = job.axis_pivot;
  const reg::AxisResult& a = job.axis;
  if (!a.accepted()) {
    job.reply = "refused: calibrate axis solve: " + a.reason;
    if (near.accepted() && far.accepted()) {
      char b[200];
      std::snprintf(b, sizeof b, " (baseline %.3f mm for an advance of %.3f mm, axis σ %.3f°, %.3f° from the design axis)",
                    a.baseline * 1e3, job.advance * 1e3, kin::rad_to_deg(a.sigma), kin::rad_to_deg(a.angle_to_design));
      job.reply += b;
    }
    return;
  }
  job.tool.tip_in_flange = near.tip;
  job.tool.axis_in_flange = a.axis;
  job.tool.x_in_flange = a.roll_reference;
  auto rec = calibration_record(job, near, "two-point", a.angle_to_design);
  job.file = job.file.empty() ? default_file("calibration") : job.file;
  reg::write_calibration(job.file, *rec);
  rec->hash = reg::calibration_hash(*rec);
  job.file_hash = rec->hash;
  job.calibration = std::move(rec);
  const kin::Vec3& u = a.axis;
  char b[640];
  std::snprintf(b, sizeof b,
                "ok calibrate axis solve: axis (%.5f, %.5f, %.5f) in the flange, %.3f° from the design axis, σ %.3f°; baseline "
                "%.3f mm for an advance of %.3f mm; far tip %d poses, residual %.3f mm RMS, tip σ %.3f mm%s%s; the tool is the "
                "calibrated tip (%.3f, %.3f, %.3f) mm on the two-point axis; written to %s",
                u.x(), u.y(), u.z(), kin::rad_to_deg(a.angle_to_design), kin::rad_to_deg(a.sigma), a.baseline * 1e3,
                job.advance * 1e3, far.poses, far.residual_rms * 1e3, far.tip_sigma[0] * 1e3,
                far.warning.empty() ? "" : "; warning: ", far.warning.c_str(), near.tip.x() * 1e3, near.tip.y() * 1e3,
                near.tip.z() * 1e3, job.file.c_str());
  job.reply = b;
  job.ok = true;
}

void System::run_calibration_use(SetupJob& job) const {
  auto rec = std::make_unique<reg::CalibrationRecord>(reg::load_calibration(job.file, utc_now()));
  reg::ChainInputs in;
  in.cal = rec.get();
  in.tool_id = rec->tool_id;
  in.robot_serial = rec->robot_serial;
  in.now_s = utc_now();
  in.cal_max_age_days = cal_limits_.max_age_days;
  const reg::ChainVerdict v = reg::check_chain(in);
  if (!v.ok && v.check <= reg::ChainCheck::calibration_age) {
    job.reply = "refused: calibrate use " + job.file + ": " + v.reason;
    return;
  }
  job.tool.tip_in_flange = vec(rec->tip_in_flange_mm, 1e-3);
  job.tool.axis_in_flange = vec(rec->axis_in_flange).normalized();
  job.tool.x_in_flange = vec(rec->x_in_flange).normalized();
  job.pivot = reg::PivotResult{};
  job.pivot.status = reg::CalStatus::accepted;
  job.pivot.poses = rec->quality.poses;
  job.pivot.tip = job.tool.tip_in_flange;
  job.pivot.divot = vec(rec->divot_in_base_mm, 1e-3);
  job.pivot.residual_rms = rec->quality.residual_rms_mm * 1e-3;
  job.pivot.residual_max = rec->quality.residual_max_mm * 1e-3;
  job.pivot.tip_sigma = vec(rec->quality.tip_sigma_mm, 1e-3);
  job.file_hash = rec->hash;
  char b[512];
  std::snprintf(b, sizeof b, "ok calibrate use: %s (created %s, %d poses, %.3f mm RMS, hash %016llx): on to Registration",
                job.file.c_str(), rec->created.c_str(), rec->quality.poses, rec->quality.residual_rms_mm,
                static_cast<unsigned long long>(rec->hash));
  job.calibration = std::move(rec);
  job.reply = b;
  job.ok = true;
}

void System::prepare_registered_geometry(SetupJob& job, const reg::Rigid& base_from_image, const kin::ToolFrame& tool,
                                         std::uint64_t registration_hash) const {
  const bool image = scenario_->frame == plan::Frame::image;
  job.base_from_image = image ? base_from_image : reg::Rigid{};
  // The convex structures moved into the base frame; ψ (imaging) queried there through the registration.
  job.anatomy = std::make_unique<safety::Anatomy>(
      plan::anatomy_regions(registered_scenario(*scenario_, job.base_from_image), safety_.region_query.max_iterations,
                            job.base_from_image.rotation, job.base_from_image.translation));
  if (!plan_) return;
  job.plan = make_registered_plan(plan_->path, plan_->file, job.base_from_image, tool, true);
  job.plan->candidate = plan_->candidate;
  job.plan->hash = plan_->hash;
  job.plan->registration_hash = registration_hash;
  if (lookup_) check_field_along(*job.plan, job.plan->lines);
}

void System::run_registration_verify(SetupJob& job) const {
  const reg::SetupSession& s = ctrl_->session();  // the fiducial table only: fixed since construction
  reg::FiducialSet set;
  std::vector<kin::Joints> joints;
  {
    int n = 0;
    for (int k = 0; k < s.fiducial_count(); ++k)
      n += job.touches[static_cast<std::size_t>(k)].touched && s.fiducial(k).role == reg::FiducialRole::fit;
    set.image.resize(3, n);
    set.robot.resize(3, n);
    int j = 0;
    for (int k = 0; k < s.fiducial_count(); ++k) {
      const reg::FiducialTouch& t = job.touches[static_cast<std::size_t>(k)];
      if (!t.touched || s.fiducial(k).role != reg::FiducialRole::fit) continue;
      set.image.col(j) = s.fiducial(k).image;
      set.robot.col(j) = t.robot;
      set.names[static_cast<std::size_t>(j)] = std::string_view(s.fiducial(k).name.data());
      joints.push_back(t.q);
      ++j;
    }
  }
  reg::RegistrationIdentity id;
  const std::string now = reg::format_utc(utc_now());
  id.created = now;
  id.scenario = scenario_->name;
  id.scenario_hash = scenario_->hash;
  id.calibration_hash = cal_rec_ ? cal_rec_->hash : 0;
  id.image_convention = scenario_->convention;
  id.fle_assumed = reg_limits_.fle_assumed;
  auto rec = std::make_unique<reg::RegistrationRecord>(
      reg::make_registration_record(job.registration, set, targets_, joints, id));
  const int c = job.check_index;
  const reg::FiducialTouch& ct = job.touches[static_cast<std::size_t>(c)];
  reg::add_check(*rec, s.fiducial(c).name.data(), s.fiducial(c).image, ct.robot, ct.q, job.check, now);
  job.file = default_file("registration");
  reg::write_registration(job.file, *rec);
  rec->hash = reg::registration_hash(*rec);
  job.file_hash = rec->hash;
  prepare_registered_geometry(job, rec->base_from_image, job.tool, rec->hash);
  char b[640];
  std::snprintf(b, sizeof b,
                "ok register verify: %s; FRE %.3f mm RMS, predicted TRE %.2f mm at the target; registration written to %s "
                "(hash %016llx)%s%s",
                job.check.reason.data(), rec->quality.fre_rms_mm, job.registration.target_tre_max * 1e3, job.file.c_str(),
                static_cast<unsigned long long>(rec->hash), job.plan ? "; the route prepared again in the base frame: " : "",
                job.plan && !job.plan->lines.empty() ? job.plan->lines.front().c_str() : "");
  job.record = std::move(rec);
  job.reply = b;
  job.ok = true;
}

void System::run_registration_use(SetupJob& job) const {
  auto rec = std::make_unique<reg::RegistrationRecord>(reg::load_registration(job.file, utc_now()));
  reg::ChainInputs in;
  in.cal = cal_rec_.get();
  in.reg = rec.get();
  in.scenario_hash = scenario_->hash;
  in.path_scenario_hash = 0;
  if (cal_rec_) in.tool_id = cal_rec_->tool_id, in.robot_serial = cal_rec_->robot_serial;
  in.now_s = utc_now();
  in.max_age_min = reg_limits_.max_age / 60.0;
  in.cal_max_age_days = cal_limits_.max_age_days;
  const reg::ChainVerdict v = reg::check_chain(in);
  if (!v.ok) {
    job.reply = "refused: register use " + job.file + ": " + v.reason;
    return;
  }
  prepare_registered_geometry(job, rec->base_from_image, job.tool, rec->hash);
  job.registration = reg::PairedPointResult{};
  job.registration.status = reg::RegStatus::accepted;
  job.registration.fitted = true;
  job.registration.base_from_image.rotation = rec->base_from_image.rotation;
  job.registration.base_from_image.translation = rec->base_from_image.translation;
  job.registration.fre_rms = rec->quality.fre_rms_mm * 1e-3;
  job.registration.fre_max = rec->quality.fre_max_mm * 1e-3;
  job.registration.fle_estimated = rec->quality.fle_estimated_mm * 1e-3;
  job.registration.fle = std::max(reg_limits_.fle_assumed, job.registration.fle_estimated);
  // The fit's geometry (centroid, principal axes) from the file's fit fiducials, as the solve had it.
  reg::Points fit(3, 0);
  for (const auto& f : rec->fiducials) {
    if (f.role != "fit" || fit.cols() >= reg::kMaxFiducials) continue;
    fit.conservativeResize(3, fit.cols() + 1);
    fit.col(fit.cols() - 1) = kin::Vec3(f.image_mm[0], f.image_mm[1], f.image_mm[2]) * 1e-3;
  }
  job.registration.n = static_cast<int>(fit.cols());
  job.registration.geometry = reg::fiducial_geometry(fit);
  for (const auto& [name, tre] : rec->quality.predicted_tre_mm)
    job.registration.target_tre_max = std::max(job.registration.target_tre_max, tre * 1e-3);
  job.check = reg::CheckResult{};
  job.check.status = reg::RegStatus::accepted;
  job.check.error = rec->quality.check_error_mm * 1e-3;
  job.file_hash = rec->hash;
  char b[512];
  std::snprintf(b, sizeof b, "ok register use: %s (verified %s, FRE %.3f mm, check %.3f mm, hash %016llx): Verified",
                job.file.c_str(), rec->verified_at.c_str(), rec->quality.fre_rms_mm, rec->quality.check_error_mm,
                static_cast<unsigned long long>(rec->hash));
  job.record = std::move(rec);
  job.reply = b;
  job.ok = true;
}

void System::run_save(SetupJob& job) const {
  const bool cal = job.kind == SetupJob::Kind::cal_save;
  if (job.file.empty()) job.file = default_file(cal ? "calibration" : "registration");
  if (cal) {
    reg::write_calibration(job.file, *cal_rec_);
    job.file_hash = reg::calibration_hash(*cal_rec_);
  } else {
    reg::write_registration(job.file, *reg_rec_);
    job.file_hash = reg::registration_hash(*reg_rec_);
  }
  char b[400];
  std::snprintf(b, sizeof b, "ok %s save: %s (hash %016llx)", cal ? "calibrate" : "register", job.file.c_str(),
                static_cast<unsigned long long>(job.file_hash));
  job.reply = b;
  job.ok = true;
}

// ---------------------------------------------------------------------------- finish (loop)

// The path from the entry through the route's inside points and the navigation reference to the
// stone, all in the base frame once registered, against the registration's geometry carried into
// that frame by the same transform (eq. 46 is invariant under it). Bounded by the route's size;
// no heap. Without a plan or a fitted registration: not evaluated (the guard says so).
void System::update_path_tre() noexcept {
  ProcedureRunner& runner = ctrl_->runner();
  const reg::PairedPointResult& r = ctrl_->session().registration();
  if (!plan_ || !plan_->route || !geometry_registered_ || !r.fitted || r.geometry.n <= 0) {
    runner.set_path_tre(reg::PathTre{});
    return;
  }
  const reg::FiducialGeometry g = reg::moved_geometry(r.geometry, geometry_from_scenario_);
  reg::PathTre p = reg::begin_path_tre(g, reg_limits_.fle_assumed, r.fle_estimated, reg_limits_.max_predicted_tre);
  const plan::AccessRoute& route = *plan_->route;
  reg::add_path_sample(p, g, route.entry);
  for (const plan::RoutePoint& q : route.route)
    if (q.inside) reg::add_path_sample(p, g, q.tip);
  for (const kin::Vec3& q : route.nav) reg::add_path_sample(p, g, q);
  runner.set_path_tre(p);
}

// An accepted calibration (tip solve, two-point axis solve, file) becomes the tool in use: the
// chain, the record (the old one stays in the job), the geometry's tool; the registration made
// with the old tool is gone. `arg` of kCalibrated: 1 from a file (on to Registration).
void System::install_calibrated_tool(SetupJob& job, int arg) noexcept {
  ctrl_->install_tool(job.tool, true);
  cal_rec_.swap(job.calibration);
  reg_rec_.reset();
  if (geometry_mutex_.try_lock()) {
    tool_in_use_ = job.tool, tool_calibrated_ = true, geometry_registered_ = false;
    geometry_mutex_.unlock();
  }
  ctrl_->runner().set_path_tre(reg::PathTre{});
  ctrl_->runner().command_signal(kCalibrated, arg);
}

void System::finish_setup_job(SetupJob& job, Reply& out) noexcept {
  std::snprintf(out.data(), out.size(), "%s", job.reply.c_str());
  Controller& c = *ctrl_;
  const ProcedureMachine& m = c.runner().machine();
  const char* text = out.data()[0] == 'o' ? out.data() + 3 : out.data();
  switch (job.kind) {
    case SetupJob::Kind::cal_solve:
    case SetupJob::Kind::cal_use: {
      const bool use = job.kind == SetupJob::Kind::cal_use;
      c.setup_event(use ? SetupAction::use : SetupAction::calibration, -1, job.pivot.residual_rms, job.file_hash, text);
      if (!job.ok) {
        if (!use) c.session().install_calibration(std::move(job.pivot), job.tool);  // the refused figures, for show
        return;
      }
      if (!m.is_in(use ? &PM::setup : &PM::tool_calibration)) {
        std::snprintf(out.data(), out.size(), "refused: calibrate: the procedure left Setup/ToolCalibration meanwhile");
        return;
      }
      c.session().install_calibration(std::move(job.pivot), job.tool);
      install_calibrated_tool(job, use ? 1 : 0);
      return;
    }
    case SetupJob::Kind::reg_verify:
    case SetupJob::Kind::reg_use: {
      const bool use = job.kind == SetupJob::Kind::reg_use;
      c.setup_event(use ? SetupAction::use : SetupAction::verify, job.check_index, job.check.error, job.file_hash, text);
      if (!job.ok) {
        if (!use) c.session().mark_suspect();  // the check passed but its consequence did not: not verified
        return;
      }
      if (!m.is_in(&PM::setup)) {
        std::snprintf(out.data(), out.size(), "refused: register: the procedure left Setup meanwhile");
        return;
      }
      if (!geometry_mutex_.try_lock()) {
        std::snprintf(out.data(), out.size(), "error: register: a plan is being prepared: try again");
        return;
      }
      geometry_registered_ = true;
      geometry_from_scenario_ = job.base_from_image;
      tool_in_use_ = job.tool, tool_calibrated_ = true;
      registration_hash_ = job.file_hash;
      geometry_mutex_.unlock();
      if (use) c.session().install_registration(job.registration, job.check);
      anatomy_.swap(job.anatomy);
      if (anatomy_) anatomy_->guard_shaft = !plan_;
      c.runner().set_anatomy(anatomy_.get());
      if (job.plan) {
        c.install_registered_route(job.plan->route.get(), job.plan->candidate);
        box_.world->set_reference(job.plan->reference);
        plan_.swap(job.plan);  // the plan replaced stays in the job, destroyed off the loop
      }
      reg_rec_.swap(job.record);
      update_path_tre();
      c.runner().command_signal(kVerified, use ? 1 : 0);
      return;
    }
    case SetupJob::Kind::cal_axis_solve: {
      c.setup_event(SetupAction::axis, -1, job.axis.angle_to_design, job.file_hash, text);
      if (!job.ok) {
        c.session().install_axis(std::move(job.axis_pivot), job.axis, job.tool);  // the refused figures, for show
        return;
      }
      if (!m.is_in(&PM::tool_calibration) || !c.session().calibrated()) {
        std::snprintf(out.data(), out.size(), "refused: calibrate axis: the procedure left Setup/ToolCalibration meanwhile");
        return;
      }
      c.session().install_axis(std::move(job.axis_pivot), job.axis, job.tool);
      install_calibrated_tool(job, 0);
      return;
    }
    case SetupJob::Kind::cal_save:
    case SetupJob::Kind::reg_save:
      c.setup_event(SetupAction::save, -1, 0.0, job.file_hash, text);
      return;
    case SetupJob::Kind::none: return;
  }
}

}  // namespace pcnl::fsm
