// The Falcon backend on the simulated Falcon (byte level, behind the FTDI seam): firmware
// detection without a reload, the bootloader upload (with the stray NUL) from a user-supplied
// image and the refusal without one, homing by pulling out and pushing in, position by FK,
// rendered force, zero torque until homed and on the way out, and the faults — unplug, stuck
// encoders, corrupted, dropped and late replies (never taken for the next request); the USB
// reset before the bootloader and the pause after every baud change (the late stray NUL).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "hal/clock.hpp"
#include "hal/falcon/falcon_device.hpp"
#include "hal/falcon/libftdi_link.hpp"
#include "hal/falcon/sim_falcon.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::hal::falcon {
namespace {

using pcnl::falcon::Vec3;

template <class F>
bool eventually(F ok, double seconds = 3.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (ok()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return ok();
}

std::string fake_image(std::size_t n) {
  const std::string path = ::testing::TempDir() + "/stand-in-firmware.bin";
  std::ofstream out(path, std::ios::binary);
  std::mt19937 rng(1);
  for (std::size_t i = 0; i < n; ++i) out.put(static_cast<char>(rng()));
  return path;  // any bytes: the simulator never needs Novint's image
}

TEST(FalconDevice, FindsLoadedFirmwareWithoutReloading) {
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
  FalconDevice dev(sim);
  ASSERT_EQ(dev.configure(), HalStatus::ok) << dev.last_error();
  EXPECT_FALSE(dev.firmware_was_loaded());
}

TEST(FalconDevice, WithoutFirmwareAndWithoutAnImageItSaysWhatToConfigure) {
  auto sim = std::make_shared<SimFalcon>();
  FalconDevice dev(sim);
  EXPECT_EQ(dev.configure(), HalStatus::failed);
  EXPECT_NE(std::string(dev.last_error()).find("falcon.firmware_path"), std::string::npos) << dev.last_error();
}

TEST(FalconDevice, LoadsTheUsersImageThroughTheBootloaderEvenWithStrayNuls) {
  for (double nul : {0.0, 1.0}) {
    auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.p_stray_nul = nul});
    FalconOptions o;
    o.firmware_path = fake_image(1500);
    FalconDevice dev(sim, o);
    ASSERT_EQ(dev.configure(), HalStatus::ok) << dev.last_error() << " (stray NUL p=" << nul << ")";
    EXPECT_TRUE(dev.firmware_was_loaded());
    EXPECT_GE(sim->uploaded(), 1500u);
    EXPECT_EQ(sim->mode(), SimFalcon::Mode::running);
  }
}

TEST(FalconDevice, HomesByPullingOutAndPushingInThenTracksTheGrip) {
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
  FalconDevice dev(sim);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  std::thread user([&] {  // the user's homing gesture
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    sim->set_grip(Vec3(0, 0, 0.172));
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    sim->set_grip(Vec3(0, 0, 0.083));
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    sim->set_grip(Vec3(0.01, -0.02, 0.13));
  });
  EXPECT_EQ(dev.activate(), HalStatus::ok) << dev.last_error();
  user.join();
  EXPECT_EQ(sim->last_leds() & pcnl::falcon::kLedGreen, pcnl::falcon::kLedGreen) << "green once homed";
  HapticSample s;
  ASSERT_TRUE(eventually([&] {
    dev.read(s);
    return (s.measured_cp - kin::Vec3(0.01, -0.02, 0.13)).norm() < 1e-4;
  })) << s.measured_cp.transpose();
  EXPECT_TRUE(s.homed);
  sim->set_buttons(0x4);
  ASSERT_TRUE(eventually([&] {
    dev.read(s);
    return s.buttons == 0x4;
  }));
  EXPECT_GT(dev.counters().loops, 10u);
}

