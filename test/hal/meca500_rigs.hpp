// The two Meca500 backends as the tests drive them: the in-process simulation (SimTransport,
// virtual time) and the TCP driver against the meca500-sim emulator, a child process on loopback
// (real time). Each says how time passes and how faults are injected; test_meca500_arm.cpp and
// the arm contract (rigs_meca500.cpp) share them.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hal/meca500/meca500_arm.hpp"
#include "hal/meca500/sim_transport.hpp"
#include "hal/meca500/tcp_transport.hpp"
#include "test/support/process.hpp"

namespace pcnl::hal::meca500::rigs {

using pcnl::testing::ChildProcess;

/// One backend under test, with its way of letting time pass and of injecting faults.
class Rig {
 public:
  virtual ~Rig() = default;
  virtual std::unique_ptr<Meca500Arm> make_arm() = 0;
  virtual void pass(double seconds) = 0;
  virtual void fault(const std::string& what) = 0;  ///< drop | restore | freeze on|off | error | stick J | delay MS | busy
  /// Whether a fault or behaviour exists here ("delay", "down": a dropped link stays down until "restore").
  virtual bool supports(const std::string&) const { return true; }
  virtual bool ready() const { return true; }
};

class SimRig : public Rig {
 public:
  std::unique_ptr<Meca500Arm> make_arm() override {
    pcnl::meca500::RobotConfig cfg;
    cfg.homing_time = 0.05;
    cfg.monitoring_interval = 0.004;
    auto t = std::make_unique<SimTransport>(cfg);
    sim_ = t.get();
    return std::make_unique<Meca500Arm>(std::move(t));
  }
  void pass(double s) override {
    for (double t = 0; t < s; t += 0.001) sim_->advance(1'000'000);
  }
  void fault(const std::string& w) override {
    if (w == "drop") sim_->drop();  // the link stays down until "restore"
    else if (w == "restore") sim_->restore();
    else if (w == "freeze on") sim_->robot().freeze_monitoring(true);
    else if (w == "freeze off") sim_->robot().freeze_monitoring(false);
    else if (w == "error") sim_->inject_error();
    else if (w == "busy") sim_->refuse_next_connect();
    else if (w.rfind("stick ", 0) == 0) sim_->robot().stick_joint(std::stoi(w.substr(6)) - 1);
  }
  bool supports(const std::string& w) const override { return w.rfind("delay", 0) != 0; }
  SimTransport& transport() { return *sim_; }

 private:
  SimTransport* sim_ = nullptr;
};

class TcpRig : public Rig {
 public:
  TcpRig() { start(0); }
  /// Starts the emulator on `port` (0: any free one); port() says which.
  void start(int port) {
    sim_ = std::make_unique<ChildProcess>(std::vector<std::string>{pcnl::testing::bin_dir() + "/meca500-sim", "--port",
                                                                   std::to_string(port), "--fault-port", "0", "--interval-s",
                                                                   "0.004", "--homing-s", "0.05"});
    const std::string a = sim_->read_line(), b = sim_->read_line();
    port_ = fault_port_ = 0;
    if (a.rfind("port ", 0) == 0) port_ = std::stoi(a.substr(5));
    if (b.rfind("fault-port ", 0) == 0) fault_port_ = std::stoi(b.substr(11));
  }
  /// The emulator process ends (its robot with it), as a robot that is switched off.
  void kill() { sim_.reset(); }
  int port() const { return port_; }
  bool ready() const override { return port_ > 0 && fault_port_ > 0; }
  /// A dropped link does not stay down: the emulator takes the next connection at once.
  bool supports(const std::string& w) const override { return w != "down"; }
  std::unique_ptr<Meca500Arm> make_arm() override {
    return std::make_unique<Meca500Arm>(std::make_unique<TcpTransport>("127.0.0.1", port_, 2.0));
  }
  void pass(double s) override { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }
  void fault(const std::string& w) override {
    if (w == "restore") return;  // the emulator accepts the next client at once after a drop
    if (w == "busy") {           // hold the robot with another client
      squatter_ = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(static_cast<std::uint16_t>(port_));
      inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
      connect(squatter_, reinterpret_cast<sockaddr*>(&a), sizeof a);
      pass(0.05);
      return;
    }
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(fault_port_));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
      const std::string line = w + "\n";
      (void)!write(fd, line.data(), line.size());
      char ok[64];
      (void)!read(fd, ok, sizeof ok);
    }
    close(fd);
  }
  /// The other client goes away.
  void release() {
    if (squatter_ >= 0) close(squatter_);
    squatter_ = -1;
  }
  ~TcpRig() override { release(); }

 private:
  std::unique_ptr<ChildProcess> sim_;
  int port_ = 0, fault_port_ = 0, squatter_ = -1;
};

}  // namespace pcnl::hal::meca500::rigs
