// The controller's benchmarks (bench_controller.cpp): the whole tick's time distribution with
// every simulated backend over a full procedure, the run-time anatomy guard's own cost per tick
// for the phantom and the patient-like scenario (budget ≤ 2 µs), and the real-time loop's
// jitter on this host.
// They run once, outside Google Benchmark, and print their figures.
#pragma once

namespace pcnl::bench {

void run_controller();

}  // namespace pcnl::bench