TEST(FalconDevice, RendersTheRequestedForceAndNothingUntilHomed) {
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
  FalconDevice dev(sim);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  // activate() waits for homing; meanwhile a force written before homing must not reach the
  // motors. Homing happens only after those checks, whatever the host's speed.
  HalStatus activated = HalStatus::failed;
  std::thread act([&] { activated = dev.activate(); });
  for (int k = 0; k < 50; ++k) {
    dev.write(HapticCommand{kin::Vec3(2, 0, 0)});
    EXPECT_EQ(sim->last_command(), (std::array<int, 3>{0, 0, 0})) << "torque before homing";
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  sim->force_homed();
  act.join();
  EXPECT_EQ(activated, HalStatus::ok) << dev.last_error();
  ASSERT_EQ(dev.write(HapticCommand{kin::Vec3(1.0, 0.5, -2.0)}), WriteStatus::ok);
  ASSERT_TRUE(eventually([&] { return (sim->rendered_force() - Vec3(1.0, 0.5, -2.0)).norm() < 0.02; }))
      << sim->rendered_force().transpose();
  dev.write(HapticCommand{kin::Vec3(0, 0, -30)});  // beyond the 8 N limit: clamped
  ASSERT_TRUE(eventually([&] { return std::abs(sim->rendered_force().norm() - 8.0) < 0.05; }));
  ASSERT_EQ(dev.deactivate(), HalStatus::ok);
  EXPECT_EQ(sim->last_command(), (std::array<int, 3>{0, 0, 0})) << "zero torque on the way out";
}

TEST(FalconDevice, TheTicksReadAndWriteNeverAllocateNorBlock) {
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
  sim->force_homed();
  FalconDevice dev(sim);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  ASSERT_EQ(dev.activate(), HalStatus::ok);
  HapticSample s;
  std::uint64_t allocs = 0;
  int fresh = 0;
  for (int k = 0; k < 500; ++k) {
    {
      pcnl::testing::ThreadAllocationScope scope;  // the tick's thread only
      fresh += dev.read(s) == ReadStatus::ok;
      dev.write(HapticCommand{kin::Vec3(0.5, 0, 0)});
      allocs += scope.count();
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  EXPECT_EQ(allocs, 0u) << "the tick's read and write only copy out of and into the triple buffers";
  EXPECT_GT(fresh, 50);
}

TEST(FalconDevice, FaultsEndInTheRightStatus) {
  {  // unplug: no reply for 100 ms → disconnected, with the reason
    auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
    sim->force_homed();
    FalconDevice dev(sim);
    ASSERT_EQ(dev.configure(), HalStatus::ok);
    ASSERT_EQ(dev.activate(), HalStatus::ok);
    sim->unplug();
    HapticSample s;
    EXPECT_TRUE(eventually([&] { return dev.read(s) == ReadStatus::disconnected; }));
    EXPECT_NE(std::string(dev.last_error()).find("stopped answering"), std::string::npos);
    EXPECT_EQ(dev.write(HapticCommand{}), WriteStatus::disconnected);
  }
  {  // stuck encoders under force
    auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
    sim->force_homed();
    FalconOptions o;
    o.stuck_timeout = 0.1;
    FalconDevice dev(sim, o);
    ASSERT_EQ(dev.configure(), HalStatus::ok);
    ASSERT_EQ(dev.activate(), HalStatus::ok);
    sim->stick_encoders(true);
    dev.write(HapticCommand{kin::Vec3(0, 0, -5)});
    HapticSample s;
    EXPECT_TRUE(eventually([&] { return dev.read(s) == ReadStatus::disconnected; }));
    EXPECT_NE(std::string(dev.last_error()).find("stuck"), std::string::npos);
  }
  {  // slow replies beyond the link timeout: a fault, not a hang
    auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
    sim->force_homed();
    FalconDevice dev(sim);
    ASSERT_EQ(dev.configure(), HalStatus::ok);
    ASSERT_EQ(dev.activate(), HalStatus::ok);
    sim->set_reply_delay_us(300000);
    HapticSample s;
    EXPECT_TRUE(eventually([&] { return dev.read(s) == ReadStatus::disconnected; }));
  }
  {  // corrupted and dropped replies: resent, still tracking
    auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true, .p_corrupt = 0.1, .p_drop = 0.1});
    sim->force_homed();
    FalconDevice dev(sim);
    ASSERT_EQ(dev.configure(), HalStatus::ok) << dev.last_error();
    ASSERT_EQ(dev.activate(), HalStatus::ok) << dev.last_error();
    sim->set_grip(Vec3(-0.01, 0.01, 0.12));
    HapticSample s;
    ASSERT_TRUE(eventually([&] {
      dev.read(s);
      return (s.measured_cp - kin::Vec3(-0.01, 0.01, 0.12)).norm() < 1e-4;
    }));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    EXPECT_NE(dev.read(s), ReadStatus::disconnected);
    EXPECT_GT(dev.counters().resends, 0u);
  }
}

/// A Falcon stepped as the simulated box steps it: external I/O on a manual clock, homed.
struct SteppedFalcon {
  std::shared_ptr<SimFalcon> sim;
  ManualClock clock;
  std::unique_ptr<FalconDevice> dev;
  explicit SteppedFalcon(SimFalcon::Options so = {.firmware_loaded = true}) : sim(std::make_shared<SimFalcon>(so)) {
    FalconOptions o;
    o.clock = &clock;
    o.external_io = true;
    o.homing_wait = [this] { clock.advance(1'000'000); };
    dev = std::make_unique<FalconDevice>(sim, o);
    sim->force_homed();
  }
  /// One cycle with the grip at p: true and the sample when the cycle published a fresh one.
  bool cycle(const Vec3& p, HapticSample& s) {
    sim->set_grip(p);
    clock.advance(1'000'000);
    dev->service();
    return dev->read(s) == ReadStatus::ok;
  }
};

Vec3 on_circle(int k) { return Vec3(0.02 * std::cos(0.05 * k), 0.02 * std::sin(0.05 * k), 0.125); }  // ≈ 1 mm per cycle

TEST(FalconDevice, ALateReplyIsDrainedAndNeverTakenForTheNextRequest) {
  // GIVEN a homed Falcon whose grip moves ≈ 1 mm per cycle, and every 10th reply held back
  // until the next command has arrived (one exchange late)
  SteppedFalcon f;
  ASSERT_EQ(f.dev->configure(), HalStatus::ok);
  ASSERT_EQ(f.dev->activate(), HalStatus::ok) << f.dev->last_error();
  HapticSample s;
  int fresh = 0, injected = 0;
  for (int k = 0; k < 300; ++k) {
    if (k % 10 == 5) f.sim->delay_replies(1), ++injected;
    if (!f.cycle(on_circle(k), s)) continue;  // the late reply's own cycle publishes nothing
    ++fresh;
    // THEN every sample published is the answer to its own cycle's command, never the late one
    ASSERT_LT((s.measured_cp - on_circle(k)).norm(), 2e-4) << "cycle " << k << ": a reply from an earlier request was used";
  }
  // AND the late replies were read, counted and discarded, and the stream is back in step
  const FalconCounters c = f.dev->counters();
  EXPECT_EQ(c.late_replies, static_cast<std::uint64_t>(injected));
  EXPECT_GE(c.stale_bytes, 16u * static_cast<std::uint64_t>(injected));
  EXPECT_EQ(fresh, 300 - injected);
  for (int k = 300; k < 305; ++k) {
    ASSERT_TRUE(f.cycle(on_circle(k), s));
    EXPECT_LT((s.measured_cp - on_circle(k)).norm(), 2e-4);
  }
}

TEST(FalconDevice, ALostReplyCostsACycleOrTwoAndNeverShiftsTheStream) {
  // GIVEN the moving grip WHEN single replies are lost now and then (one packet then comes for
  // two requests: lost or late, the host cannot tell)
  SteppedFalcon f;
  ASSERT_EQ(f.dev->configure(), HalStatus::ok);
  ASSERT_EQ(f.dev->activate(), HalStatus::ok) << f.dev->last_error();
  HapticSample s;
  int fresh = 0;
  for (int k = 0; k < 200; ++k) {
    if (k % 20 == 7) f.sim->drop_replies(1);
    if (!f.cycle(on_circle(k), s)) continue;
    ++fresh;
    // THEN what is published always answers its own cycle
    ASSERT_LT((s.measured_cp - on_circle(k)).norm(), 2e-4) << "cycle " << k;
  }
  // AND the stream recovers each time within two cycles (no cascade into a link fault)
  EXPECT_GE(fresh, 200 - 10 * 3);
  EXPECT_NE(f.dev->read(s), ReadStatus::disconnected);
}

TEST(FalconDevice, WithTheIoThreadALateReplyIsDiscardedAndTheGripStillTracked) {
  // GIVEN the driver's own I/O thread and replies held one exchange late, over and over
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
  sim->force_homed();
  FalconDevice dev(sim);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  ASSERT_EQ(dev.activate(), HalStatus::ok);
  for (int k = 0; k < 20; ++k) {
    sim->delay_replies(1);
    ASSERT_TRUE(eventually([&] { return dev.counters().late_replies > static_cast<std::uint64_t>(k); })) << k;
  }
  // THEN it never faulted, and a new grip position is tracked exactly
  sim->set_grip(Vec3(0.015, -0.01, 0.14));
  HapticSample s;
  ASSERT_TRUE(eventually([&] {
    return dev.read(s) == ReadStatus::ok && (s.measured_cp - kin::Vec3(0.015, -0.01, 0.14)).norm() < 1e-4;
  })) << s.measured_cp.transpose();
  EXPECT_EQ(dev.counters().late_replies, 20u);
}

/// Index of the first event equal to `e` at or after `from`, or −1.
long find_event(const std::vector<std::string>& ev, const std::string& e, std::size_t from = 0) {
  for (std::size_t i = from; i < ev.size(); ++i)
    if (ev[i] == e) return static_cast<long>(i);
  return -1;
}

TEST(FalconDevice, TheBootloaderStepStartsWithAUsbReset) {
  // GIVEN a Falcon without firmware WHEN the driver loads the image
  auto sim = std::make_shared<SimFalcon>();
  FalconOptions o;
  o.firmware_path = fake_image(300);
  FalconDevice dev(sim, o);
  ASSERT_EQ(dev.configure(), HalStatus::ok) << dev.last_error();
  // THEN the attempt reopened the link, reset it, and only then armed the bootloader (DTR edge)
  const std::vector<std::string> ev = sim->events();
  const long reopen = find_event(ev, "open", 1), reset = find_event(ev, "reset"), edge = find_event(ev, "dtr 1");
  ASSERT_GE(reopen, 0);
  ASSERT_GE(reset, 0) << "no USB reset";
  ASSERT_GE(edge, 0);
  EXPECT_LT(reopen, reset);
  EXPECT_LT(reset, edge) << "the reset must come before the bootloader step";
  EXPECT_EQ(find_event(ev, "reset", static_cast<std::size_t>(reset) + 1), -1) << "one attempt, one reset";
}

TEST(FalconDevice, EveryBaudChangeIsFollowedByThePauseBeforeTheNextPurgeOrWrite) {
  // GIVEN a stray NUL after every baud change that arrives 2 ms later (spec §12)
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.p_stray_nul = 1.0});
  FalconOptions o;
  o.firmware_path = fake_image(300);
  FalconDevice dev(sim, o);
  // WHEN the image is loaded THEN it loads at the first attempt
  ASSERT_EQ(dev.configure(), HalStatus::ok) << dev.last_error();
  const std::vector<std::string> ev = sim->events();
  EXPECT_EQ(std::count(ev.begin(), ev.end(), "reset"), 1) << "the NUL must not have spoilt an attempt";
  // AND each baud change (boot, upload, run: twice) is followed at once by the 5 ms pause
  int changes = 0;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (ev[i].rfind("baud ", 0) != 0) continue;
    ++changes;
    ASSERT_LT(i + 1, ev.size());
    EXPECT_EQ(ev[i + 1], "wait 5000") << "after " << ev[i];
  }
  EXPECT_GE(changes, 4);
}

