// pcnl-field: build the guidance field from demonstrations, inspect it, probe it and plot a
// slice of it (specs/haptic-field.md).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "src/config/config_error.hpp"
#include "src/field/field_builder.hpp"
#include "src/field/field_config.hpp"
#include "src/field/field_file.hpp"
#include "src/field/field_lookup.hpp"
#include "tools/common/cli.hpp"
#include "tools/common/plot.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(pcnl-field — the haptic guidance field from expert demonstrations

usage:
  pcnl-field build --demos A.csv[,B.csv...] --out FILE [--box X0,Y0,Z0,X1,Y1,Z1] [--resolution N]
                   [--push F] [--sigma-factor K] [--spacing D] [--dense] [--threads N]
  pcnl-field info  FILE [--json]
  pcnl-field probe FILE X Y Z [VX VY VZ] [--json]
  pcnl-field plot  FILE --out PNG [--axis x|y|z] [--at C] [--demos A.csv,...] [--stride N]

units: lengths are millimetres, velocities mm/s and forces newtons: a bare number is mm, mm/s
or N. Any value may carry a unit suffix instead: 200mm, 0.2m, 10mm/s, 0.01m/s, 1.5N.
  --m               bare lengths are metres and bare velocities m/s instead
  --mm              the default, stated
The text output is in mm, mm/s and N; info --json and probe --json are SI, the unit in each
key's name (origin_m, spacing_m, resample_spacing_m, push_n, force_n, ...).

options (the defaults in brackets are those of the shipped config/field.toml):
  --config FILE     build and render parameters (default field.toml by the search order below);
                    plot clips its colour scale and arrows at render.max_force_n, the device
                    clamp [8 N]
  --box ...         the grid's box in the robot base frame, each coordinate within +-1000 mm
                    (default: the demonstrations' box grown by grid.margin_mm [20 mm])
  --resolution N    nodes along the longest box edge, 2 to 1024 (default grid.resolution [128])
  --push F          the constant push toward the goal, 0 to 10 N (default field.push_n [1 N])
  --sigma-factor K  kernel width over the spacing, 0.25 to 5 (default field.sigma_factor [1.2])
  --spacing D       kernel points along the demonstrations every D, 0.05 to 20 mm
                    (default field.resample_spacing_mm [1 mm])
  --push-n, --spacing-mm  the older names of --push and --spacing (same units and suffixes)
  --dense           sum every kernel point at every node (the reference; slow)
  --threads N       worker threads, 0 to 256 (default 0: every core)
  --axis, --at      plot the slice normal to this axis at coordinate C, within the grid
                    (default: z, the middle of the grid)
  --stride N        plot: an arrow every N nodes, 1 to 1000 (default 6)
  -h, --help        this text

probe X Y Z [VX VY VZ]: a point in the robot base frame, each coordinate within +-1000 mm, and
the handle's velocity, each component within +-2000 mm/s (default 0). It prints
F = -grad(Phi) - Psi*v after the device clamp (render.max_force_n [8 N]), whether the point is
inside the grid, and whether the clamp acted.

Demonstration CSV: header t_s,x_m,y_m,z_m, then time [s] (increasing) and tip position [m]
in the robot base frame (the file is SI, as pcnld records it). build refuses a sample outside
the workspace box, a step between samples longer than the largest step, and more resampled
points than the memory budget (config [demonstrations]; a file in millimetres is named as such),
with file:line:col.

exit status: 0 ok, 1 probe outside the grid, 2 bad usage, config, demonstration or field file.

examples:
  pcnl-field build --demos expert1.csv,expert2.csv --out build/phantom.field
  pcnl-field build --demos expert1.csv --out build/phantom.field --spacing 0.5 --push 1.5N
  pcnl-field info build/phantom.field
  pcnl-field probe build/phantom.field 200 0 120 0 0 -10
  pcnl-field probe build/phantom.field 0.2m 0m 0.12m 0 0 -0.01m/s --json
  pcnl-field plot build/phantom.field --out slice.png --axis y --at 0 --demos expert1.csv
)";

using cli::Dim;

/// Typed positions in the base frame: the arm reaches about 0.5 m, so +-1 m catches a slip of
/// units (a millimetre figure typed with an `m` suffix).
constexpr cli::Range kCoordinate{-1.0, 1.0};
/// A hand on the Falcon moves well under 1 m/s; +-2 m/s catches a slip of units.
constexpr cli::Range kVelocity{-2.0, 2.0};

