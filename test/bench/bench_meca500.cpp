#include "test/bench/bench_meca500.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "hal/meca500/meca500_arm.hpp"
#include "hal/meca500/tcp_transport.hpp"
#include "test/support/process.hpp"

namespace pcnl::bench {

void run_meca500() {
  using clock = std::chrono::steady_clock;
  pcnl::testing::ChildProcess sim({pcnl::testing::bin_dir() + "/meca500-sim", "--port", "0", "--homing-s", "0.05"});
  const std::string line = sim.read_line();
  if (line.rfind("port ", 0) != 0) {
    std::printf("\nMeca500: meca500-sim did not start (%s/meca500-sim); skipped\n", pcnl::testing::bin_dir().c_str());
    return;
  }
  const int port = std::stoi(line.substr(5));
  hal::meca500::Meca500Arm arm(std::make_unique<hal::meca500::TcpTransport>("127.0.0.1", port, 2.0));
  if (arm.configure() != hal::HalStatus::ok || arm.activate() != hal::HalStatus::ok) {
    std::printf("\nMeca500: could not bring the emulated arm up: %s\n", arm.last_error());
    return;
  }
  hal::meca500::Transport& tx = arm.transport();
  hal::ArmSample s;
  auto pump_until_sync = [&](int k) {
    const auto end = clock::now() + std::chrono::seconds(5);
    while (arm.state().last_sync() != k && clock::now() < end) {
      arm.read(s);
      if (arm.state().last_sync() != k) tx.wait(100'000);
    }
    return arm.state().last_sync() == k;
  };

  // Round trip: one SyncCmdQueue(k) and its [2097][k], 2 000 times.
  std::vector<double> rt;
  for (int k = 1; k <= 2000; ++k) {
    const std::string f = "SyncCmdQueue(" + std::to_string(k) + ")" + '\0';
    const auto t0 = clock::now();
    tx.send(f.data(), f.size());
    if (!pump_until_sync(k)) break;
    rt.push_back(std::chrono::duration<double, std::micro>(clock::now() - t0).count());
  }
  std::sort(rt.begin(), rt.end());

  // Streaming: MoveJointsVel back to back for one second (reading as we go), then a
  // SyncCmdQueue: the emulator has processed everything before it when [2097] comes.
  const char cmd[] = "MoveJointsVel(0.100000,0.000000,0.000000,0.000000,0.000000,0.000000)";
  long sent = 0;
  const auto t0 = clock::now();
  while (clock::now() - t0 < std::chrono::seconds(1)) {
    for (int i = 0; i < 16; ++i) {
      if (tx.send(cmd, sizeof cmd) == static_cast<long>(sizeof cmd)) ++sent;
    }
    arm.read(s);
  }
  const std::string f = std::string("SyncCmdQueue(99999)") + '\0';
  tx.send(f.data(), f.size());
  const bool synced = pump_until_sync(99999);
  const double secs = std::chrono::duration<double>(clock::now() - t0).count();

  std::printf("\nMeca500 over loopback (meca500-sim):\n");
  if (!rt.empty()) {
    std::printf("  round trip SyncCmdQueue -> [2097]   median %6.1f us   p99 %6.1f us   (%zu round trips)\n", rt[rt.size() / 2],
                rt[rt.size() * 99 / 100], rt.size());
  }
  std::printf("  MoveJointsVel streaming              %8.0f commands/s sustained (%ld in %.2f s%s)\n",
              static_cast<double>(sent) / secs, sent, secs, synced ? "" : ", NOT all processed");
  arm.deactivate();
  arm.cleanup();
}

}  // namespace pcnl::bench
