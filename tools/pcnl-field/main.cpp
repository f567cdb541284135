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
  pcnl-field build --demos A.csv[,B.csv...] --out FILE [--box x0,y0,z0,x1,y1,z1] [--resolution N]
                   [--push-n F] [--sigma-factor K] [--spacing-mm D] [--dense] [--threads N]
  pcnl-field info  FILE [--json]
  pcnl-field probe FILE x y z [vx vy vz] [--json]
  pcnl-field plot  FILE --out PNG [--axis x|y|z] [--at C] [--demos A.csv,...] [--stride N]

options:
  --config FILE     build and render parameters (default config/field.toml)
  --box ...         grid box, base frame [m] (default: the demonstrations' box + grid.margin_mm)
  --resolution N    nodes along the longest box edge (default grid.resolution)
  --dense           sum every kernel point at every node (the reference; slow)
  --threads N       worker threads (default: every core)
  --axis, --at      plot the slice normal to this axis at this coordinate [m] (default: z, middle)
  -h, --help        this text

Demonstration CSV: header t_s,x_m,y_m,z_m, then time [s] (increasing) and tip position [m]
in the robot base frame. build refuses a sample outside the workspace box, a step between
samples longer than the largest step, and more resampled points than the memory budget
(config [demonstrations]; a file in millimetres is named as such), with file:line:col. Positions and velocities on the command line are in m and m/s.
probe prints F = -grad(Phi) - Psi*v after the device clamp (render.max_force_n), whether the
point is inside the grid, and whether the clamp acted.

exit status: 0 ok, 1 probe outside the grid, 2 bad usage, config, demonstration or field file.

examples:
  pcnl-field build --demos expert1.csv,expert2.csv --out build/phantom.field
  pcnl-field info build/phantom.field
  pcnl-field probe build/phantom.field 0.2 0 0.12 0 0 -0.01
  pcnl-field plot build/phantom.field --out slice.png --axis y --at 0 --demos expert1.csv
)";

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

int build(const cli::Args& args, const field::FieldConfig& cfg) {
  field::FieldParams p = cfg.params;
  p.push = args.number_or("push-n", p.push);
  p.sigma_factor = args.number_or("sigma-factor", p.sigma_factor);
  p.resample_spacing = args.number_or("spacing-mm", p.resample_spacing * 1e3) * 1e-3;
  if (!(p.push >= 0 && p.push <= 10)) throw cli::UsageError("--push-n: expected 0 to 10 N");
  if (!(p.sigma_factor >= 0.25 && p.sigma_factor <= 5)) throw cli::UsageError("--sigma-factor: expected 0.25 to 5");
  if (!(p.resample_spacing >= 5e-5 && p.resample_spacing <= 0.02)) throw cli::UsageError("--spacing-mm: expected 0.05 to 20");
  if (args.flag("dense")) p.cutoff_weight = 0.0;
  const auto out = args.value("out");
  if (!out) throw cli::UsageError("build: --out FILE is required");
  const double res = args.number_or("resolution", cfg.resolution);
  if (!(res >= 2 && res <= field::kMaxDim && res == std::floor(res))) {
    throw cli::UsageError("--resolution: expected an integer from 2 to " + std::to_string(field::kMaxDim));
  }
  const double threads = args.number_or("threads", 0);
  if (!(threads >= 0 && threads <= 256 && threads == std::floor(threads))) throw cli::UsageError("--threads: expected 0 to 256");

  field::DemoLimits limits = cfg.demo;
  limits.spacing = p.resample_spacing;
  const std::vector<field::Demonstration> demos = read_demos(args.value_or("demos", ""), limits);
  const std::vector<field::KernelPoint> pts = field::kernel_points(demos, p);
  kin::Vec3 lo, hi;
  if (args.value("box")) {
    const std::vector<double> b = args.numbers("box", 6, "x0,y0,z0,x1,y1,z1 [m]");
    lo = kin::Vec3(b[0], b[1], b[2]);
    hi = kin::Vec3(b[3], b[4], b[5]);
    if (!((hi - lo).array() > 0).all()) throw cli::UsageError("--box: expected x1 > x0, y1 > y0, z1 > z0");
  } else {
    lo = hi = pts.front().p;
    for (const field::KernelPoint& k : pts) lo = lo.cwiseMin(k.p), hi = hi.cwiseMax(k.p);
    lo -= kin::Vec3::Constant(cfg.margin);
    hi += kin::Vec3::Constant(cfg.margin);
  }
  field::GridSpec grid;
  grid.origin = lo;
  grid.spacing = (hi - lo).maxCoeff() / (res - 1);
  for (int a = 0; a < 3; ++a) {
    grid.dims[a] = std::max(2, static_cast<int>(std::ceil((hi[a] - lo[a]) / grid.spacing - 1e-9)) + 1);
  }
  std::fprintf(stderr, "pcnl-field: %zu demonstration(s), %zu kernel points, grid %dx%dx%d (%.2f mm), %s build\n", demos.size(),
               pts.size(), grid.dims[0], grid.dims[1], grid.dims[2], grid.spacing * 1e3,
               p.cutoff_weight > 0 ? "cut-off" : "dense");
  field::BuildReport rep;
  const auto t0 = std::chrono::steady_clock::now();  // the caller times the build: src/ reads no clock
  field::FieldGrid f = field::build_field(pts, grid, p, static_cast<int>(threads), progress_bar, &rep);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  f.demo_hash = field::hash_points(demos);
  field::save_field(f, *out);
  std::printf("wrote %s: %lld nodes, %.2f s on %d threads, %.0f kernels per node", out->c_str(),
              static_cast<long long>(grid.nodes()), seconds, rep.threads, rep.mean_contributions);
  if (p.cutoff_weight > 0) std::printf(", cut-off error bound %.2g N", rep.force_error_bound);
  std::printf("\n");
  return 0;
}