TEST(FalconDevice, WithoutThePauseTheLateNulSpoilsTheUpload) {
  // GIVEN the same stray NULs WHEN the driver is told not to pause (baud_settle 0)
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.p_stray_nul = 1.0});
  FalconOptions o;
  o.firmware_path = fake_image(300);
  o.baud_settle = 0;
  o.load_attempts = 2;
  FalconDevice dev(sim, o);
  // THEN the NUL comes after the purge, lands in the echo, and every attempt fails
  EXPECT_EQ(dev.configure(), HalStatus::failed);
  EXPECT_NE(std::string(dev.last_error()).find("after 2 attempts"), std::string::npos) << dev.last_error();
}

// ---- recovery after an unplug, while the loop runs (maintain, request_activation)

constexpr SimFalcon::Options kOwnSupply{.firmware_loaded = true, .firmware_survives_unplug = true};

/// Steps a stepped Falcon's world and loop by `ms` × 1 ms: the I/O cycle, read, maintain.
void run_ms(SteppedFalcon& f, int ms, const Vec3& grip = Vec3(0, 0, 0.125)) {
  HapticSample s;
  for (int k = 0; k < ms; ++k) {
    f.sim->set_grip(grip);
    f.clock.advance(1'000'000);
    f.dev->service();
    f.dev->read(s);
    f.dev->maintain();
  }
}

