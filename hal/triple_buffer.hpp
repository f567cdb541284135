// A lock-free triple buffer: one writer thread publishes the newest value, one reader takes
// the newest published value, neither ever waits or sees a torn value. How device I/O threads
// meet the control tick (DESIGN.md: lock-free single-writer buffers).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace pcnl::hal {

template <class T>
class TripleBuffer {
 public:
  /// Writer: the slot to fill, then publish().
  T& write_slot() { return slots_[write_]; }
  void publish() noexcept {
    write_ = middle_.exchange(static_cast<std::uint8_t>(write_ | kDirty), std::memory_order_acq_rel) & kIndex;
  }
  /// Reader: true when a newer value was published since the last take; `out` is the newest.
  bool take(T& out) noexcept {
    const bool fresh = (middle_.load(std::memory_order_acquire) & kDirty) != 0;
    if (fresh) read_ = middle_.exchange(read_, std::memory_order_acq_rel) & kIndex;
    out = slots_[read_];
    return fresh;
  }

 private:
  static constexpr std::uint8_t kDirty = 0x4, kIndex = 0x3;
  std::array<T, 3> slots_{};
  std::uint8_t write_ = 0, read_ = 1;
  std::atomic<std::uint8_t> middle_{2};
};

}  // namespace pcnl::hal
