#include "tools/pcnl-register/solve_cmd.hpp"

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>

#include "src/config/robot_config.hpp"
#include "src/kinematics/chain.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/calibrated_tool.hpp"
#include "src/reg/chain.hpp"
#include "src/reg/reg_config.hpp"
#include "src/reg/registration_file.hpp"
#include "src/reg/registration_limits.hpp"
#include "src/reg/setup_session.hpp"
#include "src/reg/utc_time.hpp"
#include "tools/pcnl-register/csv_input.hpp"
#include "tools/pcnl-register/points_cmd.hpp"
#include "tools/pcnl-register/report.hpp"
#include "tools/pcnl-register/scenario_input.hpp"

namespace pcnl::register_tool {

namespace {

using reg::Vec3;

constexpr const char* kTool = "pcnl-register";

/// One touch of the file resolved against the scenario: which fiducial, its joints, the tip.
struct Touch {
  int fiducial = -1;  ///< index in the scenario (and the session)
  kin::Joints q = kin::Joints::Zero();
  Vec3 robot = Vec3::Zero();  ///< [m] FK tip with the calibrated tool
};

/// A check fiducial's verification.
struct Check {
  int fiducial = -1;
  reg::CheckResult result;
};

std::string fiducial_names(const plan::Scenario& s) {
  std::string out;
  for (const plan::Fiducial& f : s.fiducials) out += (out.empty() ? "" : ", ") + f.name;
  return out;
}

std::vector<Touch> resolve(const std::vector<TouchRow>& rows, const std::string& file, const plan::Scenario& s,
                           const kin::Chain& chain) {
  std::vector<Touch> out;
  for (const TouchRow& r : rows) {
    Touch t;
    t.fiducial = s.fiducial_index(r.fiducial);
    if (t.fiducial < 0) {
      throw InputError(file + ":" + std::to_string(r.line) + ":" + std::to_string(r.column) + ": fiducial: expected one of " +
                       s.file + "'s fiducials (" + fiducial_names(s) + "), found \"" + r.fiducial + "\"");
    }
    for (int k = 0; k < kin::kJoints; ++k) t.q[k] = kin::deg_to_rad(r.q_deg[static_cast<std::size_t>(k)]);
    kin::ChainState fk;
    chain.forward(t.q, 0.0, fk);
    t.robot = fk.tip;
    out.push_back(t);
  }
  return out;
}

/// The calibration as the session holds an accepted one (as pcnld's `calibrate use FILE`).
reg::PivotResult accepted_calibration(const reg::CalibrationRecord& c) {
  reg::PivotResult p;
  p.status = reg::CalStatus::accepted;
  p.poses = c.quality.poses;
  p.tip = Vec3(c.tip_in_flange_mm[0], c.tip_in_flange_mm[1], c.tip_in_flange_mm[2]) * 1e-3;
  p.divot = Vec3(c.divot_in_base_mm[0], c.divot_in_base_mm[1], c.divot_in_base_mm[2]) * 1e-3;
  p.residual_rms = c.quality.residual_rms_mm * 1e-3;
  p.residual_max = c.quality.residual_max_mm * 1e-3;
  return p;
}

reg::StillVerdict still_at(const kin::Joints& q) {
  reg::StillVerdict v;
  v.still = true;  // the file's joints are the averaged still ones
  v.q_mean = q;
  return v;
}

struct Outcome {
  bool accepted = false;
  std::string reason;   ///< the refusal
  std::string warning;  ///< accepted with a remark
  bool verified = false;
  double check_error = 0.0;  ///< [m] the largest check error
};

}  // namespace

int solve_cmd(const cli::Args& a) {
  const auto scenario_file = a.value("scenario"), cal_file = a.value("calibration"), touches_file = a.value("touches");
  if (!scenario_file || !cal_file || !touches_file) {
    throw cli::UsageError("solve: expected --scenario S.toml, --calibration cal.toml and --touches touches.csv");
  }
  const std::optional<std::string> out = a.value("out");
  if (out && out->empty()) throw cli::UsageError("--out: expected a file name, found ''");
  const std::string limits_file = cli::config_file(kTool, a, "config", "registration.toml");
  const reg::CalibrationLimits cal_lim = reg::load_calibration_limits(limits_file);
  const reg::RegistrationLimits lim = reg::load_registration_limits(limits_file);
  const config::RobotConfig rc = config::load_robot_config(cli::config_file(kTool, a, "robot", "meca500.toml"));
  const plan::Scenario scenario = plan::load_scenario(*scenario_file);
  const std::int64_t now = static_cast<std::int64_t>(std::time(nullptr));
  const reg::CalibrationRecord cal = reg::load_calibration(*cal_file, now);  // refuses a time ahead of the clock
  const kin::ToolFrame tool = reg::calibrated_tool(cal);
  const kin::Chain chain(reg::with_tool(rc.chain, tool));
  const std::vector<Touch> touches =
      resolve(read_touches(*touches_file, reg::kMaxSessionFiducials), *touches_file, scenario, chain);
  if (scenario.fiducials.empty()) throw InputError(*scenario_file + ": expected [[fiducial]] tables, found none");

  // The calibration as `calibrate use` takes it: for this tool and robot, not dated ahead, not too old.
  reg::ChainInputs ci;
  ci.cal = &cal;
  ci.tool_id = cal.tool_id, ci.robot_serial = cal.robot_serial;
  ci.now_s = now;
  ci.cal_max_age_days = cal_lim.max_age_days;
  const reg::ChainVerdict cv = reg::check_chain(ci);

  // pcnld's Setup session, step by step.
  const std::vector<reg::SessionFiducial> fids = session_fiducials(scenario);
  NamedTargets targets;
  scenario_targets(scenario, false, targets);
  auto session = std::make_unique<reg::SetupSession>();  // ~50 kB: not on the stack
  session->set_limits(cal_lim, lim, reg::StillRule{});
  session->set_fiducials(fids.data(), static_cast<int>(fids.size()));
  session->install_calibration(accepted_calibration(cal), tool);
  Outcome o;
  o.accepted = true;
  const auto refuse = [&](const std::string& why) {
    if (o.accepted) o.accepted = false, o.reason = why;
  };
  if (!cv.ok && cv.check <= reg::ChainCheck::calibration_age) refuse("calibration " + *cal_file + ": " + cv.reason);
  for (const Touch& t : touches) {
    if (fids[static_cast<std::size_t>(t.fiducial)].role != reg::FiducialRole::fit) continue;
    const reg::SessionReply r = session->touch(t.fiducial, still_at(t.q), t.robot);
    if (!r.ok) refuse(r.text.data());
  }
  const reg::SessionReply solved = session->solve_registration(targets.set);
  if (!solved.ok) refuse(solved.text.data());
  const reg::PairedPointResult& fit = session->registration();
  if (fit.status == reg::RegStatus::warning) o.warning = fit.reason.data();
  std::vector<Check> checks;
  for (const Touch& t : touches) {
    const reg::SessionFiducial& f = fids[static_cast<std::size_t>(t.fiducial)];
    if (f.role != reg::FiducialRole::check || !session->registration_solved()) continue;
    Check c;
    c.fiducial = t.fiducial;
    const reg::SessionReply r = session->verify(t.fiducial, still_at(t.q), t.robot);  // as `register verify NAME`
    // The figures of a refused one too (the session keeps only a passed check).
    c.result = r.ok ? session->check() : reg::verify_check(fit, f.image, t.robot, f.name.data(), lim);
    if (!r.ok) refuse(r.text.data());
    o.check_error = std::max(o.check_error, c.result.error);
    checks.push_back(c);
  }
  o.verified = o.accepted && !checks.empty();
  if (o.accepted && checks.empty()) {
    const std::string w = "no check fiducial touched: the registration is not verified (pcnld's register use refuses it until "
                          "a check fiducial is touched and register verify passes)";
    o.warning = o.warning.empty() ? w : o.warning + "; " + w;
  }

  // The output: the points subcommand's figures, then the verification and the chain's hashes.
  const reg::FiducialSet set = session->fit_set();
  int worst = -1;
  for (int k = 0; k < static_cast<int>(targets.set.points.cols()); ++k) {
    if (worst < 0 || fit.target_tre[static_cast<std::size_t>(k)] > fit.target_tre[static_cast<std::size_t>(worst)]) worst = k;
  }
  const std::optional<Vec3> at = worst >= 0 ? std::optional<Vec3>(targets.set.points.col(worst)) : std::nullopt;
  const Figures g = figures(fit, set, fit.fitted ? fit.fle : lim.fle_assumed, at);
  if (a.flag("json")) {
    Json j = points_json(fit, set, g, Verdict{o.accepted, o.reason, o.warning});  // the whole: calibration, solve, checks
    j.raw("tre_at_name", worst >= 0 ? Json::quote(targets.names[static_cast<std::size_t>(worst)]) : "null");
    Json tre;
    for (int k = 0; k < static_cast<int>(targets.set.points.cols()); ++k) {
      tre.num(targets.names[static_cast<std::size_t>(k)], fit.fitted ? fit.target_tre[static_cast<std::size_t>(k)] * 1e3 : -1.0);
    }
    j.raw("predicted_tre_mm", fit.fitted ? tre.text() : "null");
    j.num("max_predicted_tre_mm", lim.max_predicted_tre * 1e3);
    std::vector<std::string> cl;
    for (const Check& c : checks) {
      Json x;
      x.str("name", scenario.fiducials[static_cast<std::size_t>(c.fiducial)].name);
      x.str("status", c.result.status == reg::RegStatus::refused ? "refused" : c.result.status == reg::RegStatus::warning ? "warning" : "accepted");
      x.num("error_mm", c.result.error * 1e3).num("expected_mm", c.result.expected * 1e3).num("ratio", c.result.ratio);
      x.str("text", c.result.reason.data());
      cl.push_back(x.text());
    }
    j.raw("checks", Json::list(cl));
    j.num("check_error_mm", checks.empty() ? -1.0 : o.check_error * 1e3).num("max_check_error_mm", lim.max_check_error * 1e3);
    j.boolean("verified", o.verified);
    j.str("scenario_hash", plan::hash_hex(scenario.hash)).str("calibration_hash", plan::hash_hex(cal.hash));
    j.raw("out", out && o.accepted ? Json::quote(*out) : "null");
    std::printf("%s\n", j.text().c_str());
  } else {
    print_points_text(fit, set, g,
                      "registration: " + std::to_string(touches.size()) + " touches of " + *touches_file + ", scenario " +
                          *scenario_file + ", calibration " + *cal_file + " (tool tip " +
                          mm3(tool.tip_in_flange.x(), tool.tip_in_flange.y(), tool.tip_in_flange.z()) + " mm in the flange)");
    std::printf("\n  status        %s\n", o.accepted ? "accepted" : ("REFUSED: " + o.reason).c_str());
    if (!o.warning.empty()) std::printf("  warning       %s\n", o.warning.c_str());
    for (int k = 0; fit.fitted && k < static_cast<int>(targets.set.points.cols()); ++k) {
      std::printf("  predicted TRE %s mm at %s (limit %s)\n", mm(fit.target_tre[static_cast<std::size_t>(k)]).c_str(),
                  targets.names[static_cast<std::size_t>(k)].c_str(), mm(lim.max_predicted_tre, 2).c_str());
    }
    for (const Check& c : checks) std::printf("  check         %s\n", c.result.reason.data());
    std::printf("  verified      %s\n", o.verified ? "yes" : "no");
    std::printf("  hashes        scenario %s, calibration %s\n", plan::hash_hex(scenario.hash).c_str(), plan::hash_hex(cal.hash).c_str());
  }

  if (out) {
    if (!o.accepted) {
      std::fprintf(stderr, "%s: refused: %s not written\n", kTool, out->c_str());
      return 1;
    }
    // As pcnld's `register verify` writes it (fsm/system_setup.cpp run_registration_verify).
    std::vector<kin::Joints> joints;
    for (int k = 0; k < session->fiducial_count(); ++k) {
      const reg::FiducialTouch& t = session->touch_of(k);
      if (t.touched && session->fiducial(k).role == reg::FiducialRole::fit) joints.push_back(t.q);
    }
    reg::RegistrationIdentity id;
    id.created = reg::format_utc(now);
    id.scenario = scenario.name;
    id.scenario_hash = scenario.hash;
    id.calibration_hash = cal.hash;
    id.image_convention = scenario.convention;
    id.fle_assumed = lim.fle_assumed;
    reg::RegistrationRecord rec = reg::make_registration_record(fit, set, targets.set, joints, id);
    for (const Check& c : checks) {
      const reg::SessionFiducial& f = fids[static_cast<std::size_t>(c.fiducial)];
      const auto it = std::find_if(touches.begin(), touches.end(), [&](const Touch& t) { return t.fiducial == c.fiducial; });
      reg::add_check(rec, f.name.data(), f.image, it->robot, it->q, c.result, id.created);
    }
    reg::write_registration(*out, rec);
    std::fprintf(stderr, "%s: wrote %s (hash %s%s)\n", kTool, out->c_str(), plan::hash_hex(reg::registration_hash(rec)).c_str(),
                 rec.verified ? ", verified" : ", not verified");
  }
  return o.accepted ? 0 : 1;
}

}  // namespace pcnl::register_tool