/// The device clock's time from now until the next reconnect attempt is made [s] (10 ms steps,
/// maintain() each step); −1 if none within `limit`.
double until_next_attempt(SteppedFalcon& f, double limit = 5.0) {
  const std::uint64_t before = f.dev->counters().reconnect_attempts;
  for (int k = 1; k <= static_cast<int>(limit * 100); ++k) {
    f.clock.advance(10'000'000);
    f.dev->maintain();
    if (f.dev->counters().reconnect_attempts > before) return k * 0.01;
  }
  return -1;
}

/// Active, unplugged for 150 ms, plugged in again for 250 ms: reconnected (inactive).
::testing::AssertionResult unplugged_and_back(SteppedFalcon& f) {
  if (f.dev->configure() != HalStatus::ok || f.dev->activate() != HalStatus::ok)
    return ::testing::AssertionFailure() << "bring-up: " << f.dev->last_error();
  f.sim->unplug(true);
  run_ms(f, 150);
  f.sim->unplug(false);
  run_ms(f, 250);
  if (f.dev->lifecycle() != Lifecycle::inactive)
    return ::testing::AssertionFailure() << "not reconnected: " << f.dev->last_error() << " / " << f.dev->recovery_text();
  return ::testing::AssertionSuccess();
}

TEST(FalconRecovery, SteppedAnUnplugIsRetriedWithABackOffOnTheDevicesClockThenTheReplugReconnects) {
  // GIVEN an active Falcon stepped as the simulated box steps it WHEN its cable is pulled
  SteppedFalcon f(kOwnSupply);
  ASSERT_EQ(f.dev->configure(), HalStatus::ok);
  ASSERT_EQ(f.dev->activate(), HalStatus::ok) << f.dev->last_error();
  f.sim->unplug(true);
  for (int k = 0; k < 200 && f.dev->lifecycle() != Lifecycle::error; ++k) run_ms(f, 1);
  // THEN the link fault puts it in error, and maintain() has tried once at once
  ASSERT_EQ(f.dev->lifecycle(), Lifecycle::error);
  EXPECT_EQ(f.dev->counters().reconnect_attempts, 1u);
  EXPECT_STREQ(f.dev->recovery_text(), "reconnecting: attempt 2, next in 0.2 s");
  EXPECT_NE(std::string(f.dev->last_error()).find("stopped answering"), std::string::npos) << f.dev->last_error();
  // AND the next attempts come after 0.2 s doubling to 2 s, on the device's clock
  const double want[] = {0.2, 0.4, 0.8, 1.6, 2.0, 2.0};
  for (double w : want) EXPECT_NEAR(until_next_attempt(f), w, 0.0151) << "expected the next attempt after " << w << " s";
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::error) << "still unplugged";
  // WHEN it is plugged in again THEN the next attempt reconnects it: inactive, nothing moves
  f.sim->unplug(false);
  ASSERT_NEAR(until_next_attempt(f), 2.0, 0.0151);
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::inactive) << f.dev->last_error();
  EXPECT_EQ(f.dev->counters().reconnect_attempts, 8u);
  EXPECT_STRNE(f.dev->recovery_text(), "");
  HapticSample s;
  EXPECT_EQ(f.dev->read(s), ReadStatus::no_new_sample);
  EXPECT_EQ(f.dev->write(HapticCommand{kin::Vec3(1, 0, 0)}), WriteStatus::dropped) << "no force before the activation";
}

