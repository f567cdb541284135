// The phantom's anatomy (see anatomy.hpp): the shapes, the priority, the fat solve, the meshes.
#include "tools/pcnl-phantom/anatomy.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "src/config/format_text.hpp"

namespace pcnl::phantom {

namespace {

using config::format_text;
using TC = anatomy::TissueClass;

constexpr double kDeg = std::numbers::pi / 180.0;

Mat3 rot_x(double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  Mat3 m;
  m << 1, 0, 0, 0, c, -s, 0, s, c;
  return m;
}
Mat3 rot_y(double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  Mat3 m;
  m << c, 0, s, 0, 1, 0, -s, 0, c;
  return m;
}
Mat3 rot_z(double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  Mat3 m;
  m << c, -s, 0, s, c, 0, 0, 0, 1;
  return m;
}

/// splitmix64: a fixed generator, the same numbers on every platform and library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed) {}
  double uniform(double lo, double hi) {
    std::uint64_t z = (s_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return lo + (hi - lo) * (static_cast<double>(z >> 11) * 0x1.0p-53);
  }
  double jitter(double nominal, double half) { return nominal + uniform(-half, half); }
  Vec3 jitter(const Vec3& v, double half) { return Vec3(jitter(v.x(), half), jitter(v.y(), half), jitter(v.z(), half)); }

 private:
  std::uint64_t s_;
};

bool in_ellipsoid(const Vec3& q, const Vec3& e) {
  const double x = q.x() / e.x(), y = q.y() / e.y(), z = q.z() / e.z();
  return x * x + y * y + z * z <= 1.0;
}

bool in_box(const Vec3& p, double x0, double x1, double y0, double y1, double z0, double z1) {
  return p.x() >= x0 && p.x() <= x1 && p.y() >= y0 && p.y() <= y1 && p.z() >= z0 && p.z() <= z1;
}

double ellipse_q(double x, double y, double sx, double sy) { return (x / sx) * (x / sx) + (y / sy) * (y / sy); }

Vec3 bezier(const std::array<Vec3, 3>& b, double t) { return (1 - t) * (1 - t) * b[0] + 2 * (1 - t) * t * b[1] + t * t * b[2]; }

/// A tube along `pts` with a section of semi-axes a (≈ craniocaudal) and b.
Tube make_tube(std::vector<Vec3> pts, double a, double b) {
  Tube t;
  t.points = std::move(pts);
  t.semi_a = a;
  t.semi_b = b;
  const double r = std::max(a, b);
  t.lo = t.hi = t.points.front();
  for (const Vec3& p : t.points) {
    t.lo = t.lo.cwiseMin(p);
    t.hi = t.hi.cwiseMax(p);
  }
  t.lo.array() -= r;
  t.hi.array() += r;
  return t;
}

/// The section frame at a tangent: N = the craniocaudal direction made normal to T, B = T × N.
void section_frame(const Vec3& tangent, Vec3& n, Vec3& b) {
  const Vec3 t = tangent.normalized();
  Vec3 up(0, 0, 1);
  if (std::fabs(t.dot(up)) > 0.95) up = Vec3(1, 0, 0);
  n = (up - up.dot(t) * t).normalized();
  b = t.cross(n);
}

/// Catmull–Rom through `c` (ends repeated), `per_span` samples per span.
std::vector<Vec3> catmull_rom(const std::vector<Vec3>& c, int per_span) {
  std::vector<Vec3> out;
  const std::size_t n = c.size();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const Vec3 p0 = c[i == 0 ? 0 : i - 1], p1 = c[i], p2 = c[i + 1], p3 = c[std::min(i + 2, n - 1)];
    for (int s = 0; s < per_span; ++s) {
      const double t = static_cast<double>(s) / per_span, t2 = t * t, t3 = t2 * t;
      out.push_back(0.5 * (2 * p1 + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 + (-p0 + 3 * p1 - 3 * p2 + p3) * t3));
    }
  }
  out.push_back(c.back());
  return out;
}

}  // namespace

// ------------------------------------------------------------------------------ label table

