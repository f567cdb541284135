// pcnl-register: the offline tool calibration and image-to-robot registration of
// specs/registration.md §7 from recorded data — the same library code the console's setup steps
// run (src/reg: pivot, paired_point, setup_session, chain and the calibration and registration
// files) — the chain check of the files, the predicted TRE of a scenario's fiducials, and the
// Monte Carlo check of the predicted-TRE formula.
#include <cstdio>
#include <string>
#include <vector>

#include "tools/common/cli.hpp"
#include "tools/pcnl-register/check_cmd.hpp"
#include "tools/pcnl-register/montecarlo.hpp"
#include "tools/pcnl-register/pivot_cmd.hpp"
#include "tools/pcnl-register/points_cmd.hpp"
#include "tools/pcnl-register/predict_cmd.hpp"
#include "tools/pcnl-register/solve_cmd.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(pcnl-register — tool calibration and image-to-robot registration from recorded data

usage:
  pcnl-register pivot --poses FILE [--axis FILE2 --advance-mm D] [--pose-frame frf|flange]
                      [--out cal.toml] [--tool-name NAME] [--tool-id ID] [--robot-serial SN]
                      [--json] [--plot DIR] [--config registration.toml] [--robot meca500.toml]
  pcnl-register pivot --joints FILE [--axis FILE2 --advance-mm D] [--out cal.toml]
                      [--tool-name NAME] [--tool-id ID] [--robot-serial SN] [--json] [--plot DIR]
                      [--config FILE] [--robot FILE]
  pcnl-register points --image FILE --robot FILE [--target x,y,z] [--fle-mm F] [--json]
                       [--plot DIR] [--config registration.toml]
  pcnl-register solve --scenario S.toml --calibration cal.toml --touches touches.csv
                      [--out reg.toml] [--json] [--robot meca500.toml] [--config FILE]
  pcnl-register check reg.toml --scenario S.toml --calibration cal.toml --path path.toml
                      [--tool-id ID] [--robot-serial SN] [--json] [--config FILE]
  pcnl-register predict --scenario S.toml [--fle-mm 0.5] [--choose K] [--path path.toml]
                        [--plot DIR] [--json] [--config FILE]
  pcnl-register montecarlo [--scenario S.toml | --fiducials N] [--trials 1000] [--fle-mm 0.3]
                           [--seed 1] [--json]
                           [--plot DIR]

