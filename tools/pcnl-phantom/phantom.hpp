// pcnl-phantom's generator (specs/imaging-anatomy.md §5): the anatomy point-sampled at the
// voxel centres of a grid (two threads over z slabs), then the files — labelmaps (NRRD,
// .seg.nrrd plain and 2-layer, NIfTI-1 .nii.gz, NIfTI-2 .nii), STL of the analytic kidney, ribs
// and colon, truth.json and the planning scenario phantom.toml. Same options, same bytes.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "src/anatomy/label_volume.hpp"
#include "tools/pcnl-phantom/anatomy.hpp"

namespace pcnl::phantom {

enum class Variant { standard, mm1, aniso, oblique, custom };

struct Options {
  std::string out;                      ///< the output folder (created)
  bool nrrd = true, nifti = true;       ///< --format nrrd | nifti | all
  std::uint64_t seed = 0;
  Variant variant = Variant::standard;
  double voxel_mm = 0.8;                ///< Variant::custom and oblique: isotropic spacing
  bool retrorenal = false;
  std::optional<double> fat_mm, skin_calyx_mm;
  int threads = 2;
  std::function<void(double)> progress; ///< fraction sampled (optional)
};

/// "default", "1mm", "aniso", "oblique" or "voxel-H".
std::string variant_name(const Options& o);

/// The grid of a variant (LPS; §5: 250³ × 0.8 mm, first centre (−169.6, −79.6, −119.6), …).
anatomy::Grid3 variant_grid(const Options& o);

struct Result {
  anatomy::LabelVolume labels;          ///< plain labelmap (values of the table)
  std::vector<std::string> files;       ///< written, in order
  double fat_mm = 0, skin_calyx_mm = 0;
  bool skin_inside_box = true;          ///< the back's and right flank's skin inside the box
  double sample_seconds = 0, write_seconds = 0;
};

/// Samples and writes everything; throws std::runtime_error (or the writers' errors) naming
/// the file on failure.
Result generate(const Options& o);

/// A connected component (26-connectivity) of one label value.
struct Component {
  std::size_t voxels = 0;
  Vec3 centroid = Vec3::Zero();  ///< mean of the voxel centres, LPS mm
  std::size_t seed = 0;          ///< one voxel of it (linear index)
  std::int32_t id = 0;           ///< order found
};

/// The components of `value` in a plain labelmap, largest first (ties: the order found, i.e.
/// by linear index); mark[n] = the rank of voxel n's component, −1 elsewhere.
std::vector<Component> components(const anatomy::LabelVolume& v, std::uint16_t value, std::vector<std::int32_t>& mark);

/// The labelmap alone (no files): for tests and the benchmark.
anatomy::LabelVolume sample(const Anatomy& a, const anatomy::Grid3& g, int threads,
                            const std::function<void(double)>& progress, std::vector<std::uint16_t>* under_stone = nullptr);

}  // namespace pcnl::phantom
