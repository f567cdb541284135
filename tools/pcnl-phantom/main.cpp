// pcnl-phantom: the synthetic right-kidney patient of specs/imaging-anatomy.md §5 — labelmaps,
// surfaces, analytic truth and a planning scenario in the image frame.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "tools/common/cli.hpp"
#include "tools/pcnl-phantom/phantom.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(pcnl-phantom — the synthetic right-kidney patient (specs/imaging-anatomy.md §5)

usage:
  pcnl-phantom --out DIR [--format nrrd|nifti|all] [--seed S]
               [--voxel-mm H | --variant default|1mm|aniso|oblique] [--retrorenal]
               [--fat-mm F | --skin-calyx-mm D] [--threads N]

A prone patient in LPS millimetres (anatomy origin: the L1 vertebral body's centre): skin, fat,
muscle, the right kidney (cortex, medulla, sinus fat; 15° coronal, 10° sagittal, hilum turned
40° anteriorly), pelvis and ureter, six calyces (infundibula and cups), three stones (12 mm in
the lower posterior calyx, 8 mm in the pelvis, a branched one), ribs 11 and 12, vertebrae
T11-L3, liver, colon, aorta, IVC, renal artery (behind the IVC) and vein, the lung's lower lobe
and the posterior pleural recess. The same options give the same bytes.

options:
  --out DIR         the output folder (created if missing)
  --format F        nrrd, nifti or all [all]
  --seed S          0 (the nominal anatomy of the spec's table) or another whole number up to
                    2^63 - 1: the parameters jittered within plausible ranges [0]
  --variant V       default: 250^3 voxels of 0.8 mm aligned with LPS, first centre
                    (-169.6, -79.6, -119.6); 1mm: 200^3 x 1 mm; aniso: 256 x 256 x 80 of
                    0.78 x 0.78 x 2.5 mm; oblique: 250^3 x 0.8 mm, the anatomy turned 12° about S
                    and 7° about L in the grid. All cover x -170..30, y -80..120, z -120..80 mm
  --voxel-mm H      isotropic voxels of H mm over the same box, 0.3 to 10 mm (instead of --variant)
  --retrorenal      the ascending colon behind the lateral half of the lower pole
  --skin-calyx-mm D the skin-to-calyx distance along the lower posterior calyx's axis (cup centre
                    outward to the skin) the fat is solved for, 40 to 200 mm [95]
  --fat-mm F        the subcutaneous fat instead, 0 to 100 mm (the distance is then measured)
  --threads N       sampling threads, 1 to 64 [2]
  -h, --help        this text

files in DIR:
  phantom.nrrd             labelmap, uint8, gzip, LPS (nrrd, all)
  phantom.seg.nrrd         the same voxels with named, coloured Slicer segments (nrrd, all)
  phantom-layers.seg.nrrd  2 layers: the stones in layer 1 over what lies under them (nrrd, all)
  phantom.nii.gz           NIfTI-1, sform = qform, codes 1 (nifti, all)
  phantom-n2.nii           NIfTI-2 (nifti, all)
  kidney_right.stl, rib_right_11.stl, rib_right_12.stl, colon.stl
                           the analytic surfaces, ASCII STL, SPACE=LPS (always)
  truth.json               every primitive in LPS mm, the targets' analytic points, voxel counts
                           and centroids, the calyx axis, the skin normal, skin_calyx_mm (always)
  phantom.toml             the planning scenario in the image frame, its labelmap pinned by
                           FNV-1a: phantom.seg.nrrd (nrrd, all) or phantom.nii.gz (nifti)

exit status: 0 written, 2 bad usage or a file that cannot be written.

examples:
  pcnl-phantom --out build/phantom
  pcnl-phantom --out /tmp/p --format nifti --seed 7 --variant oblique
  pcnl-phantom --out /tmp/p --voxel-mm 2 --retrorenal --skin-calyx-mm 110
)";

// A bar on a terminal; a line per quarter otherwise (a log or a pipe keeps no carriage returns).
void progress_bar(double f) {
  static const bool tty = isatty(fileno(stderr)) != 0;
  if (!tty) {
    static int said = -1;
    const int quarter = static_cast<int>(f * 4 + 1e-9);
    if (quarter > said) std::fprintf(stderr, "  sampling %3d %%\n", quarter * 25), said = quarter;
    return;
  }
  const int width = 40, done = static_cast<int>(f * width + 0.5);
  std::fprintf(stderr, "\r  sampling [%.*s%*s] %3.0f %%", done, "########################################", width - done, "",
               100.0 * f);
  if (f >= 1.0) std::fputc('\n', stderr);
  std::fflush(stderr);
}

