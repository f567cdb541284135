// `pcnl-assess study`: runs the simulated training study (study.hpp) and reports it — the
// table per group and trial, the between-group tests for the last training trial and the
// retention trial, JSON, and the PNG plots (plot_study.py; skipped with a note when python3's
// matplotlib is missing).
#pragma once

#include "tools/common/cli.hpp"

namespace pcnl::assess::study {

/// Exit status: 0 ok (also when only the plots were skipped for want of matplotlib), 1 the
/// plot script failed; bad options throw cli::UsageError.
int study_command(const cli::Args& a);

}  // namespace pcnl::assess::study
