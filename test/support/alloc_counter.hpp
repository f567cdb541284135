// Counts every call of the global operator new in the binary that links alloc_counter.cpp,
// so a test can prove a real-time path performs zero heap allocations.
#pragma once

#include <cstdint>

namespace pcnl::testing {

std::uint64_t heap_allocations();              ///< operator new calls so far, all threads
std::uint64_t heap_allocations_this_thread();  ///< operator new calls so far, this thread

/// Allocations made while it lived: `AllocationScope s; run(); EXPECT_EQ(s.count(), 0u);`
class AllocationScope {
 public:
  AllocationScope() : start_(heap_allocations()) {}
  std::uint64_t count() const { return heap_allocations() - start_; }

 private:
  std::uint64_t start_;
};

/// Allocations made by this thread while it lived (other threads, e.g. device I/O, not counted).
class ThreadAllocationScope {
 public:
  ThreadAllocationScope() : start_(heap_allocations_this_thread()) {}
  std::uint64_t count() const { return heap_allocations_this_thread() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace pcnl::testing
