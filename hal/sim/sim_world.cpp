#include "hal/sim/sim_world.hpp"

#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "hal/can/can_safety_node.hpp"
#include "hal/can/socketcan_bus.hpp"
#include "hal/falcon/falcon_device.hpp"
#include "hal/falcon/operator_hand.hpp"
#include "hal/falcon/sim_falcon.hpp"
#include "hal/meca500/meca500_arm.hpp"
#include "hal/meca500/sim_transport.hpp"
#include "src/can/sim_node.hpp"
#include "src/config/robot_config.hpp"

namespace pcnl::hal::sim {

namespace {
falcon::HandSkill skill_of(const std::string& name) {
  falcon::HandSkill s;
  if (name == "expert") {
    s.bandwidth = 12.0, s.tremor = 0.00005, s.noise = 0.00002, s.drift = 0.0, s.compliance = 0.001;
  } else {  // a novice: slower, shakier, drifting
    s.bandwidth = 5.0, s.tremor = 0.0003, s.noise = 0.0002, s.drift = 0.0005, s.compliance = 0.004;
  }
  return s;
}
}  // namespace

SimWorld::SimWorld(const config::BoxConfig& cfg, Clock& clock, VirtualClock* virtual_clock)
    : cfg_(cfg), clock_(clock), virtual_(virtual_clock) {
  frames_.reserve(64);
  last_ns_ = clock_.now_ns();
  set_up_phantom();
}

void SimWorld::set_up_phantom() {
  try {
    if (cfg_.robot.empty()) throw std::runtime_error("the box names no robot config");
    const config::RobotConfig rc = config::load_robot_config(cfg_.robot);
    const kin::JointLimits* lim = rc.find_limits(cfg_.limits);
    if (lim == nullptr) throw std::runtime_error(cfg_.robot + ": no joint-limit set \"" + cfg_.limits + "\"");
    // The simulated operator keeps every joint kOperatorClearance inside the active limits, as a
    // person at the console would: a touch at the limit itself would trip joint_limit_margin
    // (safety.toml, 1 deg shipped) on the way there.
    kin::JointLimits inner = *lim;
    inner.lower.array() += kOperatorClearance;
    inner.upper.array() -= kOperatorClearance;
    oracle_ = OracleRobot{rc.chain, inner, rc.ik, cfg_.phantom.repeatability};
    kin::Vec3 centre = kin::Vec3::Zero();
    if (!cfg_.scenario.empty()) {
      fiducials_ = plan::load_scenario(cfg_.scenario).fiducials;
      for (const plan::Fiducial& f : fiducials_) centre += f.position / static_cast<double>(fiducials_.size());
    }
    truth_ = draw_phantom(cfg_.phantom, rc.chain.tool_frame(), centre);
    // The touches' own stream, apart from the truth's: the same seed, another sequence.
    touch_rng_.seed(cfg_.phantom.seed * 0x9E3779B97F4A7C15ull + 1);
    phantom_ = true;
  } catch (const std::exception& e) {
    phantom_error_ = e.what();
  }
}

WorldStatus SimWorld::touch_pose(std::string_view target, int variant, kin::Joints& q) {
  if (!phantom_) return WorldStatus::not_supported;
  const double rms = cfg_.phantom.touch_error_rms;
  if (target == "divot") {
    const bool axis_set = variant >= kAxisVariant;
    const int k = axis_set ? variant - kAxisVariant : variant;
    if (k < 0 || k >= kPivotPoses) return WorldStatus::unknown;
    return pivot_joints(truth_, oracle_, k, kPivotPoses, touch_rng_, rms, q, axis_set ? kAxisAdvance : 0.0)
               ? WorldStatus::ok
               : WorldStatus::not_supported;
  }
  for (const plan::Fiducial& f : fiducials_) {
    if (f.name != target) continue;
    if (variant != 0) return WorldStatus::unknown;
    const kin::Vec3 p = truth_.base_from_image(f.position);
    const kin::Vec3 a = truth_.base_from_image.rotation * f.approach;
    return touch_joints(truth_, oracle_, p, a, 0.0, 0.0, touch_rng_, rms, q) ? WorldStatus::ok : WorldStatus::not_supported;
  }
  return WorldStatus::unknown;
}

bool SimWorld::truth(PhantomTruth& out) const {
  if (!phantom_) return false;
  out = truth_;
  return true;
}

SimWorld::~SimWorld() = default;

std::unique_ptr<Arm> SimWorld::make_arm() {
  pcnl::meca500::RobotConfig rc;
  auto tx = std::make_unique<meca500::SimTransport>(rc, clock_.now_ns());
  arm_ = tx.get();
  return std::make_unique<meca500::Meca500Arm>(std::move(tx));
}

std::unique_ptr<HapticDevice> SimWorld::make_haptic() {
  // A Falcon on its own supply: `unplug-haptic` pulls only the USB cable, so that after
  // `replug-haptic` the driver reconnects by itself (a Falcon that lost power needs configure).
  falcon_ =
      std::make_shared<falcon::SimFalcon>(falcon::SimFalcon::Options{.firmware_loaded = true, .firmware_survives_unplug = true});
  hand_ = std::make_unique<falcon::OperatorHand>(
      skill_of(cfg_.op.skill),
      pcnl::falcon::Vec3(cfg_.teleop.handle_home.x(), cfg_.teleop.handle_home.y(), cfg_.teleop.handle_home.z()), cfg_.op.seed);
  hand_ref_ = cfg_.teleop.handle_home;
  falcon::FalconOptions o;
  o.clock = &clock_;
  o.external_io = true;
  o.homing_wait = [this] { homing_gesture(); };
  auto dev = std::make_unique<falcon::FalconDevice>(falcon_, o);
  falcon_dev_ = dev.get();
  return dev;
}

std::unique_ptr<SafetyNode> SimWorld::make_node() {
  int fds[2];
  if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, fds) != 0)
    throw std::runtime_error("the simulated CAN bus: socketpair failed");
  const pcnl::can::NodeIds ids{static_cast<std::uint8_t>(cfg_.node.node_id), static_cast<std::uint8_t>(cfg_.node.host_id)};
  auto host = std::make_unique<can::SocketCanBus>(can::SocketCanBus::adopt(fds[0]));
  host->set_filter({ids.node_heartbeat(), ids.tpdo1(), ids.emcy()});
  node_bus_ = std::make_unique<can::SocketCanBus>(can::SocketCanBus::adopt(fds[1]));
  node_ = std::make_unique<pcnl::can::SimNode>(ids);
  can::NodeTimeouts timeouts;
  const auto tol = static_cast<std::int64_t>(cfg_.loop.stall_tolerance * 1e9);
  node_->host_heartbeat_timeout_ns = std::max(node_->host_heartbeat_timeout_ns, tol);
  node_->rpdo_deadline_ns = std::max(node_->rpdo_deadline_ns, tol);
  timeouts.heartbeat_ns = std::max(timeouts.heartbeat_ns, tol);
  node_->power_on(clock_.now_ns(), frames_);
  return std::make_unique<can::CanSafetyNode>(std::move(host), clock_, ids, timeouts);
}

