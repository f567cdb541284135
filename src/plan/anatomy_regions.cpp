#include "src/plan/anatomy_regions.hpp"

#include "src/config/config_error.hpp"

namespace pcnl::plan {

safety::Anatomy anatomy_regions(const Scenario& s, int max_iterations) {
  safety::Anatomy a;
  a.tool_radius = s.tool.radius;
  a.skin_point = s.skin.center;
  a.skin_normal = s.skin.normal;
  a.max_iterations = max_iterations;
  for (const Structure& st : s.structures) {
    if (!st.obstacle) continue;
    if (a.count == safety::kMaxAnatomy)
      throw config::ConfigError(s.file, "structure", 0, 0,
                                "expected at most " + std::to_string(safety::kMaxAnatomy) +
                                    " obstacle structures (the tick's fixed table), found more");
    safety::AnatomyZone& z = a.zones[a.count++];
    z.region = st.region;
    z.margin = st.margin;
    z.withdraw_margin = 0.0;
    safety::bounding_sphere(z.region, z.bound_center, z.bound_radius);
  }
  return a;
}

}  // namespace pcnl::plan
