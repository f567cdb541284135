#include "src/anatomy/targets.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "src/anatomy/sdf_lookup.hpp"

namespace pcnl::anatomy {

namespace {

const SdfField& field_of(const Sdf& sdf, int field) {
  if (field < 0 || field >= static_cast<int>(sdf.fields.size()))
    throw SdfError("field " + std::to_string(field) + ": out of range (" + std::to_string(sdf.fields.size()) + " fields)");
  return sdf.fields[static_cast<std::size_t>(field)];
}

Index3 unravel(const Grid3& g, std::size_t n) {
  const auto nx = static_cast<std::size_t>(g.dims[0]), ny = static_cast<std::size_t>(g.dims[1]);
  return {static_cast<std::int32_t>(n % nx), static_cast<std::int32_t>((n / nx) % ny), static_cast<std::int32_t>(n / (nx * ny))};
}

Vec3 centre(const Grid3& g, const Index3& n) { return g.to_lps(Vec3(n[0], n[1], n[2])); }

struct Labelled {
  Component c;
  std::vector<std::uint32_t> nodes;
};

/// Every component with its nodes (the nodes are needed for ties and the principal axis).
std::vector<Labelled> label_components(const Sdf& sdf, int field) {
  const SdfField& f = field_of(sdf, field);
  const Grid3& g = sdf.grid;
  const std::size_t n = g.voxels();
  std::vector<std::uint8_t> state(n, 0);  // 1: inside, not yet visited
  for (std::size_t i = 0; i < n; ++i) state[i] = f.value(i) < 0.0 ? 1 : 0;
  std::vector<Labelled> out;
  std::vector<std::uint32_t> stack;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (state[seed] != 1) continue;
    Labelled l;
    l.c.first = seed;
    state[seed] = 2;
    stack.assign(1, static_cast<std::uint32_t>(seed));
    while (!stack.empty()) {
      const std::uint32_t v = stack.back();
      stack.pop_back();
      l.nodes.push_back(v);
      const Index3 p = unravel(g, v);
      for (int dk = -1; dk <= 1; ++dk)
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) {
            const std::int64_t i = p[0] + di, j = p[1] + dj, k = p[2] + dk;
            if (i < 0 || j < 0 || k < 0 || i >= g.dims[0] || j >= g.dims[1] || k >= g.dims[2]) continue;
            const std::size_t w = g.linear(i, j, k);
            if (state[w] != 1) continue;
            state[w] = 2;
            stack.push_back(static_cast<std::uint32_t>(w));
          }
    }
    Component& c = l.c;
    c.voxels = l.nodes.size();
    c.lo = {std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::max()};
    c.hi = {-1, -1, -1};
    Vec3 sum = Vec3::Zero();
    for (const std::uint32_t v : l.nodes) {
      const Index3 p = unravel(g, v);
      for (int a = 0; a < 3; ++a) c.lo[static_cast<std::size_t>(a)] = std::min(c.lo[static_cast<std::size_t>(a)], p[static_cast<std::size_t>(a)]),
                                  c.hi[static_cast<std::size_t>(a)] = std::max(c.hi[static_cast<std::size_t>(a)], p[static_cast<std::size_t>(a)]);
      sum += Vec3(p[0], p[1], p[2]);
    }
    c.centroid = g.to_lps(sum / static_cast<double>(c.voxels));
    // Deepest: the minimum φ, ties → nearest the centroid, then the smaller index.
    double best = std::numeric_limits<double>::infinity(), best_d = best;
    std::uint32_t arg = l.nodes.front();
    for (const std::uint32_t v : l.nodes) {
      const double phi = f.value(v);
      const double d = (centre(g, unravel(g, v)) - c.centroid).squaredNorm();
      if (phi < best || (phi == best && (d < best_d || (d == best_d && v < arg)))) best = phi, best_d = d, arg = v;
    }
    c.deepest = centre(g, unravel(g, arg));
    c.deepest_phi = best;
    out.push_back(std::move(l));
  }
  std::stable_sort(out.begin(), out.end(), [](const Labelled& a, const Labelled& b) { return a.c.voxels > b.c.voxels; });
  return out;
}

}  // namespace

std::vector<Component> components(const Sdf& sdf, int field) {
  std::vector<Component> out;
  for (Labelled& l : label_components(sdf, field)) out.push_back(l.c);
  return out;
}

TargetPoint target_point(const Sdf& sdf, int field, const Component& c, TargetRule rule) {
  field_of(sdf, field);
  TargetPoint t;
  if (rule == TargetRule::deepest) {
    t.point = c.deepest, t.used = TargetRule::deepest;
    return t;
  }
  const double h_max = sdf.grid.spacing().maxCoeff();
  const SdfSample s = SdfLookup(sdf, field).sample(c.centroid);
  if (s.inside && -s.value >= h_max) {
    t.point = c.centroid, t.used = TargetRule::centroid;
    return t;
  }
  t.point = c.deepest, t.used = TargetRule::deepest;
  char b[160];
  std::snprintf(b, sizeof b, "its centroid is %s (%.2f mm deep, less than one voxel, %.2f mm): the deepest point is used",
                s.inside && s.value < 0 ? "barely inside" : "outside it", s.inside ? -s.value : 0.0, h_max);
  t.warning = b;
  return t;
}

Vec3 inside_centroid(const Sdf& sdf, int field) {
  const SdfField& f = field_of(sdf, field);
  const Grid3& g = sdf.grid;
  Vec3 sum = Vec3::Zero();
  std::size_t n = 0;
  for (std::size_t v = 0; v < g.voxels(); ++v) {
    if (f.value(v) >= 0.0) continue;
    const Index3 p = unravel(g, v);
    sum += Vec3(p[0], p[1], p[2]), ++n;
  }
  if (n == 0) throw SdfError("field " + f.name + ": no voxel inside it");
  return g.to_lps(sum / static_cast<double>(n));
}

