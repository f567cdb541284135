// Device decoding benchmarks: one Falcon sample (packet decode + thigh angles + warm-started FK)
// and one CAN TPDO1 decode (DLC, CRC, bits, consistency).
#include <benchmark/benchmark.h>

#include <cmath>

#include "src/can/safety_protocol.hpp"
#include "src/falcon/kinematics.hpp"
#include "src/falcon/packet.hpp"

namespace {

using namespace pcnl;

void BM_FalconDecodeFk(benchmark::State& state) {
  // Statuses along a slow circle, as the I/O thread sees them at 1 kHz.
  std::vector<falcon::Packet> packets;
  for (int k = 0; k < 1000; ++k) {
    const falcon::Vec3 p(0.02 * std::cos(k * 0.006), 0.02 * std::sin(k * 0.006), 0.125 + 0.01 * std::sin(k * 0.003));
    falcon::Vec3 th;
    falcon::inverse(p, th);
    falcon::Status s;
    for (int i = 0; i < 3; ++i) s.encoder[i] = static_cast<std::int16_t>(falcon::counts_from_thigh_deg(th[i] * 180.0 / M_PI));
    s.homed = 7;
    packets.push_back(falcon::encode_status(s));
  }
  falcon::Vec3 p(0.02, 0, 0.125);
  std::size_t k = 0;
  for (auto _ : state) {
    falcon::Status s;
    falcon::decode_status(packets[k++ % packets.size()], s);
    falcon::Vec3 th;
    for (int i = 0; i < 3; ++i) th[i] = falcon::thigh_deg_from_counts(s.encoder[i]) * M_PI / 180.0;
    const falcon::FkResult fk = falcon::forward(th, p);
    if (fk.ok) p = fk.p;
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_FalconDecodeFk);

void BM_CanTpdo1Decode(benchmark::State& state) {
  const can::NodeIds ids;
  can::SafetyStatus s;
  s.estop_ch_a = s.estop_ch_b = s.estop_ok = s.pedal_ch_a = s.pedal_ch_b = s.pedal_enable = true;
  std::vector<can::Frame> frames;
  for (int c = 0; c < 256; ++c) s.counter = static_cast<std::uint8_t>(c), frames.push_back(can::encode_tpdo1(ids, s));
  std::size_t k = 0;
  for (auto _ : state) {
    can::SafetyStatus out;
    benchmark::DoNotOptimize(can::decode_tpdo1(ids, frames[k++ & 255], out));
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_CanTpdo1Decode);

}  // namespace
