// The dates of the calibration and registration files (specs/registration.md §1, §5.4): every
// time a real UTC one by the project's parser (src/reg/utc_time.hpp) — 2026-02-30 refused, as a
// 13th month, a 24th hour or 2026-02-29 (2026 is no leap year) — each refusal at file:line:col
// naming the key, what was expected and the text found; and, given the caller's clock, a created
// (or verified_at, or a pose's time) more than kClockSkew (5 min) after now refused, within it accepted.
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/reg/calibration_file.hpp"
#include "src/reg/registration_file.hpp"
#include "src/reg/utc_time.hpp"

namespace pcnl::reg {
namespace {

using ::testing::HasSubstr;

constexpr const char* kCreated = "2026-05-04T09:12:44Z";

std::int64_t utc(const char* text) {
  std::int64_t s = 0;
  EXPECT_TRUE(parse_utc(text, s)) << text;
  return s;
}

CalibrationRecord calibration() {
  CalibrationRecord r;
  r.created = kCreated;
  r.tool = r.tool_id = "needle-01";
  r.robot = "Meca500 R3", r.robot_serial = "M500-0042";
  r.tip_in_flange_mm = {0, 0, 150};
  r.quality.poses = 4;
  for (int k = 0; k < 4; ++k) r.poses.push_back({{10.0 * k, 0, 0, 0, 0, 0}, "tip", kCreated});
  return r;
}

RegistrationRecord registration(bool verified = true) {
  RegistrationRecord r;
  r.created = kCreated;
  r.scenario = "phantom";
  r.scenario_hash = 0x0123456789abcdefULL;
  r.calibration_hash = 0xfedcba9876543210ULL;
  r.verified = verified;
  r.verified_at = verified ? "2026-05-04T09:20:00Z" : "";
  for (int k = 0; k < 4; ++k) {
    RegistrationFiducialRecord f;
    f.name = "F" + std::to_string(k + 1);
    f.image_mm = {10.0 * k, 20.0 * (k % 2), 5.0 * k};
    r.fiducials.push_back(f);
  }
  return r;
}

/// `text` with the first `key = "…"` line's value replaced by `value`.
std::string with_time(std::string text, const std::string& key, const std::string& value) {
  const std::size_t at = text.find("\n" + key + " = \"");
  EXPECT_NE(at, std::string::npos) << key;
  const std::size_t open = text.find('"', at), close = text.find('"', open + 1);
  return text.replace(open + 1, close - open - 1, value);
}

template <class Load>
std::string refusal(Load load) {
  try {
    load();
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string calibration_refusal(const std::string& text) {
  return refusal([&] { parse_calibration(text, "cal.toml"); });
}
std::string calibration_refusal(const std::string& text, std::int64_t now) {
  return refusal([&] { parse_calibration(text, "cal.toml", now); });
}
std::string registration_refusal(const std::string& text) {
  return refusal([&] { parse_registration(text, "reg.toml"); });
}
std::string registration_refusal(const std::string& text, std::int64_t now) {
  return refusal([&] { parse_registration(text, "reg.toml", now); });
}

TEST(FileDates, GivenTheSampleFilesWhenLoadedWithAClockAfterTheirTimesThenTheyLoad) {
  EXPECT_EQ(calibration_refusal(calibration_text(calibration()), utc("2026-05-04T10:00:00Z")), "(no error)");
  EXPECT_EQ(registration_refusal(registration_text(registration()), utc("2026-05-04T10:00:00Z")), "(no error)");
  EXPECT_EQ(registration_refusal(registration_text(registration(false)), utc("2026-05-04T10:00:00Z")), "(no error)");
}

TEST(FileDates, GivenACalibrationCreatedOnFebruaryThe30thWhenLoadedThenRefusedAtTheLineNamingKeyExpectedAndFound) {
  const std::string why = calibration_refusal(with_time(calibration_text(calibration()), "created", "2026-02-30T09:12:44Z"));
  EXPECT_THAT(why, HasSubstr("cal.toml:"));
  EXPECT_THAT(why, HasSubstr("calibration.created: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ, found \"2026-02-30T09:12:44Z\""));
  EXPECT_THAT(why, ::testing::ContainsRegex("cal\\.toml:[0-9]+:[0-9]+")) << why;
}

TEST(FileDates, GivenACalibrationWithImpossibleDatesOrTimesWhenLoadedThenEachIsRefused) {
  const std::string text = calibration_text(calibration());
  for (const char* bad : {"2026-13-01T00:00:00Z", "2026-02-29T12:00:00Z", "2026-05-04T24:00:00Z", "2026-05-04T09:60:00Z",
                          "2026-05-04T09:12:60Z", "1969-12-31T23:59:59Z", "2026-05-04T09:12:44+01:00", "2026-05-04t09:12:44z"}) {
    EXPECT_THAT(calibration_refusal(with_time(text, "created", bad)),
                HasSubstr(std::string("calibration.created: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ, found \"") + bad))
        << bad;
  }
  CalibrationRecord leap = calibration();
  leap.created = "2028-02-29T12:00:00Z";
  EXPECT_EQ(calibration_refusal(calibration_text(leap)), "(no error)") << "2028 is a leap year";
}

TEST(FileDates, GivenACalibrationPoseTimedOnApril31stWhenLoadedThenThePoseTimeIsRefused) {
  const std::string why = calibration_refusal(with_time(calibration_text(calibration()), "time", "2026-04-31T09:12:44Z"));
  EXPECT_THAT(why, HasSubstr("calibration.pose[1].time: expected an ISO 8601 UTC time"));
  EXPECT_THAT(why, HasSubstr("found \"2026-04-31T09:12:44Z\""));
}

TEST(FileDates, GivenACalibrationCreatedMoreThanFiveMinutesAfterNowWhenLoadedWithTheClockThenRefusedWithBothTimes) {
  const std::string text = calibration_text(calibration());
  const std::string why = calibration_refusal(text, utc(kCreated) - kClockSkew - 1);
  EXPECT_THAT(why, HasSubstr("calibration.created: expected a time not after now (2026-05-04T09:07:43Z) + 5 min, found "
                             "\"2026-05-04T09:12:44Z\": is the clock right?"));
  EXPECT_EQ(calibration_refusal(text, utc(kCreated) - kClockSkew), "(no error)") << "within the skew";
  EXPECT_EQ(calibration_refusal(text), "(no error)") << "without a clock nothing is compared with now";
}

TEST(FileDates, GivenARegistrationCreatedOnFebruaryThe30thWhenLoadedThenRefusedAtItsKey) {
  const std::string why = registration_refusal(with_time(registration_text(registration()), "created", "2026-02-30T09:12:44Z"));
  EXPECT_THAT(why, ::testing::ContainsRegex("reg\\.toml:[0-9]+:[0-9]+"));
  EXPECT_THAT(why, HasSubstr("registration.created: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ, found "
                             "\"2026-02-30T09:12:44Z\""));
}

TEST(FileDates, GivenARegistrationVerifiedOnFebruaryThe29thOf2026WhenLoadedThenVerifiedAtIsRefused) {
  const std::string why = registration_refusal(with_time(registration_text(registration()), "verified_at", "2026-02-29T09:20:00Z"));
  EXPECT_THAT(why, HasSubstr("registration.verified_at: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ, found "
                             "\"2026-02-29T09:20:00Z\""));
}

TEST(FileDates, GivenARegistrationCreatedInTheFutureWhenLoadedWithTheClockThenRefused) {
  const std::string text = registration_text(registration());
  const std::string why = registration_refusal(text, utc("2026-05-04T09:00:00Z"));
  EXPECT_THAT(why, HasSubstr("registration.created: expected a time not after now (2026-05-04T09:00:00Z) + 5 min, found "
                             "\"2026-05-04T09:12:44Z\""));
}

TEST(FileDates, GivenARegistrationVerifiedInTheFutureWhenLoadedWithTheClockThenVerifiedAtIsRefused) {
  const std::string text = registration_text(registration());  // created 09:12:44, verified 09:20:00
  const std::string why = registration_refusal(text, utc("2026-05-04T09:13:00Z"));
  EXPECT_THAT(why, HasSubstr("registration.verified_at: expected a time not after now (2026-05-04T09:13:00Z) + 5 min, found "
                             "\"2026-05-04T09:20:00Z\""));
  EXPECT_EQ(registration_refusal(text, utc("2026-05-04T09:15:00Z")), "(no error)") << "09:20 is within 5 min of 09:15";
}

}  // namespace
}  // namespace pcnl::reg