/// A point or vector for people: "x, y, z" in the human unit of `dim` (mm by default).
std::string mm3(const kin::Vec3& v, Dim dim = Dim::length) {
  return cli::human(v.x(), dim) + ", " + cli::human(v.y(), dim) + ", " + cli::human(v.z(), dim);
}

/// The demonstrations, checked against `limits` (config/field.toml [demonstrations]); the memory
/// budget is shared: each file may use what the files before it left.
std::vector<field::Demonstration> read_demos(const std::string& list, field::DemoLimits limits) {
  std::vector<field::Demonstration> out;
  for (const std::string& f : cli::split_csv(list)) {
    if (f.empty()) continue;
    out.push_back(field::read_demonstration(f, limits));
    limits.max_points -=
        std::min(limits.max_points - 1, field::resampled_points_bound(field::arc_length(out.back().points), limits.spacing));
  }
  if (out.empty()) throw cli::UsageError("--demos: expected at least one CSV file");
  return out;
}

void progress_bar(double f) {
  const int width = 40, done = static_cast<int>(f * width + 0.5);
  std::fprintf(stderr, "\r  building [%.*s%*s] %3.0f %%", done, "########################################", width - done, "",
               100.0 * f);
  if (f >= 1.0) std::fputc('\n', stderr);
  std::fflush(stderr);
}

/// An integer option within [lo, hi].
int count_or(const cli::Args& args, const char* name, int fallback, int lo, int hi) {
  const double v = args.number_or(name, fallback);
  if (!(v >= lo && v <= hi && v == std::floor(v))) {
    throw cli::UsageError(std::string("--") + name + ": expected an integer from " + std::to_string(lo) + " to " +
                          std::to_string(hi) + ", found " + cli::num(v));
  }
  return static_cast<int>(v);
}

/// The build parameters: the config's, with the command line's overrides, each range-checked.
field::FieldParams build_params(const cli::Args& args, const field::FieldConfig& cfg) {
  field::FieldParams p = cfg.params;
  p.push = args.quantity_or("push", "push-n", Dim::force, p.push, {0.0, 10.0});
  p.sigma_factor = args.number_or("sigma-factor", p.sigma_factor);
  if (!(p.sigma_factor >= 0.25 && p.sigma_factor <= 5)) {
    throw cli::UsageError("--sigma-factor: expected a value in [0.25, 5], found " + cli::num(p.sigma_factor));
  }
  p.resample_spacing = args.quantity_or("spacing", "spacing-mm", Dim::length, p.resample_spacing, {5e-5, 0.02});
  if (args.flag("dense")) p.cutoff_weight = 0.0;
  return p;
}

/// The grid's box: --box, or the kernel points' bounding box grown by the config's margin.
void grid_box(const cli::Args& args, const field::FieldConfig& cfg, const std::vector<field::KernelPoint>& pts, kin::Vec3& lo,
              kin::Vec3& hi) {
  if (!args.value("box")) {
    lo = hi = pts.front().p;
    for (const field::KernelPoint& k : pts) lo = lo.cwiseMin(k.p), hi = hi.cwiseMax(k.p);
    lo -= kin::Vec3::Constant(cfg.margin);
    hi += kin::Vec3::Constant(cfg.margin);
    return;
  }
  const std::vector<double> b = args.quantities("box", 6, Dim::length, kCoordinate, "X0,Y0,Z0,X1,Y1,Z1");
  lo = kin::Vec3(b[0], b[1], b[2]);
  hi = kin::Vec3(b[3], b[4], b[5]);
  if (!((hi - lo).array() > 0).all()) throw cli::UsageError("--box: expected X1 > X0, Y1 > Y0, Z1 > Z0");
  const bool any_inside = std::any_of(pts.begin(), pts.end(), [&](const field::KernelPoint& k) {
    return (k.p.array() >= lo.array()).all() && (k.p.array() <= hi.array()).all();
  });
  if (!any_inside) {
    throw cli::UsageError("--box: (" + mm3(lo) + ") .. (" + mm3(hi) + ") mm holds no demonstration sample (bare numbers are mm)");
  }
}

