// The parallel-for of src/parallel: every index exactly once under both schedules, the empty
// range, more workers than indices, progress on the calling thread (non-decreasing, ending with
// 1.0), results that do not depend on the worker count, exceptions carried to the caller, and
// the C library's reuse of thread stacks, in a forked child that a watchdog kills if it hangs.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "src/parallel/parallel_for.hpp"

namespace pcnl::parallel {
namespace {

/// How often each index of [0, n) was visited.
std::vector<int> visits(std::size_t n, const ForOptions& o) {
  std::vector<std::atomic<int>> seen(n);
  parallel_for(n, o, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) ++seen[i];
  });
  std::vector<int> out;
  for (auto& s : seen) out.push_back(s.load());
  return out;
}

TEST(ParallelFor, GivenAStaticPartitionWhenRunThenEveryIndexIsVisitedOnce) {
  for (int threads : {1, 2, 3, 7}) {
    ForOptions o;
    o.threads = threads;
    EXPECT_EQ(visits(1001, o), std::vector<int>(1001, 1)) << threads << " threads";
  }
}

TEST(ParallelFor, GivenChunksWhenRunThenEveryIndexIsVisitedOnce) {
  for (std::size_t chunk : {1u, 3u, 64u, 5000u}) {
    ForOptions o;
    o.threads = 3, o.chunk = chunk;
    EXPECT_EQ(visits(1001, o), std::vector<int>(1001, 1)) << "chunk " << chunk;
  }
}

TEST(ParallelFor, GivenAnEmptyRangeWhenRunThenTheBodyIsNotCalledAndProgressEndsAtOne) {
  std::vector<double> reports;
  ForOptions o;
  o.threads = 4;
  o.progress = [&](double f) { reports.push_back(f); };
  int calls = 0;
  EXPECT_EQ(parallel_for(0, o, [&](std::size_t, std::size_t, int) { ++calls; }), 0);
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(reports, std::vector<double>{1.0});
}

TEST(ParallelFor, GivenMoreThreadsThanIndicesWhenRunThenOneWorkerPerIndexAndEachOnce) {
  std::vector<std::atomic<int>> worker_of(3);
  ForOptions o;
  o.threads = 16;
  const int w = parallel_for(3, o, [&](std::size_t b, std::size_t e, int k) {
    for (std::size_t i = b; i < e; ++i) worker_of[i] += k + 1;
  });
  EXPECT_EQ(w, 3);
  int sum = 0;
  for (auto& x : worker_of) {
    EXPECT_GE(x.load(), 1);
    EXPECT_LE(x.load(), 3);
    sum += x.load();
  }
  EXPECT_EQ(sum, 1 + 2 + 3) << "three workers, one index each";
}

TEST(ParallelFor, GivenAStaticPartitionWhenRunTwiceThenEachWorkerGetsTheSameBlock) {
  // Worker w's block is [n·w/W, n·(w+1)/W): a per-worker reduction combined in worker order
  // is the same on every run.
  ForOptions o;
  o.threads = 3;
  std::vector<std::pair<std::size_t, std::size_t>> blocks(3);
  parallel_for(10, o, [&](std::size_t b, std::size_t e, int k) { blocks[static_cast<std::size_t>(k)] = {b, e}; });
  EXPECT_EQ(blocks, (std::vector<std::pair<std::size_t, std::size_t>>{{0, 3}, {3, 6}, {6, 10}}));
}

TEST(ParallelFor, GivenAPerIndexComputationWhenTheWorkerCountChangesThenTheResultDoesNot) {
  auto run = [](int threads, std::size_t chunk) {
    std::vector<double> out(777);
    ForOptions o;
    o.threads = threads, o.chunk = chunk;
    parallel_for(out.size(), o, [&](std::size_t b, std::size_t e, int) {
      for (std::size_t i = b; i < e; ++i) out[i] = std::sqrt(static_cast<double>(i)) * 1.000001;
    });
    return out;
  };
  const std::vector<double> one = run(1, 0);
  EXPECT_EQ(run(2, 0), one);
  EXPECT_EQ(run(5, 7), one);
}

