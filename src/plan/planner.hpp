// The planner end to end: NSGA-II on the path problem, the Pareto set as candidates with the
// figures a surgeon reads, the choice among them (knee, weights, extremes, by index), the path
// and Pareto files, and the reach check against the Meca500 with its tool.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "src/kinematics/rcm_ik.hpp"
#include "src/plan/path_problem.hpp"

namespace pcnl::plan {

struct Candidate {
  std::vector<double> x;                    ///< decision variables
  std::array<double, kPathObjectives> f{};  ///< objectives as optimised (sparse samples)
  PathMetrics m;                            ///< re-checked densely
  std::vector<Vec3> control;                ///< E, P1..Pm, G [m]
};

struct PlanResult {
  std::string entry_name;  ///< the scenario's entry, or "free" (chosen on the skin patch)
  std::string target_name;
  std::vector<Candidate> front;  ///< feasible, non-dominated, distinct; sorted by length
  long evaluations = 0;
  double seconds = 0;  ///< [s] the run time, set by the caller that timed plan() (pareto.toml records it)
  int generations = 0, population = 0;
  double hypervolume = 0;  ///< of the front normalised to its own ranges, reference 1.1 per axis
  /// When nothing is feasible: the constraint values of the least-violating path (> 0 is
  /// violated, in mm, degrees or fractions of κ_max; see path_problem.hpp).
  std::array<double, kPathConstraints> least_violation{};
};

/// entry < 0: free entry on the skin patch. Throws std::invalid_argument for bad indices.
PlanResult plan(const Scenario& s, int entry, int target, const PlannerSettings& settings, int threads,
                const std::function<void(int, int)>& progress = {});

enum class PickMode { knee, weights, safest, shortest, index };

/// The chosen candidate's index. Objectives are normalised over the front (min → 0, max → 1):
/// knee = nearest the ideal point; weights = least Σ wₖ·f̂ₖ; safest = largest closest
/// approach; shortest = least length; index = `index`. Throws std::invalid_argument for an
/// empty front, an index out of range or negative/all-zero weights.
int pick(const std::vector<Candidate>& front, PickMode mode, const std::array<double, kPathObjectives>& weights = {},
         int index = 0);

/// The path the controller loads.
struct PlannedPath {
  std::string scenario, scenario_file, scenario_hash;
  std::string entry, target, tool, pick;
  int candidate = 0;
  std::vector<Vec3> control;  ///< E, P1..Pm, G [m]
  PathMetrics m;
};

/// Writes the chosen path / the whole Pareto set as TOML (read back by load_path_file /
/// load_pareto_file). Throws std::runtime_error on I/O.
void write_path_file(const std::string& file, const Scenario& s, const PlanResult& r, int chosen, const std::string& pick_text);
void write_pareto_file(const std::string& file, const Scenario& s, const PlanResult& r, int chosen);

/// Reads a path file and re-checks it, never trusting it (path_file.cpp): it belongs to `s`
/// (same hash), is well formed, every number is in its range, every stored figure equals the one recomputed from its control
/// points by the planner's own code (PathProblem::metrics_of), and the recomputed path meets
/// every constraint (clearance with margins, curvature, entry stretch and angle, under the skin,
/// calyx approach). Throws config::ConfigError naming the file, line and key otherwise (for a
/// figure: stored and recomputed values). The returned metrics are the recomputed ones.
PlannedPath load_path_file(const std::string& file, const Scenario& s);

/// A Pareto file read back: its header and every candidate (load_pareto_file).
struct ParetoSet {
  std::string scenario, scenario_file, scenario_hash, tool;
  int chosen = 0;  ///< the candidate pcnl-plan wrote to path.toml beside it
  /// entry, target, the run's figures, and the front in file order: each candidate's control
  /// points and its recomputed metrics (x and f, not stored, are empty). write_path_file(…, i, …)
  /// writes candidate i's path file as pcnl-plan plan would have.
  PlanResult result;
};

/// Reads a Pareto file (write_pareto_file) and re-checks it like load_path_file: it belongs to
/// `s` (same hash), every number is in its range, the candidates are indexed 0, 1, … in order,
/// and each candidate is re-checked as a path file's is (same code): a stored figure that
/// disagrees with the recomputed one, or a violated constraint, refuses the whole file with
/// "candidate N: key: stored …, recomputed …" at the key's file:line:col (config::ConfigError).
ParetoSet load_pareto_file(const std::string& file, const Scenario& s);

/// Whether the arm reaches each tip with the shaft through `entry` (cold IK). Returns the
/// index of the first tip it cannot reach, or -1; `why` gets the IK's reason.
int first_unreachable(const kin::RcmIk& ik, const Vec3& entry, const std::vector<Vec3>& tips, std::string* why = nullptr);

/// `n` points along a path's B-spline, uniformly in u (for the reach check and plots).
std::vector<Vec3> sample_path(const std::vector<Vec3>& control, int n);

}  // namespace pcnl::plan