int build(const cli::Args& args, const field::FieldConfig& cfg) {
  const field::FieldParams p = build_params(args, cfg);
  const auto out = args.value("out");
  if (!out) throw cli::UsageError("build: --out FILE is required");
  const int res = count_or(args, "resolution", cfg.resolution, 2, field::kMaxDim);
  const int threads = count_or(args, "threads", 0, 0, 256);

  field::DemoLimits limits = cfg.demo;
  limits.spacing = p.resample_spacing;
  const std::vector<field::Demonstration> demos = read_demos(args.value_or("demos", ""), limits);
  const std::vector<field::KernelPoint> pts = field::kernel_points(demos, p);
  kin::Vec3 lo, hi;
  grid_box(args, cfg, pts, lo, hi);
  field::GridSpec grid;
  grid.origin = lo;
  grid.spacing = (hi - lo).maxCoeff() / (res - 1);
  for (int a = 0; a < 3; ++a) {
    grid.dims[a] = std::max(2, static_cast<int>(std::ceil((hi[a] - lo[a]) / grid.spacing - 1e-9)) + 1);
  }
  std::fprintf(stderr,
               "pcnl-field: %zu demonstration(s), %zu kernel points, grid %dx%dx%d (%s mm) over (%s) .. (%s) mm, %s build\n",
               demos.size(), pts.size(), grid.dims[0], grid.dims[1], grid.dims[2], cli::human(grid.spacing, Dim::length).c_str(),
               mm3(lo).c_str(), mm3(hi).c_str(), p.cutoff_weight > 0 ? "cut-off" : "dense");
  field::BuildReport rep;
  const auto t0 = std::chrono::steady_clock::now();  // the caller times the build: src/ reads no clock
  field::FieldGrid f = field::build_field(pts, grid, p, threads, progress_bar, &rep);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  f.demo_hash = field::hash_points(demos);
  field::save_field(f, *out);
  std::printf("wrote %s: %lld nodes, %.2f s on %d threads, %.0f kernels per node", out->c_str(),
              static_cast<long long>(grid.nodes()), seconds, rep.threads, rep.mean_contributions);
  if (p.cutoff_weight > 0) std::printf(", cut-off error bound %.2g N", rep.force_error_bound);
  std::printf("\n");
  return 0;
}

/// FILE and the words after it, before the first option (probe's X Y Z [VX VY VZ]).
struct Positional {
  std::string file;
  std::vector<std::string> words;
  int next = 3;
};

Positional positional(int argc, char** argv, const char* cmd) {
  Positional p;
  if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) throw cli::UsageError(std::string(cmd) + ": FILE is required");
  p.file = argv[2];
  for (p.next = 3; p.next < argc && std::string(argv[p.next]).rfind("--", 0) != 0; ++p.next) p.words.push_back(argv[p.next]);
  return p;
}

int info(const field::FieldGrid& f, const std::string& file, bool json) {
  double max_f = 0, max_psi = 0;
  for (std::size_t i = 0; i < f.data.size(); i += 4) {
    const kin::Vec3 g(double(f.data[i]), double(f.data[i + 1]), double(f.data[i + 2]));
    max_f = std::max(max_f, g.norm());
    max_psi = std::max(max_psi, double(f.data[i + 3]));
  }
  const kin::Vec3 hi = f.grid.node(f.grid.dims[0] - 1, f.grid.dims[1] - 1, f.grid.dims[2] - 1);
  const field::FieldParams& p = f.params;
  char hash[20];
  std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(f.demo_hash));
  if (json) {
    cli::JsonObject o;
    o.field("file", file).vec("origin_m", f.grid.origin).vec("end_m", hi).field("spacing_m", f.grid.spacing);
    const double dims[3] = {double(f.grid.dims[0]), double(f.grid.dims[1]), double(f.grid.dims[2])};
    o.array("dims", dims, 3).field("kernel_points", int(f.demo_points)).field("demo_hash", std::string(hash));
    o.field("resample_spacing_m", p.resample_spacing).field("sigma_factor", p.sigma_factor).field("push_n", p.push);
    o.field("damping_n_s_m", p.damping)
        .field("cutoff_weight", p.cutoff_weight)
        .field("stiffness_outside_n_m", p.stiffness.outside);
    o.field("max_force_n", max_f).field("max_psi_n_s_m", max_psi);
    std::printf("%s\n", o.str().c_str());
    return 0;
  }
  std::printf("%s\n", file.c_str());
  std::printf("  grid        %d x %d x %d nodes, spacing %.3f mm\n", f.grid.dims[0], f.grid.dims[1], f.grid.dims[2],
              f.grid.spacing * 1e3);
  std::printf("  box [mm]    (%s) .. (%s)\n", mm3(f.grid.origin).c_str(), mm3(hi).c_str());
  std::printf("  kernels     %u points, demonstrations hash %s\n", f.demo_points, hash);
  std::printf("  parameters  spacing %.2f mm, sigma %.2f x spacing, push %.2f N, damping %.2f N s/m, %s\n",
              p.resample_spacing * 1e3, p.sigma_factor, p.push, p.damping,
              p.cutoff_weight > 0 ? ("cut-off " + cli::num(p.cutoff_weight)).c_str() : "dense");
  std::printf("  stiffness   %s, %.0f N/m", p.stiffness.kind == field::Stiffness::Kind::constant ? "constant" : "tissue",
              p.stiffness.outside);
  if (p.stiffness.kind != field::Stiffness::Kind::constant) std::printf(" outside, %.0f N/m inside", p.stiffness.inside);
  std::printf("\n  largest     |F| %.3f N, Psi %.3f N s/m (unclamped grid values)\n", max_f, max_psi);
  return 0;
}

