// The Meca500 codec: framing across split reads and several frames per read, over-long and
// non-ASCII frames, command parsing (case, silent prefix, parentheses, spaces, exponents,
// booleans, LogTrace's free text), reply parsing (brackets inside the payload), the robot-side
// number format (never exponent, never -0, never inf), and random input that never breaks it.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/meca500/codec.hpp"

namespace pcnl::meca500 {
namespace {

std::vector<std::string> split_all(FrameSplitter& s, const std::string& bytes, std::size_t chunk,
                                   std::vector<FrameSplitter::Status>* statuses = nullptr) {
  std::vector<std::string> out;
  for (std::size_t at = 0; at < bytes.size();) {
    const std::size_t n = std::min(chunk, bytes.size() - at);
    std::size_t fed = 0;
    while (fed < n) {
      fed += s.feed(bytes.data() + at + fed, n - fed);
      std::string_view f;
      for (auto st = s.next(f); st != FrameSplitter::Status::need_more; st = s.next(f)) {
        if (statuses) statuses->push_back(st);
        if (st == FrameSplitter::Status::frame) out.emplace_back(f);
      }
    }
    at += n;
  }
  return out;
}

TEST(Meca500Codec, FramesSurviveAnySplitAndSeveralPerRead) {
  const std::string stream = std::string("[3000][Connected to Meca500 R3 v9.1.0]") + '\0' + "[2007][0,0,0,0,0,1,1]" + '\0' +
                             "[2200][5016662,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000]" + '\0';
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 13u, 64u, 1000u}) {
    FrameSplitter s(false);
    const auto frames = split_all(s, stream, chunk);
    ASSERT_EQ(frames.size(), 3u) << "chunk " << chunk;
    EXPECT_EQ(frames[1], "[2007][0,0,0,0,0,1,1]");
    EXPECT_EQ(s.buffered(), 0u);
  }
}

TEST(Meca500Codec, CommandsMayEndWithNewlineOrNulAndBadFramesAreReported) {
  FrameSplitter s(true);
  std::vector<FrameSplitter::Status> st;
  const std::string big(kMaxFrame + 10, 'A');
  const auto frames =
      split_all(s, std::string("ActivateRobot\nHome\r\n") + '\0' + big + '\0' + "Get\xc2\xb0" + '\0' + "Home" + '\0', 5, &st);
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(frames[0], "ActivateRobot");
  EXPECT_EQ(frames[1], "Home");
  EXPECT_EQ(frames[2], "");  // the lone NUL mecademicpy sends after connect
  EXPECT_EQ(frames[3], "Home");
  EXPECT_NE(std::find(st.begin(), st.end(), FrameSplitter::Status::too_long), st.end());
  EXPECT_NE(std::find(st.begin(), st.end(), FrameSplitter::Status::non_ascii), st.end());
}

TEST(Meca500Codec, ParsesCommandsTheWayClientsWriteThem) {
  Command c;
  ASSERT_EQ(parse_command("-MoveJoints(10, -20.5,1e-05, +2,1E3 , 0)", c), ParseStatus::ok);
  EXPECT_TRUE(c.is("movejoints"));
  EXPECT_TRUE(c.silent);
  ASSERT_EQ(c.argc, 6);
  EXPECT_TRUE(c.args_ok);
  EXPECT_DOUBLE_EQ(c.args[1], -20.5);
  EXPECT_DOUBLE_EQ(c.args[2], 1e-5);
  EXPECT_DOUBLE_EQ(c.args[3], 2);
  EXPECT_DOUBLE_EQ(c.args[4], 1000);
  ASSERT_EQ(parse_command("activaterobot", c), ParseStatus::ok);
  EXPECT_TRUE(c.is("activaterobot"));
  EXPECT_EQ(c.argc, 0);
  ASSERT_EQ(parse_command("ActivateRobot()", c), ParseStatus::ok);
  EXPECT_TRUE(c.has_parens);
  ASSERT_EQ(parse_command("SetEob(True)", c), ParseStatus::ok);
  EXPECT_DOUBLE_EQ(c.args[0], 1.0);
  ASSERT_EQ(parse_command("MoveJointsVel(1,2,inf,4,5,6)", c), ParseStatus::ok);
  EXPECT_FALSE(c.args_ok) << "inf is not a valid argument";
  ASSERT_EQ(parse_command("MoveJoints(1,,3)", c), ParseStatus::ok);
  EXPECT_FALSE(c.args_ok);
  ASSERT_EQ(parse_command("LogTrace(\"a (b), c\x1b[33m\")", c), ParseStatus::ok);
  EXPECT_EQ(c.raw_args, "\"a (b), c\x1b[33m\"");
  EXPECT_EQ(parse_command("", c), ParseStatus::empty);
  EXPECT_EQ(parse_command("MoveJoints(1,2", c), ParseStatus::syntax);
  EXPECT_EQ(parse_command("Move Joints(1)", c), ParseStatus::syntax);
  EXPECT_EQ(parse_command("(1,2)", c), ParseStatus::syntax);
}