TEST(FalconRecovery, SteppedAfterTheReconnectTheRequestedActivationHomesWithTheGestureAndTheForceIsBack) {
  // GIVEN a Falcon reconnected after an unplug (inactive, its homing lost)
  SteppedFalcon f(kOwnSupply);
  ASSERT_TRUE(unplugged_and_back(f));
  // WHEN the operator asks for the activation
  EXPECT_EQ(f.dev->request_activation(), HalStatus::ok);
  EXPECT_EQ(f.dev->request_activation(), HalStatus::ok) << "asking again changes nothing";
  run_ms(f, 20);
  // THEN the I/O runs with the LED red and the device waits for homing, saying what to do
  EXPECT_EQ(f.sim->last_leds() & pcnl::falcon::kLedRed, pcnl::falcon::kLedRed);
  EXPECT_TRUE(f.sim->awaiting_homing());
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::inactive);
  EXPECT_STREQ(f.dev->recovery_text(), "homing: pull the grip all the way out, then push it straight in");
  f.dev->write(HapticCommand{kin::Vec3(2, 0, 0)});
  run_ms(f, 5);
  EXPECT_EQ(f.sim->last_command(), (std::array<int, 3>{0, 0, 0})) << "torque before homing";
  // WHEN the user pulls the grip out and pushes it in THEN it is active, the LED green
  run_ms(f, 5, Vec3(0, 0, 0.172));
  run_ms(f, 5, Vec3(0, 0, 0.083));
  run_ms(f, 5);
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::active);
  EXPECT_STREQ(f.dev->recovery_text(), "");
  EXPECT_EQ(f.sim->last_leds() & pcnl::falcon::kLedGreen, pcnl::falcon::kLedGreen);
  EXPECT_FALSE(f.sim->awaiting_homing());
  // AND the position and the force path work again
  HapticSample s;
  run_ms(f, 2, Vec3(0.01, -0.02, 0.13));
  ASSERT_TRUE(f.cycle(Vec3(0.01, -0.02, 0.13), s));
  EXPECT_LT((s.measured_cp - kin::Vec3(0.01, -0.02, 0.13)).norm(), 1e-4);
  EXPECT_TRUE(s.homed);
  ASSERT_EQ(f.dev->write(HapticCommand{kin::Vec3(1.0, 0.5, -2.0)}), WriteStatus::ok);
  run_ms(f, 3, Vec3(0.01, -0.02, 0.13));
  EXPECT_LT((f.sim->rendered_force() - Vec3(1.0, 0.5, -2.0)).norm(), 0.02) << f.sim->rendered_force().transpose();
}

