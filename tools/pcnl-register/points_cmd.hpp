// `pcnl-register points`: the offline paired-point registration image → robot
// (specs/registration.md §3) from two CSV files of named points — the fiducials in the image
// and where the calibrated tip touched them — matched by name. Solved by reg::register_points
// with the [registration] limits of registration.toml; reports R and t (robot = R·image + t, in
// the image file's own coordinates), the FRE per fiducial, leave-one-out, the estimated FLE and
// the predicted TRE (Fitzpatrick, West & Maurer 1998, eq. 46) at --target for the given FLE; plots
// the per-fiducial figures and the predicted TRE on two orthogonal planes through the target.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "src/reg/paired_point.hpp"
#include "tools/common/cli.hpp"
#include "tools/pcnl-register/report.hpp"

namespace pcnl::register_tool {

/// Exit status: 0 accepted (a warning allowed), 1 refused, 2 bad input (thrown).
int points_cmd(const cli::Args& a);

/// The figures beside the library's result that the output and the plots show (points, solve).
struct Figures {
  double fle = 0.0;  ///< [m] the given FLE (--fle-mm, else fle_assumed)
  bool has_target = false;
  reg::Vec3 target = reg::Vec3::Zero();  ///< [m] image frame; the centroid without a target
  double tre = 0.0;                      ///< [m] eq. 46 at the target for `fle`
  std::vector<double> fre_expected;      ///< [m] √(FLE² − TRE²(x_k)): FWM's expected residual of each fiducial
};
Figures figures(const reg::PairedPointResult& r, const reg::FiducialSet& f, double fle, const std::optional<reg::Vec3>& target);

/// What the JSON's status, reason and warning say.
struct Verdict {
  bool accepted = false;
  std::string reason;   ///< when refused
  std::string warning;  ///< "" for none
};
/// The registration's own (refused, or accepted with its warning).
Verdict verdict(const reg::PairedPointResult& r);

/// The JSON of a registration (status, reason, rotation, translation_mm, fre_rms_mm, fre_mm,
/// loo_mm, outlier, tre_expected_mm, …), for the caller to extend and print.
Json points_json(const reg::PairedPointResult& r, const reg::FiducialSet& f, const Figures& g, const Verdict& v);
/// The table of a registration under `title`.
void print_points_text(const reg::PairedPointResult& r, const reg::FiducialSet& f, const Figures& g, const std::string& title);

}  // namespace pcnl::register_tool
