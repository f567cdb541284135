// The telemetry log: records round-trip, every damage is told apart (torn tail, corruption, bad
// header), the ring never blocks or allocates on the tick's side, and a writer killed mid-run
// leaves a log that reads cleanly up to its last flush. The CSV names what a person reads, and
// the interlock bits of the record are pinned to their names (a log-format contract).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>

#include "hal/spsc_ring.hpp"
#include "hal/telemetry/log_writer.hpp"
#include "src/safety/interlock.hpp"
#include "src/telemetry/record.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::telemetry {
namespace {

TickRecord sample(std::uint64_t k) {
  TickRecord r;
  r.t_ns = static_cast<std::int64_t>(k) * 1'000'000 + 17;
  r.tick = k;
  r.state = 7 + static_cast<std::uint32_t>(k % 5);
  r.interlocks = k % 3 == 0 ? 0x10u : 0u;
  r.tick_ns = 4200 + static_cast<std::uint32_t>(k);
  r.flags = kPedal | (k % 2 ? kClutch : 0);
  r.phase = static_cast<std::uint8_t>(k % 5);
  r.ik_status = 1;
  for (int i = 0; i < 6; ++i) r.q_measured[i] = 0.1 * i + 1e-6 * static_cast<double>(k), r.q_command[i] = -0.2 * i;
  r.tip = {0.2, 0.01 * static_cast<double>(k), 0.1}, r.tip_target = {0.2, 0.0, 0.09};
  r.device = {0.01, -0.02, 0.03}, r.force = {0.5, -1.5, 2.0};
  r.rcm_deviation = 1e-4, r.tip_error = 2e-4, r.path_deviation = 3e-4, r.depth = 0.05;
  return r;
}

/// A stand-in for fsm::state_path_of_id (src/ does not see fsm/; test/fsm pins the real one).
const char* fake_state_names(std::uint32_t id) noexcept { return id == 9 ? "Procedure/Navigation/Teleop" : "Other"; }

std::vector<std::uint8_t> log_bytes(int n) {
  std::vector<std::uint8_t> b(kHeaderBytes + n * kRecordBytes);
  encode_header(123456789, b.data());
  for (int k = 0; k < n; ++k) encode(sample(k), static_cast<std::uint32_t>(k), b.data() + kHeaderBytes + k * kRecordBytes);
  return b;
}

TEST(TelemetryRecord, RoundTripsEveryField) {
  const auto b = log_bytes(50);
  const LogContents c = parse_log(b.data(), b.size(), "t.log");
  EXPECT_EQ(c.end, LogEnd::clean);
  EXPECT_EQ(c.start_ns, 123456789);
  ASSERT_EQ(c.records.size(), 50u);
  const TickRecord a = sample(31), r = c.records[31];
  EXPECT_EQ(r.t_ns, a.t_ns);
  EXPECT_EQ(r.tick, a.tick);
  EXPECT_EQ(r.state, a.state);
  EXPECT_EQ(r.interlocks, a.interlocks);
  EXPECT_EQ(r.flags, a.flags);
  EXPECT_EQ(r.phase, a.phase);
  EXPECT_EQ(r.q_measured, a.q_measured);
  EXPECT_EQ(r.force, a.force);
  EXPECT_EQ(r.depth, a.depth);
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>("123456789"), 9), 0xCBF43926u) << "CRC-32/IEEE check value";
  EXPECT_NE(csv_row(r, &fake_state_names).find("0.031000017,31,"), std::string::npos) << csv_row(r, &fake_state_names);
  const std::string head = csv_header(), row = csv_row(r, &fake_state_names);
  EXPECT_EQ(std::count(head.begin(), head.end(), ','), std::count(row.begin(), row.end(), ','));
}

