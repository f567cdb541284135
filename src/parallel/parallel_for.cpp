#include "src/parallel/parallel_for.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace pcnl::parallel {

namespace {

/// What the workers and the calling thread share during one parallel_for.
struct Shared {
  std::mutex m;
  std::condition_variable cv;
  std::size_t done = 0;      // indices finished (guarded by m)
  int running = 0;           // workers not yet returned (guarded by m)
  std::exception_ptr error;  // the first exception (guarded by m)
  std::atomic<std::size_t> next_chunk{0};
  std::atomic<bool> stop{false};

  void finished(std::size_t count) {
    {
      const std::lock_guard<std::mutex> lock(m);
      done += count;
    }
    cv.notify_one();
  }
  void failed(std::exception_ptr e) {
    const std::lock_guard<std::mutex> lock(m);
    if (!error) error = std::move(e);
    stop = true;
  }
  void returned() {
    {
      const std::lock_guard<std::mutex> lock(m);
      --running;
    }
    cv.notify_one();
  }
};

/// Worker k's share: its static block, or chunks taken in order until none is left.
void run_worker(Shared& sh, std::size_t n, const ForOptions& o, int workers, int k,
                const std::function<void(std::size_t, std::size_t, int)>& body) {
  try {
    if (o.chunk == 0) {
      const std::size_t w = static_cast<std::size_t>(workers), kk = static_cast<std::size_t>(k);
      const std::size_t begin = n * kk / w, end = n * (kk + 1) / w;
      body(begin, end, k);
      sh.finished(end - begin);
    } else {
      const std::size_t chunks = (n + o.chunk - 1) / o.chunk;
      for (std::size_t c = sh.next_chunk++; c < chunks && !sh.stop; c = sh.next_chunk++) {
        const std::size_t begin = c * o.chunk, end = std::min(n, begin + o.chunk);
        body(begin, end, k);
        sh.finished(end - begin);
      }
    }
  } catch (...) {
    sh.failed(std::current_exception());
  }
  sh.returned();
}

/// The calling thread's part when progress is asked for: report each new count of finished
/// indices until every worker has returned. An exception from the callback stops the run.
void report_progress(Shared& sh, std::size_t n, const Progress& progress) {
  std::unique_lock<std::mutex> lock(sh.m);
  std::size_t seen = 0;
  while (sh.running > 0) {
    sh.cv.wait(lock, [&] { return sh.running == 0 || sh.done != seen; });
    if (sh.done == seen) continue;
    seen = sh.done;
    if (seen >= n || sh.error) continue;  // 1.0 is reported once, after the join
    lock.unlock();
    try {
      progress(static_cast<double>(seen) / static_cast<double>(n));
    } catch (...) {
      sh.failed(std::current_exception());
    }
    lock.lock();
  }
}

}  // namespace

int worker_count(int threads) noexcept {
  if (threads >= 1) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

int parallel_for(std::size_t n, const ForOptions& o,
                 const std::function<void(std::size_t begin, std::size_t end, int worker)>& body) {
  if (n == 0) {
    if (o.progress) o.progress(1.0);
    return 0;
  }
  const std::size_t chunks = o.chunk == 0 ? n : (n + o.chunk - 1) / o.chunk;
  const int workers = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(worker_count(o.threads)), chunks));
  Shared sh;
  sh.running = workers;
  // Without progress the calling thread is worker 0; with it, it only reports.
  const int first_thread = o.progress ? 0 : 1;
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(workers));
  try {
    for (int k = first_thread; k < workers; ++k) {
      pool.emplace_back(run_worker, std::ref(sh), n, std::cref(o), workers, k, std::cref(body));
    }
  } catch (...) {  // no thread could be started: the ones that did finish the work
    sh.failed(std::current_exception());
    const std::lock_guard<std::mutex> lock(sh.m);
    sh.running -= workers - first_thread - static_cast<int>(pool.size());
  }
  if (o.progress) {
    report_progress(sh, n, o.progress);
  } else {
    run_worker(sh, n, o, workers, 0, body);
  }
  for (std::thread& t : pool) t.join();
  if (sh.error) std::rethrow_exception(sh.error);
  if (o.progress) o.progress(1.0);
  return workers;
}

}  // namespace pcnl::parallel
