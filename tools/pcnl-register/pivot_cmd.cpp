#include "tools/pcnl-register/pivot_cmd.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>

#include "src/config/robot_config.hpp"
#include "src/kinematics/chain.hpp"
#include "src/reg/calibration_file.hpp"
#include "src/reg/pivot.hpp"
#include "src/reg/reg_config.hpp"
#include "src/reg/setup_session.hpp"
#include "src/reg/transform.hpp"
#include "tools/common/plot.hpp"
#include "tools/pcnl-register/csv_input.hpp"
#include "tools/pcnl-register/pose_ik.hpp"
#include "tools/pcnl-register/report.hpp"

namespace pcnl::register_tool {

namespace {

using reg::Mat3;
using reg::Vec3;

constexpr const char* kTool = "pcnl-register";
constexpr double kNone = std::numeric_limits<double>::quiet_NaN();  ///< written as null

const char* check_name(reg::PivotCheck c) {
  switch (c) {
    case reg::PivotCheck::none: return "none";
    case reg::PivotCheck::poses: return "poses";
    case reg::PivotCheck::finite: return "finite";
    case reg::PivotCheck::spread: return "spread";
    case reg::PivotCheck::conditioning: return "conditioning";
    case reg::PivotCheck::solve: return "solve";
    case reg::PivotCheck::residual: return "residual";
    case reg::PivotCheck::outlier: return "outlier";
    case reg::PivotCheck::tip_sigma: return "tip_sigma";
    case reg::PivotCheck::design: return "design";
  }
  return "?";
}

/// Whether the solve ran (the refusals before it leave tip, divot and residuals unset).
bool solved(const reg::PivotResult& r) {
  using C = reg::PivotCheck;
  return r.accepted() || !(r.failed == C::poses || r.failed == C::finite || r.failed == C::spread ||
                           r.failed == C::conditioning || r.failed == C::solve);
}

/// R_flange←FRF from the Meca500's zero check pose (specs/meca500-protocol.md §8.1: all joints 0
/// reports the flange at (190, 0, 308) mm, (α, β, γ) = (0, 90, 0)) and the configured chain's FK
/// at zero: R_flange←FRF = R_base←flange(0)ᵀ·R_base←FRF(0). Same origin (the spec's §1).
Mat3 flange_from_frf(const kin::Chain& chain) {
  kin::ChainState s;
  chain.forward(kin::Joints::Zero(), 0.0, s);
  return reg::nearest_rotation(s.flange_rotation.transpose() * reg::mobile_xyz(0.0, kin::deg_to_rad(90), 0.0));
}

reg::DesignTool turned(const reg::DesignTool& d, const Mat3& r) { return {r * d.tip, r * d.axis, r * d.line_point}; }

struct Input {
  reg::PivotPoses poses;
  reg::PivotPoses axis_poses;    ///< --axis: the second point's poses (two-point axis, §2.2 B)
  bool frf = false;              ///< the poses are T_base←FRF (else T_base←flange)
  std::string what;              ///< "flange poses in Mecademic's FRF", …
  std::vector<JointRow> joints;  ///< --joints: the records; --poses with --out: each pose's IK joints
  std::vector<JointRow> axis_joints;  ///< the same of --axis: the second point's
};

/// How --poses with --out finds each pose's joints: the 6-DoF pose IK (pose_ik.hpp) within the
/// robot config's `default` limits, the poses turned from the FRF into the DH flange frame first.
struct PoseJoints {
  const kin::JointLimits* limits = nullptr;  ///< nullptr: no --out, no IK
  bool frf = false;
  Mat3 flange_frf = Mat3::Identity();
};

JointRow pose_joints(const std::string& file, const PoseRow& r, const reg::Rigid& pose, const kin::Chain& chain,
                     const PoseJoints& pj) {
  // R_base←flange = R_base←FRF·R_flange←FRFᵀ, the same origin.
  const reg::Rigid flange = pj.frf ? reg::Rigid{pose.rotation * pj.flange_frf.transpose(), pose.translation} : pose;
  const PoseIk ik = pose_ik(chain, *pj.limits, flange);
  if (!ik.converged) {
    char b[512];
    std::snprintf(b, sizeof b,
                  "%s:%d:1: --out: expected a flange pose the robot reaches with joints within the robot config's "
                  "default limits (to 1e-9 m and 1e-9 rad), found (%.3f, %.3f, %.3f) mm, (%.3f, %.3f, %.3f) deg %s "
                  "(closest: %.3f mm and %.4f deg off)",
                  file.c_str(), r.line, r.v[0], r.v[1], r.v[2], r.v[3], r.v[4], r.v[5],
                  ik.outside_limits ? "reached only outside the limits" : "out of reach", ik.position_error * 1e3,
                  kin::rad_to_deg(ik.rotation_error));
    throw InputError(b);
  }
  JointRow j;
  j.line = r.line;
  for (int k = 0; k < kin::kJoints; ++k) j.v[static_cast<std::size_t>(k) + 1] = kin::rad_to_deg(ik.q[k]);
  return j;  // time 0: relative, the file gives the pose its creation time
}

/// The flange poses of one file (--poses: as reported, turned by nothing; --joints: FK), the
/// joint records kept for --out (--poses: by the pose IK when `pj` asks for it).
void read_file(const std::string& file, bool cartesian, const kin::Chain& chain, const PoseJoints& pj,
               reg::PivotPoses& poses, std::vector<JointRow>* joints) {
  if (cartesian) {
    for (const PoseRow& r : read_poses(file, reg::kMaxPivotPoses)) {
      const reg::Rigid pose = reg::meca_pose(r.v);
      poses.add(pose);
      if (pj.limits) joints->push_back(pose_joints(file, r, pose, chain, pj));
    }
    return;
  }
  *joints = read_joints(file, reg::kMaxPivotPoses);
  for (const JointRow& r : *joints) {
    kin::Joints q;
    for (int k = 0; k < kin::kJoints; ++k) q[k] = kin::deg_to_rad(r.v[static_cast<std::size_t>(k) + 1]);
    kin::ChainState s;
    chain.forward(q, 0.0, s);
    poses.add({s.flange_rotation, s.flange_position});
  }
}

Input read_input(const cli::Args& a, const kin::Chain& chain, const Mat3& flange_frf, const kin::JointLimits* ik_limits) {
  const auto poses = a.value("poses"), joints = a.value("joints"), axis = a.value("axis");  // exactly one (pivot_cmd)
  Input in;
  if (poses) {
    in.frf = a.value_or("pose-frame", "frf") == "frf";  // checked by pivot_cmd
    in.what = in.frf ? "flange poses in Mecademic's FRF" : "flange poses in the DH flange frame";
  } else {
    in.what = "joint records, FK by the robot config's DH chain: the DH flange frame";
  }
  const PoseJoints pj{ik_limits, in.frf, flange_frf};
  read_file(poses ? *poses : *joints, !!poses, chain, pj, in.poses, &in.joints);
  if (axis) read_file(*axis, !!poses, chain, pj, in.axis_poses, &in.axis_joints);
  return in;
}

/// The two-point axis of --axis (§2.2 B): the second point's pivot and the axis from both.
struct AxisSolve {
  bool asked = false;
  double advance = 0.0;  ///< [m] Δ, --advance-mm
  reg::PivotResult far;
  reg::AxisResult axis;
};

bool accepted(const reg::PivotResult& r, const AxisSolve& ax) { return r.accepted() && (!ax.asked || ax.axis.accepted()); }

std::string reason_of(const reg::PivotResult& r, const AxisSolve& ax) {
  if (!r.accepted()) return r.reason;
  return ax.asked && !ax.axis.accepted() ? "two-point axis: " + ax.axis.reason : "";
}

std::string axis_json(const AxisSolve& ax, const Input& in, const Mat3& flange_frf) {
  if (!ax.asked) return "null";
  const reg::AxisResult& a = ax.axis;
  const bool ok = a.accepted();
  const bool measured = a.baseline > 0.0;  // both tips solved
  const Vec3 u_flange = in.frf ? Vec3(flange_frf * a.axis) : a.axis;
  const auto v = [&](const Vec3& u) { return ok ? Json::array({u.x(), u.y(), u.z()}) : std::string("null"); };
  Json j;
  j.str("status", ok ? "accepted" : "refused").raw("reason", ok ? "null" : Json::quote(a.reason));
  j.raw("axis_in_flange", v(a.axis)).raw("axis_in_dh_flange", v(u_flange)).raw("x_in_flange", v(a.roll_reference));
  j.num("advance_mm", ax.advance * 1e3).num("baseline_mm", measured ? a.baseline * 1e3 : kNone);
  j.num("sigma_deg", ok ? kin::rad_to_deg(a.sigma) : kNone).num("angle_to_design_deg", measured ? kin::rad_to_deg(a.angle_to_design) : kNone);
  const reg::PivotResult& f = ax.far;
  j.str("far_status", f.accepted() ? "accepted" : "refused").raw("far_reason", f.accepted() ? "null" : Json::quote(f.reason));
  j.integer("far_poses", f.poses).raw("far_tip_in_flange_mm", solved(f) ? Json::mm3(f.tip) : "null");
  j.num("far_rms_residual_mm", solved(f) ? f.residual_rms * 1e3 : kNone).num("far_max_residual_mm", solved(f) ? f.residual_max * 1e3 : kNone);
  return j.text();
}

std::vector<double> mm_list(const std::array<double, reg::kMaxPivotPoses>& v, int n) {
  std::vector<double> out;
  for (int i = 0; i < n; ++i) out.push_back(v[static_cast<std::size_t>(i)] * 1e3);
  return out;
}

void print_json(const reg::PivotResult& r, const AxisSolve& ax, const Input& in, const Mat3& flange_frf,
                const reg::CalibrationLimits& lim) {
  const bool ok = solved(r);
  const Vec3 tip_flange = in.frf ? Vec3(flange_frf * r.tip) : r.tip;
  const Vec3 tip_frf = flange_frf.transpose() * tip_flange;
  const bool all = accepted(r, ax);
  Json j;
  j.str("status", all ? "accepted" : "refused");
  j.raw("reason", all ? "null" : Json::quote(reason_of(r, ax)));
  j.raw("warning", r.warning.empty() ? "null" : Json::quote(r.warning));
  j.str("check", r.accepted() && !all ? "axis" : check_name(r.failed)).integer("poses", r.poses);
  j.str("axis_method", ax.asked ? "two-point" : "design");
  j.str("tip_frame", in.frf ? "FRF" : "flange");
  j.str("tip_frame_note", in.frf ? "the poses' frame: Mecademic's flange reference frame (FRF) when the poses come from the robot"
                                 : "the DH flange frame 6 of the robot config (meca500.toml)");
  const auto v3 = [&](const Vec3& v) { return ok ? Json::mm3(v) : std::string("null"); };
  j.raw("tip_in_flange_mm", v3(r.tip)).raw("divot_in_base_mm", v3(r.divot));
  j.raw("tip_in_dh_flange_mm", v3(tip_flange)).raw("tip_in_frf_mm", v3(tip_frf));
  j.num("rms_residual_mm", ok ? r.residual_rms * 1e3 : kNone).num("max_residual_mm", ok ? r.residual_max * 1e3 : kNone);
  j.raw("max_residual_pose", ok ? std::to_string(r.residual_max_pose + 1) : "null");
  j.num("sigma_mm", ok ? r.sigma * 1e3 : kNone);
  j.num("spread_deg", kin::rad_to_deg(r.geometry.spread)).num("conditioning", r.geometry.conditioning);
  j.raw("tip_sigma_mm", v3(r.tip_sigma));
  std::vector<std::string> axes;
  for (int k = 0; k < 3; ++k) {
    const Vec3 c = r.tip_sigma_axes.col(k);
    axes.push_back(Json::array({c.x(), c.y(), c.z()}));
  }
  j.raw("tip_sigma_axes", ok ? Json::list(axes) : "null");
  j.num("design_distance_mm", ok ? r.design_distance * 1e3 : kNone)
      .num("design_line_distance_mm", ok ? r.design_line_distance * 1e3 : kNone);
  j.raw("residuals_mm", ok ? Json::array(mm_list(r.residual, r.poses)) : "null");
  j.raw("loo_mm", ok ? Json::array(mm_list(r.loo, r.poses)) : "null");
  j.raw("outlier_pose", r.outlier >= 0 ? std::to_string(r.outlier + 1) : "null");
  Json l;  // the limits as the config states them (the mm/deg → SI → mm/deg round trip rounded off)
  const auto stated = [](double v) { return std::round(v * 1e9) / 1e9; };
  l.integer("min_poses", lim.min_poses).num("min_spread_deg", stated(kin::rad_to_deg(lim.min_spread)));
  l.num("min_conditioning", lim.min_conditioning).num("max_residual_rms_mm", stated(lim.max_residual_rms * 1e3));
  l.num("max_residual_mm", stated(lim.max_residual * 1e3)).num("max_tip_sigma_mm", stated(lim.max_tip_sigma * 1e3));
  j.raw("limits", l.text());
  j.raw("axis", axis_json(ax, in, flange_frf));
  std::printf("%s\n", j.text().c_str());
}

void print_axis_text(const AxisSolve& ax, const Input& in, const Mat3& flange_frf) {
  if (!ax.asked) return;
  const reg::AxisResult& a = ax.axis;
  const reg::PivotResult& f = ax.far;
  std::printf("\n  two-point axis (second point advanced %s mm, %d poses)\n", mm(ax.advance, 2).c_str(), f.poses);
  std::printf("  status        %s\n", a.accepted() ? "accepted" : ("REFUSED: " + a.reason).c_str());
  if (solved(f)) {
    std::printf("  far tip       %s mm, residual %s mm RMS (max %s)\n", mm3(f.tip.x(), f.tip.y(), f.tip.z()).c_str(),
                mm(f.residual_rms).c_str(), mm(f.residual_max).c_str());
  }
  if (a.baseline > 0.0) {
    std::printf("  baseline      %s mm for an advance of %s mm; %.3f deg from the design axis\n", mm(a.baseline).c_str(),
                mm(ax.advance).c_str(), kin::rad_to_deg(a.angle_to_design));
  }
  if (!a.accepted()) return;
  const Vec3 u = in.frf ? Vec3(flange_frf * a.axis) : a.axis;
  std::printf("  axis          (%.6f, %.6f, %.6f) in the DH flange frame, sigma %.3f deg\n", u.x(), u.y(), u.z(),
              kin::rad_to_deg(a.sigma));
}

void print_text(const reg::PivotResult& r, const AxisSolve& ax, const Input& in, const std::string& file, const Mat3& flange_frf,
                const reg::CalibrationLimits& lim) {
  std::printf("pivot calibration: %d poses from %s (%s)\n", r.poses, file.c_str(), in.what.c_str());
  std::printf("  status        %s\n", accepted(r, ax) ? "accepted" : ("REFUSED: " + reason_of(r, ax)).c_str());
  if (!r.warning.empty()) std::printf("  warning       %s\n", r.warning.c_str());
  std::printf("  spread        %.1f deg (need >= %.0f)\n", kin::rad_to_deg(r.geometry.spread), kin::rad_to_deg(lim.min_spread));
  std::printf("  conditioning  %.3f (need >= %.2f)\n", r.geometry.conditioning, lim.min_conditioning);
  if (!solved(r)) return;
  const Vec3 tip_flange = in.frf ? Vec3(flange_frf * r.tip) : r.tip;
  const Vec3 tip_frf = flange_frf.transpose() * tip_flange;
  std::printf("  tip           %s mm in the %s\n", mm3(r.tip.x(), r.tip.y(), r.tip.z()).c_str(),
              in.frf ? "poses' frame (Mecademic's FRF)" : "DH flange frame");
  if (in.frf) {
    std::printf("                %s mm in the DH flange frame (meca500.toml [tool.frame])\n",
                mm3(tip_flange.x(), tip_flange.y(), tip_flange.z()).c_str());
  } else {
    std::printf("                %s mm in Mecademic's FRF (for SetTrf)\n", mm3(tip_frf.x(), tip_frf.y(), tip_frf.z()).c_str());
  }
  std::printf("  divot         %s mm in the base frame\n", mm3(r.divot.x(), r.divot.y(), r.divot.z()).c_str());
  std::printf("  residual      %s mm RMS (limit %s), max %s mm at pose %d (limit %s), per-axis sigma %s mm\n",
              mm(r.residual_rms).c_str(), mm(lim.max_residual_rms, 2).c_str(), mm(r.residual_max).c_str(),
              r.residual_max_pose + 1, mm(lim.max_residual, 2).c_str(), mm(r.sigma).c_str());
  std::printf("  tip 1 sigma   %s mm along its principal axes (limit %s on the worst)\n",
              mm3(r.tip_sigma.x(), r.tip_sigma.y(), r.tip_sigma.z()).c_str(), mm(lim.max_tip_sigma, 2).c_str());
  std::printf("  design        tip %s mm from the design tip (tolerance %s), %s mm off the design shaft line (tolerance %s)\n",
              mm(r.design_distance, 2).c_str(), mm(lim.design_tolerance, 1).c_str(), mm(r.design_line_distance, 2).c_str(),
              mm(lim.design_line_tolerance, 2).c_str());
  std::printf("\n  %4s  %12s  %16s\n", "pose", "residual mm", "leave-one-out mm");
  for (int i = 0; i < r.poses; ++i) {
    const auto k = static_cast<std::size_t>(i);
    std::printf("  %4d  %12.4f  %16.4f%s\n", i + 1, r.residual[k] * 1e3, r.loo[k] * 1e3,
                i == r.outlier ? "  <- stands apart" : "");
  }
  print_axis_text(ax, in, flange_frf);
}

/// The calibration file of an accepted solve: tip and divot as solved, in the DH flange frame
/// (poses in the FRF turned into it), the design axis (no second point) or the two-point axis,
/// with its roll reference; each pose's joints (the records, or the pose IK's for --poses), the
/// second point's as stage "axis" poses.
void write_out(const std::string& path, const reg::PivotResult& solve, const AxisSolve& ax, const Input& in,
               const config::RobotConfig& rc, const reg::DesignTool& design, const Mat3& flange_frf, const cli::Args& a) {
  const Mat3 turn = in.frf ? flange_frf : Mat3::Identity();  // R_flange←poses' frame
  reg::PivotResult r = solve;
  r.tip = turn * r.tip;  // the divot is in the base, the residuals and sigmas do not turn
  reg::CalibrationRecord rec;
  rec.created = utc_now();
  rec.tool = a.value_or("tool-name", "tool");
  rec.tool_id = a.value_or("tool-id", "");
  rec.robot = rc.model;
  rec.robot_serial = a.value_or("robot-serial", "");
  rec.method = "pivot";
  rec.axis_method = ax.asked ? "two-point" : "design";
  if (ax.asked) {
    // The roll reference of the axis in the DH flange frame (the FRF's x projected would be another).
    const Vec3 u = turn * ax.axis.axis;
    reg::set_result(rec, r, u, reg::roll_reference(u), ax.axis.angle_to_design);
  } else {
    reg::set_result(rec, r, design.axis, reg::roll_reference(design.axis), 0.0);
  }
  rec.quality.length_mm = rc.chain.tool.length * 1e3;
  for (int stage = 0; stage < (ax.asked ? 2 : 1); ++stage) {
    for (const JointRow& j : stage ? in.axis_joints : in.joints) {
      reg::CalibrationPoseRecord p;
      for (std::size_t k = 0; k < 6; ++k) p.joints_deg[k] = j.v[k + 1];
      p.stage = stage ? "axis" : "tip";
      // A time since the Unix epoch is the record's own; a relative one says only the order.
      p.time = j.v[0] >= 1e9 ? utc_time(j.v[0]) : rec.created;
      rec.poses.push_back(p);
    }
  }
  reg::write_calibration(path, rec);
}

int plot(const reg::PivotResult& r, const reg::CalibrationLimits& lim, const std::string& dir) {
  cli::Plot p(kTool, "tools/pcnl-register/plot_register.py");
  if (!p.available()) return 2;
  {
    std::ofstream o(p.data_file("pivot.csv"));
    o << "pose,residual_mm,loo_mm,outlier\n";
    for (int i = 0; i < r.poses; ++i) {
      const auto k = static_cast<std::size_t>(i);
      o << i + 1 << ',' << cli::num(r.residual[k] * 1e3) << ',' << cli::num(r.loo[k] * 1e3) << ',' << (i == r.outlier) << '\n';
    }
    std::ofstream l(p.data_file("pivot_limits.csv"));
    l << "rms_mm,max_rms_mm,max_mm,status\n"
      << cli::num(r.residual_rms * 1e3) << ',' << cli::num(lim.max_residual_rms * 1e3) << ',' << cli::num(lim.max_residual * 1e3)
      << ',' << (r.accepted() ? "accepted" : "refused") << '\n';
  }
  if (p.run({"pivot", p.data_dir(), dir}) != cli::Plot::Outcome::drawn) return 2;
  std::fprintf(stderr, "%s: wrote %s/pivot_residuals.png\n", kTool, dir.c_str());
  return 0;
}

}  // namespace

int pivot_cmd(const cli::Args& a) {
  const std::optional<std::string> out = a.value("out");
  // The arguments first (a bad one is named before any file is looked for), then the configs.
  if (!!a.value("poses") == !!a.value("joints")) {
    throw cli::UsageError("pivot: expected exactly one of --poses FILE or --joints FILE");
  }
  if (a.value("pose-frame") && !a.value("poses")) {
    throw cli::UsageError("--pose-frame: only with --poses (joint records give the DH flange frame)");
  }
  const std::string frame = a.value_or("pose-frame", "frf");
  if (frame != "frf" && frame != "flange") throw cli::UsageError("--pose-frame: expected frf or flange, found '" + frame + "'");
  if (!!a.value("axis") != !!a.value("advance-mm")) {
    throw cli::UsageError("--axis FILE2 and --advance-mm D go together: the second point's poses and how far it was advanced");
  }
  AxisSolve ax;
  ax.asked = !!a.value("axis");
  if (ax.asked) ax.advance = a.quantity_or("advance-mm", cli::Dim::length, 0.0, {reg::kMinAxisAdvance, reg::kMaxAxisAdvance});
  const reg::CalibrationLimits lim = reg::load_calibration_limits(cli::config_file(kTool, a, "config", "registration.toml"));
  const config::RobotConfig rc = config::load_robot_config(cli::config_file(kTool, a, "robot", "meca500.toml"));
  const kin::Chain chain(rc.chain);
  const Mat3 flange_frf = flange_from_frf(chain);
  // --poses with --out: each pose's joints by the pose IK, within the default limits.
  const Input in = read_input(a, chain, flange_frf, out && a.value("poses") ? rc.find_limits("default") : nullptr);
  const std::string dir = plot_dir(a);  // made once the input has been read
  const reg::DesignTool design = reg::design_tool(rc.chain.tool);
  const reg::DesignTool design_in_poses = in.frf ? turned(design, flange_frf.transpose()) : design;
  // With a second point the tip's acceptance alone decides the first solve (as pcnld's
  // `calibrate solve`): the design line of §2.2 A does not apply to a measured axis.
  const reg::PivotResult r =
      reg::calibrate_pivot(in.poses, lim, design_in_poses, ax.asked ? reg::AxisMethod::two_point : reg::AxisMethod::design);
  if (ax.asked) {  // as pcnld's `calibrate axis solve` (fsm/system_setup.cpp run_axis_solve)
    ax.far = reg::calibrate_pivot(in.axis_poses, lim, reg::advanced(design_in_poses, ax.advance), reg::AxisMethod::two_point);
    ax.axis = reg::calibrate_axis(r, ax.far, ax.advance, design_in_poses, lim);
  }
  const std::string file = *a.value(a.value("poses") ? "poses" : "joints");
  if (a.flag("json")) {
    print_json(r, ax, in, flange_frf, lim);
  } else {
    print_text(r, ax, in, file, flange_frf, lim);
  }
  if (out) {
    if (accepted(r, ax)) {
      write_out(*out, r, ax, in, rc, design, flange_frf, a);
      std::fprintf(stderr, "%s: wrote %s\n", kTool, out->c_str());
    } else {
      std::fprintf(stderr, "%s: refused: %s not written\n", kTool, out->c_str());
    }
  }
  const int status = accepted(r, ax) ? 0 : 1;
  if (!dir.empty() && plot(r, lim, dir) != 0) return 2;
  return status;
}

}  // namespace pcnl::register_tool