/// A whole number within [lo, hi], typed exactly (no sign games, no exponent).
unsigned long long whole(const std::string& name, const std::string& text, unsigned long long hi) {
  bool ok = !text.empty() && text.size() <= 19;
  for (const char c : text) ok = ok && c >= '0' && c <= '9';
  unsigned long long v = ok ? std::stoull(text) : 0;
  if (!ok || v > hi)
    throw cli::UsageError("--" + name + ": expected a whole number 0 to " + std::to_string(hi) + ", found '" + text + "'");
  return v;
}

double mm(const cli::Args& args, const std::string& name, double lo, double hi) {
  const double v = args.quantity_or(name, cli::Dim::length, 0, {lo * 1e-3, hi * 1e-3});
  return v * 1e3;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_main("pcnl-phantom", kUsage, argc, argv, [&]() -> int {
    const cli::Args args(argc, argv, 1,
                         {"out", "format", "seed", "voxel-mm", "variant", "fat-mm", "skin-calyx-mm", "threads"},
                         {"retrorenal"});
    phantom::Options o;
    const auto out = args.value("out");
    if (!out || out->empty()) throw cli::UsageError("--out: expected the output folder");
    o.out = *out;
    const std::string format = args.value_or("format", "all");
    if (format == "nrrd") o.nifti = false;
    else if (format == "nifti") o.nrrd = false;
    else if (format != "all") throw cli::UsageError("--format: expected nrrd, nifti or all, found '" + format + "'");
    if (const auto s = args.value("seed")) o.seed = whole("seed", *s, 9223372036854775807ull);
    if (const auto t = args.value("threads")) o.threads = static_cast<int>(whole("threads", *t, 64));
    if (o.threads < 1) throw cli::UsageError("--threads: expected a whole number 1 to 64, found 0");
    if (args.value("voxel-mm") && args.value("variant"))
      throw cli::UsageError("--voxel-mm and --variant: expected one of them, found both");
    if (args.value("voxel-mm")) {
      o.variant = phantom::Variant::custom;
      o.voxel_mm = mm(args, "voxel-mm", 0.3, 10);
    } else {
      const std::string v = args.value_or("variant", "default");
      if (v == "default") o.variant = phantom::Variant::standard;
      else if (v == "1mm") o.variant = phantom::Variant::mm1;
      else if (v == "aniso") o.variant = phantom::Variant::aniso;
      else if (v == "oblique") o.variant = phantom::Variant::oblique;
      else throw cli::UsageError("--variant: expected default, 1mm, aniso or oblique, found '" + v + "'");
    }
    if (args.value("fat-mm") && args.value("skin-calyx-mm"))
      throw cli::UsageError("--fat-mm and --skin-calyx-mm: expected one of them (the other follows), found both");
    if (args.value("fat-mm")) o.fat_mm = mm(args, "fat-mm", 0, 100);
    if (args.value("skin-calyx-mm")) o.skin_calyx_mm = mm(args, "skin-calyx-mm", 40, 200);
    o.retrorenal = args.flag("retrorenal");
    o.progress = progress_bar;

    // The folder must be writable before a minute of sampling is spent.
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (!std::filesystem::is_directory(o.out) || ::access(o.out.c_str(), W_OK) != 0)
      throw cli::UsageError("--out: '" + o.out + "': expected a folder that can be created and written");

    const pcnl::anatomy::Grid3 g = phantom::variant_grid(o);
    const phantom::Vec3 h = g.spacing();
    std::printf("pcnl-phantom: seed %llu, variant %s%s, %d x %d x %d voxels of %g x %g x %g mm\n",
                static_cast<unsigned long long>(o.seed), phantom::variant_name(o).c_str(), o.retrorenal ? " (retrorenal colon)" : "",
                g.dims[0], g.dims[1], g.dims[2], h.x(), h.y(), h.z());
    std::fflush(stdout);
    const phantom::Result r = phantom::generate(o);
    std::printf("  skin-to-calyx %.3f mm along the lower posterior calyx's axis, fat %.3f mm%s\n", r.skin_calyx_mm, r.fat_mm,
                o.fat_mm ? " (given)" : " (solved)");
    if (!r.skin_inside_box)
      std::printf("  note: with %.3f mm of fat the skin of the back and the right flank lie outside the %g x %g x %g mm "
                  "box (the field of view)\n",
                  r.fat_mm, 200.0, 200.0, 200.0);
    std::printf("  sampled in %.2f s, files in %.2f s\n", r.sample_seconds, r.write_seconds);
    for (const std::string& f : r.files) {
      const auto p = std::filesystem::path(o.out) / f;
      std::printf("  wrote %s (%ju bytes)\n", p.string().c_str(), static_cast<std::uintmax_t>(std::filesystem::file_size(p)));
    }
    return 0;
  });
}