TEST(FalconRecovery, SteppedAFaultWhileHomingStartsTheReconnectAgain) {
  SteppedFalcon f(kOwnSupply);
  ASSERT_TRUE(unplugged_and_back(f));
  ASSERT_EQ(f.dev->request_activation(), HalStatus::ok);
  run_ms(f, 10);
  // WHEN the cable is pulled again during the homing THEN error, and reconnecting again
  f.sim->unplug(true);
  run_ms(f, 150);
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::error);
  EXPECT_EQ(std::string(f.dev->recovery_text()).rfind("reconnecting: attempt 2, next in", 0), 0u) << f.dev->recovery_text();
  EXPECT_EQ(f.dev->request_activation(), HalStatus::invalid_state) << "not while reconnecting";
}

TEST(FalconRecovery, AFalconThatLostItsFirmwareIsSaidSoAndNeverLoadedFromMaintain) {
  // GIVEN a Falcon whose unplug cut its power (the firmware is gone), an image configured
  SimFalcon::Options so;
  so.firmware_loaded = true;
  SteppedFalcon f(so);
  ASSERT_EQ(f.dev->configure(), HalStatus::ok);
  ASSERT_EQ(f.dev->activate(), HalStatus::ok);
  f.sim->unplug(true);
  run_ms(f, 150);
  f.sim->unplug(false);
  // WHEN the next attempt opens the link THEN each maintain() probes once (bounded), ten in all
  ASSERT_GT(until_next_attempt(f), 0);
  double longest = 0;  // [s] for the record: one probe of 200 µs per call
  for (int k = 1; k < 10; ++k) {
    EXPECT_STREQ(f.dev->recovery_text(), "reconnecting: attempt 2, checking the firmware") << "probe " << k;
    const auto t0 = std::chrono::steady_clock::now();
    f.dev->maintain();
    longest = std::max(longest, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  RecordProperty("longest_probe_maintain_us", static_cast<int>(longest * 1e6));
  std::printf("longest stepped maintain() probing a Falcon without firmware: %.1f us\n", longest * 1e6);
  // THEN it says the firmware is lost and what loads it, stays in error, and loads nothing
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::error);
  EXPECT_NE(std::string(f.dev->last_error()).find("lost its firmware"), std::string::npos) << f.dev->last_error();
  EXPECT_NE(std::string(f.dev->recovery_text()).find("cleanup, then configure"), std::string::npos) << f.dev->recovery_text();
  EXPECT_GT(until_next_attempt(f), 0) << "and checks again later";
  run_ms(f, 20);
  EXPECT_EQ(f.sim->mode(), SimFalcon::Mode::no_firmware);
  EXPECT_EQ(find_event(f.sim->events(), "dtr 1"), -1) << "no bootloader step from maintain()";
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::error);
}

TEST(FalconRecovery, StuckEncodersAreNotALinkFaultAndAreNotRetried) {
  SteppedFalcon f(kOwnSupply);
  ASSERT_EQ(f.dev->configure(), HalStatus::ok);
  ASSERT_EQ(f.dev->activate(), HalStatus::ok);
  f.sim->stick_encoders(true);
  f.dev->write(HapticCommand{kin::Vec3(0, 0, -5)});
  run_ms(f, 700);
  EXPECT_EQ(f.dev->lifecycle(), Lifecycle::error);
  EXPECT_NE(std::string(f.dev->last_error()).find("stuck"), std::string::npos);
  EXPECT_EQ(f.dev->counters().reconnect_attempts, 0u);
  EXPECT_STREQ(f.dev->recovery_text(), "");
}

TEST(FalconRecovery, RequestActivationOnlyFromInactive) {
  SteppedFalcon f(kOwnSupply);
  EXPECT_EQ(f.dev->request_activation(), HalStatus::invalid_state) << "unconfigured";
  ASSERT_EQ(f.dev->configure(), HalStatus::ok);
  ASSERT_EQ(f.dev->activate(), HalStatus::ok);
  EXPECT_EQ(f.dev->request_activation(), HalStatus::invalid_state) << "active";
}