TEST(ParallelFor, GivenProgressWhenRunThenItIsReportedOnTheCallingThreadNonDecreasingAndEndsAtOne) {
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<double> reports;
  bool on_caller = true;
  ForOptions o;
  o.threads = 3, o.chunk = 1;
  o.progress = [&](double f) {
    on_caller = on_caller && std::this_thread::get_id() == caller;
    reports.push_back(f);
  };
  std::atomic<int> body_on_caller{0};
  parallel_for(200, o, [&](std::size_t, std::size_t, int) {
    body_on_caller += std::this_thread::get_id() == caller;
    std::this_thread::yield();
  });
  EXPECT_TRUE(on_caller);
  EXPECT_EQ(body_on_caller.load(), 0) << "with progress the calling thread only reports";
  ASSERT_FALSE(reports.empty());
  for (std::size_t i = 1; i < reports.size(); ++i) EXPECT_LE(reports[i - 1], reports[i]);
  EXPECT_GE(reports.front(), 0.0);
  EXPECT_EQ(reports.back(), 1.0);
  EXPECT_EQ(std::count(reports.begin(), reports.end(), 1.0), 1);
}

TEST(ParallelFor, GivenABodyThatThrowsWhenRunThenTheCallerGetsTheException) {
  for (bool with_progress : {false, true}) {
    ForOptions o;
    o.threads = 3, o.chunk = 2;
    bool reached_one = false;
    if (with_progress) o.progress = [&](double f) { reached_one = reached_one || f == 1.0; };
    EXPECT_THROW(parallel_for(100, o,
                              [](std::size_t b, std::size_t, int) {
                                if (b == 40) throw std::runtime_error("index 40");
                              }),
                 std::runtime_error);
    EXPECT_FALSE(reached_one) << "a failed run does not claim to be complete";
  }
}

TEST(ParallelFor, GivenTheCallingThreadsBlockThrowsWhenRunThenTheOtherWorkersAreJoinedAndItPropagates) {
  ForOptions o;
  o.threads = 2;  // static: worker 0 (the calling thread) gets [0, 5)
  std::atomic<int> others{0};
  try {
    parallel_for(10, o, [&](std::size_t b, std::size_t, int) {
      if (b == 0) throw std::invalid_argument("first block");
      ++others;
    });
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "first block");
  }
  EXPECT_EQ(others.load(), 1) << "the other worker ran its block and was joined";
}

TEST(ParallelFor, GivenZeroThreadsWhenCountingWorkersThenEveryCoreIsUsed) {
  EXPECT_EQ(worker_count(0), static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  EXPECT_EQ(worker_count(-3), worker_count(0));
  EXPECT_EQ(worker_count(5), 5);
}

/// In a child process of its own group: threads started and joined three times (the second
/// and third reuse the stacks the C library cached), then a fork whose child starts threads
/// again. Exit 0 when every index was visited each time.
[[noreturn]] void thread_churn_child() {
  setpgid(0, 0);
  const auto churn = [] {
    const std::vector<int> v = visits(64, ForOptions{.threads = 3, .chunk = 4, .progress = {}});
    return std::all_of(v.begin(), v.end(), [](int c) { return c == 1; });
  };
  for (int k = 0; k < 3; ++k) {
    if (!churn()) _exit(2);
  }
  const pid_t grandchild = fork();
  if (grandchild == 0) _exit(churn() ? 0 : 3);
  int status = 0;
  if (grandchild < 0 || waitpid(grandchild, &status, 0) != grandchild) _exit(4);
  _exit(WIFEXITED(status) ? WEXITSTATUS(status) : 5);
}

TEST(ParallelFor, GivenThreadsStartedAndJoinedWhenTheProcessForksThenBothStartThreadsAgainAndExit) {
  // The hang of the 2026-12-18 arm64 run under qemu-user (a loader and a C library from two
  // glibc builds: pthread_create walked a stack cache that was not one): here it fails instead.
  const pid_t child = fork();
  ASSERT_GE(child, 0) << "fork failed";
  if (child == 0) thread_churn_child();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  int status = 0;
  pid_t done = 0;
  while ((done = waitpid(child, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (done == 0) {
    kill(-child, SIGKILL);
    kill(child, SIGKILL);
    waitpid(child, &status, 0);
    FAIL() << "the child starting threads did not exit within 120 s: pthread_create or fork loops "
              "(under qemu-user: a loader and a C library of two glibc builds, tools/cross/test.sh)";
  }
  ASSERT_EQ(done, child);
  ASSERT_TRUE(WIFEXITED(status)) << "the child was killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0) << "2: an index was not visited once; 3: not in the forked "
                                       "grandchild; 4: fork or waitpid failed; 5: the grandchild died";
}

}  // namespace
}  // namespace pcnl::parallel