Vec3 principal_axis(const Sdf& sdf, int field, const Component& c) {
  for (const Labelled& l : label_components(sdf, field)) {
    if (l.c.first != c.first) continue;
    Mat3 cov = Mat3::Zero();
    for (const std::uint32_t v : l.nodes) {
      const Vec3 d = centre(sdf.grid, unravel(sdf.grid, v)) - c.centroid;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
    return es.eigenvectors().col(2).normalized();  // eigenvalues ascending
  }
  throw SdfError("field " + sdf.fields[static_cast<std::size_t>(field)].name + ": no such component");
}

Vec3 project_to_surface(const Sdf& sdf, int field, const Vec3& p_mm, bool& ok) {
  const SdfLookup look(sdf, field);
  Vec3 p = p_mm;
  ok = false;
  for (int it = 0; it < 5; ++it) {
    const SdfSample s = look.sample(p);
    if (!s.inside) return p;
    if (std::fabs(s.value) <= 0.05) return ok = true, p;
    const Vec3 g = s.gradient * std::fmax(s.gradient_norm, kGradientFloor);  // ∇I_φ
    p -= s.value * g / std::fmax(g.squaredNorm(), kGradientFloor * kGradientFloor);
  }
  const SdfSample s = look.sample(p);
  ok = s.inside && std::fabs(s.value) <= 0.05;
  return p;
}

EntryPatchFit fit_entry_patch(const Sdf& sdf, int field, const Vec3& center_mm, double radius_mm) {
  const SdfField& f = field_of(sdf, field);
  const Grid3& g = sdf.grid;
  const SdfLookup look(sdf, field);
  const auto in = [&](std::int64_t i, std::int64_t j, std::int64_t k) { return f.value(g.linear(i, j, k)) < 0.0; };
  std::vector<Vec3> pts, normals;
  const double r2 = radius_mm * radius_mm;
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const bool border = i == 0 || j == 0 || k == 0 || i == g.dims[0] - 1 || j == g.dims[1] - 1 || k == g.dims[2] - 1;
        const Vec3 c = g.to_lps(Vec3(double(i), double(j), double(k)));
        if ((c - center_mm).squaredNorm() > r2) continue;
        if (border && in(i, j, k)) {
          char b[200];
          std::snprintf(b, sizeof b,
                        "field %s: the entry patch reaches the edge of the grid at (%.1f, %.1f, %.1f) mm LPS: the skin there is "
                        "outside the field of view or the region of interest",
                        f.name.c_str(), c.x(), c.y(), c.z());
          throw SdfError(b);
        }
        if (border || in(i, j, k)) continue;
        if (!(in(i - 1, j, k) || in(i + 1, j, k) || in(i, j - 1, k) || in(i, j + 1, k) || in(i, j, k - 1) || in(i, j, k + 1))) continue;
        bool ok = false;
        const Vec3 p = project_to_surface(sdf, field, c, ok);
        if (!ok || (p - center_mm).squaredNorm() > r2) continue;
        const SdfSample s = look.sample(p);
        pts.push_back(p);
        normals.push_back(s.gradient.normalized());
      }
  EntryPatchFit fit;
  if (pts.size() < 3) {
    char b[200];
    std::snprintf(b, sizeof b, "field %s: no skin within %.1f mm of (%.1f, %.1f, %.1f) mm LPS (%zu points)", f.name.c_str(), radius_mm,
                  center_mm.x(), center_mm.y(), center_mm.z(), pts.size());
    throw SdfError(b);
  }
  Vec3 mean_n = Vec3::Zero();
  for (const Vec3& n : normals) mean_n += n;
  mean_n.normalize();
  std::vector<Vec3> kept;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (normals[i].dot(mean_n) >= 0.5) kept.push_back(pts[i]);  // within 60°
  }
  fit.dropped = pts.size() - kept.size();
  fit.points = kept.size();
  if (kept.size() < 3) throw SdfError("field " + f.name + ": the skin near the entry patch has no consistent outward side");
  Vec3 m = Vec3::Zero();
  for (const Vec3& p : kept) m += p;
  m /= static_cast<double>(kept.size());
  Mat3 cov = Mat3::Zero();
  for (const Vec3& p : kept) cov += (p - m) * (p - m).transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
  Vec3 n = es.eigenvectors().col(0).normalized();
  if (n.dot(mean_n) < 0) n = -n;
  bool ok = false;
  Vec3 c = project_to_surface(sdf, field, m, ok);
  if (!ok) c = m;  // the plane's centre itself: within the planarity of the skin
  Vec3 u = Vec3::UnitZ() - n.z() * n;
  if (u.norm() < 0.1) u = Vec3::UnitY() - n.y() * n;  // a patch facing the head or feet: u posterior
  u.normalize();
  fit.center = c, fit.normal = n, fit.u_axis = u, fit.v_axis = n.cross(u);
  for (const Vec3& p : kept) {
    fit.half_u = std::max(fit.half_u, std::fabs((p - c).dot(fit.u_axis)));
    fit.half_v = std::max(fit.half_v, std::fabs((p - c).dot(fit.v_axis)));
    fit.planarity = std::max(fit.planarity, std::fabs((p - m).dot(n)));
  }
  if (fit.planarity > 5.0) {
    char b[160];
    std::snprintf(b, sizeof b, "the skin departs %.1f mm from the patch's plane (more than 5 mm): entry angles are approximate", fit.planarity);
    fit.warning = b;
  }
  return fit;
}

}  // namespace pcnl::anatomy
