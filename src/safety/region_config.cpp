#include "src/safety/region_config.hpp"

#include <cstring>

namespace pcnl::safety {

namespace {

using config::TomlTable;
constexpr double kMm = 1e-3;

double size_mm(TomlTable& t, std::string_view key) { return t.number_in(key, kRegionSizeMm) * kMm; }

kin::Vec3 vec_mm(TomlTable& t, std::string_view key) {
  const auto a = t.numbers_in<3>(key, kReachMm);
  return kin::Vec3(a[0], a[1], a[2]) * kMm;
}

kin::Vec3 sizes3(TomlTable& t, std::string_view key) {
  const auto a = t.numbers_in<3>(key, kRegionSizeMm);
  return kin::Vec3(a[0], a[1], a[2]) * kMm;
}

kin::Mat3 rotation(TomlTable& t) {
  if (!t.has("rpy_deg")) return kin::Mat3::Identity();
  const auto rpy = t.numbers_in<3>("rpy_deg", config::Range{-360, 360, "deg"});
  return (Eigen::AngleAxisd(kin::deg_to_rad(rpy[2]), kin::Vec3::UnitZ()) *
          Eigen::AngleAxisd(kin::deg_to_rad(rpy[1]), kin::Vec3::UnitY()) *
          Eigen::AngleAxisd(kin::deg_to_rad(rpy[0]), kin::Vec3::UnitX()))
      .toRotationMatrix();
}

void read_hull(TomlTable& t, ConvexRegion& r) {
  const auto pts = t.rows_in<3>("points_mm", 4, kMaxHullPoints, kReachMm);
  r.hull_count = static_cast<int>(pts.size());
  kin::Vec3 mean = kin::Vec3::Zero();
  for (int i = 0; i < r.hull_count; ++i) {
    for (int k = 0; k < 3; ++k) r.hull[i][k] = pts[i][k] * kMm;
    mean += kin::Vec3(r.hull[i][0], r.hull[i][1], r.hull[i][2]);
  }
  r.center = mean / r.hull_count;
  // Not flat: the points must span a volume (a tetrahedron at least 0.1 mm thick).
  auto at = [&](int i) { return kin::Vec3(r.hull[i][0], r.hull[i][1], r.hull[i][2]); };
  int a = 0, b = 0, c = 0;
  for (int i = 1; i < r.hull_count; ++i) {
    if ((at(i) - at(a)).norm() > (at(b) - at(a)).norm()) b = i;
  }
  const kin::Vec3 ab = (at(b) - at(a)).normalized();
  double best = 0;
  for (int i = 0; i < r.hull_count; ++i) {
    const kin::Vec3 w = at(i) - at(a);
    const double d = (w - w.dot(ab) * ab).norm();
    if (d > best) best = d, c = i;
  }
  const kin::Vec3 n = ab.cross(at(c) - at(a));
  double thick = 0;
  if (n.norm() > 1e-12) {
    for (int i = 0; i < r.hull_count; ++i) thick = std::max(thick, std::abs((at(i) - at(a)).dot(n.normalized())));
  }
  if (thick < 1e-4) {
    t.fail("points_mm",
           "expected points spanning a volume, found them " + std::string(n.norm() > 1e-12 ? "in one plane" : "on one line"));
  }
}

}  // namespace

const char* shape_name(Shape s) {
  switch (s) {
    case Shape::sphere: return "sphere";
    case Shape::box: return "box";
    case Shape::capsule: return "capsule";
    case Shape::cylinder: return "cylinder";
    case Shape::ellipsoid: return "ellipsoid";
    case Shape::hull: return "hull";
  }
  return "?";
}

ConvexRegion read_region(TomlTable& t) {
  ConvexRegion r;
  const std::string nm = t.string("name");
  if (nm.empty() || nm.size() >= r.name.size()) {
    t.fail("name",
           "expected a name of 1 to " + std::to_string(r.name.size() - 1) + " characters, found " + std::to_string(nm.size()));
  }
  std::memcpy(r.name.data(), nm.data(), nm.size());
  const std::string shape = t.string("shape");
  if (shape == "sphere") {
    r.shape = Shape::sphere;
    r.center = vec_mm(t, "center_mm");
    r.radius = size_mm(t, "radius_mm");
  } else if (shape == "box") {
    r.shape = Shape::box;
    r.center = vec_mm(t, "center_mm");
    r.half_extents = sizes3(t, "half_extents_mm");
    r.rotation = rotation(t);
  } else if (shape == "ellipsoid") {
    r.shape = Shape::ellipsoid;
    r.center = vec_mm(t, "center_mm");
    r.half_extents = sizes3(t, "semi_axes_mm");
    r.rotation = rotation(t);
  } else if (shape == "capsule" || shape == "cylinder") {
    r.shape = shape == "capsule" ? Shape::capsule : Shape::cylinder;
    r.p0 = vec_mm(t, "from_mm");
    r.p1 = vec_mm(t, "to_mm");
    r.radius = size_mm(t, "radius_mm");
    if ((r.p1 - r.p0).norm() < 1e-6) t.fail("to_mm", "expected an axis end different from from_mm");
    r.center = 0.5 * (r.p0 + r.p1);
  } else if (shape == "hull") {
    r.shape = Shape::hull;
    read_hull(t, r);
  } else {
    t.fail("shape",
           "expected \"sphere\", \"box\", \"capsule\", \"cylinder\", \"ellipsoid\" or \"hull\", found \"" + shape + "\"");
  }
  return r;
}

}  // namespace pcnl::safety