const std::vector<LabelInfo>& label_table() {
  static const std::vector<LabelInfo> k = {
      {kBody, "body", "body", TC::body, "", {0.694, 0.478, 0.396}},
      {kFat, "fat", "subcutaneous fat", TC::soft_tissue, "", {0.902, 0.863, 0.518}},
      {kMuscle, "muscle", "muscle", TC::soft_tissue, "", {0.753, 0.408, 0.341}},
      {kCortex, "kidney_right", "right kidney", TC::kidney, "", {0.725, 0.400, 0.325}},
      {kMedulla, "kidney_right_medulla", "right kidney medulla", TC::kidney, "", {0.600, 0.290, 0.250}},
      {kSinus, "renal_sinus_fat_right", "renal sinus fat", TC::kidney, "", {0.960, 0.900, 0.620}},
      {kPelvis, "renal pelvis", "renal pelvis", TC::collecting_system, "", {0.850, 0.780, 0.250}},
      {kCalyxUpperPosterior, "calyx upper posterior", "calyx upper posterior", TC::collecting_system, "target", {0.980, 0.850, 0.200}},
      {kCalyxUpperAnterior, "calyx upper anterior", "calyx upper anterior", TC::collecting_system, "target", {0.900, 0.700, 0.150}},
      {kCalyxMiddlePosterior, "calyx middle posterior", "calyx middle posterior", TC::collecting_system, "target", {0.980, 0.800, 0.300}},
      {kCalyxMiddleAnterior, "calyx middle anterior", "calyx middle anterior", TC::collecting_system, "target", {0.880, 0.650, 0.250}},
      {kCalyxLowerPosterior, "calyx lower posterior", "calyx lower posterior", TC::collecting_system, "target", {1.000, 0.900, 0.000}},
      {kCalyxLowerAnterior, "calyx lower anterior", "calyx lower anterior", TC::collecting_system, "target", {0.850, 0.600, 0.100}},
      {kStone, "stone", "stone", TC::stone, "", {0.950, 0.950, 0.900}},
      {kRib11, "rib_right_11", "rib 11 right", TC::bone, "", {0.945, 0.839, 0.569}},
      {kRib12, "rib_right_12", "rib 12 right", TC::bone, "", {0.920, 0.800, 0.520}},
      {kVertebrae, "vertebrae_T11-L3", "vertebrae T11-L3", TC::bone, "", {0.890, 0.850, 0.780}},
      {kLiver, "liver", "liver", TC::organ, "", {0.867, 0.510, 0.396}},
      {kColon, "colon", "colon", TC::bowel, "", {0.800, 0.600, 0.400}},
      {kAorta, "aorta", "aorta", TC::vessel, "", {0.878, 0.380, 0.318}},
      {kIvc, "inferior_vena_cava", "inferior vena cava", TC::vessel, "", {0.000, 0.592, 0.808}},
      {kRenalArtery, "renal_artery_right", "right renal artery", TC::vessel, "", {0.900, 0.150, 0.150}},
      {kRenalVein, "renal_vein_right", "right renal vein", TC::vessel, "", {0.200, 0.300, 0.900}},
      {kLung, "lung_lower_lobe_right", "right lung lower lobe", TC::tissue_surface, "", {0.850, 0.700, 0.750}},
      {kPleuralRecess, "pleural_recess_right", "right pleural recess", TC::tissue_surface, "", {0.600, 0.800, 0.950}},
  };
  return k;
}

const LabelInfo* find_label(std::uint8_t value) {
  for (const LabelInfo& l : label_table())
    if (l.value == value) return &l;
  return nullptr;
}

// ------------------------------------------------------------------------------ parameters

Params jittered(Params p, std::uint64_t seed, int draw) {
  if (seed == 0) return p;
  Rng r(seed + 0xd1b54a32d192ed03ull * static_cast<std::uint64_t>(draw));
  p.kidney_center = r.jitter(p.kidney_center, 4);
  for (int a = 0; a < 3; ++a) p.kidney_semi[a] *= r.uniform(0.94, 1.06);
  p.coronal_deg = r.jitter(p.coronal_deg, 4);
  p.sagittal_deg = r.jitter(p.sagittal_deg, 3);
  p.hilum_deg = r.jitter(p.hilum_deg, 4);
  p.cortex_mm = r.jitter(p.cortex_mm, 1);
  p.posterior_row_deg = r.jitter(p.posterior_row_deg, 4);
  p.anterior_row_deg = r.jitter(p.anterior_row_deg, 6);
  p.calyx_offset_mm = r.jitter(p.calyx_offset_mm, 3);
  p.stone_lower_diameter = r.uniform(11.5, 13.5);
  p.stone_pelvis_diameter = r.uniform(6, 9);
  for (double& d : p.branched_diameters) d = r.jitter(d, 0.5);
  for (auto* rib : {&p.rib11, &p.rib12})
    for (std::size_t i = 1; i < 3; ++i) (*rib)[i] = r.jitter((*rib)[i], 3);
  p.liver_center = r.jitter(p.liver_center, 5);
  p.colon_shift = r.jitter(p.colon_shift, 4);
  p.aorta_xy.x() = r.jitter(p.aorta_xy.x(), 2);
  p.ivc_xy.x() = r.jitter(p.ivc_xy.x(), 2);
  p.dome_top_z = r.jitter(p.dome_top_z, 5);
  return p;
}