/// A clock the test moves while the device's thread reads it.
class SharedManualClock final : public Clock {
 public:
  std::int64_t now_ns() const noexcept override { return now_.load(); }
  void advance(double s) noexcept { now_ += static_cast<std::int64_t>(s * 1e9); }

 private:
  std::atomic<std::int64_t> now_{1'000'000'000};
};

TEST(FalconRecovery, ThreadedTheAttemptsRunOnTheDevicesThreadOnItsClockThenTheGestureHomesIt) {
  // GIVEN an active Falcon with its own I/O thread, on a clock the test moves
  auto sim = std::make_shared<SimFalcon>(kOwnSupply);
  sim->force_homed();
  SharedManualClock clock;
  FalconOptions o;
  o.clock = &clock;
  FalconDevice dev(sim, o);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  ASSERT_EQ(dev.activate(), HalStatus::ok) << dev.last_error();
  double longest = 0;  // the longest maintain() [s], for the record
  auto tick = [&] {
    HapticSample s;
    dev.read(s);
    const auto t0 = std::chrono::steady_clock::now();
    dev.maintain();
    longest = std::max(longest, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  };
  auto attempts = [&] { return dev.counters().reconnect_attempts; };
  // WHEN the cable is pulled and 100 ms pass without a reply THEN error (the clock moves on:
  // a cycle in flight at the unplug may have stamped its reply after the first step), and the
  // first attempt comes at once
  sim->unplug(true);
  ASSERT_TRUE(eventually([&] {
    clock.advance(0.01);
    tick();
    return dev.lifecycle() == Lifecycle::error;
  }));
  ASSERT_TRUE(eventually([&] { return tick(), attempts() == 1; }));
  // AND the next ones only when the device's clock has passed the back-off (0.2 s, then 0.4 s)
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  tick();
  EXPECT_EQ(attempts(), 1u) << "no attempt before the back-off";
  EXPECT_EQ(std::string(dev.recovery_text()).rfind("reconnecting: attempt 2, next in", 0), 0u) << dev.recovery_text();
  clock.advance(0.2);
  ASSERT_TRUE(eventually([&] { return tick(), attempts() == 2; }));
  clock.advance(0.3);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(attempts(), 2u);
  clock.advance(0.1);
  ASSERT_TRUE(eventually([&] { return tick(), attempts() == 3; }));
  // WHEN it is plugged in again THEN the next attempt reconnects it (inactive)
  sim->unplug(false);
  clock.advance(0.8);
  ASSERT_TRUE(eventually([&] { return tick(), dev.lifecycle() == Lifecycle::inactive; })) << dev.recovery_text();
  EXPECT_EQ(attempts(), 4u);
  // WHEN the operator asks for the activation and the user homes the grip THEN active
  ASSERT_EQ(dev.request_activation(), HalStatus::ok);
  ASSERT_TRUE(eventually([&] { return sim->awaiting_homing(); }));
  EXPECT_STREQ(dev.recovery_text(), "homing: pull the grip all the way out, then push it straight in");
  for (const Vec3& p : {Vec3(0, 0, 0.172), Vec3(0, 0, 0.083), Vec3(0.01, -0.02, 0.13)}) {
    sim->set_grip(p);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    tick();
  }
  ASSERT_TRUE(eventually([&] { return tick(), dev.lifecycle() == Lifecycle::active; })) << dev.recovery_text();
  // AND the force path works again
  ASSERT_EQ(dev.write(HapticCommand{kin::Vec3(1.0, 0.5, -2.0)}), WriteStatus::ok);
  EXPECT_TRUE(eventually([&] { return (sim->rendered_force() - Vec3(1.0, 0.5, -2.0)).norm() < 0.02; }))
      << sim->rendered_force().transpose();
  EXPECT_EQ(dev.deactivate(), HalStatus::ok);
  RecordProperty("longest_maintain_us", static_cast<int>(longest * 1e6));
  std::printf("longest threaded maintain(): %.1f us\n", longest * 1e6);
}

TEST(FalconRecovery, ThreadedACleanupWhileReconnectingStopsTheThread) {
  auto sim = std::make_shared<SimFalcon>(kOwnSupply);
  sim->force_homed();
  FalconDevice dev(sim);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  ASSERT_EQ(dev.activate(), HalStatus::ok);
  sim->unplug(true);
  ASSERT_TRUE(eventually([&] {
    HapticSample s;
    dev.read(s);
    dev.maintain();
    return dev.counters().reconnect_attempts >= 1;
  }));
  EXPECT_EQ(dev.cleanup(), HalStatus::ok);
  EXPECT_STREQ(dev.recovery_text(), "");
  sim->unplug(false);
  ASSERT_EQ(dev.configure(), HalStatus::ok) << "the blocking way back still works";
  HapticSample s;
  EXPECT_EQ(dev.read(s), ReadStatus::no_new_sample);
  EXPECT_EQ(dev.lifecycle(), Lifecycle::inactive) << "the old fault went with cleanup";
  sim->force_homed();  // the unplug lost the homing: the user's gesture
  ASSERT_EQ(dev.activate(), HalStatus::ok) << dev.last_error();
}

TEST(FalconRecovery, AnActivationAfterAnUnplugWaitsForANewHomingNotTheSampleFromBefore) {
  // GIVEN a Falcon that was homed, then unplugged (its homing lost) and brought back by hand
  auto sim = std::make_shared<SimFalcon>(kOwnSupply);
  sim->force_homed();
  FalconOptions o;
  o.homing_timeout = 0.3;
  FalconDevice dev(sim, o);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  ASSERT_EQ(dev.activate(), HalStatus::ok);
  sim->unplug(true);
  HapticSample s;
  ASSERT_TRUE(eventually([&] { return dev.read(s) == ReadStatus::disconnected; }));
  ASSERT_EQ(dev.cleanup(), HalStatus::ok);
  sim->unplug(false);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  // WHEN it is activated without the gesture THEN it does not home on the old sample
  EXPECT_EQ(dev.activate(), HalStatus::failed);
  EXPECT_NE(std::string(dev.last_error()).find("did not home"), std::string::npos) << dev.last_error();
}

}  // namespace
}  // namespace pcnl::hal::falcon

