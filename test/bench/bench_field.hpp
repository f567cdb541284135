// Guidance-field benchmarks (bench_field.cpp): the builds run once before Google Benchmark
// (they take seconds), the lookup is a Google Benchmark.
#pragma once

#include <map>
#include <string>

namespace pcnl::bench {

void run_field_builds();
void print_field_summary(const std::map<std::string, double>& ns);

}  // namespace pcnl::bench
