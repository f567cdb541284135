#include "tools/pcnl-register/scenario_input.hpp"

#include <cstdio>

namespace pcnl::register_tool {

void scenario_targets(const plan::Scenario& s, bool entries, NamedTargets& out) {
  out.names.clear(), out.entry.clear();
  std::vector<reg::Vec3> p;
  for (const plan::Target& t : s.targets) out.names.push_back(t.name), p.push_back(t.position), out.entry.push_back(false);
  if (entries) {
    for (const plan::Entry& e : s.entries) out.names.push_back(e.name), p.push_back(e.position), out.entry.push_back(true);
  }
  const auto n = static_cast<Eigen::Index>(std::min<std::size_t>(p.size(), reg::kMaxFiducials));
  out.names.resize(static_cast<std::size_t>(n)), out.entry.resize(static_cast<std::size_t>(n));
  out.set.points.resize(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    out.set.points.col(k) = p[static_cast<std::size_t>(k)];
    out.set.names[static_cast<std::size_t>(k)] = out.names[static_cast<std::size_t>(k)];
  }
}

PathTre path_tre(const reg::FiducialGeometry& g, double fle, const std::vector<reg::Vec3>& control, int n) {
  PathTre out;
  out.points = plan::sample_path(control, n);
  double s = 0.0;
  for (std::size_t i = 0; i < out.points.size(); ++i) {
    if (i > 0) s += (out.points[i] - out.points[i - 1]).norm();
    out.s.push_back(s);
    out.tre.push_back(reg::predicted_tre(g, out.points[i], fle));
    if (out.worst < 0 || out.tre.back() > out.tre[static_cast<std::size_t>(out.worst)]) out.worst = static_cast<int>(i);
  }
  return out;
}

std::vector<reg::SessionFiducial> session_fiducials(const plan::Scenario& s) {
  std::vector<reg::SessionFiducial> out;
  for (const plan::Fiducial& f : s.fiducials) {
    reg::SessionFiducial d;
    std::snprintf(d.name.data(), d.name.size(), "%s", f.name.c_str());
    d.image = f.position;
    d.role = f.role == plan::Fiducial::Role::fit ? reg::FiducialRole::fit : reg::FiducialRole::check;
    out.push_back(d);
  }
  return out;
}

}  // namespace pcnl::register_tool
