#include "src/safety/interlocks.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include "src/anatomy/tissue.hpp"

namespace pcnl::safety {

namespace {

constexpr double kNsToS = 1e-9;

template <class M>
bool finite(const M& m) {
  return m.allFinite();
}

bool all_finite(const Snapshot& s) {
  return finite(s.device_position) && finite(s.q_measured) && finite(s.qd_measured) &&
         (!s.has_command || finite(s.q_commanded)) && (!s.has_target || (finite(s.q_target) && finite(s.tip_target))) &&
         finite(s.tip_measured) && std::isfinite(s.rcm_deviation) && finite(s.guidance_force) &&
         std::isfinite(s.last_tick_duration);
}

/// Age of a stamp [s]; "never" is infinitely old.
double age(std::int64_t now, std::int64_t stamp) {
  return stamp <= 0 ? std::numeric_limits<double>::infinity() : static_cast<double>(now - stamp) * kNsToS;
}

/// Compared in whole nanoseconds, so that a sample exactly at its limit is on time.
bool too_old(std::int64_t now, std::int64_t stamp, double max_age) {
  return stamp <= 0 || now - stamp > static_cast<std::int64_t>(std::llround(max_age * 1e9));
}

class Checker {
 public:
  Checker(const Snapshot& s, const SafetyLimits& lim, const kin::JointLimits& j, InterlockMask armed, const Anatomy* anatomy)
      : s_(s), lim_(lim), joints_(j), armed_(armed), anatomy_(anatomy) {}

  Evaluation run() {
    if (armed(Interlock::non_finite) && !all_finite(s_)) trip(Interlock::non_finite, 1.0, 0.0);
    if (armed(Interlock::estop_chain)) {
      if (!s_.estop_ok) trip(Interlock::estop_chain, 0.0, 1.0, 0);
      else if (s_.power_expected && !s_.power_feedback) trip(Interlock::estop_chain, 0.0, 1.0, 1);
    }
    if (armed(Interlock::enable_pedal) && (!s_.pedal_enable || s_.pedal_panic)) {
      trip(Interlock::enable_pedal, s_.pedal_panic ? 3.0 : 1.0, 2.0);  // pedal position
    }
    if (armed(Interlock::safety_node_fault) && s_.node_fault_latched) {
      trip(Interlock::safety_node_fault, 1.0, 0.0);
    }
    heartbeat(Interlock::heartbeat_haptic, s_.haptic_stamp_ns, lim_.haptic_max_age);
    heartbeat(Interlock::heartbeat_arm, s_.arm_stamp_ns, lim_.arm_max_age);
    heartbeat(Interlock::heartbeat_can_node, s_.node_stamp_ns, lim_.can_node_max_age);
    if (armed(Interlock::joint_divergence) && s_.has_command) {
      int j;
      const double d = (s_.q_commanded - s_.q_measured).cwiseAbs().maxCoeff(&j);
      if (d > lim_.joint_divergence) trip(Interlock::joint_divergence, d, lim_.joint_divergence, j);
    }
    if (armed(Interlock::joint_limit_margin)) {
      limit_margin(s_.q_measured);
      if (s_.has_target) limit_margin(s_.q_target);
    }
    if (armed(Interlock::joint_speed)) {
      for (int j = 0; j < kin::kJoints; ++j) {
        if (std::abs(s_.qd_measured[j]) > lim_.joint_speed_max[j]) {
          trip(Interlock::joint_speed, std::abs(s_.qd_measured[j]), lim_.joint_speed_max[j], j);
          break;
        }
      }
    }
    if (armed(Interlock::rcm_deviation) && s_.rcm_deviation > lim_.rcm_max_deviation) {
      trip(Interlock::rcm_deviation, s_.rcm_deviation, lim_.rcm_max_deviation);
    }
    if (armed(Interlock::workspace_box)) {
      workspace(s_.tip_measured);
      if (s_.has_target) workspace(s_.tip_target);
    }
    if (armed(Interlock::forbidden_region)) {
      const bool fused = can_fuse_imaged();
      forbidden(s_.tip_measured, fused);
      if (s_.has_target) forbidden(s_.tip_target, fused);
      if (fused) fused_imaged();  // after the convex findings: the first one is kept
    }
    if (armed(Interlock::force_clamp)) {
      const double f = s_.guidance_force.norm();
      if (f > lim_.guidance_force_max) trip(Interlock::force_clamp, f, lim_.guidance_force_max);
    }
    if (armed(Interlock::ik_failure) && s_.ik_failed) trip(Interlock::ik_failure, 1.0, 0.0);
    if (armed(Interlock::tick_overrun) && s_.last_tick_duration > lim_.tick_budget) {
      trip(Interlock::tick_overrun, s_.last_tick_duration, lim_.tick_budget);
    }
    return e_;
  }

