// The client side of the Meca500 protocol, without a socket: what our arm backends send and
// how they read what comes back (specs/meca500-protocol.md §10). State comes only from [2007];
// joints from the monitoring stream ([2210] encoders when enabled, else [2200] targets), each
// cycle closed by [2230]; command errors (1xxx) and status events (3xxx) are kept for the
// lifecycle calls. Feeding never allocates after construction.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "src/meca500/codec.hpp"

namespace pcnl::meca500 {

class ClientState {
 public:
  /// Consumes received bytes; `now_ns` stamps monitoring cycles completed in them.
  void feed(const char* data, std::size_t n, std::int64_t now_ns) noexcept;

  bool greeted() const { return greeting_ == 3000; }
  int greeting_code() const { return greeting_; }  ///< 3000 ok, 3001 busy, … (0: none yet)
  bool has_status() const { return has_status_; }
  const StatusFlags& flags() const { return flags_; }

  /// The newest complete monitoring cycle: joints [deg], robot timestamp [µs], host stamp [ns].
  std::uint64_t cycles() const { return cycles_; }
  const Joints6& joints() const { return joints_; }
  std::int64_t robot_time_us() const { return robot_us_; }
  std::int64_t cycle_stamp_ns() const { return cycle_ns_; }

  /// Counts of each reply code seen (codes 0..3999), to wait for acknowledgements.
  std::uint32_t seen(int code) const { return code >= 0 && code < 4000 ? seen_[code] : 0; }
  int last_error() const { return last_error_; }          ///< newest 1xxx or error-like 3xxx (0: none)
  std::uint32_t malformed() const { return malformed_; }  ///< frames that did not parse
  int last_sync() const { return last_sync_; }
  int last_checkpoint() const { return last_checkpoint_; }

 private:
  void frame(std::string_view f, std::int64_t now_ns) noexcept;

  FrameSplitter split_{false};
  int greeting_ = 0;
  bool has_status_ = false;
  StatusFlags flags_{};
  Joints6 joints_{}, pending_{};
  bool pending_valid_ = false, have_encoders_ = false;
  std::int64_t robot_us_ = 0, pending_us_ = 0, cycle_ns_ = 0;
  std::uint64_t cycles_ = 0;
  std::array<std::uint32_t, 4000> seen_{};
  int last_error_ = 0, last_sync_ = -1, last_checkpoint_ = 0;
  std::uint32_t malformed_ = 0;
};

}  // namespace pcnl::meca500
