// The registration file (specs/registration.md §5.4, src/reg/registration_file.hpp): a record
// made from a real fit round-trips exactly (text → load → text, every field equal); every key
// damaged in type, range or shape is refused naming the file and the key; an edited value is
// refused by the hash, naming both hashes; a verification adds the check and rewrites the hash.
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/registration_file.hpp"
#include "test/support/fiducial_fixtures.hpp"

namespace pcnl::reg {
namespace {

using testing::check_layout;
using testing::mm3;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

struct Made {
  RegistrationRecord rec;
  PairedPointResult fit;
  RigidTransform truth;
};

/// A registration of the check-value layout under a random pose, touched with 0.3 mm FLE,
/// verified by one check fiducial.
Made made(std::uint64_t seed = 7, bool verified = true) {
  std::mt19937_64 rng(seed);
  Made m;
  m.truth = testing::random_pose(rng);
  FiducialSet set = testing::touched(check_layout(), m.truth, 0.3e-3, rng);
  static const char* names[] = {"rim front left", "rim front right", "rim left", "rim right", "plate \"A\"", "plate B"};
  for (int k = 0; k < 6; ++k) set.names[static_cast<std::size_t>(k)] = names[k];
  TargetSet targets;
  targets.points = testing::points_mm({{0, 0, -80}, {10, -20, -30}});
  targets.names[0] = "lower pole stone";
  const RegistrationLimits lim;
  m.fit = register_points(set, targets, lim);
  EXPECT_NE(m.fit.status, RegStatus::refused) << m.fit.reason.data();
  std::vector<kin::Joints> joints(6);
  for (int k = 0; k < 6; ++k) joints[static_cast<std::size_t>(k)] = kin::Joints::Constant(0.1 * k - 0.2);
  RegistrationIdentity id;
  id.created = "2026-05-04T09:12:44Z";
  id.scenario = "phantom";
  id.scenario_hash = 0x0123456789abcdefull;
  id.calibration_hash = 0xfedcba9876543210ull;
  id.image_convention = Convention::ras;
  id.fle_assumed = lim.fle_assumed;
  m.rec = make_registration_record(m.fit, set, targets, joints, id);
  if (verified) {
    const Vec3 x = mm3(5, 10, -60), y = m.truth(x) + mm3(0.2, -0.1, 0.1);
    const CheckResult c = verify_check(m.fit, x, y, "near stone", lim);
    EXPECT_EQ(c.status, RegStatus::accepted) << c.reason.data();
    add_check(m.rec, "near stone", x, y, kin::Joints::Constant(0.3), c, "2026-05-04T09:20:00Z");
  }
  return m;
}

std::string refusal(const std::string& text) {
  try {
    parse_registration(text, "reg.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

/// `text` with the first line starting with `key = ` replaced by `key = value` (or removed when
/// value is null).
std::string with_line(const std::string& text, const std::string& key, const char* value) {
  const std::string head = key + " = ";
  std::size_t at = text.rfind("\n" + head, 0) == 0 ? 0 : text.find("\n" + head);
  EXPECT_NE(at, std::string::npos) << key;
  at += 1;
  const std::size_t end = text.find('\n', at);
  return text.substr(0, at) + (value ? head + value + "\n" : "") + text.substr(end + 1);
}

TEST(RegistrationFile, GIVEN_a_fitted_and_verified_record_WHEN_written_and_read_THEN_every_field_comes_back_exactly) {
  const Made m = made();
  const std::string text = registration_text(m.rec);
  const RegistrationRecord r = parse_registration(text, "reg.toml");
  EXPECT_EQ(registration_text(r), text);
  EXPECT_EQ(r.hash, registration_hash(m.rec));
  EXPECT_EQ(r.created, m.rec.created);
  EXPECT_EQ(r.scenario, "phantom");
  EXPECT_EQ(r.scenario_hash, 0x0123456789abcdefull);
  EXPECT_EQ(r.calibration_hash, 0xfedcba9876543210ull);
  EXPECT_EQ(r.image_convention, Convention::ras);
  EXPECT_TRUE(r.verified);
  EXPECT_EQ(r.verified_at, "2026-05-04T09:20:00Z");
  EXPECT_EQ(r.base_from_image.rotation, m.rec.base_from_image.rotation) << "bit for bit";
  EXPECT_EQ(r.base_from_image.translation, m.rec.base_from_image.translation) << "bit for bit";
  EXPECT_LE((r.base_from_image.translation - m.fit.base_from_image.translation).cwiseAbs().maxCoeff(), 1e-15)
      << "the mm-exact translation is a few ulps from the fit's";
  EXPECT_EQ(r.quality.fre_rms_mm, m.fit.fre_rms * 1e3);
  EXPECT_EQ(r.quality.fle_estimated_mm, m.fit.fle_estimated * 1e3);
  EXPECT_EQ(r.quality.fle_assumed_mm, 0.5);
  EXPECT_EQ(r.quality.predicted_tre_mm, m.rec.quality.predicted_tre_mm);
  ASSERT_EQ(r.quality.predicted_tre_mm.count("lower pole stone"), 1u);
  EXPECT_EQ(r.quality.predicted_tre_mm.at("lower pole stone"), m.fit.target_tre[0] * 1e3);
  EXPECT_EQ(r.quality.predicted_tre_mm.count("target 2"), 1u) << "an unnamed target gets its number";
  ASSERT_EQ(r.fiducials.size(), 7u);
  for (std::size_t i = 0; i < r.fiducials.size(); ++i) {
    const RegistrationFiducialRecord &a = r.fiducials[i], &b = m.rec.fiducials[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.role, b.role);
    EXPECT_EQ(a.image_mm, b.image_mm);
    EXPECT_EQ(a.joints_deg, b.joints_deg);
    EXPECT_EQ(a.robot_mm, b.robot_mm);
    EXPECT_EQ(a.residual_mm, b.residual_mm);
    EXPECT_EQ(a.loo_mm, b.loo_mm);
  }
  EXPECT_EQ(r.fiducials[4].name, "plate \"A\"") << "quotes escaped and read back";
  EXPECT_EQ(r.fiducials[0].residual_mm, m.fit.fre_point[0] * 1e3);
  EXPECT_EQ(r.fiducials[0].loo_mm, m.fit.loo.error[0] * 1e3);
  EXPECT_EQ(r.fiducials[6].role, "check");
  EXPECT_EQ(r.fiducials[6].loo_mm, -1.0);
  EXPECT_EQ(r.quality.check_error_mm, r.fiducials[6].residual_mm);
  // The record's transform is the fit's, to the ulp.
  const Vec3 x = mm3(0, 0, -80);
  EXPECT_LT((r.base_from_image(x) - m.fit.base_from_image(x)).norm(), 1e-15);
}

TEST(RegistrationFile, GIVEN_many_random_fits_WHEN_round_tripped_through_a_file_THEN_each_reloads_with_its_hash) {
  const std::string dir = ::testing::TempDir();
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    const Made m = made(seed, seed % 2 == 0);
    const std::string path = dir + "/pcnl-reg-" + std::to_string(seed) + ".toml";
    write_registration(path, m.rec);
    const RegistrationRecord r = load_registration(path);
    EXPECT_EQ(registration_text(r), registration_text(m.rec)) << seed;
    EXPECT_EQ(r.base_from_image.translation, m.rec.base_from_image.translation) << seed;
    EXPECT_EQ(r.verified, seed % 2 == 0);
    std::remove(path.c_str());
  }
}

TEST(RegistrationFile, GIVEN_mm_exact_WHEN_applied_THEN_the_value_reads_back_from_its_mm_text_bit_for_bit) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 10000; ++i) {
    const double v = u(rng);
    const double t = mm_exact(v);
    EXPECT_LE(std::abs(t - v), 1e-15);
    const double mm = std::stod(exact_number(t * 1e3));  // what the file holds
    ASSERT_EQ(mm * 1e-3, t) << exact_number(v);          // what the loader makes of it
    ASSERT_EQ(t * 1e3, mm) << exact_number(v);           // and the hash of that, again the file's text
  }
}

TEST(RegistrationFile, GIVEN_a_verification_WHEN_added_THEN_the_record_is_verified_and_its_hash_changes) {
  const Made unverified = made(7, false);
  const Made verified = made(7, true);
  EXPECT_FALSE(unverified.rec.verified);
  EXPECT_EQ(unverified.rec.verified_at, "");
  EXPECT_EQ(unverified.rec.quality.check_error_mm, 0.0);
  EXPECT_TRUE(verified.rec.verified);
  EXPECT_NE(registration_hash(unverified.rec), registration_hash(verified.rec));
  EXPECT_NO_THROW(parse_registration(registration_text(unverified.rec), "reg.toml"));
  // A failed check is recorded but does not verify.
  RegistrationRecord r = unverified.rec;
  CheckResult bad;
  bad.status = RegStatus::refused, bad.error = 3e-3;
  add_check(r, "far", mm3(0, 0, 0), mm3(3, 0, 0), kin::Joints::Zero(), bad, "2026-05-04T09:30:00Z");
  EXPECT_FALSE(r.verified);
  EXPECT_EQ(r.quality.check_error_mm, 3.0);
}

TEST(RegistrationFile, GIVEN_an_edited_value_WHEN_loaded_THEN_the_hash_refuses_it_naming_both_values) {
  const std::string text = registration_text(made().rec);
  const std::string edited = with_line(text, "fre_rms_mm", "0.1");
  const std::string why = refusal(edited);
  const std::string stored = plan::hash_hex(registration_hash(made().rec));
  EXPECT_TRUE(has(why, "reg.toml:")) << why;
  EXPECT_TRUE(has(why, "registration.hash: expected ")) << why;
  EXPECT_TRUE(has(why, "found \"" + stored + "\"")) << why;
  EXPECT_TRUE(has(why, "the file was edited or damaged")) << why;
  // The computed one is named too: the hash of the edited record.
  RegistrationRecord e = made().rec;
  e.quality.fre_rms_mm = 0.1;
  EXPECT_TRUE(has(why, "expected " + plan::hash_hex(registration_hash(e)))) << why;
}

TEST(RegistrationFile, GIVEN_each_key_damaged_WHEN_loaded_THEN_the_refusal_names_the_key) {
  const std::string text = registration_text(made().rec);
  struct Case {
    const char* key;
    const char* value;  // null: the line removed
    const char* expect;
  };
  const Case cases[] = {
      {"format", "\"pcnl-tool-calibration\"", "registration.format: expected \"pcnl-registration\""},
      {"version", "2", "registration.version"},
      {"created", "\"2026-05-04 09:12:44\"", "registration.created: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ"},
      {"created", "\"2026-02-30T09:12:44Z\"", "registration.created: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ"},
      {"created", nullptr, "registration.created"},
      {"hash", "\"zz\"", "registration.hash"},
      {"scenario", "3", "registration.scenario"},
      {"scenario_hash", "\"0123\"", "registration.scenario_hash: expected 16 lower-case hex digits, found \"0123\""},
      {"calibration_hash", "\"FEDCBA9876543210\"", "registration.calibration_hash: expected 16 lower-case hex digits"},
      {"image_convention", "\"RAI\"", "registration.image_convention: expected \"LPS\" or \"RAS\", found \"RAI\""},
      {"image_convention", nullptr, "registration.image_convention: missing key"},
      {"verified", "\"yes\"", "registration.verified"},
      {"verified", nullptr, "registration.verified: missing key"},
      {"verified_at", "\"\"", "registration.verified_at: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ"},
      {"verified_at", "\"2026-05-04T09:00:00Z\"", "registration.verified_at: expected a time not before created"},
      {"rotation", "[[1, 0, 0], [0, 1, 0], [0, 0, 1.001]]", "registration.base_from_image.rotation: expected a rotation matrix"},
      {"rotation", "[[-1, 0, 0], [0, 1, 0], [0, 0, 1]]", "registration.base_from_image.rotation: expected a proper rotation"},
      {"rotation", nullptr, "registration.base_from_image.rotation: missing key"},
      {"translation_mm", "[1, 2, nan]", "registration.base_from_image.translation_mm"},
      {"fre_rms_mm", "-1", "registration.quality.fre_rms_mm: expected a value in [0, 1000] mm, found -1"},
      {"fre_max_mm", "inf", "registration.quality.fre_max_mm: expected a value in [0, 1000] mm"},
      {"fle_assumed_mm", nullptr, "registration.quality.fle_assumed_mm"},
      {"fle_estimated_mm", "\"0.3\"", "registration.quality.fle_estimated_mm"},
      {"check_error_mm", "1e308", "registration.quality.check_error_mm"},
      {"predicted_tre_mm", "{ \"lower pole stone\" = -0.2 }", "registration.quality.predicted_tre_mm.lower pole stone"},
      {"predicted_tre_mm", "0.8", "registration.quality.predicted_tre_mm"},
      {"name", "\"\"", "registration.fiducial[1].name: expected a fiducial name"},
      {"name", "\"rim front right\"", "registration.fiducial[2].name: expected a unique fiducial name"},
      {"role", "\"touch\"", "registration.fiducial[1].role: expected \"fit\" or \"check\", found \"touch\""},
      {"image_mm", "[1, 2]", "registration.fiducial[1].image_mm"},
      {"joints_deg", "[0, 0, 0, 0, 0, 1e9]", "registration.fiducial[1].joints_deg[6]: expected a value in [-36000, 36000] deg"},
      {"robot_mm", "[0, 0, 5000]", "registration.fiducial[1].robot_mm[3]: expected a value in [-1000, 1000] mm"},
      {"residual_mm", "-0.1", "registration.fiducial[1].residual_mm"},
      {"loo_mm", "-0.5", "registration.fiducial[1].loo_mm: expected a value in [0, 1000] mm or -1"},
      {"loo_mm", nullptr, "registration.fiducial[1].loo_mm"},
  };
  for (const Case& c : cases) {
    const std::string why = refusal(with_line(text, c.key, c.value));
    EXPECT_TRUE(has(why, "reg.toml:")) << c.key << ": " << why;
    EXPECT_TRUE(has(why, c.expect)) << c.key << " = " << (c.value ? c.value : "(removed)") << "\nexpected: " << c.expect
                                    << "\nfound: " << why;
  }
  EXPECT_TRUE(has(refusal(text + "\n[registration.extra]\nx = 1\n"), "unknown key")) << "an unknown table";
  EXPECT_TRUE(has(refusal(with_line(text, "fre_rms_mm", "0.1\nfre_mean_mm = 0.1")), "unknown key"));
  // The first fit fiducial turned into a check before the other fits: fit ones come first.
  const std::string swapped = with_line(text, "role", "\"check\"");
  EXPECT_TRUE(has(refusal(swapped), "expected the fit fiducials first")) << refusal(swapped);
}

TEST(RegistrationFile, GIVEN_fewer_than_four_fit_fiducials_WHEN_loaded_THEN_it_is_refused) {
  std::string text = registration_text(made().rec);
  // Drop the first three [[registration.fiducial]] tables.
  for (int i = 0; i < 3; ++i) {
    const std::size_t a = text.find("[[registration.fiducial]]");
    const std::size_t b = text.find("[[registration.fiducial]]", a + 1);
    text.erase(a, b - a);
  }
  EXPECT_TRUE(has(refusal(text), "registration.fiducial: expected 4 to 16 [[registration.fiducial]] with role \"fit\", found 3"))
      << refusal(text);
}

}  // namespace
}  // namespace pcnl::reg
