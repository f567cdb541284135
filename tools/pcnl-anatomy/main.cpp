// pcnl-anatomy: a patient's segmentation → the SDF file the box loads (specs/imaging-anatomy.md
// §3–4), and the distances at a point of such a file.
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/label_table.hpp"
#include "src/anatomy/sdf_file.hpp"
#include "src/config/config_error.hpp"
#include "tools/common/cli.hpp"
#include "tools/imaging/import.hpp"
#include "tools/pcnl-anatomy/plot_cmd.hpp"
#include "tools/pcnl-anatomy/report.hpp"

namespace {

using namespace pcnl;

const char* kImportUsage = R"(usage:
  pcnl-anatomy import [LABELMAP] --labels FILE --out FILE.sdf [--whole] [--threads N] [--json]

Reads the label table FILE (a label table, or a scenario: its convex [[structure]]s are skipped)
and its labelmaps and mask files (.nrrd, .nhdr, .seg.nrrd, .nii, .nii.gz; masks also closed
.stl/.obj), checks them (one grid, pinned FNV-1a hashes, every label value mapped or ignored,
targets and the entry non-empty, no target voxel inside an obstacle), builds the distance fields
on the region of interest and writes FILE.sdf atomically (PCNLSDF1).
  LABELMAP          replaces the table's labelmap (a table with at most one)
  --labels FILE     the label table
  --out FILE.sdf    the SDF file (default: the table's [imaging] sdf_file)
  --whole           the whole grid instead of the ROI (targets and entry patch + roi_margin_mm)
  --threads N       distance-transform threads, 1 to 64 (default 2)
  --json            the report as JSON on stdout (the progress stays on stderr)
The report: per structure its selector, class, role, margin, voxels, components and LPS box;
per field its class, role and margin; the grid, the ROI, the file's size, the time; warnings
(an empty structure, a coarse grid, a flipped header, no bowel label).
)";

const char* kProbeUsage = R"(usage:
  pcnl-anatomy probe FILE.sdf X Y Z [--ras] [--json]

The point in the patient frame in mm, LPS (DICOM's patient coordinates, Slicer's files) unless
--ras (a point copied from Slicer's GUI); each coordinate within +-2000 mm, a unit suffix (mm, m)
allowed. Prints per field d_nom (nominal distance, negative inside) and c_lo (the guaranteed
lower bound), the continuous voxel index and whether the point is inside the grid's node hull;
outside it there are no distances (JSON: "inside_grid": false, "distance_mm": null), exit 0.
)";

std::string usage() {
  return std::string("pcnl-anatomy — a patient's segmentation into the distance fields the box loads\n\n") + kImportUsage + "\n" +
         kProbeUsage + "\n" + anatomy_tool::kPlotUsage +
         "\nexit status: 0 ok, 1 refused input (the message names the file and the field), 2 bad usage.\n"
         "\nexamples:\n"
         "  pcnl-anatomy import ct/segmentation.seg.nrrd --labels case.toml --out case.sdf\n"
         "  pcnl-anatomy probe case.sdf -65 10 -20\n"
         "  pcnl-anatomy probe case.sdf 65 -10 -20 --ras --json\n"
         "  pcnl-anatomy plot case.toml --path out/plan/path.toml --view prone --out slices.png\n";
}

constexpr cli::Range kCoordinate{-2.0, 2.0};  // [m] as parse_quantity takes it

void progress_line(const std::string& stage, double fraction) {
  static std::string last;
  static const bool tty = isatty(fileno(stderr)) != 0;
  if (tty) {
    const int width = 40, done = static_cast<int>(fraction * width + 0.5);
    std::fprintf(stderr, "\r  [%.*s%*s] %3.0f %% %-40.40s", done, "########################################", width - done, "",
                 100.0 * fraction, stage.c_str());
    if (fraction >= 1.0) std::fputc('\n', stderr);
    std::fflush(stderr);
  } else if (stage != last) {
    std::fprintf(stderr, "pcnl-anatomy: %3.0f %% %s\n", 100.0 * fraction, stage.c_str());
  }
  last = stage;
}

int run_import(int argc, char** argv) {
  int next = 2;
  std::string labelmap;
  if (next < argc && std::strncmp(argv[next], "--", 2) != 0) labelmap = argv[next++];
  const cli::Args args(argc, argv, next, {"labels", "out", "threads"}, {"whole", "json", "help"});
  const auto labels = args.value("labels");
  if (!labels) throw cli::UsageError("import: --labels FILE is required");
  const double threads = args.number_or("threads", 2);
  if (!(threads >= 1 && threads <= 64 && threads == static_cast<int>(threads)))
    throw cli::UsageError("--threads: expected an integer from 1 to 64, found " + cli::num(threads));
  anatomy::LabelTable table = anatomy::load_label_table(*labels);
  if (!labelmap.empty()) anatomy::set_labelmap(table, labelmap);
  const std::string out = args.value_or("out", table.imaging.sdf_file);
  if (out.empty()) throw cli::UsageError("import: --out FILE.sdf is required (the table has no [imaging] sdf_file)");
  if (table.imaging.labelmaps.empty() && labelmap.empty() && table.structures.empty())
    throw cli::UsageError("import: LABELMAP is required (the table lists no labelmaps and no mask files)");
  imaging::ImportOptions o;
  o.whole = args.flag("whole");
  o.threads = static_cast<int>(threads);
  o.progress = progress_line;
  const imaging::ImportResult r = imaging::import_to_file(table, out, o);
  const std::string text = args.flag("json") ? anatomy_tool::import_json(table, r, out) : anatomy_tool::import_text(table, r, out);
  std::fputs(text.c_str(), stdout);
  return 0;
}

int run_probe(int argc, char** argv) {
  if (argc < 3 || std::strncmp(argv[2], "--", 2) == 0) throw cli::UsageError("probe: FILE.sdf is required");
  const std::string file = argv[2];
  std::vector<std::string> words;
  int next = 3;
  // Negative coordinates start with '-' but not "--".
  for (; next < argc && std::strncmp(argv[next], "--", 2) != 0; ++next) words.emplace_back(argv[next]);
  if (words.size() != 3) throw cli::UsageError("probe: expected X Y Z after FILE.sdf, found " + std::to_string(words.size()) + " values");
  const cli::Args args(argc, argv, next, {}, {"ras", "json", "help", "mm", "m"});
  const cli::Unit bare = cli::bare_unit(args, cli::Dim::length);
  anatomy::Vec3 typed;
  static const char* const kNames[3] = {"X", "Y", "Z"};
  for (int i = 0; i < 3; ++i)
    typed[i] = 1e3 * cli::parse_quantity(words[static_cast<std::size_t>(i)], cli::Dim::length, bare, kCoordinate,
                                         std::string("probe ") + kNames[i]);
  const bool ras = args.flag("ras");
  const anatomy::Vec3 p(ras ? -typed.x() : typed.x(), ras ? -typed.y() : typed.y(), typed.z());
  const anatomy::Sdf sdf = anatomy::load_sdf(file);
  const std::string text = args.flag("json") ? anatomy_tool::probe_json(sdf, p, typed, ras) : anatomy_tool::probe_text(sdf, p, typed, ras);
  std::fputs(text.c_str(), stdout);
  return 0;
}

int run_plot(int argc, char** argv) {
  if (argc < 3 || std::strncmp(argv[2], "--", 2) == 0) throw cli::UsageError("plot: SCENARIO is required");
  const cli::Args args(argc, argv, 3, {"out", "path", "target", "view", "half-width-mm"}, {"help", "mm", "m"});
  return anatomy_tool::plot_cmd(argv[2], args);
}

/// Refused input: status 1 with the message (it names the file and the field).
int refused(const std::exception& e) {
  std::fprintf(stderr, "pcnl-anatomy: %s\n", e.what());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string full = usage();
  if (argc >= 3) {  // `pcnl-anatomy import --help`: that subcommand's usage
    const std::string cmd = argv[1];
    for (int i = 2; i < argc; ++i) {
      const std::string a = argv[i];
      if ((a == "--help" || a == "-h") && (cmd == "import" || cmd == "probe" || cmd == "plot")) {
        std::fputs(cmd == "import" ? kImportUsage : cmd == "probe" ? kProbeUsage : anatomy_tool::kPlotUsage, stdout);
        return 0;
      }
    }
  }
  return cli::run_main("pcnl-anatomy", full.c_str(), argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    if (cmd != "import" && cmd != "probe" && cmd != "plot")
      throw cli::UsageError("unknown subcommand '" + cmd + "'; expected import, probe or plot");
    try {
      if (cmd == "plot") return run_plot(argc, argv);
      return cmd == "import" ? run_import(argc, argv) : run_probe(argc, argv);
    } catch (const cli::UsageError&) {
      throw;
    } catch (const config::ConfigError& e) {
      return refused(e);
    } catch (const std::runtime_error& e) {  // ImportError, the readers' errors, SdfError
      return refused(e);
    } catch (const anatomy::EdtError& e) {
      return refused(e);
    }
  });
}
