// pcnl-plan's whole-number options (--threads, --pop, --generations, --seed), checked with the
// option named, and the `benchmark` subcommand: NSGA-II on a ZDT/DTLZ test problem with its
// hypervolume against the problem's reference point (specs/path-planning.md).
#pragma once

#include "tools/common/cli.hpp"

namespace pcnl::plan_tool {

/// --threads: 0 (every core) to 256.
int threads_of(const cli::Args& a);
/// --NAME as an integer in [lo, hi], `fallback` when absent.
int int_option(const cli::Args& a, const char* name, int fallback, int lo, int hi);
/// `pcnl-plan benchmark`: prints the run as text or JSON (SI, the unit in each key).
int benchmark_cmd(const cli::Args& a);

}  // namespace pcnl::plan_tool
