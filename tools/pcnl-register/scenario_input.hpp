// What pcnl-register's solve, check and predict take from a scenario (src/plan/scenario.hpp):
// its fiducials as the Setup session holds them, and its targets (and entries) as the points
// where the predicted TRE is checked, each with the name that owns the text reg::Names views.
#pragma once

#include <string>
#include <vector>

#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/setup_session.hpp"

namespace pcnl::register_tool {

/// A TargetSet with the names it views (keep the object alive while the set is used; not copyable
/// safely: the views point into `names`).
struct NamedTargets {
  std::vector<std::string> names;
  reg::TargetSet set;
  std::vector<bool> entry;  ///< per point: an entry (else a target)

  NamedTargets() = default;
  NamedTargets(const NamedTargets&) = delete;
  NamedTargets& operator=(const NamedTargets&) = delete;
};

/// The scenario's targets — as pcnld's Setup checks them — and, with `entries`, its entries
/// after them (at most reg::kMaxFiducials points in all; the rest are left out).
void scenario_targets(const plan::Scenario& s, bool entries, NamedTargets& out);

/// The predicted TRE (eq. 46) along a path's B-spline (scenario frame), at `n` samples uniform in u.
struct PathTre {
  std::vector<reg::Vec3> points;  ///< [m] the samples, entry first
  std::vector<double> s;          ///< [m] arc length from the entry (chords)
  std::vector<double> tre;        ///< [m]
  int worst = -1;                 ///< index of the largest
  double max() const { return worst >= 0 ? tre[static_cast<std::size_t>(worst)] : 0.0; }
};
PathTre path_tre(const reg::FiducialGeometry& g, double fle, const std::vector<reg::Vec3>& control, int n = 200);

/// The scenario's fiducials as pcnld's Setup session holds them (fsm/system_setup.cpp).
std::vector<reg::SessionFiducial> session_fiducials(const plan::Scenario& s);

}  // namespace pcnl::register_tool