// ------------------------------------------------------------------------------ geometry helpers

double ellipsoid_distance(const Vec3& y_in, const Vec3& e) {
  const Vec3 y = y_in.cwiseAbs() + Vec3::Constant(1e-12);
  const double q = (y.array() / e.array()).square().sum();
  const double emin = e.minCoeff();
  // Closest point x_i = e_i² y_i / (t + e_i²), t the root of G(t) = Σ (e_i y_i / (t + e_i²))² − 1
  // (decreasing on t > −e_min²): t < 0 inside, t > 0 outside.
  double lo = -emin * emin, hi = q <= 1 ? 0.0 : e.maxCoeff() * y.norm();
  for (int it = 0; it < 100; ++it) {
    const double t = 0.5 * (lo + hi);
    double g = -1;
    for (int i = 0; i < 3; ++i) {
      const double v = e[i] * y[i] / (t + e[i] * e[i]);
      g += v * v;
    }
    (g > 0 ? lo : hi) = t;
    if (hi - lo <= 1e-12 * std::max(1.0, std::fabs(hi))) break;
  }
  const double t = 0.5 * (lo + hi);
  Vec3 x;
  for (int i = 0; i < 3; ++i) x[i] = e[i] * e[i] * y[i] / (t + e[i] * e[i]);
  return (x - y).norm();
}

double ray_exit_ellipse(const Vec3& o, const Vec3& u, const Vec3& c, double sx, double sy) {
  const double ox = (o.x() - c.x()) / sx, oy = (o.y() - c.y()) / sy, ux = u.x() / sx, uy = u.y() / sy;
  const double a = ux * ux + uy * uy, b = 2 * (ox * ux + oy * uy), cc = ox * ox + oy * oy - 1;
  if (a <= 0) return std::numeric_limits<double>::infinity();
  return (-b + std::sqrt(std::max(0.0, b * b - 4 * a * cc))) / (2 * a);
}

bool Tube::contains(const Vec3& p) const {
  if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) return false;
  const double r = std::max(semi_a, semi_b);
  const std::size_t n = points.size();
  // Flat caps: nothing beyond the planes through the end points normal to the end segments.
  if (closed_ends && ((p - points[0]).dot(points[1] - points[0]) < 0 || (p - points[n - 1]).dot(points[n - 1] - points[n - 2]) > 0))
    return false;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const Vec3& a = points[i];
    const Vec3 d = points[i + 1] - a;
    // segment box
    const Vec3 slo = a.cwiseMin(points[i + 1]).array() - r, shi = a.cwiseMax(points[i + 1]).array() + r;
    if ((p.array() < slo.array()).any() || (p.array() > shi.array()).any()) continue;
    const double len2 = d.squaredNorm();
    double t = len2 > 0 ? (p - a).dot(d) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    Vec3 v = p - (a + t * d);
    if (semi_a == semi_b) {
      if (v.squaredNorm() <= semi_a * semi_a) return true;
      continue;
    }
    Vec3 nn, bb;
    section_frame(d, nn, bb);
    const double x = v.dot(nn) / semi_a, y = v.dot(bb) / semi_b;  // the section plane's components
    if (x * x + y * y <= 1.0) return true;
  }
  return false;
}

// ------------------------------------------------------------------------------ the anatomy