TEST(TelemetryCsv, NamesTheStatePhaseAndInterlocksAndKeepsTheNumbersAtTheEnd) {
  // GIVEN a record in Teleop (id 9), navigation, with e-stop chain and node fault latched
  TickRecord r = sample(4);
  r.state = 9;
  r.phase = 3;
  r.interlocks = safety::bit(safety::Interlock::estop_chain) | safety::bit(safety::Interlock::safety_node_fault);
  // WHEN written as CSV
  const std::string row = csv_row(r, &fake_state_names), head = csv_header();
  // THEN the columns a person reads are names, and the numbers follow at the end
  EXPECT_EQ(head.rfind("t_s,tick,state,phase,flags,interlocks,", 0), 0u) << head;
  EXPECT_NE(row.find(",4,Procedure/Navigation/Teleop,navigation,1,estop_chain|safety_node_fault,"), std::string::npos) << row;
  EXPECT_TRUE(head.ends_with(",depth_m,state_id,interlock_mask")) << head;
  EXPECT_TRUE(row.ends_with(",9,5")) << row;
  // AND nothing latched is an empty field, not a number
  r.interlocks = 0;
  EXPECT_NE(csv_row(r, &fake_state_names).find(",navigation,1,,"), std::string::npos) << csv_row(r, &fake_state_names);
}

TEST(TelemetryFormat, InterlockBitsAndPhasesArePinnedToTheirNames) {
  // The record's interlock mask is bit k = safety::Interlock k: old logs must read the same.
  const char* const bits[] = {"estop_chain",   "enable_pedal",       "safety_node_fault", "heartbeat_haptic",
                              "heartbeat_arm", "heartbeat_can_node", "joint_divergence",  "joint_limit_margin",
                              "joint_speed",   "rcm_deviation",      "forbidden_region",  "workspace_box",
                              "force_clamp",   "ik_failure",         "tick_overrun",      "non_finite"};
  ASSERT_EQ(std::size(bits), static_cast<std::size_t>(safety::kInterlockCount));
  for (int k = 0; k < safety::kInterlockCount; ++k) EXPECT_EQ(interlock_names(1u << k), bits[k]) << "bit " << k;
  EXPECT_EQ(interlock_names(0), "");
  EXPECT_EQ(interlock_names(0x1u | 0x4000u, ", "), "estop_chain, tick_overrun");
  EXPECT_EQ(interlock_names(1u << 20), "bit20") << "a bit from a newer build is still shown";
  const char* const phases[] = {"none", "incision", "puncture", "navigation", "retraction"};
  for (int k = 0; k < kPhaseCount; ++k) EXPECT_STREQ(phase_name(static_cast<std::uint8_t>(k)), phases[k]);
  EXPECT_STREQ(phase_name(5), "?");
}

TEST(TelemetryRecord, ATornTailCorruptionAndABadHeaderAreToldApart) {
  auto b = log_bytes(20);
  // Cut mid-record: the first 19 records read, the tail is torn.
  const LogContents torn = parse_log(b.data(), b.size() - 40, "t.log");
  EXPECT_EQ(torn.end, LogEnd::torn_tail);
  EXPECT_EQ(torn.records.size(), 19u);
  EXPECT_NE(torn.problem.find("torn last record at byte"), std::string::npos) << torn.problem;
  // The last record complete in length but with bad bytes (a lost page): torn too.
  auto last = b;
  last[last.size() - 10] ^= 0xFF;
  EXPECT_EQ(parse_log(last.data(), last.size(), "t.log").end, LogEnd::torn_tail);
  EXPECT_EQ(parse_log(last.data(), last.size(), "t.log").records.size(), 19u);
  // A flipped bit in the middle: corruption, reported where, never misread.
  auto mid = b;
  mid[kHeaderBytes + 5 * kRecordBytes + 40] ^= 0x01;
  const LogContents c = parse_log(mid.data(), mid.size(), "t.log");
  EXPECT_EQ(c.end, LogEnd::corrupt);
  EXPECT_EQ(c.records.size(), 5u);
  EXPECT_NE(c.problem.find("corrupt record 5 at byte " + std::to_string(kHeaderBytes + 5 * kRecordBytes) + ": checksum mismatch"),
            std::string::npos)
      << c.problem;
  auto hdr = b;
  hdr[12] ^= 1;
  EXPECT_THROW(parse_log(hdr.data(), hdr.size(), "t.log"), std::runtime_error);
  EXPECT_THROW(parse_log(b.data(), 10, "t.log"), std::runtime_error);
  try {
    std::vector<std::uint8_t> junk(100, 'x');
    parse_log(junk.data(), junk.size(), "junk.log");
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.log: not a pcnl log"), std::string::npos) << e.what();
  }
}

