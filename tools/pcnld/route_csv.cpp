#include "tools/pcnld/route_csv.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace pcnl::pcnld {

void write_route_csv(const plan::AccessRoute& route, const std::string& file) {
  std::FILE* f = std::fopen(file.c_str(), "w");
  if (!f) throw std::runtime_error("--route-out " + file + ": " + std::strerror(errno));
  // SI, every figure's column naming its unit (issue 17 point 7): programs and people read it.
  std::fprintf(f,
               "s_m,tip_x_m,tip_y_m,tip_z_m,ik_tip_x_m,ik_tip_y_m,ik_tip_z_m,shaft_x_m,shaft_y_m,shaft_z_m,tilt_rad,"
               "deflection_m,inside\n");
  for (const plan::RoutePoint& p : route.route) {
    const kin::Vec3 d = (p.target.tip - p.target.shaft_point).normalized();
    std::fprintf(f, "%.5f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%d\n", p.s, p.tip.x(), p.tip.y(), p.tip.z(),
                 p.target.tip.x(), p.target.tip.y(), p.target.tip.z(), p.target.shaft_point.x(), p.target.shaft_point.y(),
                 p.target.shaft_point.z(), std::acos(std::clamp(d.dot(route.axis), -1.0, 1.0)), p.deflection.norm(),
                 p.inside ? 1 : 0);
  }
  std::fclose(f);
}

}  // namespace pcnl::pcnld
