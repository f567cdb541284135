// The registration file of specs/registration.md §5.4: `[registration]` (identity, the chain's
// hashes — the scenario's and the calibration's —, the image convention, the verification),
// `[registration.base_from_image]` (T_base←image, rotation matrix and translation_mm),
// `[registration.quality]` (FRE, FLE, the check error, the predicted TRE by target name) and
// `[[registration.fiducial]]` (the raw touches, so pcnl-register can re-solve offline). The
// habits are calibration_file.hpp's: the record holds the file's units (mm, deg; the
// transform's translation in m, kept to a value whose mm text reads back to it bit for bit), so
// write → load is exact; `hash` is FNV-1a 64 over the canonical text of every field but itself
// (numbers %.17g, fixed order, the predicted TRE in name order) and the loader recomputes it:
// an edited or damaged file is refused naming both values, as is every key out of its type or
// range (file:line:col: registration.key: expected …, found …). Verification rewrites the
// file, so its hash changes. Times come from the caller (src/ reads no clock).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "src/kinematics/types.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/rigid.hpp"
#include "src/reg/transform.hpp"

namespace pcnl::reg {

inline constexpr const char* kRegistrationFormat = "pcnl-registration";
inline constexpr int kRegistrationVersion = 1;

struct RegistrationFiducialRecord {
  std::string name;
  std::string role = "fit";  ///< "fit" | "check"
  std::array<double, 3> image_mm{};
  std::array<double, 6> joints_deg{};  ///< the averaged still joints of the touch
  std::array<double, 3> robot_mm{};    ///< the calibrated tip at those joints, base frame
  double residual_mm = 0.0;            ///< fit: r_k = |T̂·x_k − y_k|; check: the verification error e_c
  double loo_mm = -1.0;                ///< fit, N ≥ 5: leave-one-out e_k; −1 when not computed (a check, or N < 5)
};

struct RegistrationQuality {
  double fre_rms_mm = 0.0;
  double fre_max_mm = 0.0;
  double fle_assumed_mm = 0.0;
  double fle_estimated_mm = 0.0;
  double check_error_mm = 0.0;                      ///< the largest check-fiducial error; 0 until verified
  std::map<std::string, double> predicted_tre_mm;  ///< eq. 46 at each named target / entry
};

struct RegistrationRecord {
  int version = kRegistrationVersion;
  std::string created;     ///< UTC ISO 8601
  std::uint64_t hash = 0;  ///< set by the loader (and in write_registration's text)
  std::string scenario;    ///< the scenario's name
  std::uint64_t scenario_hash = 0;
  std::uint64_t calibration_hash = 0;
  Convention image_convention = Convention::lps;  ///< as the scenario declared it (base-frame scenarios: LPS)
  bool verified = false;
  std::string verified_at;  ///< UTC ISO 8601 when verified, else ""
  Rigid base_from_image;    ///< T_base←image (LPS), SI
  RegistrationQuality quality;
  std::vector<RegistrationFiducialRecord> fiducials;  ///< fit ones first, in the fit's order; then checks
};

/// What a registration record needs beyond the fit.
struct RegistrationIdentity {
  std::string created;  ///< UTC ISO 8601
  std::string scenario;
  std::uint64_t scenario_hash = 0;
  std::uint64_t calibration_hash = 0;
  Convention image_convention = Convention::lps;
  double fle_assumed = 0.5e-3;  ///< [m] the limits' fle_assumed
};

/// The record of a fitted registration (unverified): the transform, FRE/FLE, the predicted TRE
/// at each of `targets` (names from targets.names; empty ones read "target <k+1>"), and one fit
/// fiducial per column of `set` with its residual and leave-one-out error. `joints` holds the
/// touches' joints [rad] in the set's order (empty: zeros).
RegistrationRecord make_registration_record(const PairedPointResult& fit, const FiducialSet& set, const TargetSet& targets,
                                            std::span<const kin::Joints> joints, const RegistrationIdentity& id);

/// Records a verification touch of check fiducial `name` (image x_c [m], touched y_c [m] at
/// joints q [rad]) and its result; a passed check (status not refused) marks the record verified
/// at `time`, check_error_mm becomes the largest check error recorded.
void add_check(RegistrationRecord& rec, const std::string& name, const Vec3& image, const Vec3& robot, const kin::Joints& q,
               const CheckResult& check, const std::string& time);

/// FNV-1a 64 over the canonical text of every field except `hash`.
std::uint64_t registration_hash(const RegistrationRecord& rec);
/// The file's text, its hash computed here (rec.hash is ignored).
std::string registration_text(const RegistrationRecord& rec);
/// Writes registration_text(rec) to `path`; throws std::runtime_error naming the file.
void write_registration(const std::string& path, const RegistrationRecord& rec);

/// Reads and checks a registration file: every key, its type and range, the format and version,
/// the hash, every time a real UTC one (src/reg/utc_time.hpp). Throws config::ConfigError naming
/// file, key and value. With `now_s` (UTC seconds, the caller's clock) a time more than
/// kClockSkew after it is refused too; without, nothing is compared with now (offline reading).
RegistrationRecord load_registration(const std::string& path);
RegistrationRecord parse_registration(const std::string& text, const std::string& name);
RegistrationRecord load_registration(const std::string& path, std::int64_t now_s);
RegistrationRecord parse_registration(const std::string& text, const std::string& name, std::int64_t now_s);

/// `t` [m] moved by a few ulps (≤ 1e-15 m) to a value the file's mm reads back to bit for bit:
/// m = fl(t'·1e3) with fl(m·1e-3) = t' and fl(t'·1e3) = m again, so a written transform loads
/// to the same doubles and the same hash.
double mm_exact(double t);

}  // namespace pcnl::reg