Anatomy::Anatomy(const Params& p) : p_(p) {
  // Kidney frame: hilum turned anteriorly about the long axis, then the coronal tilt (upper
  // pole medial, +x) and the sagittal tilt (upper pole posterior, +y).
  const Mat3 r = rot_x(-p.sagittal_deg) * rot_y(p.coronal_deg) * rot_z(-p.hilum_deg);
  k_.col(0) = r * Vec3(0, 0, 1);
  k_.col(1) = r * Vec3(-1, 0, 0);
  k_.col(2) = r * Vec3(0, 1, 0);
  const Vec3& c = p.kidney_center;
  const Vec3& e = p.kidney_semi;
  const auto lps = [&](const Vec3& q) -> Vec3 { return c + k_ * q; };

  // Calyces: rows upper / middle / lower × posterior / anterior; the capsule point at s along
  // the long axis in the row's direction d; the cup cup_depth under it toward the start.
  const Vec3 pelvis = p.pelvis_center_local;
  const double rows[3] = {p.calyx_offset_mm, 0.0, -p.calyx_offset_mm};
  const double branch[3] = {p.branch_offset_mm, 0.0, -p.branch_offset_mm};
  const std::uint8_t labels[6] = {kCalyxUpperPosterior, kCalyxUpperAnterior, kCalyxMiddlePosterior,
                                  kCalyxMiddleAnterior, kCalyxLowerPosterior, kCalyxLowerAnterior};
  for (int row = 0; row < 3; ++row) {
    for (int side = 0; side < 2; ++side) {
      const double ang = side == 0 ? p.posterior_row_deg : -p.anterior_row_deg;
      const Vec3 d(0, std::cos(ang * kDeg), std::sin(ang * kDeg));
      const double s = rows[row];
      const double rest = 1 - (s / e.x()) * (s / e.x());
      const double rho = std::sqrt(rest / ((d.y() / e.y()) * (d.y() / e.y()) + (d.z() / e.z()) * (d.z() / e.z())));
      const Vec3 q_cap(s, rho * d.y(), rho * d.z());
      const Vec3 q_start = pelvis + Vec3(branch[row], 0, 0);
      const Vec3 axis_local = (q_cap - q_start).normalized();
      Calyx cx;
      cx.label = labels[2 * row + side];
      cx.start = lps(q_start);
      cx.capsule = lps(q_cap);
      cx.cup = lps(q_cap - p.cup_depth_mm * axis_local);
      cx.axis = k_ * axis_local;
      cx.cup_radius = p.cup_radius;
      calyces_.push_back(cx);
    }
  }
  // Stones: the lower posterior calyx's (its cup dilated around it), the pelvis's, the branched.
  stone_lower_ = {calyces_[4].cup, 0.5 * p.stone_lower_diameter};
  calyces_[4].cup_radius = std::max(p.cup_radius, stone_lower_.r + 1.0);
  stone_pelvis_ = {lps(pelvis), 0.5 * p.stone_pelvis_diameter};
  {
    // A V: sphere A in the lower anterior cup, B on its infundibulum branched_arm_mm back toward
    // the pelvis, C branched_arm_mm from B at branched_angle_deg from B→A; rods join B–A and B–C.
    // Its centroid lies between the arms. C's side (turned about B→A in 30° steps) is the one
    // farthest from the other two stones with C at least its radius + 1 mm inside the capsule.
    const Calyx& la = calyces_[5];
    const Vec3 a = la.cup, b = la.cup - p.branched_arm_mm * la.axis;
    const Vec3 ba = (a - b).normalized();
    const Vec3 w0 = (k_.col(2) - k_.col(2).dot(ba) * ba).normalized(), w1 = ba.cross(w0);
    const double ang = p.branched_angle_deg * kDeg, rc = 0.5 * p.branched_diameters[2];
    Vec3 cpt = b;
    double best = -1e300;
    for (int step = 0; step < 12; ++step) {
      const double phi = step * 30 * kDeg;
      const Vec3 w = std::cos(phi) * w0 + std::sin(phi) * w1;
      const Vec3 c_try = b + p.branched_arm_mm * (std::cos(ang) * ba + std::sin(ang) * w);
      if (kidney_signed_distance(c_try) > -(rc + 1)) continue;
      double gap = 1e300;
      for (int s = 0; s <= 10; ++s) {
        const Vec3 x = b + 0.1 * s * (c_try - b);
        const double rx = s == 10 ? rc : p.branched_rod_radius;
        for (const Sphere& o : {stone_lower_, stone_pelvis_}) gap = std::min(gap, (x - o.c).norm() - o.r - rx);
      }
      if (gap > best) best = gap, cpt = c_try;
    }
    // A stays ≥ 3 mm from the lower posterior calyx's stone next door (the two lower cups are
    // ~14 mm apart): a jittered anatomy shrinks A (to 6 mm at least) rather than merge them.
    const double ra = std::clamp((a - stone_lower_.c).norm() - stone_lower_.r - 3.0, 3.0, 0.5 * p.branched_diameters[0]);
    branched_ = {Sphere{a, ra}, Sphere{b, 0.5 * p.branched_diameters[1]},
                 Sphere{cpt, 0.5 * p.branched_diameters[2]}};
    branched_rods_ = make_tube({a, b, cpt}, p.branched_rod_radius, p.branched_rod_radius);
    branched_rods_.closed_ends = false;
  }
  // Ureter: from the pelvis out through the hilum, then down along the psoas.
  {
    const Vec3 u0 = lps(pelvis + Vec3(-6, -4, 0));
    const Vec3 u1 = lps(Vec3(-14, -e.y() - 6, 0));
    const Vec3 u2(u1.x() + 4, u1.y() + 6, -80);
    const Vec3 u3(u1.x() + 6, u1.y() + 8, -150);
    ureter_ = make_tube(catmull_rom({u0, u1, u2, u3}, 8), p.ureter_radius, p.ureter_radius);
    ureter_.closed_ends = false;
  }
  // Renal artery: from the aorta in the L1/L2 disc space, in front of the vertebral body,
  // behind the IVC, into the sinus; the vein from the IVC in front of it.
  {
    const Vec3 hil_a = lps(Vec3(0, -24, 2)), hil_v = lps(Vec3(0, -24, -4));
    const double z = p.artery_z;
    artery_ = make_tube({Vec3(p.aorta_xy.x(), p.aorta_xy.y(), z), Vec3(-4, -14, z), Vec3(p.ivc_xy.x() - 4, -6, z - 1),
                         hil_a},
                        p.artery_radius, p.artery_radius);
    vein_ = make_tube({Vec3(p.ivc_xy.x(), p.ivc_xy.y(), hil_v.z() + 2), Vec3(p.ivc_xy.x() - 14, p.ivc_xy.y() + 8, hil_v.z() + 1),
                       hil_v},
                      p.vein_radius, p.vein_radius);
    artery_.closed_ends = vein_.closed_ends = false;
  }
  // Ribs: quadratic Béziers sampled in 48 segments, elliptic sections, flat ends.
  const auto rib = [&](const std::array<Vec3, 3>& b) {
    std::vector<Vec3> pts;
    for (int i = 0; i <= 48; ++i) pts.push_back(bezier(b, i / 48.0));
    return make_tube(std::move(pts), p.rib_semi_major, p.rib_semi_minor);
  };
  rib11_ = rib(p.rib11);
  rib12_ = rib(p.rib12);
  // Colon: ascending colon lateral-anterior to the lower pole, the hepatic flexure anterior
  // (under the liver), the transverse colon toward the left; the retrorenal variant runs up
  // behind the lateral half of the lower pole and comes forward round the kidney's side.
  {
    std::vector<Vec3> cp;
    if (!p.retrorenal) {
      cp = {Vec3(-108, -38, -150), Vec3(-108, -38, -60), Vec3(-104, -48, -20), Vec3(-85, -68, 0),
            Vec3(-40, -86, 8),     Vec3(10, -90, 10),    Vec3(50, -90, 10)};
    } else {
      cp = {Vec3(-95, 33, -150), Vec3(-95, 33, -80), Vec3(-115, -5, -40), Vec3(-100, -55, -5),
            Vec3(-40, -86, 8),   Vec3(10, -90, 10),  Vec3(50, -90, 10)};
    }
    for (Vec3& v : cp) v += p.colon_shift;
    colon_ = make_tube(catmull_rom(cp, 12), p.colon_radius, p.colon_radius);
  }
  // Vertebrae T11, T12, L1 (z = 0), L2, L3.
  const double pitch = p.vertebra_height + p.disc_height;
  vert_z_ = {2 * pitch, pitch, 0.0, -pitch, -2 * pitch};

  // The fat: given, or solved for the skin-to-calyx distance (monotone in the fat).
  const Calyx& lp = calyces_[4];
  const auto distance = [&](double fat) {
    return ray_exit_ellipse(lp.cup, lp.axis, p.body_center, p.muscle_semi_x + fat + p.skin_mm,
                            p.muscle_semi_y + fat + p.skin_mm);
  };
  if (p.fat_mm) {
    fat_ = *p.fat_mm;
  } else {
    double lo = 0, hi = 200;
    if (distance(hi) < p.target_skin_calyx_mm || distance(lo) > p.target_skin_calyx_mm)
      throw FatRangeError(format_text("skin-to-calyx %.6g mm: expected a distance reachable with 0 to 200 mm of fat "
                                           "(%.4g to %.4g mm)",
                                           p.target_skin_calyx_mm, distance(lo), distance(hi)));
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (distance(mid) < p.target_skin_calyx_mm ? lo : hi) = mid;
    }
    fat_ = 0.5 * (lo + hi);
    if (fat_ < 5 || fat_ > 60)
      throw FatRangeError(format_text("skin-to-calyx %.6g mm: needs %.3g mm of fat, expected 5 to 60 mm (spec §5)",
                                           p.target_skin_calyx_mm, fat_));
  }
  skin_calyx_ = distance(fat_);
  skin_exit_ = lp.cup + skin_calyx_ * lp.axis;
}

