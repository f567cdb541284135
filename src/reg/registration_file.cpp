#include "src/reg/registration_file.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "src/config/fnv1a.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/record_text.hpp"

namespace pcnl::reg {

namespace {

std::array<double, 3> mm(const Vec3& v) { return {v.x() * 1e3, v.y() * 1e3, v.z() * 1e3}; }

std::array<double, 6> deg(const kin::Joints& q) {
  std::array<double, 6> out{};
  for (int i = 0; i < 6; ++i) out[static_cast<std::size_t>(i)] = kin::rad_to_deg(q(i));
  return out;
}

/// The transform as the file holds it: translation snapped to mm_exact.
Rigid exact(const Rigid& t) {
  Rigid out = t;
  // The loader keeps a matrix orthonormal to rounding bit for bit (transform.hpp): make it one.
  if (orthonormality_error(out.rotation) > 4 * std::numeric_limits<double>::epsilon()) out.rotation = nearest_rotation(out.rotation);
  for (int i = 0; i < 3; ++i) out.translation(i) = mm_exact(t.translation(i));
  return out;
}

/// Every field but the hash, in the file's order, to a sink.
template <class Sink>
void emit(const RegistrationRecord& r, Sink& out) {
  out.section("registration");
  out.str("format", kRegistrationFormat);
  out.integer("version", r.version);
  out.str("created", r.created);
  out.after_created();
  out.str("scenario", r.scenario);
  out.str("scenario_hash", plan::hash_hex(r.scenario_hash));
  out.str("calibration_hash", plan::hash_hex(r.calibration_hash));
  out.str("image_convention", name(r.image_convention));
  out.boolean("verified", r.verified);
  out.str("verified_at", r.verified_at);
  out.section("registration.base_from_image");
  out.transform(exact(r.base_from_image));
  const RegistrationQuality& q = r.quality;
  out.section("registration.quality");
  out.num("fre_rms_mm", q.fre_rms_mm), out.num("fre_max_mm", q.fre_max_mm);
  out.num("fle_assumed_mm", q.fle_assumed_mm), out.num("fle_estimated_mm", q.fle_estimated_mm);
  out.num("check_error_mm", q.check_error_mm);
  out.map("predicted_tre_mm", q.predicted_tre_mm);
  for (const RegistrationFiducialRecord& f : r.fiducials) {
    out.section("[registration.fiducial]");
    out.str("name", f.name), out.str("role", f.role);
    out.vec("image_mm", f.image_mm.data(), 3);
    out.vec("joints_deg", f.joints_deg.data(), 6);
    out.vec("robot_mm", f.robot_mm.data(), 3);
    out.num("residual_mm", f.residual_mm), out.num("loo_mm", f.loo_mm);
  }
}

}  // namespace

double mm_exact(double t) {
  // The file holds m = fl(t·1e3), the loader t' = fl(m·1e-3), the hash re-formats fl(t'·1e3):
  // find the m nearest fl(t·1e3) with fl(fl(m·1e-3)·1e3) = m; then t' is a fixed point.
  if (!std::isfinite(t)) return t;
  const double m0 = t * 1e3;
  double up = m0, down = m0;
  for (int i = 0; i < 64; ++i) {
    if ((up * 1e-3) * 1e3 == up) return up * 1e-3;
    if ((down * 1e-3) * 1e3 == down) return down * 1e-3;
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    down = std::nextafter(down, -std::numeric_limits<double>::infinity());
  }
  return t;
}

RegistrationRecord make_registration_record(const PairedPointResult& fit, const FiducialSet& set, const TargetSet& targets,
                                            std::span<const kin::Joints> joints, const RegistrationIdentity& id) {
  RegistrationRecord r;
  r.created = id.created;
  r.scenario = id.scenario;
  r.scenario_hash = id.scenario_hash;
  r.calibration_hash = id.calibration_hash;
  r.image_convention = id.image_convention;
  r.base_from_image = exact(Rigid{fit.base_from_image.rotation, fit.base_from_image.translation});
  RegistrationQuality& q = r.quality;
  q.fre_rms_mm = fit.fre_rms * 1e3, q.fre_max_mm = fit.fre_max * 1e3;
  q.fle_assumed_mm = id.fle_assumed * 1e3, q.fle_estimated_mm = fit.fle_estimated * 1e3;
  for (Eigen::Index k = 0; k < targets.points.cols(); ++k) {
    const std::string_view n = targets.names[static_cast<std::size_t>(k)];
    q.predicted_tre_mm[n.empty() ? "target " + std::to_string(k + 1) : std::string(n)] =
        fit.target_tre[static_cast<std::size_t>(k)] * 1e3;
  }
  for (int k = 0; k < set.size(); ++k) {
    const auto i = static_cast<std::size_t>(k);
    RegistrationFiducialRecord f;
    f.name = set.names[i].empty() ? "F" + std::to_string(k + 1) : std::string(set.names[i]);
    f.image_mm = mm(set.image.col(k));
    f.robot_mm = mm(set.robot.col(k));
    if (i < joints.size()) f.joints_deg = deg(joints[i]);
    f.residual_mm = fit.fre_point[i] * 1e3;
    f.loo_mm = fit.loo.ran ? fit.loo.error[i] * 1e3 : -1.0;
    r.fiducials.push_back(f);
  }
  return r;
}

void add_check(RegistrationRecord& rec, const std::string& name, const Vec3& image, const Vec3& robot, const kin::Joints& q,
               const CheckResult& check, const std::string& time) {
  RegistrationFiducialRecord f;
  f.name = name, f.role = "check";
  f.image_mm = mm(image), f.robot_mm = mm(robot), f.joints_deg = deg(q);
  f.residual_mm = check.error * 1e3;
  rec.fiducials.push_back(f);
  rec.quality.check_error_mm = std::max(rec.quality.check_error_mm, f.residual_mm);
  if (check.status != RegStatus::refused) rec.verified = true, rec.verified_at = time;
}

std::uint64_t registration_hash(const RegistrationRecord& rec) {
  CanonicalText c(true);
  emit(rec, c);
  return config::fnv1a64(c.s);
}

std::string registration_text(const RegistrationRecord& rec) {
  TomlText t("# Image-to-robot registration (specs/registration.md §5.4). Written by pcnl; the hash covers every field.\n",
             registration_hash(rec));
  emit(rec, t);
  return t.s;
}

void write_registration(const std::string& path, const RegistrationRecord& rec) {
  write_record_file(path, registration_text(rec), "the registration");
}

}  // namespace pcnl::reg