TEST(Meca500Codec, ClassifiesEachArgumentAndKeepsItsText) {
  // GIVEN a command whose arguments are each malformed in a different way
  Command c;
  ASSERT_EQ(parse_command("MoveJoints(1.5, , abc, nan, -inf, 1e400, 1e300, 0x10)", c), ParseStatus::ok);
  // THEN each argument says how it parsed, only finite numbers are numbers, and the text is kept
  ASSERT_EQ(c.argc, 8);
  EXPECT_FALSE(c.args_ok);
  const ArgStatus want[] = {ArgStatus::number,     ArgStatus::empty,    ArgStatus::not_a_number, ArgStatus::non_finite,
                            ArgStatus::non_finite, ArgStatus::overflow, ArgStatus::number,       ArgStatus::not_a_number};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(c.arg_status[static_cast<std::size_t>(i)], want[i]) << "argument " << i + 1;
  EXPECT_DOUBLE_EQ(c.args[6], 1e300) << "finite: the range is the command's to check";
  EXPECT_EQ(c.arg_text(0), "1.5");
  EXPECT_EQ(c.arg_text(2), "abc");
  EXPECT_EQ(c.arg_text(5), "1e400");
  EXPECT_EQ(c.arg_text(8), "") << "beyond the last";
  // WHEN there are more arguments than the parser keeps THEN it says so
  std::string many = "MoveJoints(0";
  for (int i = 0; i < kMaxArgs; ++i) many += ",0";
  ASSERT_EQ(parse_command(many + ")", c), ParseStatus::ok);
  EXPECT_TRUE(c.too_many);
  EXPECT_FALSE(c.args_ok);
  EXPECT_EQ(c.argc, kMaxArgs);
}

TEST(Meca500Codec, ParsesRepliesWithBracketsInThePayload) {
  int code;
  std::string_view p;
  ASSERT_TRUE(parse_reply("[1001][Empty command or command unrecognized. - Command: 'a[1]']", code, p));
  EXPECT_EQ(code, 1001);
  EXPECT_EQ(p, "Empty command or command unrecognized. - Command: 'a[1]'");
  ASSERT_TRUE(parse_reply("[2117][]", code, p));
  EXPECT_EQ(p, "");
  EXPECT_FALSE(parse_reply("2007][1]", code, p));
  EXPECT_FALSE(parse_reply("[20x7][1]", code, p));
  double v[8];
  EXPECT_EQ(parse_numbers("5016662, 1.500000,-2", v, 8), 3);
  EXPECT_DOUBLE_EQ(v[1], 1.5);
  EXPECT_EQ(parse_numbers("1,zwei", v, 8), -1);
}

TEST(Meca500Codec, RobotSideNumbersAreFixedPointOnly) {
  std::string s;
  append_fixed(s, -1e-9);
  s += ',';
  append_fixed(s, 1e-5);
  s += ',';
  append_fixed(s, INFINITY);
  s += ',';
  append_fixed(s, -60.25);
  EXPECT_EQ(s, "0.000000,0.000010,0.000000,-60.250000");
  const double a[3] = {1, -0.5, 1e-7};
  EXPECT_EQ(format_command("MoveJointsVel", a, 3), std::string("MoveJointsVel(1.000000,-0.500000,0.000000)") + '\0');
  std::string r;
  append_reply(r, 2007, "1,1,0,0,0,1,1");
  EXPECT_EQ(r, std::string("[2007][1,1,0,0,0,1,1]") + '\0');
}

TEST(Meca500Codec, RandomBytesNeverBreakTheParsers) {
  // The parser fuzz target's property, deterministic: any bytes, any split, no crash and no
  // frame longer than the limit.
  std::mt19937_64 rng(3);
  const char alphabet[] = "MoveJoints(,.-+e)[]0123456789 \n\r\t\x80\xff\x1b";
  for (int round = 0; round < 2000; ++round) {
    std::string bytes(rng() % 3000, '\0');
    for (char& ch : bytes) ch = (rng() % 8 == 0) ? '\0' : alphabet[rng() % (sizeof alphabet - 1)];
    FrameSplitter s(round % 2 == 0);
    for (const std::string& f : split_all(s, bytes, 1 + rng() % 200)) {
      ASSERT_LE(f.size(), kMaxFrame);
      Command c;
      (void)parse_command(f, c);
      ASSERT_LE(c.argc, kMaxArgs);
      int code;
      std::string_view p;
      (void)parse_reply(f, code, p);
      double v[16];
      (void)parse_numbers(f, v, 16);
    }
  }
}

}  // namespace
}  // namespace pcnl::meca500
