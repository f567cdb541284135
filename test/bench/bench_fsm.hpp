// The procedure-machine benchmarks (bench_fsm.cpp) and their summary for pcnl-bench's report.
#pragma once

#include <map>
#include <string>

namespace pcnl::bench {

/// Prints the dispatch, interlock and tick figures from the per-benchmark times [ns].
void print_fsm_summary(const std::map<std::string, double>& ns);

}  // namespace pcnl::bench
