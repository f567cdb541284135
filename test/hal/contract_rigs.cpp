// Every backend of every interface, one list each: a new backend is one more entry here.
#include "test/hal/contract_rigs.hpp"

namespace pcnl::hal::contract {

const char* to_string(Fault f) {
  switch (f) {
    case Fault::configure_fails: return "a failing configure";
    case Fault::link_lost: return "a lost link";
    case Fault::silent: return "a silent far side";
  }
  return "?";
}

namespace {
template <class R>
std::vector<Backend<R>> with(Backend<R> first, std::vector<Backend<R>> rest) {
  std::vector<Backend<R>> out;
  out.push_back(std::move(first));
  for (Backend<R>& b : rest) out.push_back(std::move(b));
  return out;
}
template <class R>
void append_as_devices(std::vector<Backend<Rig>>& out, const std::vector<Backend<R>>& in, const char* kind) {
  for (const Backend<R>& b : in) {
    Backend<Rig> d;
    d.name = kind;
    d.name += '_';
    d.name += b.name;
    d.make = [make = b.make]() -> std::unique_ptr<Rig> { return make(); };
    out.push_back(std::move(d));
  }
}
}  // namespace

std::vector<Backend<HapticRig>> haptic_backends() { return with(fake_haptic(), falcon_backends()); }
std::vector<Backend<ArmRig>> arm_backends() { return with(fake_arm(), meca500_backends()); }
std::vector<Backend<SafetyNodeRig>> safety_node_backends() { return with(fake_safety_node(), can_backends()); }

std::vector<Backend<Rig>> all_backends() {
  std::vector<Backend<Rig>> out;
  append_as_devices(out, haptic_backends(), "haptic");
  append_as_devices(out, arm_backends(), "arm");
  append_as_devices(out, safety_node_backends(), "node");
  return out;
}

}  // namespace pcnl::hal::contract
