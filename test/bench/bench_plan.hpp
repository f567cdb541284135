// Planning benchmarks (bench_plan.cpp): NSGA-II on the six test problems (ZDT1 at 100 × 250 is
// the reference case: time and hypervolume), and the phantom and patient-like plans at
// population 200 × 250 generations (budget ≤ 1 s each on 2 cores). They run once before
// Google Benchmark; one path evaluation and the geometry queries are Google Benchmarks.
#pragma once

#include <map>
#include <string>

namespace pcnl::bench {

void run_plans();
void print_plan_summary(const std::map<std::string, double>& ns);

}  // namespace pcnl::bench
