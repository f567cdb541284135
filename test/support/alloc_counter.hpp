// Counts every call of the global operator new in the binary that links alloc_counter.cpp,
// so a test can prove a real-time path performs zero heap allocations.
#pragma once

#include <cstdint>

namespace pcnl::testing {

std::uint64_t heap_allocations();  ///< operator new calls so far, all threads

/// Allocations made while it lived: `AllocationScope s; run(); EXPECT_EQ(s.count(), 0u);`
class AllocationScope {
 public:
  AllocationScope() : start_(heap_allocations()) {}
  std::uint64_t count() const { return heap_allocations() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace pcnl::testing
