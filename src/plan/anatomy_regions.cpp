#include "src/plan/anatomy_regions.hpp"

#include <algorithm>

#include "src/config/config_error.hpp"

namespace pcnl::plan {

namespace {

// The obstacle fields of the imaged structures, one entry per field with the smallest margin of
// its structures (a class's field holds all of them; ψ folded each class's margin).
void attach_classes(const Scenario& s, safety::ImagedAnatomy& im, const kin::Mat3& r, const kin::Vec3& t) {
  for (const Structure& st : s.structures) {
    if (!st.imaged || st.role != anatomy::Role::obstacle || st.field < 0 || st.field == s.safety_field) continue;
    safety::ImagedClass* k = nullptr;
    for (int c = 0; c < im.class_count; ++c)
      if (im.classes[static_cast<std::size_t>(c)].field_index == st.field) k = &im.classes[static_cast<std::size_t>(c)];
    const double m = 1e3 * st.margin;
    if (k) {
      k->margin_mm = std::min(k->margin_mm, m);
      continue;
    }
    if (im.class_count == safety::kMaxImagedClasses) continue;  // naming only: the guard is ψ
    k = &im.classes[static_cast<std::size_t>(im.class_count++)];
    k->field.emplace(*s.sdf, st.field, r, t);
    k->field_index = st.field;
    k->tissue_class = static_cast<std::uint8_t>(st.tissue);
    k->margin_mm = m;
  }
}

}  // namespace

safety::Anatomy anatomy_regions(const Scenario& s, int max_iterations) {
  safety::Anatomy a;
  a.tool_radius = s.tool.radius;
  a.skin_point = s.skin.center;
  a.skin_normal = s.skin.normal;
  a.max_iterations = max_iterations;
  for (const Structure& st : s.structures) {
    if (!st.obstacle || st.imaged) continue;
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

safety::Anatomy anatomy_regions(const Scenario& registered, int max_iterations, const kin::Mat3& base_from_image_rotation,
                                const kin::Vec3& base_from_image_translation, int max_lookups) {
  safety::Anatomy a = anatomy_regions(registered, max_iterations);
  if (!registered.sdf || registered.safety_field < 0) return a;
  const anatomy::Sdf& sdf = *registered.sdf;
  safety::ImagedAnatomy& im = a.imaged;
  im.sdf = registered.sdf;
  im.psi.emplace(sdf, registered.safety_field, base_from_image_rotation, base_from_image_translation);
  im.psi_index = registered.safety_field;
  im.max_lookups = std::clamp(max_lookups, 1, anatomy::kMaxShaftLookups);
  im.step_min_mm = 0.5 * sdf.grid.spacing().minCoeff();
  attach_classes(registered, im, base_from_image_rotation, base_from_image_translation);
  double relief = sdf.fields[static_cast<std::size_t>(registered.safety_field)].margin_mm;
  bool any = false;
  for (const Structure& st : registered.structures) {
    if (!st.imaged || st.role != anatomy::Role::obstacle) continue;
    relief = std::min(relief, 1e3 * st.margin), any = true;
  }
  im.withdraw_relief_mm = any ? std::max(relief, 0.0) : 0.0;
  return a;
}

}  // namespace pcnl::plan