TEST(SpscRing, NeverBlocksNeverAllocatesAndCountsDrops) {
  hal::SpscRing<int, 8> ring;
  pcnl::testing::AllocationScope scope;
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(ring.push(i));
  EXPECT_FALSE(ring.push(99)) << "full: dropped, not waited for";
  EXPECT_EQ(ring.dropped(), 1u);
  int v = -1;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(ring.pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.pop(v));
  EXPECT_EQ(scope.count(), 0u);
}

TEST(TelemetryLog, WritesEveryRecordWithoutAllocatingOnTheTicksSide) {
  const std::string file = ::testing::TempDir() + "/telemetry-writer.log";
  hal::TelemetryLog log;
  std::string err;
  ASSERT_TRUE(log.open(file, 42, err)) << err;
  int pushed = 0;
  {
    pcnl::testing::ThreadAllocationScope scope;
    for (int k = 0; k < 20000; ++k) {
      while (!log.record(sample(static_cast<std::uint64_t>(k)))) usleep(100);  // the test may wait; a tick would drop
      ++pushed;
      if (k % 5000 == 0) log.request_flush();
    }
    EXPECT_EQ(scope.count(), 0u);
  }
  log.close();
  const LogContents c = read_log(file);
  EXPECT_EQ(c.end, LogEnd::clean) << c.problem;
  ASSERT_EQ(static_cast<int>(c.records.size()), pushed);
  EXPECT_EQ(c.records[12345].tick, 12345u);
  EXPECT_EQ(c.start_ns, 42);
}

TEST(TelemetryLog, AWriterKilledMidRunLeavesALogReadableUpToItsLastFlush) {
  const std::string file = ::testing::TempDir() + "/telemetry-killed.log";
  int pipe_fd[2];
  ASSERT_EQ(pipe(pipe_fd), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(pipe_fd[0]);
    hal::TelemetryLog log;
    std::string err;
    if (!log.open(file, 0, err)) _exit(3);
    for (std::uint64_t k = 0;; ++k) {
      log.record(sample(k));
      if (k == 3000) log.request_flush();
      if (k > 3000 && log.flushed() >= 3001) {  // tell the parent how much is on disk, go on writing
        const std::uint64_t f = log.flushed();
        if (write(pipe_fd[1], &f, sizeof f) != sizeof f) _exit(4);
        for (std::uint64_t j = k + 1;; ++j) {
          log.record(sample(j));
          usleep(20);
        }
      }
      usleep(20);
    }
  }
  close(pipe_fd[1]);
  std::uint64_t flushed = 0;
  ASSERT_EQ(read(pipe_fd[0], &flushed, sizeof flushed), static_cast<ssize_t>(sizeof flushed));
  usleep(50000);
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  close(pipe_fd[0]);
  const LogContents c = read_log(file);
  EXPECT_NE(c.end, LogEnd::corrupt) << c.problem;
  EXPECT_GE(c.records.size(), flushed) << "everything flushed before the kill is there";
  for (std::size_t k = 0; k < c.records.size(); ++k) {
    if (c.records[k].tick != k) {
      ADD_FAILURE() << "record " << k << " misread as tick " << c.records[k].tick;
      break;
    }
  }
  // Cut it mid-record by hand as well: still read up to the cut, the tail reported.
  std::ifstream in(file, std::ios::binary);
  std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t cut = c.good_bytes - kRecordBytes / 2;
  const LogContents t = parse_log(b.data(), cut, file);
  EXPECT_EQ(t.end, LogEnd::torn_tail);
  EXPECT_EQ(t.records.size(), c.records.size() - 1);
}

}  // namespace
}  // namespace pcnl::telemetry