 private:
  bool armed(Interlock i) const { return (armed_ & bit(i)) != 0; }
  void trip(Interlock i, double value, double limit, int index = -1) {
    if (e_.trips(i)) return;  // keep the first finding
    e_.tripped |= bit(i);
    e_.info[static_cast<int>(i)] = {value, limit, index};
  }
  void heartbeat(Interlock i, std::int64_t stamp, double max_age) {
    if (!armed(i)) return;
    if (too_old(s_.now_ns, stamp, max_age)) trip(i, age(s_.now_ns, stamp), max_age);
  }
  void limit_margin(const kin::Joints& q) {
    for (int j = 0; j < kin::kJoints; ++j) {
      const double m = std::min(q[j] - joints_.lower[j], joints_.upper[j] - q[j]);
      if (m < lim_.joint_limit_margin) {
        trip(Interlock::joint_limit_margin, m, lim_.joint_limit_margin, j);
        return;
      }
    }
  }
  void workspace(const kin::Vec3& p) {
    for (int k = 0; k < 3; ++k) {
      if (p[k] < lim_.workspace_min[k]) return trip(Interlock::workspace_box, p[k], lim_.workspace_min[k], k);
      if (p[k] > lim_.workspace_max[k]) return trip(Interlock::workspace_box, p[k], lim_.workspace_max[k], k);
    }
  }
  // One ψ trace for both tips when both are under the skin and close (safety::kFusedTipGap): the
  // target's shaft with r widened by their distance. Not clear: it trips, at most that gap early.
  bool can_fuse_imaged() const {
    if (!anatomy_ || !anatomy_->imaged.set() || !s_.has_target) return false;
    return (s_.tip_measured - s_.tip_target).norm() <= kFusedTipGap && under_skin(*anatomy_, s_.tip_measured) &&
           under_skin(*anatomy_, s_.tip_target);
  }
  void fused_imaged() {
    const kin::Vec3& t = s_.tip_target;
    const AnatomyHit a = check_imaged(*anatomy_, shaft_from(t), t, s_.withdrawing, (s_.tip_measured - t).norm());
    if (a.zone >= 0) trip(Interlock::forbidden_region, a.tip_clearance, a.margin, a.trip_index());
  }
  kin::Vec3 shaft_from(const kin::Vec3& p) const { return s_.has_entry && anatomy_->guard_shaft ? s_.entry_point : p; }
  void forbidden(const kin::Vec3& p, bool imaged_done) {
    for (int r = 0; r < lim_.region_count; ++r) {
      const RegionHit h = query(lim_.regions[r], p, lim_.region_query);
      if (h != RegionHit::outside) {
        return trip(Interlock::forbidden_region, h == RegionHit::inside ? 1.0 : 0.5, 0.0, r);
      }
    }
    if (!anatomy_ || !under_skin(*anatomy_, p)) return;
    AnatomyHit a = check_convex(*anatomy_, shaft_from(p), p, s_.withdrawing);
    if (a.zone < 0 && !imaged_done) a = check_imaged(*anatomy_, shaft_from(p), p, s_.withdrawing);
    if (a.zone >= 0) trip(Interlock::forbidden_region, a.tip_clearance, a.margin, a.trip_index());
  }

