// The HAL contract suites' common frame: one suite per device interface, each run against every
// backend of that interface (the scripted fake, the simulated ones behind the real drivers, the
// real ones where this machine has them), plus one lifecycle suite run against all of them.
// A backend is reached through a Rig: it owns the device, its far side (a simulated Falcon, a
// robot model, a CAN node) and its clock, and says which faults it can inject. A backend that
// cannot do what a case needs answers not_supported and the case skips with the reason; a
// backend that cannot run here at all (no Falcon on USB, no kernel CAN) says what is missing
// and every case skips with that message.
//
// Adding a backend to an interface's suite: write a rig deriving from that interface's rig
// (HapticRig, ArmRig, SafetyNodeRig in contract_rigs.hpp), implement pass() on its clock,
// sample() and the hooks it can honour, and append `{"name", [] { return make<YourRig>(); }}`
// to that interface's backends() list in contract_rigs.cpp: both the lifecycle suite and the
// interface suite then run on it. A new device kind: a rig base for its interface (deriving
// from Rig, mapping read_any()/write_neutral() onto its read/write), a backends() list, an
// INSTANTIATE line in test_device_contract.cpp, and a test_<kind>_contract.cpp for what only
// that interface promises.
#pragma once

#include <cctype>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hal/device.hpp"

namespace pcnl::hal::contract {

/// What a case may ask a backend to do to itself.
enum class Fault {
  configure_fails,  ///< the next configure() fails (device absent, robot held by another client)
  link_lost,        ///< the link breaks in operation (unplug, connection drop, bus gone)
  silent,           ///< the far side stays connected but sends nothing (frozen stream, no heartbeat)
};
const char* to_string(Fault f);

class Rig {
 public:
  virtual ~Rig() = default;
  /// "" when the backend can run here; otherwise what is missing (every case skips with it).
  virtual std::string missing() { return ""; }
  /// "" unless a part of the build the backend needs is broken (every case fails with it).
  virtual std::string broken() { return ""; }
  virtual Device& device() = 0;
  /// Lets `seconds` pass for the backend and its far side: a manual clock stepped by 1 ms with
  /// the simulation serviced, or a short real sleep for backends that run on the wall clock.
  virtual void pass(double seconds) = 0;
  /// One tick: the interface's read(), then its neutral write (zero force, hold, no request).
  virtual ReadStatus read_any() = 0;
  virtual WriteStatus write_neutral() = 0;
  /// The stamp of the sample the last read_any() returned [ns].
  virtual std::int64_t stamp() const = 0;
  /// What the far side must do before activate() can succeed (homing, a node's boot-up).
  virtual void before_activate() {}
  /// ok, or not_supported with why_not() saying why.
  virtual HalStatus inject(Fault) { return HalStatus::not_supported; }
  virtual std::string why_not(Fault f) const { return std::string("cannot inject ") + to_string(f); }
  /// Ends every injected fault, so that the lifecycle can bring the device back.
  virtual void heal() {}
  /// How long silence may last before read() must say disconnected [s].
  virtual double silence_timeout() const { return 0.0; }
  /// Whether pass() moves a manual clock (exact timeout boundaries) rather than the wall clock
  /// (where a loaded host may stretch a tick, so only "after the timeout" can be asserted).
  virtual bool manual_clock() const { return true; }

  /// Ticks at 1 kHz for `seconds` (read, neutral write, pass 1 ms); the last read's status.
  ReadStatus ticks(double seconds) {
    ReadStatus st = read_any();
    for (double t = 0; t < seconds; t += 0.001) {
      write_neutral();
      pass(0.001);
      st = read_any();
    }
    return st;
  }
  /// configure + activate; false (with the failure added to the test) if either fails.
  bool bring_up() {
    if (device().configure() != HalStatus::ok) return add_failure("configure"), false;
    before_activate();
    if (device().activate() != HalStatus::ok) return add_failure("activate"), false;
    return true;
  }

 private:
  void add_failure(const char* what) { ADD_FAILURE() << what << " failed: " << device().last_error(); }
};

/// One backend as a test parameter: its name (the case name's suffix) and its factory.
template <class R>
struct Backend {
  std::string name;
  std::function<std::unique_ptr<R>()> make;
};
template <class R>
void PrintTo(const Backend<R>& b, std::ostream* os) {
  *os << b.name;
}
template <class R>
std::string backend_name(const ::testing::TestParamInfo<Backend<R>>& p) {
  std::string n;
  for (char c : p.param.name) n += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return n;
}

/// The fixture of every contract suite: makes the parameter's rig, skips when it cannot run.
template <class R>
class ContractTest : public ::testing::TestWithParam<Backend<R>> {
 protected:
  void SetUp() override {
    rig_ = this->GetParam().make();
    ASSERT_NE(rig_, nullptr);
    ASSERT_EQ(rig_->broken(), "");
    const std::string why = rig_->missing();
    if (!why.empty()) GTEST_SKIP() << this->GetParam().name << " cannot run here: " << why;
  }
  R& rig() { return *rig_; }
  std::unique_ptr<R> rig_;
};

}  // namespace pcnl::hal::contract

/// Injects `fault` into `rig`, or skips the case saying why the backend cannot.
#define CONTRACT_INJECT(rig, fault)                                                                        \
  do {                                                                                                     \
    if ((rig).inject(fault) == ::pcnl::hal::HalStatus::not_supported) {                                    \
      GTEST_SKIP() << "not supported by this backend: " << ::pcnl::hal::contract::to_string(fault) << " (" \
                   << (rig).why_not(fault) << ")";                                                         \
    }                                                                                                      \
  } while (0)