Anatomy make_anatomy(const Params& base, std::uint64_t seed, int* draw) {
  const auto jitter = [&](int d) {
    Params p = jittered(Params{}, seed, d);
    p.retrorenal = base.retrorenal;
    p.fat_mm = base.fat_mm;
    p.target_skin_calyx_mm = base.target_skin_calyx_mm;
    return p;
  };
  const int draws = seed == 0 ? 1 : 16;
  std::optional<Anatomy> first;
  int first_draw = 0;
  for (int d = 0; d < draws; ++d) {
    try {
      Anatomy a(jitter(d));
      if (seed == 0 || base.fat_mm || a.fat_mm() <= a.box_fat_limit()) {
        if (draw) *draw = d;
        return a;
      }
      if (!first) first = a, first_draw = d;
    } catch (const FatRangeError&) {
      if (d + 1 >= draws && !first) throw;
    }
  }
  if (draw) *draw = first_draw;
  return *first;
}

double Anatomy::box_fat_limit() const {
  return std::min(p_.body_center.x() - p_.muscle_semi_x - kBoxLo.x(), kBoxHi.y() - p_.body_center.y() - p_.muscle_semi_y) -
         p_.skin_mm - 1.0;
}

Vec3 Anatomy::kidney_pole(bool upper) const {
  return p_.kidney_center + (upper ? 1.0 : -1.0) * p_.kidney_semi.x() * k_.col(0);
}

