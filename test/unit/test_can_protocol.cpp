// The safety node's frames against the spec's own numbers: the CRC-8/SAE-J1850 check value,
// the worked TPDO1, RPDO1 and EMCY examples byte for byte, the CRC bound to the COB-ID, every
// decode refusal, and random frames that never break the decoder.
#include <random>

#include <gtest/gtest.h>

#include "src/can/safety_protocol.hpp"

namespace pcnl::can {
namespace {

Frame frame(std::uint32_t id, std::initializer_list<int> bytes) {
  Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  int i = 0;
  for (int b : bytes) f.data[i++] = static_cast<std::uint8_t>(b);
  return f;
}

TEST(CanProtocol, Crc8CheckValueAndCobIdBinding) {
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc8_j1850(check, 9), 0x4B);
  const std::uint8_t healthy[] = {0x37, 0x07, 0x0B, 0x7D, 0x00, 0x0B, 0x2A};
  EXPECT_EQ(frame_crc(0x190, healthy, 7), 0xFC);
  EXPECT_EQ(frame_crc(0x191, healthy, 7), 0x99) << "replayed on another identifier";
  const std::uint8_t zero[7] = {};
  EXPECT_EQ(frame_crc(0x190, zero, 7), 0xCD);
}

TEST(CanProtocol, TheWorkedTpdo1ExamplesDecodeAndEncodeByteForByte) {
  const NodeIds ids;
  SafetyStatus s;
  // all healthy, operating, 1.25 N on the tool, counter 0x2A
  ASSERT_EQ(decode_tpdo1(ids, frame(0x190, {0x37, 0x07, 0x0B, 0x7D, 0x00, 0x0B, 0x2A, 0xFC}), s), DecodeStatus::ok);
  EXPECT_TRUE(s.estop_ok && s.power_feedback && s.node_enable_out && s.pedal_enable && s.tool_value_valid);
  EXPECT_EQ(s.tool_raw, 125);
  EXPECT_EQ(s.counter, 0x2A);
  EXPECT_FALSE(s.fault_latched);
  EXPECT_EQ(encode_tpdo1(ids, s).data, (frame(0x190, {0x37, 0x07, 0x0B, 0x7D, 0x00, 0x0B, 0x2A, 0xFC}).data));
  // e-stop pressed, pedal released
  ASSERT_EQ(decode_tpdo1(ids, frame(0x190, {0x00, 0x00, 0x0B, 0x7D, 0x00, 0x0B, 0x2B, 0x76}), s), DecodeStatus::ok);
  EXPECT_FALSE(s.estop_ok);
  EXPECT_FALSE(s.pedal_enable);
  // e-stop discrepancy, fault latched
  ASSERT_EQ(decode_tpdo1(ids, frame(0x190, {0x09, 0x07, 0x0B, 0x7D, 0x00, 0x0F, 0x2C, 0x48}), s), DecodeStatus::ok);
  EXPECT_TRUE(s.estop_discrepancy && s.fault_latched && !s.estop_ok);
  // host heartbeat lost: output dropped, fault latched
  ASSERT_EQ(decode_tpdo1(ids, frame(0x190, {0x17, 0x07, 0x0B, 0x7D, 0x00, 0x0E, 0x2D, 0xA1}), s), DecodeStatus::ok);
  EXPECT_FALSE(s.node_enable_out);
  EXPECT_FALSE(s.host_hb_ok);
  EXPECT_TRUE(s.fault_latched);
}

TEST(CanProtocol, EveryBadTpdo1IsRefusedForItsReason) {
  const NodeIds ids;
  SafetyStatus s;
  EXPECT_EQ(decode_tpdo1(ids, frame(0x191, {0x37, 0x07, 0x0B, 0x7D, 0x00, 0x0B, 0x2A, 0xFC}), s), DecodeStatus::wrong_id);
  EXPECT_EQ(decode_tpdo1(ids, frame(0x190, {0x37, 0x07, 0x0B, 0x7D, 0x00, 0x0B, 0x2A}), s), DecodeStatus::wrong_dlc);
  EXPECT_EQ(decode_tpdo1(ids, frame(0x190, {0x37, 0x07, 0x0B, 0x7D, 0x00, 0x0B, 0x2A, 0xFD}), s), DecodeStatus::bad_crc);
  // ESTOP_OK claimed with channel B open: inconsistent (valid CRC)
  SafetyStatus lie;
  lie.estop_ch_a = true, lie.estop_ok = true;
  EXPECT_EQ(decode_tpdo1(ids, encode_tpdo1(ids, lie), s), DecodeStatus::inconsistent);
  SafetyStatus pedal_lie;
  pedal_lie.pedal_enable = true;
  EXPECT_EQ(decode_tpdo1(ids, encode_tpdo1(ids, pedal_lie), s), DecodeStatus::inconsistent);
  Frame rtr = encode_tpdo1(ids, SafetyStatus{});
  rtr.id |= kRtrFlag;
  EXPECT_EQ(decode_tpdo1(ids, rtr, s), DecodeStatus::wrong_id);
}

TEST(CanProtocol, Rpdo1HeartbeatNmtAndEmcyExamples) {
  const NodeIds ids;
  EXPECT_EQ(encode_rpdo1(ids, {true, false, 5}).data, (frame(0x210, {0x01, 0x00, 0x05, 0x3F}).data));
  EXPECT_EQ(encode_rpdo1(ids, {true, true, 6}).data, (frame(0x210, {0x03, 0x00, 0x06, 0x1B}).data));
  HostCommand c;
  ASSERT_EQ(decode_rpdo1(ids, frame(0x210, {0x03, 0x00, 0x06, 0x1B}), c), DecodeStatus::ok);
  EXPECT_TRUE(c.enable_request && c.fault_ack);
  EXPECT_EQ(decode_rpdo1(ids, frame(0x210, {0x03, 0x00, 0x06, 0x1C}), c), DecodeStatus::bad_crc);
  const Frame nmt = encode_nmt(kStart, 0x10);
  EXPECT_EQ(nmt.id, 0x000u);
  EXPECT_EQ(nmt.data[0], 0x01);
  EXPECT_EQ(nmt.data[1], 0x10);
  const Frame emcy = encode_emcy(ids, Emcy{0x8130, 0x11, 0x01, 0x17, 0x07, 0x0E});
  EXPECT_EQ(emcy.id, 0x090u);
  EXPECT_EQ(emcy.data, (frame(0x090, {0x30, 0x81, 0x11, 0x01, 0x17, 0x07, 0x0E, 0x00}).data));
  Emcy e;
  ASSERT_TRUE(decode_emcy(ids, emcy, e));
  EXPECT_EQ(e.error_code, 0x8130);
  EXPECT_EQ(e.fault_id, 0x01);
}

TEST(CanProtocol, RandomFramesNeverBreakTheDecoders) {
  // The CAN frame decoders' fuzz property, deterministic.
  const NodeIds ids;
  std::mt19937_64 rng(8);
  int ok = 0;
  for (int k = 0; k < 200000; ++k) {
    Frame f;
    f.id = static_cast<std::uint32_t>(rng()) & (k % 2 ? 0xFFFFFFFFu : 0x7FFu);
    if (k % 3 == 0) f.id = ids.tpdo1();
    f.len = static_cast<std::uint8_t>(rng() % 16);  // including invalid DLCs
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
    SafetyStatus s;
    HostCommand c;
    Emcy e;
    ok += decode_tpdo1(ids, f, s) == DecodeStatus::ok;
    (void)decode_rpdo1(ids, f, c);
    (void)decode_emcy(ids, f, e);
  }
  EXPECT_LT(ok, 2000) << "random frames with a valid CRC and consistent bits should be rare";
}

}  // namespace
}  // namespace pcnl::can