// The user's homing gesture, one part per I/O cycle: pull the grip out, push it in, let go at
// the handle's home; again if the Falcon has not homed by then.
void SimWorld::gesture_step() {
  gesture_ = gesture_ % 12 + 1;
  const kin::Vec3& h = cfg_.teleop.handle_home;
  if (gesture_ == 3) falcon_->set_grip(pcnl::falcon::Vec3(0, 0, 0.172));
  if (gesture_ == 6) falcon_->set_grip(pcnl::falcon::Vec3(0, 0, 0.083));
  if (gesture_ == 9) {
    falcon_->set_grip(pcnl::falcon::Vec3(h.x(), h.y(), h.z()));
    hand_->reset(pcnl::falcon::Vec3(h.x(), h.y(), h.z()));  // the hand holds the grip there afterwards
  }
}

// While the blocking activate() waits for homing: the gesture, then one cycle's time passes.
void SimWorld::homing_gesture() {
  gesture_step();
  if (virtual_) {
    virtual_->set(virtual_->now_ns() + 1'000'000);
  } else {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void SimWorld::settle() noexcept {
  if (arm_ && virtual_) virtual_->set(arm_->now_ns());
  if (arm_ && !virtual_) {
    // The arm's bring-up ran its model ahead on simulated waits; let real time catch up.
    while (clock_.now_ns() < arm_->now_ns()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  last_ns_ = clock_.now_ns();
}

void SimWorld::step(const OperatorCue& cue) noexcept {
  const std::int64_t now = clock_.now_ns();
  const double dt = std::clamp(static_cast<double>(now - last_ns_) * 1e-9, 0.0, 0.05);
  last_ns_ = now;
  if (arm_ && now > arm_->now_ns()) arm_->advance(now - arm_->now_ns());
  if (node_) {
    pcnl::can::Frame f;
    while (node_bus_->read(f) == 1) node_->on_frame(f, now, frames_);
    node_->step(now, frames_);
    for (const pcnl::can::Frame& o : frames_) node_bus_->write(o);
    frames_.clear();
  }
  if (falcon_ && falcon_dev_) {
    // The aim moves one loop period per step at the operator's pace (the loop's rate, not
    // the host's: a stalled host does not make the surgeon jump ahead).
    // The driver homing while the loop runs (an activation the operator requested after a
    // replug: its LED red, the arms not homed): the hand does the gesture instead of the task.
    if (falcon_->awaiting_homing()) gesture_step();
    else step_operator(aim_.aim(cue, cfg_.op.pace, cfg_.loop.period), dt);
    falcon_dev_->service();
  }
}

// The simulated surgeon: looks at the tip on the console and moves the handle to bring it to
// the aim point (an integrating visual correction through the teleop mapping), with the hand's
// own lag, tremor, drift and compliance to the rendered force; re-centres the handle with the
// clutch when it nears the edge of the Falcon's workspace.
void SimWorld::step_operator(const OperatorView& view, double dt) noexcept {
  const config::TeleopConfig& m = cfg_.teleop;
  const kin::Vec3 hand_now = hand();
  if (view.task != last_task_) {  // a new task: the hand's slow drift starts afresh
    hand_->reset(hand_->position());
    last_task_ = view.task;
  }
  switch (view.task) {
    case OperatorView::Task::idle: break;
    case OperatorView::Task::centre_handle: hand_ref_ = m.handle_home; break;
    case OperatorView::Task::follow: {
      const double reach = (hand_now - m.handle_home).norm();
      if (!auto_clutch_ && reach > 0.035) {  // near the workspace's edge: clutch and re-centre
        auto_clutch_ = true;
        clutch_since_ = last_ns_;
        hand_->reset(hand_->position());  // a deliberate move: the slow drift starts afresh
      }
      if (auto_clutch_) {
        hand_ref_ = m.handle_home;
        if (reach < 0.004 || last_ns_ - clutch_since_ > 1'500'000'000) auto_clutch_ = false;
      } else {
        const kin::Vec3 err_base = view.aim - view.tip;
        const double gain = 4.0;  // [1/s] how fast the operator corrects what they see
        hand_ref_ += dt * gain * (m.device_to_base.transpose() * err_base) / m.scale;
      }
      break;
    }
  }
  const bool clutch = clutch_ || auto_clutch_;
  falcon_->set_buttons(clutch ? static_cast<std::uint8_t>(1u << m.clutch_button) : std::uint8_t{0});
  const pcnl::falcon::Vec3 f = falcon_->rendered_force();
  hand_->step(dt, pcnl::falcon::Vec3(hand_ref_.x(), hand_ref_.y(), hand_ref_.z()), f);
  const pcnl::falcon::Vec3& p = hand_->position();
  falcon_->set_grip(p);
}

kin::Vec3 SimWorld::hand() const {
  if (!hand_) return kin::Vec3::Zero();
  const pcnl::falcon::Vec3& p = hand_->position();
  return {p.x(), p.y(), p.z()};
}

void SimWorld::drop_arm_link() {
  if (arm_) arm_->drop();
}
void SimWorld::restore_arm_link() {
  if (arm_) arm_->restore();
}
void SimWorld::arm_error() {
  if (arm_) arm_->inject_error();
}
void SimWorld::unplug_haptic() {
  if (falcon_) falcon_->unplug(true);
}
void SimWorld::replug_haptic() {
  if (falcon_) falcon_->unplug(false);
}
void SimWorld::silence_node_heartbeat(bool on) {
  if (node_) node_->faults.no_heartbeat = on, node_->faults.no_tpdo = on;
}
void SimWorld::press_estop(bool pressed) {
  if (node_) node_->inputs.estop_a = node_->inputs.estop_b = !pressed;
}
void SimWorld::press_pedal(bool pressed) {
  if (node_) node_->inputs.pedal_a = node_->inputs.pedal_b = pressed, node_->inputs.pedal_panic = false;
}
void SimWorld::press_clutch(bool pressed) { clutch_ = pressed; }

WorldStatus SimWorld::act(std::string_view a) {
  struct Action {
    const char* name;
    void (*run)(SimWorld&);
  };
  static constexpr Action kActions[] = {
      {"pedal press", [](SimWorld& w) { w.press_pedal(true); }},
      {"pedal release", [](SimWorld& w) { w.press_pedal(false); }},
      {"estop press", [](SimWorld& w) { w.press_estop(true); }},
      {"estop release", [](SimWorld& w) { w.press_estop(false); }},
      {"clutch press", [](SimWorld& w) { w.press_clutch(true); }},
      {"clutch release", [](SimWorld& w) { w.press_clutch(false); }},
      {"drop-arm", [](SimWorld& w) { w.drop_arm_link(); }},
      {"unplug-haptic", [](SimWorld& w) { w.unplug_haptic(); }},
      {"replug-haptic", [](SimWorld& w) { w.replug_haptic(); }},
      {"restore-arm", [](SimWorld& w) { w.restore_arm_link(); }},
      {"arm-error", [](SimWorld& w) { w.arm_error(); }},
      {"can-silence on", [](SimWorld& w) { w.silence_node_heartbeat(true); }},
      {"can-silence off", [](SimWorld& w) { w.silence_node_heartbeat(false); }},
  };
  for (const Action& x : kActions)
    if (a == x.name) {
      x.run(*this);
      return WorldStatus::ok;
    }
  return WorldStatus::unknown;
}

// ------------------------------------------------------------------ the fatal path's witness

namespace {
// Formatting without stdio (async-signal-safe).
struct Text {
  char* out;
  std::size_t n, len = 0;
  void put(const char* s) {
    while (*s && len + 1 < n) out[len++] = *s++;
    out[len] = 0;
  }
  void num(long v) {
    char d[24];
    int k = 0;
    const bool neg = v < 0;
    unsigned long u = neg ? 0ul - static_cast<unsigned long>(v) : static_cast<unsigned long>(v);
    for (bool first = true; (first || u) && k < 22; first = false) {
      d[k++] = static_cast<char>('0' + u % 10);
      u /= 10;
    }
    if (neg) d[k++] = '-';
    char r[24];
    for (int i = 0; i < k; ++i) r[i] = d[k - 1 - i];
    r[k] = 0;
    put(r);
  }
  void hex2(unsigned v) {
    const char h[3] = {"0123456789ABCDEF"[(v >> 4) & 15], "0123456789ABCDEF"[v & 15], 0};
    put(h);
  }
};
}  // namespace

std::size_t SimWorld::witness(char* out, std::size_t n) noexcept {
  Text t{out, n};
  if (n) out[0] = 0;
  std::array<int, 3> m{};
  if (falcon_ && falcon_->try_last_command(m)) {
    t.put("falcon: last motor command ");
    for (int i = 0; i < 3; ++i) t.num(m[i]), t.put(i < 2 ? " " : "");
  } else if (falcon_) {
    t.put("falcon: busy");
  }
  if (arm_) {  // the frames the fatal path sent, NUL-separated
    t.put(falcon_ ? "; arm: " : "arm: ");
    const std::string_view b = arm_->panic_bytes();
    if (b.empty()) t.put("nothing from the fatal path");
    char frame[2] = {0, 0};
    for (std::size_t i = 0; i < b.size(); ++i) {
      if (b[i] == '\0') {
        if (i + 1 < b.size()) t.put(", ");
        continue;
      }
      frame[0] = b[i];
      t.put(frame);
    }
  }
  if (node_bus_) {
    const pcnl::can::NodeIds ids{static_cast<std::uint8_t>(cfg_.node.node_id), static_cast<std::uint8_t>(cfg_.node.host_id)};
    pcnl::can::Frame f, rpdo{}, hb{};
    bool have_rpdo = false, have_hb = false;
    for (int k = 0; k < 256 && node_bus_->read(f) == 1; ++k) {  // what the node has not taken yet
      if (f.id == ids.rpdo1()) rpdo = f, have_rpdo = true;
      if (f.id == ids.host_heartbeat()) hb = f, have_hb = true;
    }
    pcnl::can::HostCommand c;
    t.put("; node: last RPDO1 ");
    if (have_rpdo && pcnl::can::decode_rpdo1(ids, rpdo, c) == pcnl::can::DecodeStatus::ok) {
      t.put(c.enable_request ? "enable request on" : "enable request off");
    } else {
      t.put(have_rpdo ? "undecodable" : "none since the last step");
    }
    t.put(", last host heartbeat ");
    if (have_hb) t.hex2(hb.data[0]);
    else t.put("none since the last step");
  }
  return t.len;
}

}  // namespace pcnl::hal::sim