Vec3 Anatomy::pelvis_center() const { return p_.kidney_center + k_ * p_.pelvis_center_local; }

Vec3 Anatomy::skin_normal(const Vec3& p) const {
  const double sx = p_.muscle_semi_x + fat_ + p_.skin_mm, sy = p_.muscle_semi_y + fat_ + p_.skin_mm;
  return Vec3((p.x() - p_.body_center.x()) / (sx * sx), (p.y() - p_.body_center.y()) / (sy * sy), 0).normalized();
}

Vec3 Anatomy::skin_point(double x_hint, double y_hint, double z) const {
  const double sx = p_.muscle_semi_x + fat_ + p_.skin_mm, sy = p_.muscle_semi_y + fat_ + p_.skin_mm;
  const double dx = x_hint - p_.body_center.x(), dy = y_hint - p_.body_center.y();
  const double k = 1.0 / std::sqrt(ellipse_q(dx, dy, sx, sy));
  return Vec3(p_.body_center.x() + k * dx, p_.body_center.y() + k * dy, z);
}

Vec3 Anatomy::back_skin_point(double x, double z) const {
  const double sx = p_.muscle_semi_x + fat_ + p_.skin_mm, sy = p_.muscle_semi_y + fat_ + p_.skin_mm;
  const double f = (x - p_.body_center.x()) / sx;
  return Vec3(x, p_.body_center.y() + sy * std::sqrt(std::max(0.0, 1 - f * f)), z);
}

double Anatomy::kidney_signed_distance(const Vec3& p) const {
  const Vec3 q = k_.transpose() * (p - p_.kidney_center);
  const double d = ellipsoid_distance(q, p_.kidney_semi);
  return in_ellipsoid(q, p_.kidney_semi) ? -d : d;
}

std::uint8_t Anatomy::kidney_label(const Vec3& p) const {
  const Vec3 q = k_.transpose() * (p - p_.kidney_center);
  const Vec3& e = p_.kidney_semi;
  if (std::fabs(q.x()) > e.x() || std::fabs(q.y()) > e.y() || std::fabs(q.z()) > e.z() || !in_ellipsoid(q, e)) return 0;
  if (in_ellipsoid(q - p_.sinus_center_local, p_.sinus_semi)) return kSinus;
  return ellipsoid_distance(q, e) <= p_.cortex_mm ? kCortex : kMedulla;
}

bool Anatomy::in_liver(const Vec3& p) const {
  if (!in_ellipsoid(p - p_.liver_center, p_.liver_semi)) return false;
  const Vec3 q = k_.transpose() * (p - p_.kidney_center);
  const double g = p_.liver_kidney_gap;
  const Vec3& e = p_.kidney_semi;
  if (std::fabs(q.x()) > e.x() + g || std::fabs(q.y()) > e.y() + g || std::fabs(q.z()) > e.z() + g) return true;
  if (in_ellipsoid(q, e)) return false;
  return ellipsoid_distance(q, e) > g;
}

