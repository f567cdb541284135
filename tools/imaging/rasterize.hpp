// A closed surface mesh → a voxel mask on a Grid3 (specs/imaging-anatomy.md §1.3): a node is
// inside when the ray from it along +i crosses the surface an odd number of times. The grid's
// axes may be oblique to LPS: everything runs in the continuous index space ξ = A⁻¹(p − o), where
// the rays are the lines (j, k) = integers.
//
// Exact and watertight by construction:
// - Fixed point. Each vertex's ξ is rounded once to a multiple of 2⁻¹⁶ voxel (|ξ| ≤ 2²⁰ voxels,
//   else refused); shared vertices round identically, so the surface stays closed, and every
//   predicate below is evaluated exactly in 128-bit integers (no floating-point tie can flip).
//   The rounding moves the surface by ≤ 2⁻¹⁷ voxel (< 0.01 µm at 1 mm).
// - Symbolic perturbation (Simulation-of-Simplicity style, fixed): node n is taken at
//   n + (ε³, ε, ε²), 1 ≫ ε ≫ ε² ≫ ε³ > 0. The perturbed ray (j + ε, k + ε²) passes through no
//   vertex and no edge of any triangle, and the perturbed node lies on no triangle's plane, so
//   each passage through the surface is counted exactly once — no double count at a shared edge
//   or vertex, no gap — and a node exactly on the surface gets one fixed answer. Edge test
//   orient(a, b, q) = D₀ − (b_k − a_k)·ε + (b_j − a_j)·ε²: the first non-zero term decides; a
//   triangle whose projection onto (j, k) has zero area is never crossed; a node on a triangle's
//   plane N·(x − a) = 0 is decided by N_j, then N_k, then N_i.
// - Consequence on axis-aligned faces lying exactly on node planes: a box [a, b] (integers in
//   index space) holds the nodes a ≤ n < b on each axis, i.e. exactly ∏(b − a) of them.
// The mesh's orientation sign does not matter (parity), only that it is closed (read_mesh checks).
#pragma once

#include <cstdint>

#include "src/anatomy/grid.hpp"
#include "src/anatomy/label_volume.hpp"
#include "tools/imaging/mesh.hpp"

namespace pcnl::imaging {

/// Fixed-point scale of ξ: 2¹⁶ steps per voxel; vertices must satisfy |ξ_a| ≤ 2²⁰.
inline constexpr std::int64_t kRasterScale = std::int64_t{1} << 16;
inline constexpr double kRasterMaxIndex = 1048576.0;  // 2²⁰

/// The mask of `mesh` on `grid`: `label` inside, 0 outside; source and fnv1a from the mesh.
/// Throws MeshError for label 0, an empty or singular grid, or a vertex beyond ±2²⁰ voxels.
anatomy::LabelVolume rasterize(const Mesh& mesh, const anatomy::Grid3& grid, std::uint16_t label = 1);

}  // namespace pcnl::imaging
