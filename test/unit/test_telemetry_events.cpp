// The telemetry log's events (src/telemetry/event.hpp): they round-trip beside the tick records
// in one sequence, a damaged event is refused naming its byte, a version 1 log (ticks only) still
// reads and a newer version is refused by its number; the tick's event ring never allocates,
// drops and counts when full, and the writer then says in the log how many were lost.
#include <unistd.h>

#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hal/telemetry/log_writer.hpp"
#include "src/safety/interlock.hpp"
#include "src/telemetry/record.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::telemetry {
namespace {

TickRecord tick(std::uint64_t k) {
  TickRecord r;
  r.t_ns = static_cast<std::int64_t>(k) * 1'000'000;
  r.tick = k;
  r.state = 2;
  return r;
}

EventRecord trip(std::uint64_t k) {
  EventRecord e;
  e.t_ns = static_cast<std::int64_t>(k) * 1'000'000;
  e.tick = k;
  e.kind = EventKind::trip;
  e.subject = static_cast<std::uint8_t>(safety::Interlock::heartbeat_arm);
  e.value = 0.127, e.limit = 0.025, e.index = -1;
  e.say("heartbeat_arm: newest sample %.1f ms old, limit %.1f ms", 127.0, 25.0);
  return e;
}

// A log of `n` ticks with a trip event after every fourth; `offsets` gets each event's byte.
std::vector<std::uint8_t> mixed_log(int n, std::vector<std::size_t>* offsets = nullptr, std::uint32_t version = kVersion) {
  std::vector<std::uint8_t> b(kHeaderBytes);
  encode_header(5, b.data(), version);
  std::uint32_t seq = 0;
  for (int k = 0; k < n; ++k) {
    std::size_t at = b.size();
    b.resize(at + kRecordBytes);
    encode(tick(static_cast<std::uint64_t>(k)), seq++, b.data() + at);
    if (version < 2 || k % 4 != 3) continue;
    at = b.size();
    if (offsets) offsets->push_back(at);
    b.resize(at + kEventBytes);
    encode(trip(static_cast<std::uint64_t>(k)), seq++, b.data() + at);
  }
  return b;
}

TEST(TelemetryEvents, GIVEN_ticks_and_events_in_one_log_WHEN_read_THEN_every_field_of_each_comes_back_in_order) {
  const auto b = mixed_log(20);
  const LogContents c = parse_log(b.data(), b.size(), "mixed.log");
  EXPECT_EQ(c.end, LogEnd::clean) << c.problem;
  EXPECT_EQ(c.version, kVersion);
  EXPECT_EQ(c.records.size(), 20u);
  ASSERT_EQ(c.events.size(), 5u);
  const EventRecord& e = c.events[2];
  EXPECT_EQ(e.kind, EventKind::trip);
  EXPECT_EQ(e.tick, 11u);
  EXPECT_EQ(e.t_ns, 11'000'000);
  EXPECT_EQ(e.subject, static_cast<std::uint8_t>(safety::Interlock::heartbeat_arm));
  EXPECT_DOUBLE_EQ(e.value, 0.127);
  EXPECT_DOUBLE_EQ(e.limit, 0.025);
  EXPECT_EQ(e.index, -1);
  EXPECT_STREQ(e.text.data(), "heartbeat_arm: newest sample 127.0 ms old, limit 25.0 ms");
  EXPECT_EQ(event_text(e), "heartbeat_arm: newest sample 127.0 ms old, limit 25.0 ms [value 0.127, limit 0.025 SI]");
  const std::string j = event_json(e, 0, [](std::uint32_t) noexcept { return "S"; });
  EXPECT_NE(j.find("\"kind\":\"trip\",\"text\":\"heartbeat_arm: newest sample 127.0 ms old"), std::string::npos) << j;
  EXPECT_NE(j.find("\"interlock\":\"heartbeat_arm\",\"value_si\":0.127,\"limit_si\":0.025,\"index\":-1"), std::string::npos) << j;
}

TEST(TelemetryEvents, GIVEN_a_flipped_byte_in_an_event_WHEN_read_THEN_the_read_stops_there_naming_the_event_and_its_byte) {
  std::vector<std::size_t> at;
  auto b = mixed_log(20, &at);
  b[at[1] + 40] ^= 0x01;  // inside the second event's payload
  const LogContents c = parse_log(b.data(), b.size(), "bad.log");
  EXPECT_EQ(c.end, LogEnd::corrupt);
  EXPECT_EQ(c.events.size(), 1u) << "the event before it is kept, nothing after it is misread";
  EXPECT_EQ(c.records.size(), 8u);
  // The second event is item 9 of the sequence (ticks 0..7 and the first event before it).
  EXPECT_NE(c.problem.find("corrupt event 9 at byte " + std::to_string(at[1]) + ": checksum mismatch"), std::string::npos)
      << c.problem;
  EXPECT_EQ(c.good_bytes, at[1]);
}

TEST(TelemetryEvents, GIVEN_a_version_1_log_WHEN_read_THEN_its_ticks_read_as_before_with_no_events) {
  const auto b = mixed_log(12, nullptr, 1);
  const LogContents c = parse_log(b.data(), b.size(), "old.log");
  EXPECT_EQ(c.end, LogEnd::clean) << c.problem;
  EXPECT_EQ(c.version, 1u);
  EXPECT_EQ(c.records.size(), 12u);
  EXPECT_TRUE(c.events.empty());
}

TEST(TelemetryEvents, GIVEN_a_log_of_a_newer_version_WHEN_read_THEN_it_is_refused_naming_the_version) {
  const auto b = mixed_log(3, nullptr, kVersion + 1);
  try {
    parse_log(b.data(), b.size(), "new.log");
    FAIL() << "a newer version was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("new.log: log version " + std::to_string(kVersion + 1) + " (bytes 8-11)"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("written by a newer pcnld"), std::string::npos) << e.what();
  }
}

TEST(TelemetryEventRing, GIVEN_a_full_ring_WHEN_the_tick_pushes_more_THEN_it_never_allocates_or_waits_and_the_loss_is_logged) {
  const std::string file = ::testing::TempDir() + "/event-ring.log";
  hal::TelemetryLog log;
  // The writer is not running yet: nothing drains, so the ring fills.
  int accepted = 0;
  {
    pcnl::testing::ThreadAllocationScope scope;
    for (int k = 0; k < static_cast<int>(hal::TelemetryLog::kEventSlots) + 10; ++k)
      accepted += log.event(trip(static_cast<std::uint64_t>(k)));
    EXPECT_EQ(scope.count(), 0u) << "the tick's side of the event ring allocates nothing";
  }
  EXPECT_EQ(accepted, static_cast<int>(hal::TelemetryLog::kEventSlots));
  EXPECT_EQ(log.events_dropped(), 10u);
  std::string err;
  ASSERT_TRUE(log.open(file, 0, err)) << err;
  for (int k = 0; k < 20000 && log.events_written() < hal::TelemetryLog::kEventSlots + 1; ++k) usleep(500);  // drained
  {
    pcnl::testing::ThreadAllocationScope scope;
    for (int k = 0; k < 50; ++k) {
      while (!log.record(tick(static_cast<std::uint64_t>(k)))) usleep(100);
      while (!log.event(trip(static_cast<std::uint64_t>(1000 + k)))) usleep(100);  // a test may wait; a tick drops
    }
    EXPECT_EQ(scope.count(), 0u);
  }
  log.close();
  const LogContents c = read_log(file);
  EXPECT_EQ(c.end, LogEnd::clean) << c.problem;
  EXPECT_EQ(c.records.size(), 50u);
  ASSERT_EQ(c.events.size(), hal::TelemetryLog::kEventSlots + 1 + 50);
  const EventRecord& lost = c.events[hal::TelemetryLog::kEventSlots];
  EXPECT_EQ(lost.kind, EventKind::lost);
  EXPECT_DOUBLE_EQ(lost.value, 10.0);
  EXPECT_STREQ(lost.text.data(), "10 events lost: the event ring was full");
  EXPECT_EQ(log.events_written(), c.events.size());
}

TEST(TelemetryEvents, GIVEN_a_file_WHEN_hashed_THEN_it_is_the_fnv1a_64_of_its_bytes) {
  const std::string file = ::testing::TempDir() + "/hashed.txt";
  FILE* f = std::fopen(file.c_str(), "wb");
  std::fputs("a", f);
  std::fclose(f);
  EXPECT_EQ(hash_text(file_hash(file)), "af63dc4c8601ec8c");  // FNV-1a 64 of "a" (the published test vector)
  EXPECT_THROW(file_hash(file + ".missing"), std::runtime_error);
}

}  // namespace
}  // namespace pcnl::telemetry
