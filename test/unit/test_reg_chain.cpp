// The chain check of specs/registration.md §5.4 and the Standby row of §5.2
// (src/reg/chain.hpp): one accepted chain, then one test per refusal row, each changing one link
// of it and expecting that link named with both of its values; and the strict UTC time parser
// and formatter the chain reads the files' times with (src/reg/utc_time.hpp).
#include <string>

#include <gtest/gtest.h>

#include "src/plan/scenario.hpp"
#include "src/reg/chain.hpp"
#include "src/reg/utc_time.hpp"

namespace pcnl::reg {
namespace {

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::int64_t utc(const char* s) {
  std::int64_t t = -1;
  EXPECT_TRUE(parse_utc(s, t)) << s;
  return t;
}

/// A calibration of 09:00, a registration of 09:30 verified at 09:40, checked at 10:00.
struct Chain : ::testing::Test {
  CalibrationRecord cal;
  RegistrationRecord reg;
  ChainInputs in;

  void SetUp() override {
    cal.created = "2026-05-04T09:00:00Z";
    cal.tool = "18G needle", cal.tool_id = "needle-7", cal.robot = "Meca500 R3", cal.robot_serial = "M500-1234";
    cal.hash = calibration_hash(cal);
    reg.created = "2026-05-04T09:30:00Z";
    reg.scenario = "phantom";
    reg.scenario_hash = 0x1111222233334444ull;
    reg.calibration_hash = cal.hash;
    reg.verified = true;
    reg.verified_at = "2026-05-04T09:40:00Z";
    in.cal = &cal, in.reg = &reg;
    in.scenario_hash = reg.scenario_hash;
    in.path_scenario_hash = reg.scenario_hash;
    in.tool_id = "needle-7", in.robot_serial = "M500-1234";
    in.now_s = utc("2026-05-04T10:00:00Z");
    in.max_age_min = 240, in.cal_max_age_days = 30;
  }