int probe(const field::FieldGrid& f, const Positional& pos, const cli::Args& args, const field::FieldConfig& cfg) {
  const std::size_t n = pos.words.size();
  if (n != 3 && n != 6) {
    throw cli::UsageError("probe: expected X Y Z [VX VY VZ] after FILE, found " + std::to_string(n) + " values");
  }
  static const char* const kNames[6] = {"X", "Y", "Z", "VX", "VY", "VZ"};
  double v6[6] = {0, 0, 0, 0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const Dim dim = i < 3 ? Dim::length : Dim::velocity;
    v6[i] = cli::parse_quantity(pos.words[i], dim, cli::bare_unit(args, dim), i < 3 ? kCoordinate : kVelocity,
                                std::string("probe ") + kNames[i]);
  }
  const kin::Vec3 x(v6[0], v6[1], v6[2]), v(v6[3], v6[4], v6[5]);
  const field::FieldLookup look(f, cfg.outside, cfg.max_force);
  const field::GuidanceForce g = look.force(x, v);
  if (args.flag("json")) {
    cli::JsonObject o;
    o.vec("position_m", x).vec("velocity_m_s", v);
    o.vec("force_n", g.force).field("requested_n", g.requested).field("inside", g.inside).field("clamped", g.clamped);
    std::printf("%s\n", o.str().c_str());
  } else {
    std::printf("at [mm]      %s, velocity [mm/s] %s\n", mm3(x).c_str(), mm3(v, Dim::velocity).c_str());
    std::printf("force [N]    %.4f %.4f %.4f  |F| %.4f%s\n", g.force.x(), g.force.y(), g.force.z(), g.force.norm(),
                g.clamped ? "  (clamped)" : "");
    std::printf("inside       %s\n", g.inside ? "yes" : "no (outside the grid: the render.outside policy applies)");
  }
  // A point typed in metres as bare numbers lands within a few mm of the origin: say so.
  if (!g.inside && x.cwiseAbs().maxCoeff() < 0.002) {
    std::fprintf(stderr, "pcnl-field: probe: (%s) mm is outside the grid, by the origin: metres typed without --m or a unit?\n",
                 mm3(x).c_str());
  }
  return g.inside ? 0 : 1;
}

/// The device clamp the plot's colour scale stops at: render.max_force_n of --config, or of
/// config/field.toml when it is there; 0 (unclipped, said on stderr) when no config was named
/// and the default is not found, so that a plot needs no repository.
double plot_clamp(const cli::Args& args) {
  std::string file;
  try {
    file = cli::config_file("pcnl-field", args, "config", "field.toml");
  } catch (const std::runtime_error& e) {
    if (args.value("config")) throw;
    std::fprintf(stderr,
                 "pcnl-field: plot: no field.toml found (%s): the colour scale is not clipped at the device clamp "
                 "(--config FILE names one)\n",
                 e.what());
    return 0;
  }
  return field::load_field_config(file).max_force;
}