bool Anatomy::in_vertebra(const Vec3& p) const {
  const double h = 0.5 * p_.vertebra_height;
  for (std::size_t n = 0; n < vert_z_.size(); ++n) {
    const double z0 = vert_z_[n];
    if (p.z() < z0 - h - 14 || p.z() > z0 + h + 4) continue;
    const double dz = p.z() - z0;
    if (std::fabs(dz) <= h && ellipse_q(p.x(), p.y(), p_.vertebra_semi_x, p_.vertebra_semi_y) <= 1) return true;  // body
    if (std::fabs(dz) <= 8 && std::fabs(p.x()) >= 8 && std::fabs(p.x()) <= 16 && p.y() >= 10 && p.y() <= 30) return true;  // pedicles
    if (std::fabs(dz) <= 10 && in_box(p, -16, 16, 30, 40, z0 - 10, z0 + 10)) return true;  // lamina
    if (in_box(p, -4, 4, 40, p_.spinous_to_y, z0 - 14, z0 + 4)) return true;              // spinous process
    const double tx = n >= 2 ? p_.transverse_to_x : 26.0;  // lumbar: long transverse processes
    if (in_box(p, -tx, tx, 20, 32, z0 - 6, z0 + 6)) return true;
  }
  return false;
}

double Anatomy::lung_dome(double x, double y) const {
  const double dx = x - p_.dome_center_x, dy = y - p_.dome_center_y;
  return std::max(p_.lung_floor_z, p_.dome_top_z - (dx * dx + dy * dy) / p_.dome_curvature_mm);
}

std::uint8_t Anatomy::body_label(const Vec3& p) const {
  const double x = p.x() - p_.body_center.x(), y = p.y() - p_.body_center.y();
  const double sx = p_.muscle_semi_x, sy = p_.muscle_semi_y;
  if (ellipse_q(x, y, sx, sy) <= 1) return kMuscle;
  if (ellipse_q(x, y, sx + fat_, sy + fat_) <= 1) return kFat;
  if (ellipse_q(x, y, sx + fat_ + p_.skin_mm, sy + fat_ + p_.skin_mm) <= 1) return kBody;
  return 0;
}

std::uint8_t Anatomy::label(const Vec3& p, std::uint8_t* without_stone) const {
  const std::uint8_t body = body_label(p);
  if (without_stone) *without_stone = 0;
  if (body == 0) return 0;
  bool stone = false;
  // Collecting system and stones: near the kidney only.
  const Vec3 q = k_.transpose() * (p - p_.kidney_center);
  const Vec3& e = p_.kidney_semi;
  std::uint8_t under = 0;
  if (std::fabs(q.x()) <= e.x() + 12 && std::fabs(q.y()) <= e.y() + 12 && std::fabs(q.z()) <= e.z() + 12) {
    const auto in_sphere = [&](const Sphere& s) { return (p - s.c).squaredNorm() <= s.r * s.r; };
    stone = in_sphere(stone_lower_) || in_sphere(stone_pelvis_) || in_sphere(branched_[0]) || in_sphere(branched_[1]) ||
            in_sphere(branched_[2]) || branched_rods_.contains(p);
    for (const Calyx& c : calyces_) {
      if ((p - c.cup).squaredNorm() <= c.cup_radius * c.cup_radius) {
        under = c.label;
        break;
      }
      const Vec3 d = c.cup - c.start;
      const double t = std::clamp((p - c.start).dot(d) / d.squaredNorm(), 0.0, 1.0);
      if ((p - c.start - t * d).squaredNorm() <= p_.infundibulum_radius * p_.infundibulum_radius) {
        under = c.label;
        break;
      }
    }
    if (under == 0 && in_ellipsoid(q - p_.pelvis_center_local, p_.pelvis_semi)) under = kPelvis;
  }
  if (under == 0 && ureter_.contains(p)) under = kPelvis;
  if (under == 0) {
    const auto in_cyl = [&](const Vec3& c, double r) {
      const double dx = p.x() - c.x(), dy = p.y() - c.y();
      return dx * dx + dy * dy <= r * r;
    };
    if (in_cyl(p_.aorta_xy, p_.aorta_radius)) under = kAorta;
    else if (in_cyl(p_.ivc_xy, p_.ivc_radius)) under = kIvc;
    else if (artery_.contains(p)) under = kRenalArtery;
    else if (vein_.contains(p)) under = kRenalVein;
  }
  if (under == 0) under = kidney_label(p);
  if (under == 0) {
    if (rib11_.contains(p)) under = kRib11;
    else if (rib12_.contains(p)) under = kRib12;
    else if (in_vertebra(p)) under = kVertebrae;
    else if (colon_.contains(p)) under = kColon;
    else if (in_liver(p)) under = kLiver;
  }
  if (under == 0 && body == kMuscle && p.x() <= p_.lung_medial_x) {
    const double x = p.x() - p_.body_center.x(), y = p.y() - p_.body_center.y();
    const double w = p_.thorax_wall_mm;
    const double sx = p_.muscle_semi_x - w, sy = p_.muscle_semi_y - w;
    if (ellipse_q(x, y, sx, sy) <= 1) {
      const double dome = lung_dome(p.x(), p.y());
      const bool clear_of_liver = !in_ellipsoid(p - p_.liver_center, p_.liver_semi + Vec3::Constant(p_.liver_kidney_gap));
      if (p.z() >= dome && clear_of_liver) {
        under = kLung;
      } else if (p.z() < dome && p.z() >= p_.rib12_level_z && y > 0 && clear_of_liver) {
        const double wz = p_.recess_mm * (p.z() - p_.rib12_level_z) / std::max(1e-9, dome - p_.rib12_level_z);
        if (ellipse_q(x, y, sx - wz, sy - wz) > 1) under = kPleuralRecess;
      }
    }
  }
  if (under == 0) under = body;
  if (without_stone) *without_stone = under;
  return stone ? static_cast<std::uint8_t>(kStone) : under;
}

