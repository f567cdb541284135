#include "tools/pcnl-plan/options.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/opt/hypervolume.hpp"
#include "src/opt/nsga2.hpp"
#include "src/opt/test_problems.hpp"

namespace pcnl::plan_tool {

int threads_of(const cli::Args& a) {
  const double t = a.number_or("threads", 0);
  if (!(t >= 0 && t <= 256 && t == std::floor(t))) throw cli::UsageError("--threads: expected 0 to 256");
  return static_cast<int>(t);
}

int int_option(const cli::Args& a, const char* name, int fallback, int lo, int hi) {
  const double v = a.number_or(name, fallback);
  if (!(v >= lo && v <= hi && v == std::floor(v))) {
    throw cli::UsageError(std::string("--") + name + ": expected an integer from " + std::to_string(lo) + " to " +
                          std::to_string(hi));
  }
  return static_cast<int>(v);
}

int benchmark_cmd(const cli::Args& a) {
  const std::string name = a.value_or("problem", "zdt1");
  opt::Problem p;
  try {
    p = opt::test_problem(name);
  } catch (const std::invalid_argument&) {
    throw cli::UsageError("--problem: expected zdt1, zdt2, zdt3, zdt4, zdt6 or dtlz2, found '" + name + "'");
  }
  opt::Nsga2Params prm;
  prm.population = int_option(a, "pop", 100, 4, 100000);
  if (prm.population % 2) throw cli::UsageError("--pop: expected an even number");
  prm.generations = int_option(a, "generations", 250, 0, 1000000);
  prm.seed = static_cast<std::uint64_t>(int_option(a, "seed", 1, 0, 2147483647));
  prm.threads = threads_of(a);
  const auto t0 = std::chrono::steady_clock::now();
  const opt::Nsga2Result r = opt::nsga2(p, prm);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<std::vector<double>> front;
  for (const opt::Individual& i : r.front) front.push_back(i.f);
  const std::vector<double> ref = opt::reference_point(name);
  const double hv = opt::hypervolume(front, ref);
  if (a.flag("json")) {
    std::string o = "{\"problem\":\"" + name + "\",\"population\":" + std::to_string(prm.population) +
                    ",\"generations\":" + std::to_string(prm.generations) + ",\"seed\":" + std::to_string(prm.seed) +
                    ",\"evaluations\":" + std::to_string(r.evaluations) + ",\"duration_s\":" + cli::num(seconds) +
                    ",\"hypervolume\":" + cli::num(hv) + ",\"reference\":[";
    for (std::size_t k = 0; k < ref.size(); ++k) o += (k ? "," : "") + cli::num(ref[k]);
    o += "],\"front\":[";
    for (std::size_t i = 0; i < front.size(); ++i) {
      o += i ? ",[" : "[";
      for (std::size_t k = 0; k < front[i].size(); ++k) o += (k ? "," : "") + cli::num(front[i][k]);
      o += "]";
    }
    std::printf("%s]}\n", o.c_str());
  } else {
    std::printf(
        "%s: population %d, %d generations, seed %llu: %zu points on the first front, hypervolume %.4f "
        "(reference",
        name.c_str(), prm.population, prm.generations, static_cast<unsigned long long>(prm.seed), front.size(), hv);
    for (double v : ref) std::printf(" %g", v);
    std::printf("), %.3f s, %ld evaluations\n", seconds, r.evaluations);
  }
  return 0;
}

}  // namespace pcnl::plan_tool
