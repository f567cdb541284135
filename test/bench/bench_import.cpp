// The anatomy importer end to end (tools/imaging/import.hpp; specs/imaging-anatomy.md §4.5): a
// 256³ labelmap of 0.8 mm with 10 structures — read (raw NRRD), checked, mapped, the ROI, one EDT
// per field on 2 threads, int16 fields and ψ, the report — budget ≤ 5 s on 2 cores (the brief's
// target; §4.5 lists ≤ 15 s for 9 classes on 4.5 M nodes). The file is written once, outside the
// timed loop; save_sdf is not timed.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <benchmark/benchmark.h>
#include <unistd.h>

#include "src/anatomy/label_table.hpp"
#include "tools/imaging/import.hpp"
#include "tools/imaging/nrrd.hpp"

namespace pcnl::bench {

namespace {

using anatomy::Vec3;

constexpr int kN = 256;

/// Value per voxel by priority (later wins): body, kidney, pelvis, stone, ribs, spine, liver,
/// colon, aorta, IVC — shapes placed like the phantom's (spec §5), prone, LPS.
anatomy::LabelVolume phantom() {
  anatomy::LabelVolume v;
  v.grid.dims = {kN, kN, kN};
  v.grid.axes = Vec3(0.8, 0.8, 0.8).asDiagonal();
  v.grid.origin = Vec3(-169.6, -79.6, -119.6);
  v.values.assign(v.grid.voxels(), 0);
  auto ell = [](const Vec3& p, const Vec3& c, const Vec3& r) { return (p - c).cwiseQuotient(r).squaredNorm() <= 1.0; };
  auto tube_z = [](const Vec3& p, double x, double y, double r) { return std::hypot(p.x() - x, p.y() - y) <= r; };
  for (int k = 0; k < kN; ++k)
    for (int j = 0; j < kN; ++j)
      for (int i = 0; i < kN; ++i) {
        const Vec3 p = v.grid.to_lps(Vec3(i, j, k));
        std::uint16_t x = 0;
        if (std::hypot(p.x() / 150.0, (p.y() + 50) / 150.0) <= 1.0) x = 1;          // body
        if (ell(p, Vec3(-65, 10, -20), Vec3(55, 29, 17))) x = 2;                       // kidney
        if (ell(p, Vec3(-50, 5, -20), Vec3(14, 9, 6))) x = 3;                          // pelvis
        if ((p - Vec3(-85, 15, -40)).norm() <= 6) x = 4;                               // stone
        if (tube_z(p, -60 - 0.1 * p.z(), 45, 3) && p.z() > -20 && p.z() < 60) x = 5;   // rib 11
        if (tube_z(p, -70 - 0.1 * p.z(), 55, 3) && p.z() > -60 && p.z() < 20) x = 6;   // rib 12
        if (tube_z(p, 0, 10, 14) || (std::abs(p.x()) < 8 && p.y() > 10 && p.y() < 75)) x = 7;  // vertebrae
        if (ell(p, Vec3(-80, -40, 60), Vec3(75, 70, 40))) x = 8;                       // liver
        if (tube_z(p, -110, -20, 20) && p.z() < -30) x = 9;                            // colon
        if (tube_z(p, 18, -28, 11)) x = 10;                                            // aorta
        v.values[v.grid.linear(i, j, k)] = x;
      }
  return v;
}

const char* const kTable = R"([imaging]
labelmaps = ["phantom.nrrd"]
[[structure]]
name = "body"
label = 1
class = "body"
[[structure]]
name = "kidney_right"
label = 2
class = "kidney"
[[structure]]
name = "renal pelvis"
label = 3
class = "collecting_system"
[[structure]]
name = "stone"
label = 4
class = "stone"
[[structure]]
name = "rib_right_11"
label = 5
class = "bone"
margin_mm = 6
[[structure]]
name = "rib_right_12"
label = 6
class = "bone"
[[structure]]
name = "vertebrae"
label = 7
class = "bone"
[[structure]]
name = "liver"
label = 8
class = "organ"
[[structure]]
name = "colon"
label = 9
class = "bowel"
[[structure]]
name = "aorta"
label = 10
class = "vessel"
)";

void BM_Import256TenStructures(benchmark::State& state) {
  const std::string dir = "/tmp/pcnl-bench-import-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  imaging::NrrdWriteOptions o;
  o.encoding = imaging::NrrdEncoding::raw;
  imaging::write_nrrd(phantom(), dir + "/phantom.nrrd", o);
  std::ofstream(dir + "/labels.toml") << kTable;
  const anatomy::LabelTable table = anatomy::load_label_table(dir + "/labels.toml");
  imaging::ImportOptions io;
  io.threads = 2;
  std::size_t nodes = 0, fields = 0;
  // Wall time per stage (read, map + ROI, fields) of the last iteration, for the figures.
  using Clock = std::chrono::steady_clock;
  Clock::time_point t0, t_map, t_fields;
  io.progress = [&](const std::string& stage, double) {
    if (stage == "map") t_map = Clock::now();
    if (stage.rfind("field ", 0) == 0 && t_fields < t_map) t_fields = Clock::now();
  };
  for (auto _ : state) {
    t0 = Clock::now(), t_map = t_fields = Clock::time_point{};
    const imaging::ImportResult r = imaging::import_anatomy(table, io);
    const auto t1 = Clock::now();
    state.counters["read_s"] = std::chrono::duration<double>(t_map - t0).count();
    state.counters["map_s"] = std::chrono::duration<double>(t_fields - t_map).count();
    state.counters["fields_s"] = std::chrono::duration<double>(t1 - t_fields).count();
    nodes = r.sdf.grid.voxels(), fields = r.sdf.fields.size();
    benchmark::DoNotOptimize(r.sdf.fields.data());
  }
  state.counters["roi_Mnodes"] = double(nodes) / 1e6;
  state.counters["fields"] = double(fields);
  state.SetLabel("256^3 @ 0.8 mm, 10 structures, 2 threads, budget <= 5 s");
  std::filesystem::remove_all(dir);
}

}  // namespace

BENCHMARK(BM_Import256TenStructures)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

}  // namespace pcnl::bench
