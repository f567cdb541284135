// can-node-sim: the simulated CAN safety node (specs/can-safety-node.md §9.1) on a real
// SocketCAN interface (can0, vcan0), in real time, for bench tests of the box without the
// hardware node. Inputs and faults come as lines on stdin.
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "hal/can/socketcan_bus.hpp"
#include "src/can/sim_node.hpp"
#include "tools/common/cli.hpp"

namespace {

const char* kUsage = R"(can-node-sim — a simulated CAN safety I/O node on a SocketCAN interface

usage:
  can-node-sim --interface NAME [--node-id 16] [--host-id 1]

  --interface NAME  the CAN interface (can0, vcan0); needs kernel CAN support
  --node-id N       node id (default 16 = 0x10: TPDO1 0x190, heartbeat 0x710)
  --host-id N       host id (default 1: host heartbeat 0x701)
  -h, --help        this text

Commands on stdin, one per line:
  estop press | estop release | estop discrepancy      the e-stop chain (both / one channel open)
  pedal press | pedal release | pedal panic            the enabling pedal
  power on | power off                                 robot power feedback
  fault no-heartbeat | fault no-tpdo | fault freeze-counter | fault bad-crc | fault wrong-dlc |
  fault wrong-id | fault stuck-pedal | fault clear      fault injection
  reboot                                               a spontaneous restart (boot-up frame)

example (a virtual bus on a development machine):
  sudo ip link add dev vcan0 type vcan && sudo ip link set up vcan0
  can-node-sim --interface vcan0
)";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

bool apply(const std::string& cmd, pcnl::can::SimNode& node, std::int64_t t, std::vector<pcnl::can::Frame>& out) {
  auto& in = node.inputs;
  auto& f = node.faults;
  if (cmd == "estop press") in.estop_a = in.estop_b = false;
  else if (cmd == "estop release") in.estop_a = in.estop_b = true;
  else if (cmd == "estop discrepancy") in.estop_a = true, in.estop_b = false;
  else if (cmd == "pedal press") in.pedal_a = in.pedal_b = true, in.pedal_panic = false;
  else if (cmd == "pedal release") in.pedal_a = in.pedal_b = false, in.pedal_panic = false;
  else if (cmd == "pedal panic") in.pedal_panic = true;
  else if (cmd == "power on") in.power_feedback = true;
  else if (cmd == "power off") in.power_feedback = false;
  else if (cmd == "fault no-heartbeat") f.no_heartbeat = true;
  else if (cmd == "fault no-tpdo") f.no_tpdo = true;
  else if (cmd == "fault freeze-counter") f.freeze_counter = true;
  else if (cmd == "fault bad-crc") f.bad_crc = true;
  else if (cmd == "fault wrong-dlc") f.wrong_dlc = true;
  else if (cmd == "fault wrong-id") f.wrong_id = true;
  else if (cmd == "fault stuck-pedal") f.stuck_pedal = true;
  else if (cmd == "fault clear") f = pcnl::can::NodeFaults{};
  else if (cmd == "reboot") node.reboot(t, out);
  else return false;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-h") || !std::strcmp(argv[i], "--help")) return std::fputs(kUsage, stdout), 0;
  }
  try {
    const pcnl::cli::Args args(argc, argv, 1, {"interface", "node-id", "host-id"}, {});
    const auto ifname = args.value("interface");
    if (!ifname) throw pcnl::cli::UsageError("--interface NAME is required");
    const double node_id = args.number_or("node-id", 16), host_id = args.number_or("host-id", 1);
    if (!(node_id >= 1 && node_id <= 127 && node_id == static_cast<int>(node_id)))
      throw pcnl::cli::UsageError("--node-id: expected 1 to 127");
    if (!(host_id >= 1 && host_id <= 127 && host_id == static_cast<int>(host_id)))
      throw pcnl::cli::UsageError("--host-id: expected 1 to 127");
    std::string why;
    if (!pcnl::hal::can::SocketCanBus::kernel_supports_can(why)) {
      std::fprintf(stderr, "can-node-sim: this machine has no kernel CAN support: %s\n", why.c_str());
      return 1;
    }
    pcnl::hal::can::SocketCanBus bus(*ifname);
    if (!bus.open(why)) {
      std::fprintf(stderr, "can-node-sim: %s\n", why.c_str());
      return 1;
    }
    pcnl::can::NodeIds ids{static_cast<std::uint8_t>(node_id), static_cast<std::uint8_t>(host_id)};
    pcnl::can::SimNode node(ids);
    std::vector<pcnl::can::Frame> out;
    node.power_on(now_ns(), out);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    std::fprintf(stderr, "can-node-sim: node 0x%02X on %s; commands on stdin (see --help)\n", ids.node, ifname->c_str());
    std::string line;
    while (!g_stop) {
      pollfd p{0, POLLIN, 0};
      if (poll(&p, 1, 1) == 1) {
        char b[256];
        const ssize_t r = read(0, b, sizeof b);
        if (r > 0) line.append(b, static_cast<std::size_t>(r));
        for (std::size_t nl; (nl = line.find('\n')) != std::string::npos; line.erase(0, nl + 1)) {
          const std::string cmd = line.substr(0, nl);
          if (!apply(cmd, node, now_ns(), out))
            std::fprintf(stderr, "can-node-sim: unknown command '%s' (see --help)\n", cmd.c_str());
        }
      }
      pcnl::can::Frame f;
      while (bus.read(f) == 1) node.on_frame(f, now_ns(), out);
      node.step(now_ns(), out);
      for (const auto& o : out) bus.write(o);
      out.clear();
    }
    return 0;
  } catch (const pcnl::cli::UsageError& e) {
    std::fprintf(stderr, "can-node-sim: %s (see can-node-sim --help)\n", e.what());
    return 2;
  }
}
