// pcnl-ik: check the kinematics of a tool mount. Forward kinematics of joint sets, the
// RCM-constrained inverse kinematics of tip/entry targets, a CSV batch mode on stdin for both,
// and a tracking demo (what `make run` shows until the controller exists).
#include <cstdio>
#include <iostream>
#include <string>

#include "src/config/robot_config.hpp"
#include "tools/common/cli.hpp"
#include "tools/pcnl-ik/ik_tool.hpp"

namespace {

const char* kUsage = R"(pcnl-ik — forward and RCM-constrained inverse kinematics of the Meca500 and its tool

usage:
  pcnl-ik fk   --joints q1,q2,q3,q4,q5,q6 [--depth l]
  pcnl-ik ik   --tip x,y,z --entry x,y,z [--seed q1,...,q6]      base frame
  pcnl-ik fk   --batch  < joints.csv     rows: q1,...,q6[,depth]
  pcnl-ik ik   --batch  < targets.csv    rows: tx,ty,tz,ex,ey,ez[,q1,...,q6]
  pcnl-ik demo [--speed 20] [--rate-hz 1000] [--sweep 80]
                                    insert 40 mm, sweep the tip sideways about the
                                    entry point, retract; every limit set. --speed V
                                    0.1 to 500 mm/s (default 20 mm/s), --sweep W 0 to
                                    200 mm (default 80 mm); --speed-mm-s and --sweep-mm
                                    are their older names

units: lengths are millimetres, angles degrees and speeds mm/s: a bare number is mm, deg or
mm/s. Any value (options and batch rows) may carry a unit suffix: 12mm, 0.012m, 90deg, 1.5rad,
20mm/s, 0.02m/s.
  --m               bare lengths are metres (speeds m/s) instead
  --rad             bare angles are radians instead
  --mm, --deg       the defaults, stated
Ranges: coordinates within +-1000 mm, joints within +-360 deg, depth 0 to the tool length.
The text output is in mm and deg; JSON and batch CSV output are SI, the unit in each key's
name (joints_rad, depth_m, tip_m, tip_error_m, ...).

options (all subcommands):
  --config FILE     robot config (default meca500.toml by the search order below)
  --limits NAME     joint-limit set from the config: default | modified (default: default)
  --json            fk/ik: print one JSON object (keys status, joints_rad, depth_m, flange_m,
                    flange_rotation (3x3 row-major), tip_m, shaft_point_m, tip_error_m,
                    rcm_error_m, ...; an unsolved ik has status, reason and why, and no
                    joints, pose or errors)
  -h, --help        this text

ik: without --seed the solve is cold (mid-range seed, then the config's other seeds); with
--seed it is warm-started from those joints. Batch ik rows without a seed warm-start from the
previous row's solution, like the control loop. The shaft point of an ik target is the entry
point; the insertion depth is |tip - entry|.

An ik that does not solve says so and why (the IK status and reason), and prints the
target but no joints, pose or errors (batch: those fields are empty).

exit status: 0 ok (ik: converged or degraded), 1 ik not solved, 2 bad usage or config.

examples:
  pcnl-ik fk --joints 0,0,0,0,90,0 --depth 20
  pcnl-ik fk --joints 0,0,0,0,1.5708rad,0 --depth 0.02m
  pcnl-ik ik --tip 190,50,200 --entry 190,50,230 --json
  pcnl-ik ik --limits modified --tip 190,50,200 --entry 190,50,230
  echo 0.1,0.2,0.3,0,0.5,0,0.03 | pcnl-ik fk --batch --rad --m
)";

}  // namespace

int main(int argc, char** argv) {
  using namespace pcnl;
  if (argc < 2) {
    std::fputs(pcnl::cli::with_config_help(kUsage).c_str(), stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  if (cmd == "-h" || cmd == "--help" || cmd == "help") {
    std::fputs(cli::with_config_help(kUsage).c_str(), stdout);
    return 0;
  }
  try {
    const cli::Args args(
        argc, argv, 2,
        {"config", "limits", "joints", "depth", "tip", "entry", "seed", "speed", "speed-mm-s", "rate-hz", "sweep", "sweep-mm"},
        {"json", "batch", "help", "mm", "m", "deg", "rad"});
    if (args.flag("help")) {
      std::fputs(cli::with_config_help(kUsage).c_str(), stdout);
      return 0;
    }
    const config::RobotConfig cfg = config::load_robot_config(cli::config_file("pcnl-ik", args, "config", "meca500.toml"));
    const std::string limits_name = args.value_or("limits", "default");
    const kin::JointLimits* limits = cfg.find_limits(limits_name);
    if (!limits) {
      throw cli::UsageError("--limits: no set '" + limits_name + "' in " + cfg.file + "; expected one of: " + cfg.limit_names());
    }
    const tools::IkTool tool(cfg, *limits, limits_name, args.flag("json"));
    if (cmd == "fk") return args.flag("batch") ? tool.fk_batch(std::cin, args) : tool.fk(args);
    if (cmd == "ik") return args.flag("batch") ? tool.ik_batch(std::cin, args) : tool.ik(args);
    if (cmd == "demo") return tool.demo(args);
    throw cli::UsageError("unknown subcommand '" + cmd + "'; expected fk, ik or demo");
  } catch (const cli::UsageError& e) {
    std::fprintf(stderr, "pcnl-ik: %s\n(see pcnl-ik --help)\n", e.what());
    return 2;
  } catch (const std::exception& e) {  // a config error, or a config file found nowhere
    std::fprintf(stderr, "pcnl-ik: %s\n", e.what());
    return 2;
  }
}