pivot: the tip of the tool on the flange and the divot in the base from N >= 4 still poses with
  the tip held in one divot (the "4-point TCP"), by least squares, with the acceptance of
  [calibration] in registration.toml (poses, spread, conditioning, residuals, tip sigma, the
  design tool of meca500.toml within design_tolerance_mm and, the axis being the design one,
  design_line_tolerance_mm of its shaft line).
  --poses FILE   CSV, header x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg: one flange pose per
                 row as the Meca500 reports it (GetRtCartPos: mobile XYZ Euler angles,
                 R = Rx(alpha)·Ry(beta)·Rz(gamma)), in Mecademic's flange frame FRF
                 (--pose-frame frf, the default) or already in the DH flange frame 6 of
                 meca500.toml (--pose-frame flange). The tip is reported in the poses' frame
                 (tip_in_flange_mm, tip_frame says which) and in both flange frames
                 (tip_in_dh_flange_mm: what meca500.toml [tool.frame] and the calibration file
                 hold; tip_in_frf_mm: what SetTrf takes). R_flange<-FRF is derived from the
                 zero check pose (all joints 0: (190, 0, 308) mm, (0, 90, 0) deg) and the
                 configured chain: Rz(180 deg) for the shipped table.
  --joints FILE  CSV, header time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg: one still pose
                 per row (joints averaged while still); the flange pose by FK of the robot
                 config's DH chain, so the tip is in the DH flange frame. time_s is seconds
                 since the Unix epoch (UTC), or any relative time (the file then gives each
                 pose the file's creation time).
  --axis FILE2   the shaft axis by the two-point method (specs/registration.md §2.2 B): FILE2
                 holds a second pivot set, in FILE's form, after the needle was slid D mm
                 through its clamp (or an extension cap of length D fitted); the axis is
                 u = (t_far - t_near)/|t_far - t_near|, accepted when the baseline is within
                 axis_baseline_tolerance_mm of D, its sigma below max_axis_sigma_deg and it lies
                 within design_axis_tolerance_deg of the design axis (as pcnld's `calibrate axis
                 solve`). Without it the axis is the design one and the tip must lie on the
                 design shaft line (design_line_tolerance_mm).
  --advance-mm D the measured advance of the second point, 20 to 50 mm (with --axis only)
  --out FILE     with an accepted solve: write the calibration file (format
                 pcnl-tool-calibration, created now, UTC; tip, divot and the design or two-point
                 axis in the DH flange frame, the quality figures, each pose's joints, stage
                 "tip" or "axis"; hashed), the file pcnld's `calibrate use FILE` takes. With
                 --poses each pose's joints come from a 6-DoF pose IK of the robot config's
                 chain (damped least squares from the zero joints, then other seeds; to 1e-9 m
                 and 1e-9 rad, within its default limits); a pose without one is refused
                 (exit 2, naming the file's line).
  Output: tip and divot [mm], RMS and worst residual [mm], per-axis sigma, spread [deg],
  conditioning, the tip's 1 sigma along its principal axes, distance from the design, each
  pose's residual and leave-one-out deviation, the pose standing apart (or none).

points: the rigid transform image -> robot from fiducials touched with the calibrated tip, with
  the acceptance of [registration] in registration.toml (configuration, pair distances, mirror,
  FRE, leave-one-out, predicted TRE at the target).
  --image FILE, --robot FILE
                 CSV, header name,x_mm,y_mm,z_mm: the fiducials in the image frame and where the
                 tip touched them in the robot's base frame, matched by name (each name in both
                 files, once; 4 to 16 fiducials). The image coordinates are used as the file has
                 them: R and t map that frame (LPS or RAS, whichever the file is in) to the base.
  --target x,y,z the point (image frame, mm) where the expected TRE is predicted (default: the
                 fiducials' centroid) and checked against max_predicted_tre_mm
  --fle-mm F     the fiducial localisation error, RMS 3-D, in [0, 10] mm (default
                 fle_assumed_mm of registration.toml); the predictions use max(F, FLE estimated
                 from the FRE) for the guard, F itself for tre_expected_mm
  Output: R (row-major) and t [mm] with robot = R·image + t, FRE per fiducial and RMS, each
  fiducial's expected residual sqrt(FLE^2 - TRE^2(x_k)), leave-one-out error and its
  expectation (N >= 5), the outlier named, FLE estimated, the expected TRE (Fitzpatrick, West &
  Maurer 1998, eq. 46) at the target, a warning when the fiducials are nearly coplanar.

solve: pcnld's `register touch`, `register solve` and `register verify` from recorded touches,
  by the same code (a Setup session with the calibration installed).
  --scenario S   the scenario: its [[fiducial]] tables (image positions, role fit or check) and
                 its targets, where the predicted TRE is checked
  --calibration  a calibration file (pivot --out, or pcnld's): the tool on the flange; refused
                 as pcnld's `calibrate use` refuses it (dated ahead, older than max_age_days)
  --touches FILE CSV, header fiducial,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg: one touch per
                 row, the averaged still joints; the robot point is the calibrated tip by FK of
                 the robot config's chain. Fit fiducials go into the fit; every check fiducial
                 touched is verified (error <= max_check_error_mm).
  --out FILE     an accepted solve: write the registration file (format pcnl-registration; the
                 scenario's and the calibration's hashes, T_base<-image, the quality figures,
                 every touch; verified when a check fiducial passed, else not verified, which
                 pcnld's `register use` refuses)
  Output: the figures of `points` (rotation, translation_mm, fre_mm, loo_mm, outlier, ...),
  predicted_tre_mm at each target, checks, check_error_mm, verified, the hashes.

check: the chain pcnld checks before the procedure (specs/registration.md §5.4): calibration for
  the tool and robot (--tool-id, --robot-serial; default: the calibration's own), not too old;
  the registration's calibration_hash and scenario_hash equal the files' hashes, created after
  the calibration, verified and not older than max_age_min; the path planned for the same
  scenario. Then the predicted TRE (eq. 46: the registration's fit fiducials, FLE =
  max(fle_assumed, fle_estimated)) at 200 samples along the path, against max_predicted_tre_mm.
  Exit 0 "chain ok" with the hashes; 1 naming the link that does not hold with both values, or
  where along the path the TRE exceeds the limit; 2 when a file does not load (its own hash
  included).

predict: the predicted TRE (eq. 46) at each target and entry of the scenario from its fit
  fiducials before anything is touched, for --fle-mm (default fle_assumed_mm), with the
  configuration checks of the registration (spacing, spread, collinear, nearly coplanar);
  refused when the worst exceeds max_predicted_tre_mm (at the targets, the entries and, with
  --path, along the path).
  --choose K     use K of the fit fiducials (min_fiducials to all of them), picked greedily: the
                 three with the least worst TRE over the targets (exhaustively), then one at a
                 time the one that lowers it most
  --path FILE    a path of the scenario (pcnl-plan): the predicted TRE along it too
  --plot DIR     predict_tre_target<k>.png: the predicted TRE map (mm, colour and contours) on
                 the x-y and x-z planes through target k with the fiducials (used, left out,
                 check) and the path; predict_tre_path.png with --path: the TRE along it

montecarlo: simulated registrations (a uniformly random true pose per trial, isotropic touch
  noise of 3-D RMS FLE): the expected TRE (eq. 46) against the observed RMS TRE at the target
  (0, 0, -80) mm and at two off-centre points, the RMS FRE against sqrt(1 - 2/N)·FLE, and
  Pearson rho(FRE, TRE). Layouts: the check-value layout of specs/registration.md §3.4 (N = 6)
  and a spread layout (box corners, the first four a tetrahedron) of N = 4, 6 and 8; with
  --fiducials N (4 to 16) the spread layout of N alone; with --scenario S.toml the scenario's
  fit fiducials, compared at its targets and entries (the first target is the one of rho,
  the histogram and the scatter). Each ratio must agree within 20 % and
  |rho| stay below max(0.1, 3/sqrt(trials)). Seeded and deterministic (layout k uses seed + k).
  --trials T (10 to 10^7, default 1000), --fle-mm F (default 0.3), --seed S (default 1).

options:
  --json         one JSON object on stdout instead of the table (lengths in mm, angles in deg,
                 the unit in each key; status "accepted" or "refused" with the reason)
  --plot DIR     PNG plots into DIR (made if missing; python3 with matplotlib):
                 pivot: pivot_residuals.png (residual and leave-one-out per pose, the limits);
                 points: fiducials.png (residual, leave-one-out, expected band per fiducial),
                 tre_map.png (predicted TRE on the x-y and x-z planes through the target, with
                 the fiducials); montecarlo: mc_tre_histogram.png (TRE at the target against
                 the prediction), mc_fre_tre.png (FRE against TRE)
  --config FILE  the acceptance limits (default registration.toml by the search order below)
  --robot FILE   pivot: the robot config (default meca500.toml by the search order below);
                 points: the touched fiducials (required)
  -h, --help     this text

exit status: 0 accepted (warnings allowed), for check "chain ok", for montecarlo every figure
agrees; 1 refused (the text or JSON says why), a link of the chain that does not hold, or a
Monte Carlo figure disagrees; 2 bad input: a bad argument or
option, a missing file, a bad CSV (named file:line:column), a value out of range.

examples:
  pcnl-register pivot --poses poses.csv
  pcnl-register pivot --joints joints.csv --out out/cal.toml --tool-name needle --json
  pcnl-register points --image image.csv --robot robot.csv --target 0,0,-80 --fle-mm 0.3
  pcnl-register points --image image.csv --robot robot.csv --json --plot out/reg
  pcnl-register pivot --joints near.csv --axis far.csv --advance-mm 40 --out out/cal.toml
  pcnl-register solve --scenario config/scenarios/phantom.toml --calibration out/cal.toml \
                      --touches touches.csv --out out/reg.toml --json
  pcnl-register check out/reg.toml --scenario config/scenarios/phantom.toml \
                      --calibration out/cal.toml --path out/phantom/path.toml
  pcnl-register predict --scenario config/scenarios/phantom.toml --fle-mm 0.5 --choose 4 \
                        --path out/phantom/path.toml --plot out/predict
  pcnl-register montecarlo --trials 1000 --fle-mm 0.3 --seed 1 --plot out/mc
  pcnl-register montecarlo --scenario config/scenarios/patient.toml --fle-mm 0.5
)";

}  // namespace

int main(int argc, char** argv) {
  return cli::run_main("pcnl-register", cli::with_config_help(kUsage).c_str(), argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    const std::vector<std::string> flags = {"json"};
    // Bad input (InputError, a config's ConfigError) reaches run_main: "pcnl-register: …", status 2.
    if (cmd == "pivot") {
      return register_tool::pivot_cmd(cli::Args(
          argc, argv, 2,
          {"poses", "joints", "axis", "advance-mm", "pose-frame", "out", "config", "robot", "plot", "tool-name", "tool-id",
           "robot-serial"},
          flags));
    }
    if (cmd == "points") {
      return register_tool::points_cmd(cli::Args(argc, argv, 2, {"image", "robot", "target", "fle-mm", "config", "plot"}, flags));
    }
    if (cmd == "montecarlo") {
      return register_tool::montecarlo_cmd(cli::Args(argc, argv, 2, {"trials", "fle-mm", "seed", "fiducials", "scenario", "plot"}, flags));
    }
    if (cmd == "solve") {
      return register_tool::solve_cmd(
          cli::Args(argc, argv, 2, {"scenario", "calibration", "touches", "out", "robot", "config"}, flags));
    }
    if (cmd == "check") {
      // The registration file first, then the options.
      if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) throw cli::UsageError("check: expected the registration file first (check reg.toml --scenario …)");
      return register_tool::check_cmd(
          argv[2], cli::Args(argc, argv, 3, {"scenario", "calibration", "path", "config", "tool-id", "robot-serial"}, flags));
    }
    if (cmd == "predict") {
      return register_tool::predict_cmd(cli::Args(argc, argv, 2, {"scenario", "fle-mm", "choose", "path", "plot", "config"}, flags));
    }
    throw cli::UsageError("unknown subcommand '" + cmd + "'; expected pivot, points, solve, check, predict or montecarlo");
  });
}
