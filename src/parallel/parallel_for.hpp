// The one place in src/ that starts threads: a small parallel-for over the indices [0, n) on
// a fixed number of workers, for the numerics that are worth it (the field build, NSGA-II's
// evaluations and sorting). Results never depend on scheduling when the body obeys two rules:
// each index's work depends only on the index (it writes only its own outputs), and anything
// accumulated per worker is either order-free (max, integer counts) or, with the static
// partition, combined by the caller in worker order (worker w always gets the same contiguous
// block of indices for the same n and worker count). Progress (the fraction of indices done) is
// reported on the calling thread, so the caller may print; no clock is read here: the calling
// thread wakes when a chunk completes. An exception thrown by the body stops the hand-out of
// further chunks and the first one (in time) is rethrown on the calling thread once every
// worker has stopped.
#pragma once

#include <cstddef>
#include <functional>

namespace pcnl::parallel {

/// The number of workers a request means: threads ≥ 1 as given, threads ≤ 0 every core (at
/// least 1).
int worker_count(int threads) noexcept;

/// Called on the calling thread with the fraction of indices done, non-decreasing, ending with
/// exactly 1.0 (also for an empty range).
using Progress = std::function<void(double fraction)>;

struct ForOptions {
  int threads = 0;  ///< workers; ≤ 0: every core. Never more workers than chunks.
  /// 0: static partition, one contiguous block per worker (block w = [n·w/W, n·(w+1)/W)).
  /// c ≥ 1: chunks of c indices handed out in order to whichever worker is free (balances
  /// uneven work; which worker runs an index is then not fixed).
  std::size_t chunk = 0;
  Progress progress;  ///< optional
};

/// body(begin, end, worker) runs the indices [begin, end) on worker `worker` ∈ [0, W), where
/// W = min(worker_count(threads), number of chunks); each index is in exactly one call. With
/// one worker and no progress everything runs on the calling thread. Returns W (0 for n = 0).
/// Rethrows the first exception a body threw.
int parallel_for(std::size_t n, const ForOptions& options,
                 const std::function<void(std::size_t begin, std::size_t end, int worker)>& body);

}  // namespace pcnl::parallel
