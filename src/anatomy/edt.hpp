// The exact Euclidean distance transform of specs/imaging-anatomy.md §4.1: Felzenszwalb &
// Huttenlocher's separable squared EDT (Theory of Computing 8 (2012) 415–428), one pass per
// axis, each a lower envelope of parabolas rooted at the finite samples (infinite samples are
// skipped, never ∞ − ∞). Anisotropic grids run in double (brute force to 1e-12 relative);
// isotropic grids run in integers (voxel², intersections compared by cross-multiplication:
// bit-exact), then scaled by h². The y and z passes gather 16 neighbouring x columns into a
// tile; the work is split over the workers of src/parallel/ by disjoint rows, with per-worker
// scratch rows only (results do not depend on the thread count).
//
// O = centres of the voxels whose mask value is non-zero, B = the others; for node v
//   d_O(v) = min_{c∈O} ‖v − c‖,  d_B(v) = min_{c∈B} ‖v − c‖,  φ(v) = d_O(v) − d_B(v)
// in millimetres of the grid (> 0 outside, < 0 inside: ITK's sign), clamped to ±clamp_mm.
// Every refusal (an empty set, a mask of the wrong size, a bad ROI or clamp) is a caller error:
// EdtError, nothing computed.
#pragma once

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "src/anatomy/grid.hpp"

namespace pcnl::anatomy {

/// Voxels per axis (the integer path's voxel² then stays below 2³¹; the SDF file's limit too).
inline constexpr int kMaxEdtDim = 1024;

/// Which arithmetic ran (stored in the SDF file's header, §4.4).
enum class EdtAlgorithm : std::uint32_t {
  felzenszwalb_double = 1,   ///< anisotropic spacing: double
  felzenszwalb_integer = 2,  ///< isotropic spacing: integer voxel², × h² at the end
};

/// The arithmetic signed_distance picks for a grid: integers when the three spacings are equal.
EdtAlgorithm edt_algorithm_for(const Grid3& grid);

class EdtError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct EdtOptions {
  int threads = 2;  ///< workers (src/parallel/): ≤ 0 every core
  /// [mm] D_max: values are clamped to ±clamp_mm (∞: no clamp; required finite for a ROI).
  double clamp_mm = std::numeric_limits<double>::infinity();
};

/// Squared distance [mm²] from every node to the nearest node whose mask value is non-zero
/// (`to_nonzero`) or zero (otherwise); +∞ where that set is empty. mask: grid.voxels() values,
/// i fastest. Throws EdtError for a mask of the wrong size or an empty grid.
std::vector<double> squared_distance(const Grid3& grid, const std::vector<std::uint8_t>& mask, bool to_nonzero,
                                     const EdtOptions& options = {});

struct SignedDistance {
  Grid3 grid;               ///< the grid of `phi`: the input grid, or the ROI's crop of it
  std::vector<double> phi;  ///< [mm] φ = d_O − d_B, clamped to ±clamp_mm, i fastest
  EdtAlgorithm algorithm = EdtAlgorithm::felzenszwalb_double;
  double clamp_mm = std::numeric_limits<double>::infinity();
};

/// φ on the whole grid. Refused (EdtError): a mask with no non-zero voxel (the label is
/// absent: its field would be +∞), a mask of the wrong size, clamp_mm ≤ 0 or NaN. A full mask
/// gives φ = −∞ (−clamp_mm when clamped): B is empty.
SignedDistance signed_distance(const Grid3& grid, const std::vector<std::uint8_t>& mask, const EdtOptions& options = {});

/// An index-aligned region of interest: voxels lo … lo + size − 1 of the grid.
struct Roi {
  Index3 lo{0, 0, 0};
  Index3 size{0, 0, 0};
};

/// φ on the ROI only (grid = grid.crop(roi.lo, roi.size)), computed on the ROI grown by
/// ⌈clamp_mm / h_a⌉ voxels per axis (cut at the volume's faces): equal to the whole volume's
/// clamped φ inside the ROI, since a voxel farther out than D_max on some axis cannot be nearer
/// than D_max to a ROI node. Refused (EdtError) as signed_distance, and for an infinite clamp or
/// a ROI that is empty or leaves the grid.
SignedDistance signed_distance_roi(const Grid3& grid, const std::vector<std::uint8_t>& mask, const Roi& roi,
                                   const EdtOptions& options);

}  // namespace pcnl::anatomy
