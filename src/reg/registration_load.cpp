// The loader of the registration file (registration_file.hpp): strict keys, types and ranges,
// then the hash recomputed over what was read and compared with the stored one.
#include <set>

#include "src/config/toml_table.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/registration_file.hpp"
#include "src/reg/utc_time.hpp"

namespace pcnl::reg {

namespace {

using config::Range;
using config::TomlTable;

constexpr Range kPositionMm{-1000, 1000, "mm"};  // the body box (plan::kBodyBox) and the arm's reach
constexpr Range kErrorMm{0, 1000, "mm"};
constexpr Range kJointDeg{-36000, 36000, "deg"};

/// A UTC time at `key` into `seconds`, refused when not a real one or (with a clock) in the future.
std::string utc_time(TomlTable& t, std::string_view key, std::int64_t& seconds, const std::int64_t* now_s) {
  std::string v = read_utc(t, key, seconds);
  refuse_future(t, key, seconds, now_s);
  return v;
}

std::uint64_t hash_value(TomlTable& t, std::string_view key) {
  const std::string v = t.string(key);
  bool ok = v.size() == 16;
  for (const char c : v) ok = ok && ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'));
  if (!ok) t.fail(key, "expected 16 lower-case hex digits, found \"" + v + "\"");
  return std::stoull(v, nullptr, 16);
}

bool required_bool(TomlTable& t, std::string_view key) {
  if (!t.has(key)) t.fail(key, "missing key; expected true or false");
  return t.boolean_or(key, false);
}

void read_identity(TomlTable& r, RegistrationRecord& out, const std::int64_t* now_s) {
  const std::string format = r.string("format");
  if (format != kRegistrationFormat) {
    r.fail("format", std::string("expected \"") + kRegistrationFormat + "\", found \"" + format + "\"");
  }
  out.version = static_cast<int>(r.integer("version", kRegistrationVersion, kRegistrationVersion));
  std::int64_t created = 0;
  out.created = utc_time(r, "created", created, now_s);
  out.scenario = r.string("scenario");
  out.scenario_hash = hash_value(r, "scenario_hash");
  out.calibration_hash = hash_value(r, "calibration_hash");
  out.image_convention = read_convention(r, "image_convention");
  out.verified = required_bool(r, "verified");
  if (out.verified) {
    std::int64_t verified = 0;
    out.verified_at = utc_time(r, "verified_at", verified, now_s);
    if (verified < created) {
      r.fail("verified_at", "expected a time not before created (" + out.created + "), found \"" + out.verified_at + "\"");
    }
  } else {
    out.verified_at = r.string("verified_at");
    if (!out.verified_at.empty()) r.fail("verified_at", "expected \"\" (verified = false), found \"" + out.verified_at + "\"");
  }
}

void read_quality(TomlTable q, RegistrationQuality& k) {
  k.fre_rms_mm = q.number_in("fre_rms_mm", kErrorMm);
  k.fre_max_mm = q.number_in("fre_max_mm", kErrorMm);
  k.fle_assumed_mm = q.number_in("fle_assumed_mm", kErrorMm);
  k.fle_estimated_mm = q.number_in("fle_estimated_mm", kErrorMm);
  k.check_error_mm = q.number_in("check_error_mm", kErrorMm);
  TomlTable p = q.table("predicted_tre_mm");
  for (const std::string& name : p.keys()) k.predicted_tre_mm[name] = p.number_in(name, kErrorMm);
  p.finish();
  q.finish();
}

void read_fiducials(TomlTable& r, RegistrationRecord& out) {
  std::set<std::string> names;
  int fit = 0;
  bool seen_check = false;
  for (TomlTable& t : r.tables_or_empty("fiducial")) {
    RegistrationFiducialRecord f;
    f.name = t.string("name");
    if (f.name.empty()) t.fail("name", "expected a fiducial name, found \"\"");
    if (!names.insert(f.name).second) t.fail("name", "expected a unique fiducial name, found \"" + f.name + "\" twice");
    f.role = t.string("role");
    if (f.role != "fit" && f.role != "check") t.fail("role", "expected \"fit\" or \"check\", found \"" + f.role + "\"");
    if (f.role == "fit" && seen_check) t.fail("role", "expected the fit fiducials first, found \"fit\" after a \"check\"");
    seen_check = seen_check || f.role == "check";
    fit += f.role == "fit";
    f.image_mm = t.numbers_in<3>("image_mm", kPositionMm);
    f.joints_deg = t.numbers_in<6>("joints_deg", kJointDeg);
    f.robot_mm = t.numbers_in<3>("robot_mm", kPositionMm);
    f.residual_mm = t.number_in("residual_mm", kErrorMm);
    f.loo_mm = t.number_in("loo_mm", Range{-1, 1000, "mm"});
    if (f.loo_mm < 0 && f.loo_mm != -1.0) t.fail("loo_mm", "expected a value in [0, 1000] mm or -1 (not computed), found " + config::format_number(f.loo_mm));
    t.finish();
    out.fiducials.push_back(f);
  }
  if (fit < 4 || fit > kMaxFiducials) {
    r.fail("fiducial", "expected 4 to " + std::to_string(kMaxFiducials) + " [[registration.fiducial]] with role \"fit\", found " +
                           std::to_string(fit));
  }
}

RegistrationRecord read(const config::TomlDocument& doc, const std::int64_t* now_s) {
  TomlTable root = TomlTable::root(doc);
  TomlTable r = root.table("registration");
  RegistrationRecord out;
  read_identity(r, out, now_s);
  const std::string stored = r.string("hash");
  {
    TomlTable t = r.table("base_from_image");
    out.base_from_image = read_transform(t);
    for (int i = 0; i < 3; ++i) t.require_in("translation_mm", out.base_from_image.translation(i) * 1e3, kPositionMm);
    t.finish();
  }
  read_quality(r.table("quality"), out.quality);
  read_fiducials(r, out);
  r.finish();
  root.finish();
  out.hash = registration_hash(out);
  if (stored != plan::hash_hex(out.hash)) {
    r.fail("hash", "expected " + plan::hash_hex(out.hash) + " (computed over the file's fields), found \"" + stored +
                       "\": the file was edited or damaged — register again");
  }
  return out;
}

}  // namespace

RegistrationRecord load_registration(const std::string& path) { return read(config::TomlDocument::parse_file(path), nullptr); }
RegistrationRecord parse_registration(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name), nullptr);
}
RegistrationRecord load_registration(const std::string& path, std::int64_t now_s) {
  return read(config::TomlDocument::parse_file(path), &now_s);
}
RegistrationRecord parse_registration(const std::string& text, const std::string& name, std::int64_t now_s) {
  return read(config::TomlDocument::parse_string(text, name), &now_s);
}

}  // namespace pcnl::reg