/// FILE and the numbers after it, before the first option.
struct Positional {
  std::string file;
  std::vector<double> numbers;
  int next = 3;
};

Positional positional(int argc, char** argv, const char* cmd) {
  Positional p;
  if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) throw cli::UsageError(std::string(cmd) + ": FILE is required");
  p.file = argv[2];
  for (p.next = 3; p.next < argc && std::string(argv[p.next]).rfind("--", 0) != 0; ++p.next) {
    p.numbers.push_back(
        cli::parse_numbers(argv[p.next], 1, std::string(cmd) + " argument " + std::to_string(p.next - 2), "a number")[0]);
  }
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
  std::printf("  box [m]     (%.4f, %.4f, %.4f) .. (%.4f, %.4f, %.4f)\n", f.grid.origin.x(), f.grid.origin.y(), f.grid.origin.z(),
              hi.x(), hi.y(), hi.z());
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

int probe(const field::FieldGrid& f, const Positional& pos, const field::FieldConfig& cfg, bool json) {
  if (pos.numbers.size() != 3 && pos.numbers.size() != 6) {
    throw cli::UsageError("probe: expected x y z [vx vy vz] after FILE, found " + std::to_string(pos.numbers.size()) +
                          " numbers");
  }
  const kin::Vec3 x(pos.numbers[0], pos.numbers[1], pos.numbers[2]);
  const kin::Vec3 v = pos.numbers.size() == 6 ? kin::Vec3(pos.numbers[3], pos.numbers[4], pos.numbers[5]) : kin::Vec3::Zero();
  const field::FieldLookup look(f, cfg.outside, cfg.max_force);
  const field::GuidanceForce g = look.force(x, v);
  if (json) {
    cli::JsonObject o;
    o.vec("force_n", g.force).field("requested_n", g.requested).field("inside", g.inside).field("clamped", g.clamped);
    std::printf("%s\n", o.str().c_str());
  } else {
    std::printf("force [N]  %.4f %.4f %.4f  |F| %.4f%s\n", g.force.x(), g.force.y(), g.force.z(), g.force.norm(),
                g.clamped ? "  (clamped)" : "");
    std::printf("inside     %s\n", g.inside ? "yes" : "no (outside the grid: the render.outside policy applies)");
  }
  return g.inside ? 0 : 1;
}

int plot(const field::FieldGrid& f, const std::string& file, const cli::Args& args) {
  const auto out = args.value("out");
  if (!out) throw cli::UsageError("plot: --out PNG is required");
  const std::string axis = args.value_or("axis", "z");
  if (axis != "x" && axis != "y" && axis != "z") throw cli::UsageError("--axis: expected x, y or z, found '" + axis + "'");
  const int a = axis[0] - 'x', ua = a == 0 ? 1 : 0, va = a == 2 ? 1 : 2;
  const double mid = f.grid.origin[a] + 0.5 * f.grid.spacing * (f.grid.dims[a] - 1);
  const double at = args.number_or("at", mid);
  const int k = static_cast<int>(std::lround((at - f.grid.origin[a]) / f.grid.spacing));
  if (k < 0 || k >= f.grid.dims[a]) {
    throw cli::UsageError("--at: " + cli::num(at) + " m is outside the grid along " + axis + " (" + cli::num(f.grid.origin[a]) +
                          " to " + cli::num(f.grid.origin[a] + f.grid.spacing * (f.grid.dims[a] - 1)) + ")");
  }
  const double stride = args.number_or("stride", 6);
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
  std::vector<std::string> script_args = {
      slice,      *out,
      "--stride", cli::num(stride),
      "--labels", std::string(1, "xyz"[ua]) + "," + "xyz"[va],
      "--title",  file + ": slice " + axis + " = " + cli::num(f.grid.origin[a] + k * f.grid.spacing) + " m"};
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
  return pcnl::cli::run_main("pcnl-field", kUsage, argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    const std::vector<std::string> valued = {"config",       "demos",      "out",     "box",  "resolution", "push-n",
                                             "sigma-factor", "spacing-mm", "threads", "axis", "at",         "stride"};
    const std::vector<std::string> flags = {"json", "dense", "help"};
    if (cmd == "build") {
      const cli::Args args(argc, argv, 2, valued, flags);
      return build(args, field::load_field_config(args.value_or("config", "config/field.toml")));
    }
    if (cmd == "info" || cmd == "probe" || cmd == "plot") {
      const Positional pos = positional(argc, argv, cmd.c_str());
      const cli::Args args(argc, argv, pos.next, valued, flags);
      if (cmd != "probe" && !pos.numbers.empty()) throw cli::UsageError(cmd + ": unexpected numbers after FILE");
      const field::FieldGrid f = field::load_field(pos.file);
      if (cmd == "info") return info(f, pos.file, args.flag("json"));
      if (cmd == "probe") {
        return probe(f, pos, field::load_field_config(args.value_or("config", "config/field.toml")), args.flag("json"));
      }
      return plot(f, pos.file, args);
    }
    throw cli::UsageError("unknown subcommand '" + cmd + "'; expected build, info, probe or plot");
  });
}