#include "hal/falcon/operator_hand.hpp"

namespace pcnl::hal::falcon {
namespace {

TEST(OperatorHand, FollowsTheReferenceWithItsSkillAndYieldsToTheRenderedForce) {
  // GIVEN a steady reference WHEN an expert and a novice hold it for 2 s THEN the novice is farther off
  const Vec3 ref(0, 0, 0.125);
  HandSkill expert{8.0, 0.0001, 9.0, 0.00005, 0.0, 0.004};
  HandSkill novice{2.0, 0.001, 9.0, 0.0005, 0.004, 0.004};
  OperatorHand a(expert, ref, 3), b(novice, ref, 3);
  double ea = 0, eb = 0;
  for (int k = 0; k < 2000; ++k) {
    a.step(1e-3, ref, Vec3::Zero());
    b.step(1e-3, ref, Vec3::Zero());
    ea = std::max(ea, (a.position() - ref).norm());
    eb = std::max(eb, (b.position() - ref).norm());
  }
  EXPECT_LT(ea, 0.001);
  EXPECT_GT(eb, 2 * ea);
  // a rendered force of 1 N pulls the hand by about the compliance
  OperatorHand c(HandSkill{8.0, 0, 9.0, 0, 0, 0.004}, ref);
  for (int k = 0; k < 3000; ++k) c.step(1e-3, ref, Vec3(1, 0, 0));
  EXPECT_NEAR(c.position().x(), 0.004, 2e-4);
}

TEST(FalconDevice, TheHandOnTheSimulatedGripClosesTheLoopThroughTheDriver) {
  auto sim = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
  sim->force_homed();
  FalconDevice dev(sim);
  ASSERT_EQ(dev.configure(), HalStatus::ok);
  ASSERT_EQ(dev.activate(), HalStatus::ok);
  OperatorHand hand(HandSkill{}, Vec3(0, 0, 0.125), 5);
  HapticSample s;
  for (int k = 0; k < 200; ++k) {  // the hand pushed toward +y by a 1 N guidance force
    dev.read(s);
    dev.write(HapticCommand{kin::Vec3(0, 1, 0)});
    hand.step(1e-3, Vec3(0, 0, 0.125), sim->rendered_force());
    sim->set_grip(hand.position());
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  dev.read(s);
  EXPECT_GT(s.measured_cp.y(), 0.0005) << "the rendered force did not move the simulated hand";
  EXPECT_LT((s.measured_cp - kin::Vec3(hand.position().x(), hand.position().y(), hand.position().z())).norm(), 0.002);
}

TEST(FalconOnRealHardware, OpensAFalconWhenOneIsPlugged) {
  auto link = std::make_shared<LibFtdiLink>();
  std::string why;
  if (!link->open(why)) GTEST_SKIP() << why;
  link->close();
  FalconDevice dev(link);
  EXPECT_EQ(dev.configure(), HalStatus::ok) << dev.last_error();
}

}  // namespace
}  // namespace pcnl::hal::falcon