int plot(const field::FieldGrid& f, const std::string& file, const cli::Args& args, double clamp) {
  const auto out = args.value("out");
  if (!out) throw cli::UsageError("plot: --out PNG is required");
  const std::string axis = args.value_or("axis", "z");
  if (axis != "x" && axis != "y" && axis != "z") throw cli::UsageError("--axis: expected x, y or z, found '" + axis + "'");
  const int a = axis[0] - 'x', ua = a == 0 ? 1 : 0, va = a == 2 ? 1 : 2;
  const double mid = f.grid.origin[a] + 0.5 * f.grid.spacing * (f.grid.dims[a] - 1);
  const double at = args.quantity_or("at", Dim::length, mid, kCoordinate);
  const int k = static_cast<int>(std::lround((at - f.grid.origin[a]) / f.grid.spacing));
  if (k < 0 || k >= f.grid.dims[a]) {
    throw cli::UsageError("--at: " + cli::human(at, Dim::length) + " mm is outside the grid along " + axis + " (" +
                          cli::human(f.grid.origin[a], Dim::length) + " to " +
                          cli::human(f.grid.origin[a] + f.grid.spacing * (f.grid.dims[a] - 1), Dim::length) + " mm)");
  }
  const int stride = count_or(args, "stride", 6, 1, 1000);
  cli::Plot plot("pcnl-field", "tools/pcnl-field/plot_slice.py");
  if (!plot.available()) return 2;
  const std::string slice = plot.data_file("slice.csv"), paths = plot.data_file("paths.csv");
  {
    std::ofstream s(slice);
    s << "u_m,v_m,fu_n,fv_n,fmag_n\n";
    int idx[3];
    idx[a] = k;
    for (int j = 0; j < f.grid.dims[va]; ++j) {
      for (int i = 0; i < f.grid.dims[ua]; ++i) {
        idx[ua] = i, idx[va] = j;
        const float* c = &f.data[4 * static_cast<std::size_t>(idx[0] + std::int64_t{f.grid.dims[0]} *
                                                                           (idx[1] + std::int64_t{f.grid.dims[1]} * idx[2]))];
        const kin::Vec3 x = f.grid.node(idx[0], idx[1], idx[2]);
        const double fm = kin::Vec3(double(c[0]), double(c[1]), double(c[2])).norm();
        s << cli::num(x[ua]) << ',' << cli::num(x[va]) << ',' << c[ua] << ',' << c[va] << ',' << fm << '\n';
      }
    }
  }
  char title[512];  // the slice's place to a tenth of a mm, as the axes read (a node is ~1 mm apart)
  std::snprintf(title, sizeof title, "%s: slice %s = %.1f mm", file.c_str(), axis.c_str(),
                (f.grid.origin[a] + k * f.grid.spacing) * 1e3);
  std::vector<std::string> script_args = {
      slice,     *out,  "--stride", std::to_string(stride), "--labels", std::string(1, "xyz"[ua]) + "," + "xyz"[va],
      "--title", title, "--clamp",  cli::num(clamp)};  // the colour scale stops at what the device renders
  if (args.value("demos")) {
    std::ofstream pf(paths);
    pf << "demo,u_m,v_m\n";
    for (const field::Demonstration& d : read_demos(*args.value("demos"), field::DemoLimits{})) {
      const std::string name = d.source.substr(d.source.rfind('/') + 1);
      for (const kin::Vec3& p : d.points) pf << name << ',' << cli::num(p[ua]) << ',' << cli::num(p[va]) << '\n';
    }
    script_args.insert(script_args.end(), {"--paths", paths});
  }
  if (plot.run(script_args) != cli::Plot::Outcome::drawn) return 2;
  std::printf("wrote %s\n", out->c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return pcnl::cli::run_main("pcnl-field", pcnl::cli::with_config_help(kUsage).c_str(), argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    const std::vector<std::string> valued = {"config",       "demos",   "out",        "box",     "resolution", "push", "push-n",
                                             "sigma-factor", "spacing", "spacing-mm", "threads", "axis",       "at",   "stride"};
    std::vector<std::string> flags = {"json", "dense", "help"};
    flags.insert(flags.end(), cli::kLengthUnitFlags.begin(), cli::kLengthUnitFlags.end());
    if (cmd == "build") {
      const cli::Args args(argc, argv, 2, valued, flags);
      cli::bare_unit(args, Dim::length);  // --mm and --m together are refused whatever is typed
      return build(args, field::load_field_config(cli::config_file("pcnl-field", args, "config", "field.toml")));
    }
    if (cmd == "info" || cmd == "probe" || cmd == "plot") {
      const Positional pos = positional(argc, argv, cmd.c_str());
      const cli::Args args(argc, argv, pos.next, valued, flags);
      cli::bare_unit(args, Dim::length);
      if (cmd != "probe" && !pos.words.empty()) throw cli::UsageError(cmd + ": unexpected '" + pos.words[0] + "' after FILE");
      const field::FieldGrid f = field::load_field(pos.file);
      if (cmd == "info") return info(f, pos.file, args.flag("json"));
      if (cmd == "probe") {
        return probe(f, pos, args, field::load_field_config(cli::config_file("pcnl-field", args, "config", "field.toml")));
      }
      return plot(f, pos.file, args, plot_clamp(args));
    }
    throw cli::UsageError("unknown subcommand '" + cmd + "'; expected build, info, probe or plot");
  });
}
