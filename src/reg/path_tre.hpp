// The predicted TRE along a path (specs/registration.md §3.4, §3.6, §5.2): eq. 46 of Fitzpatrick,
// West & Maurer (1998) evaluated at every sample of the selected path, entry first, with the
// registration's fit-fiducial geometry and its FLE (the estimated one when larger than the
// assumed). What Standby's step guard reads: the worst value, where it lies (the sample and the
// distance along the path from the entry) and the limit. Pure and bounded: one pass over the
// samples, no heap, no I/O; computed when a path or a registration is installed, never in the tick.
#pragma once

#include <cstdint>

#include "src/reg/paired_point.hpp"
#include "src/reg/rigid.hpp"

namespace pcnl::reg {

/// Eq. 46 along a path; `evaluated` false until computed for the path and registration in force.
struct PathTre {
  bool evaluated = false;
  int samples = 0;             ///< points evaluated
  int fiducials = 0;           ///< N, the fit fiducials
  double max = 0.0;            ///< [m] the worst predicted TRE along the path (+inf: collinear fiducials)
  int at_sample = -1;          ///< its sample (0: the entry)
  double at_s = 0.0;           ///< [m] its distance along the path from the entry
  double length = 0.0;         ///< [m] the path's length (entry → last sample)
  double entry = 0.0;          ///< [m] at the entry (the first sample)
  double target = 0.0;         ///< [m] at the last sample
  double fle = 0.0;            ///< [m] what the prediction used: max(assumed, estimated)
  bool fle_estimated = false;  ///< the estimated FLE was larger than the assumed one and was used
  double limit = 0.0;          ///< [m] [registration] max_predicted_tre_mm
  Vec3 last = Vec3::Zero();    ///< [m] the last sample (for the next chord)
  bool exceeds() const { return evaluated && !(max <= limit); }
};

/// The geometry of the fit fiducials carried by t (eq. 46 is invariant under a rigid motion: the
/// prediction at t(r) with the moved geometry equals the one at r), for samples in t's target frame.
FiducialGeometry moved_geometry(const FiducialGeometry& g, const Rigid& t) noexcept;

/// A path not evaluated yet, with FLE max(fle_assumed, fle_estimated) [m] and the limit [m].
PathTre begin_path_tre(const FiducialGeometry& g, double fle_assumed, double fle_estimated, double limit) noexcept;
/// The next sample along the path (in the frame of `g`; the entry first): eq. 46 there, the
/// arc length by the chord from the previous sample.
void add_path_sample(PathTre& p, const FiducialGeometry& g, const Vec3& point) noexcept;
/// Both, for the samples points[0..n). n = 0: not evaluated.
PathTre predicted_tre_along(const FiducialGeometry& g, double fle_assumed, double fle_estimated, double limit,
                            const Vec3* points, int n) noexcept;

/// Why the step is refused ("predicted TRE 2.41 mm at 63.0 mm along the selected path …"), into
/// out (NUL-ended, truncated); "" when the path's TRE is within the limit or not evaluated.
void path_tre_refusal(const PathTre& p, char* out, std::size_t size) noexcept;

}  // namespace pcnl::reg
