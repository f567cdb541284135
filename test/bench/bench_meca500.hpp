// Meca500 benchmarks (bench_meca500.cpp): over loopback against meca500-sim, the command round
// trip (SyncCmdQueue → [2097]) and the MoveJointsVel streaming rate the emulator sustains.
#pragma once

namespace pcnl::bench {

/// Runs both and prints them; says so and returns when the emulator cannot be started.
void run_meca500();

}  // namespace pcnl::bench