// ------------------------------------------------------------------------------ meshes

namespace {

void orient_outward(TriMesh& m) {
  double vol = 0;
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[static_cast<std::size_t>(t[0])], &b = m.vertices[static_cast<std::size_t>(t[1])],
               &c = m.vertices[static_cast<std::size_t>(t[2])];
    vol += a.dot(b.cross(c));
  }
  if (vol < 0)
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
}

}  // namespace

TriMesh kidney_mesh(const Anatomy& a, int rings, int segments) {
  TriMesh m;
  const Vec3& e = a.params().kidney_semi;
  const Mat3 k = a.kidney_frame();
  const Vec3 c = a.params().kidney_center;
  const auto at = [&](double th, double ph) {
    return Vec3(c + k * Vec3(e.x() * std::cos(th), e.y() * std::sin(th) * std::cos(ph), e.z() * std::sin(th) * std::sin(ph)));
  };
  m.vertices.push_back(c + k * Vec3(e.x(), 0, 0));
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j)
      m.vertices.push_back(at(std::numbers::pi * i / rings, 2 * std::numbers::pi * j / segments));
  m.vertices.push_back(c + k * Vec3(-e.x(), 0, 0));
  const auto ring = [&](int i, int j) { return static_cast<std::int32_t>(1 + (i - 1) * segments + (j % segments)); };
  const auto south = static_cast<std::int32_t>(m.vertices.size() - 1);
  for (int j = 0; j < segments; ++j) m.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  for (int j = 0; j < segments; ++j) m.triangles.push_back({south, ring(rings - 1, j + 1), ring(rings - 1, j)});
  orient_outward(m);
  return m;
}

TriMesh tube_mesh(const Tube& t, int segments) {
  TriMesh m;
  const std::size_t n = t.points.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 tan = i == 0 ? Vec3(t.points[1] - t.points[0])
                     : i + 1 == n ? Vec3(t.points[n - 1] - t.points[n - 2])
                                  : Vec3((t.points[i] - t.points[i - 1]).normalized() + (t.points[i + 1] - t.points[i]).normalized());
    Vec3 nn, bb;
    section_frame(tan, nn, bb);
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * std::numbers::pi * j / segments;
      m.vertices.push_back(t.points[i] + t.semi_a * std::cos(ph) * nn + t.semi_b * std::sin(ph) * bb);
    }
  }
  const auto v = [&](std::size_t i, int j) { return static_cast<std::int32_t>(i * static_cast<std::size_t>(segments) + static_cast<std::size_t>(j % segments)); };
  for (std::size_t i = 0; i + 1 < n; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.push_back({v(i, j), v(i + 1, j), v(i + 1, j + 1)});
      m.triangles.push_back({v(i, j), v(i + 1, j + 1), v(i, j + 1)});
    }
  const auto c0 = static_cast<std::int32_t>(m.vertices.size());
  m.vertices.push_back(t.points.front());
  const auto c1 = static_cast<std::int32_t>(m.vertices.size());
  m.vertices.push_back(t.points.back());
  for (int j = 0; j < segments; ++j) {
    m.triangles.push_back({c0, v(0, j), v(0, j + 1)});
    m.triangles.push_back({c1, v(n - 1, j + 1), v(n - 1, j)});
  }
  orient_outward(m);
  return m;
}

}  // namespace pcnl::phantom
