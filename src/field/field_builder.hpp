// Builds the sampled guidance field on a grid: dense (every kernel point at every node, the
// reference) or cut off (exactly the points whose kernel weighs at least cutoff_weight × the
// largest one at the node). The cut-off asks a k-d tree once per block of 2×2×2 nodes for a
// superset (radius from a lower bound on the block's largest log-weight, per-point σ), then
// scans it per node with SIMD. Parallel over slabs of the grid (src/parallel), with progress
// reported on the calling thread; the caller times the build if it wants to.
//
// The cut-off's error is bounded per node and the build reports the largest bound. With
// ε = cutoff_weight, m the largest log-weight at the node, L = −ln ε, N_X the points left out,
// s_max, σ_max, σ_min the extremes over the points and Δφ the range of φ⁰:
//   |F_cut − F_dense| ≤ N_X · ε · sqrt(2(L − m)) · (2·s_max·σ_max + 4·Δφ·σ_max/σ_min²)   (v = 0)
//   |Ψ_cut − Ψ_dense| ≤ 2 · N_X · ε · d_max
// (the excluded weights shift the normalised weights by at most 2·N_X·ε in total, and an
// excluded point's term w·|∇ log w| is largest at the cut, where it is ε·sqrt(2(L − m))/σ).
#pragma once

#include <functional>
#include <vector>

#include "src/field/field.hpp"

namespace pcnl::field {

struct BuildReport {
  int threads = 0;                   ///< worker threads asked for (0 resolved to every core)
  double force_error_bound = 0.0;    ///< [N] the largest per-node bound (0 for dense)
  double damping_error_bound = 0.0;  ///< [N·s/m]
  double mean_contributions = 0.0;   ///< kernel points summed per node
  double mean_candidates = 0.0;      ///< kernel points examined per node (cut-off)
};

/// e^x for x ≤ 0 (clamped below at −700), relative error < 1e-15: the builder's kernel weight.
double exp_nonpositive(double x) noexcept;

/// Called on the thread that called build_field with the fraction of the grid done (0..1,
/// non-decreasing, ending with 1.0), each time a slab of the grid completes.
using Progress = std::function<void(double)>;

/// Samples the field of `pts` on `grid`; threads = 0 uses every core. Dense when
/// params.cutoff_weight == 0.
FieldGrid build_field(const std::vector<KernelPoint>& pts, const GridSpec& grid, const FieldParams& params, int threads = 0,
                      const Progress& progress = {}, BuildReport* report = nullptr);

}  // namespace pcnl::field