  const Snapshot& s_;
  const SafetyLimits& lim_;
  const kin::JointLimits& joints_;
  InterlockMask armed_;
  const Anatomy* anatomy_;
  Evaluation e_{};
};

// The imaged anatomy's trip (kImagedIndexBase): the verdict and the class that set ψ there.
void describe_imaged(const TripInfo& t, char* p, std::size_t left) {
  const anatomy::ShaftVerdict v = imaged_trip_verdict(t.index);
  const int c = imaged_trip_class(t.index);
  const char* what = c < anatomy::kTissueClasses ? anatomy::name(static_cast<anatomy::TissueClass>(c)) : "obstacle";
  switch (v) {
    case anatomy::ShaftVerdict::outside:
      std::snprintf(p, left, "tool leaves the imaged anatomy's grid (its clearance is unknown there)");
      return;
    case anatomy::ShaftVerdict::undecided:
      std::snprintf(p, left, "imaged anatomy undecided along the shaft within its lookups (near the %s: %.2f mm beyond the margins, required %.2f mm)",
                    what, t.value * 1e3, t.limit * 1e3);
      return;
    default:
      std::snprintf(p, left, "tool within the margin of the imaged %s (%s: clearance less margin %.2f mm guaranteed, %.2f mm required)",
                    what, anatomy::name(v), t.value * 1e3, t.limit * 1e3);
  }
}

}  // namespace

Evaluation evaluate(const Snapshot& s, const SafetyLimits& lim, const kin::JointLimits& joints, InterlockMask armed,
                    const Anatomy* anatomy) noexcept {
  return Checker(s, lim, joints, armed, anatomy).run();
}

Reaction worst_reaction(InterlockMask m, const SafetyLimits& lim) noexcept {
  Reaction worst = Reaction::none;
  for (int k = 0; k < kInterlockCount; ++k) {
    if ((m & (InterlockMask{1} << k)) && more_severe(lim.reaction[k], worst)) worst = lim.reaction[k];
  }
  return worst;
}

void describe(Interlock i, const TripInfo& t, char* out, std::size_t size) noexcept {
  if (size == 0) return;
  const int n = std::snprintf(out, size, "%.*s: ", static_cast<int>(name(i).size()), name(i).data());
  if (n < 0 || static_cast<std::size_t>(n) >= size) return;
  char* p = out + n;
  const std::size_t left = size - static_cast<std::size_t>(n);
  const int joint = t.index + 1;
  constexpr double deg = 180.0 / M_PI;
  switch (i) {
    case Interlock::estop_chain:
      std::snprintf(p, left, t.index == 1 ? "robot power lost while expected" : "e-stop chain open");
      break;
    case Interlock::enable_pedal:
      std::snprintf(p, left, t.value >= 3.0 ? "pedal pressed through (panic)" : "enable pedal released");
      break;
    case Interlock::safety_node_fault: std::snprintf(p, left, "the CAN safety node reports a latched fault"); break;
    case Interlock::heartbeat_haptic:
    case Interlock::heartbeat_arm:
    case Interlock::heartbeat_can_node:
      if (std::isinf(t.value)) std::snprintf(p, left, "no sample received yet");
      else std::snprintf(p, left, "newest sample %.1f ms old, limit %.1f ms", t.value * 1e3, t.limit * 1e3);
      break;
    case Interlock::joint_divergence:
      std::snprintf(p, left, "joint %d commanded vs measured %.2f deg, limit %.2f deg", joint, t.value * deg, t.limit * deg);
      break;
    case Interlock::joint_limit_margin:
      std::snprintf(p, left, "joint %d %.2f deg from its limit, margin %.2f deg", joint, t.value * deg, t.limit * deg);
      break;
    case Interlock::joint_speed:
      std::snprintf(p, left, "joint %d at %.1f deg/s, limit %.1f deg/s", joint, t.value * deg, t.limit * deg);
      break;
    case Interlock::rcm_deviation:
      std::snprintf(p, left, "shaft %.2f mm from the entry point, limit %.2f mm", t.value * 1e3, t.limit * 1e3);
      break;
    case Interlock::forbidden_region:
      if (is_imaged_trip(t.index)) {
        describe_imaged(t, p, left);
        break;
      }
      if (t.index >= kAnatomyIndexBase) {
        std::snprintf(p, left, "tool within the margin of anatomy structure %d (tip clearance %.2f mm, margin %.2f mm)",
                      t.index - kAnatomyIndexBase + 1, t.value * 1e3, t.limit * 1e3);
        break;
      }
      std::snprintf(p, left,
                    t.value < 1.0 ? "tip query undecided for region %d (treated as inside)" : "tip inside forbidden region %d",
                    joint);
      break;
    case Interlock::workspace_box:
      std::snprintf(p, left, "tip %c = %.1f mm beyond the workspace bound %.1f mm", "xyz"[t.index % 3], t.value * 1e3,
                    t.limit * 1e3);
      break;
    case Interlock::force_clamp: std::snprintf(p, left, "guidance force %.2f N requested, clamp %.2f N", t.value, t.limit); break;
    case Interlock::ik_failure: std::snprintf(p, left, "no usable IK solution for the target"); break;
    case Interlock::tick_overrun:
      std::snprintf(p, left, "tick took %.0f us, budget %.0f us", t.value * 1e6, t.limit * 1e6);
      break;
    case Interlock::non_finite: std::snprintf(p, left, "NaN or inf in the tick's inputs"); break;
  }
}

InterlockMask InterlockLatch::update(const Evaluation& e, std::int64_t now_ns) noexcept {
  const InterlockMask fresh = e.tripped & ~latched_;
  for (int k = 0; k < kInterlockCount; ++k) {
    if (fresh & (InterlockMask{1} << k)) {
      info_[k] = e.info[k];
      when_[k] = now_ns;
      ++trips_;
    }
  }
  latched_ |= fresh;
  return fresh;
}

InterlockMask InterlockLatch::try_reset(const Evaluation& current) noexcept {
  const InterlockMask persisting = latched_ & current.tripped;
  if (persisting == 0) latched_ = 0;
  return persisting;
}

}  // namespace pcnl::safety
