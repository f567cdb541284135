#include "hal/sim/operator_aim.hpp"

namespace pcnl::hal::sim {

void OperatorAim::set_reference(const RouteReference& r) noexcept {
  insertion_ = r.insertion;
  navigation_ = r.navigation;
  active_ = false;
}

OperatorView OperatorAim::aim(const OperatorCue& cue, double pace, double dt) noexcept {
  OperatorView v;
  v.tip = cue.tip;
  if (cue.task == OperatorCue::Task::centre_handle) {
    v.task = OperatorView::Task::centre_handle;
    active_ = false;
    return v;
  }
  const std::span<const kin::Vec3> ref = cue.task == OperatorCue::Task::navigate ? navigation_ : insertion_;
  if (cue.task == OperatorCue::Task::idle || ref.empty()) {
    active_ = false;
    return v;
  }
  v.task = OperatorView::Task::follow;
  if (!active_ || cue.task != task_) {  // a new task: start at the reference point nearest the tip
    active_ = true, task_ = cue.task, seg_ = 0, u_ = 0;
    double best = 1e300;
    for (std::size_t i = 0; i < ref.size(); ++i)
      if ((ref[i] - cue.tip).norm() < best) best = (ref[i] - cue.tip).norm(), seg_ = i;
  }
  double step = pace * dt;
  while (step > 0 && seg_ + 1 < ref.size()) {
    const double len = (ref[seg_ + 1] - ref[seg_]).norm();
    const double left = (1 - u_) * len;
    if (step < left) {
      u_ += step / len;
      step = 0;
    } else {
      step -= left;
      ++seg_;
      u_ = 0;
    }
  }
  v.aim = seg_ + 1 < ref.size() ? kin::Vec3(ref[seg_] + u_ * (ref[seg_ + 1] - ref[seg_])) : ref.back();
  return v;
}

}  // namespace pcnl::hal::sim