  /// The verdict, which must refuse with `check` and mention every part.
  void expect_refused(ChainCheck check, std::initializer_list<std::string> parts) {
    const ChainVerdict v = check_chain(in);
    EXPECT_FALSE(v.ok);
    EXPECT_EQ(v.check, check) << chain_check_name(v.check) << ": " << v.reason;
    for (const std::string& p : parts) EXPECT_TRUE(has(v.reason, p)) << "expected \"" << p << "\" in: " << v.reason;
  }
};

TEST_F(Chain, GIVEN_every_link_matching_and_fresh_WHEN_checked_THEN_it_is_accepted) {
  const ChainVerdict v = check_chain(in);
  EXPECT_TRUE(v.ok) << v.reason;
  EXPECT_EQ(v.check, ChainCheck::none);
  EXPECT_EQ(v.reason, "");
  in.path_scenario_hash = 0;
  EXPECT_TRUE(check_chain(in).ok) << "no path loaded: that link is the path guard's";
}

TEST_F(Chain, GIVEN_no_calibration_WHEN_checked_THEN_refused) {
  in.cal = nullptr;
  expect_refused(ChainCheck::no_calibration, {"no tool calibration"});
}

TEST_F(Chain, GIVEN_a_calibration_for_another_tool_WHEN_checked_THEN_both_tool_ids_are_named) {
  in.tool_id = "needle-8";
  expect_refused(ChainCheck::calibration_tool, {"\"needle-7\"", "\"needle-8\""});
}

TEST_F(Chain, GIVEN_a_calibration_for_another_robot_WHEN_checked_THEN_both_serials_are_named) {
  in.robot_serial = "M500-9999";
  expect_refused(ChainCheck::calibration_robot, {"\"M500-1234\"", "\"M500-9999\""});
}

TEST_F(Chain, GIVEN_a_calibration_older_than_max_age_days_WHEN_checked_THEN_its_age_and_the_limit_are_named) {
  in.now_s = utc("2026-06-04T09:00:01Z");  // 31 days after the calibration
  reg.created = "2026-06-04T08:00:00Z", reg.verified_at = "2026-06-04T08:10:00Z";
  expect_refused(ChainCheck::calibration_age, {"2026-05-04T09:00:00Z", "31 days old", "max_age_days 30"});
  in.now_s = utc("2026-06-03T09:00:00Z");
  reg.created = "2026-06-03T08:00:00Z", reg.verified_at = "2026-06-03T08:10:00Z";
  EXPECT_TRUE(check_chain(in).ok) << "30 days is still inside: " << check_chain(in).reason;
}

TEST_F(Chain, GIVEN_a_calibration_dated_after_now_WHEN_checked_THEN_refused) {
  in.now_s = utc("2026-05-04T08:59:59Z");
  expect_refused(ChainCheck::calibration_future, {"2026-05-04T09:00:00Z", "2026-05-04T08:59:59Z"});
}

TEST_F(Chain, GIVEN_no_registration_WHEN_checked_THEN_refused) {
  in.reg = nullptr;
  expect_refused(ChainCheck::no_registration, {"no registration"});
}

TEST_F(Chain, GIVEN_a_registration_citing_another_calibration_WHEN_checked_THEN_both_hashes_are_named) {
  reg.calibration_hash = 0xabcdefabcdefabcdull;
  expect_refused(ChainCheck::calibration_hash, {"abcdefabcdefabcd", plan::hash_hex(cal.hash)});
}

TEST_F(Chain, GIVEN_a_registration_older_than_its_calibration_WHEN_checked_THEN_both_times_are_named) {
  reg.created = "2026-05-04T08:59:00Z";
  expect_refused(ChainCheck::registration_before_calibration, {"2026-05-04T08:59:00Z", "2026-05-04T09:00:00Z"});
}

TEST_F(Chain, GIVEN_a_registration_older_than_max_age_min_WHEN_checked_THEN_its_age_and_the_limit_are_named) {
  in.now_s = utc("2026-05-04T13:41:00Z");  // 241 min after the verification
  expect_refused(ChainCheck::registration_age, {"verified 2026-05-04T09:40:00Z", "241 min old", "max_age_min 240"});
  reg.verified_at = "2026-05-04T13:00:00Z";
  EXPECT_TRUE(check_chain(in).ok) << "verifying again renews it: " << check_chain(in).reason;
}

TEST_F(Chain, GIVEN_an_unverified_registration_WHEN_checked_THEN_refused) {
  reg.verified = false, reg.verified_at = "";
  expect_refused(ChainCheck::not_verified, {"not verified", "register verify"});
}

TEST_F(Chain, GIVEN_a_fault_since_the_verification_WHEN_checked_THEN_the_registration_is_suspect) {
  in.suspect = true;
  expect_refused(ChainCheck::suspect, {"suspect", "2026-05-04T09:40:00Z", "verify again"});
}

TEST_F(Chain, GIVEN_a_registration_for_another_scenario_WHEN_checked_THEN_both_scenario_hashes_are_named) {
  in.scenario_hash = 0x5555666677778888ull;
  in.path_scenario_hash = in.scenario_hash;
  expect_refused(ChainCheck::scenario_hash, {"1111222233334444", "5555666677778888", "\"phantom\""});
}

TEST_F(Chain, GIVEN_a_path_planned_on_another_scenario_WHEN_checked_THEN_both_hashes_are_named) {
  in.path_scenario_hash = 0x9999aaaabbbbccccull;
  expect_refused(ChainCheck::path_hash, {"9999aaaabbbbcccc", "1111222233334444"});
}

TEST_F(Chain, GIVEN_a_registration_dated_after_now_WHEN_checked_THEN_refused) {
  reg.verified_at = "2026-05-04T10:00:01Z";
  expect_refused(ChainCheck::registration_future, {"2026-05-04T10:00:01Z", "2026-05-04T10:00:00Z"});
}

TEST(UtcTime, GIVEN_the_spec_shape_WHEN_parsed_THEN_seconds_since_the_epoch_and_back) {
  std::int64_t t = 0;
  ASSERT_TRUE(parse_utc("1970-01-01T00:00:00Z", t));
  EXPECT_EQ(t, 0);
  ASSERT_TRUE(parse_utc("2026-05-04T09:12:44Z", t));
  EXPECT_EQ(t, 1777885964);  // date -u -d 2026-05-04T09:12:44Z +%s
  EXPECT_EQ(format_utc(t), "2026-05-04T09:12:44Z");
  ASSERT_TRUE(parse_utc("2024-02-29T23:59:59Z", t));
  EXPECT_EQ(format_utc(t), "2024-02-29T23:59:59Z");
  EXPECT_EQ(format_utc(t + 1), "2024-03-01T00:00:00Z");
  ASSERT_TRUE(parse_utc("2000-02-29T00:00:00Z", t)) << "2000 is a leap year";
  ASSERT_TRUE(parse_utc("9999-12-31T23:59:59Z", t));
  EXPECT_EQ(format_utc(t), "9999-12-31T23:59:59Z");
  for (std::int64_t s = 0; s < 4102444800; s += 86400 * 37 + 3671) {
    std::int64_t back = -1;
    ASSERT_TRUE(parse_utc(format_utc(s), back)) << format_utc(s);
    EXPECT_EQ(back, s);
  }
}

TEST(UtcTime, GIVEN_anything_but_the_strict_shape_WHEN_parsed_THEN_refused_and_untouched) {
  for (const char* bad : {"", "2026-05-04T09:12:44", "2026-05-04T09:12:44z", "2026-05-04t09:12:44Z", "2026-05-04 09:12:44Z",
                          "2026-05-04T09:12:44+00:00", "2026-05-04T09:12:44.5Z", "2026-5-04T09:12:44Z", "2026-13-04T09:12:44Z",
                          "2026-00-04T09:12:44Z", "2026-02-29T09:12:44Z", "1900-02-29T00:00:00Z", "2026-04-31T09:12:44Z",
                          "2026-05-04T24:00:00Z", "2026-05-04T09:60:00Z", "2026-05-04T09:12:60Z", "1969-12-31T23:59:59Z",
                          " 2026-05-04T09:12:44Z", "2026-05-04T09:12:44Z ", "2026-05-04T09:1a:44Z"}) {
    std::int64_t t = 42;
    EXPECT_FALSE(parse_utc(bad, t)) << bad;
    EXPECT_EQ(t, 42) << bad;
  }
}

}  // namespace
}  // namespace pcnl::reg
