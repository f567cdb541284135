// pcnl-step's pieces without a daemon: the strict JSON reader, the status reply read field by
// field (each problem named), the operator's status view, and the console's commands against a
// scripted link (a typo never reaches the daemon; wait polls until the state comes).
//
// The tool's console, JSON and status objects are linked into this suite (the Makefile's
// TEST_OBJS_cli: the tools are not a library).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hal/world.hpp"
#include "tools/pcnl-step/console.hpp"
#include "tools/pcnl-step/json.hpp"
#include "tools/pcnl-step/status.hpp"

namespace {

using namespace pcnl::step;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The protocol's example reply, as documented for pcnld's `status`.
const std::string kExample =
    R"({"state":"Procedure/Navigation/Teleop","mode":"teleop","phase":"navigation","why_not":"","next_step":"retraction: the robot withdraws the tool along the route","latched":["pedal_enable"],"trips":0,)"
    R"( "t_s":12.345,"ticks":12345,"puncture_mode":"autonomous","selected_path":68,"recording":false,"completed":0,)"
    R"( "devices":{"haptic":{"lifecycle":"active","read":"ok","age_ms":0.9,"error":"","clutch":false},)"
    R"(            "arm":{"lifecycle":"active","read":"ok","age_ms":4.1,"error":""},)"
    R"(            "safety_node":{"lifecycle":"active","read":"ok","age_ms":2.0,"error":"","estop_ok":true,"pedal":true}},)"
    R"( "live":{"tip_error_mm":0.12,"rcm_deviation_mm":0.01,"guidance_force_n":1.2,"depth_mm":40.1,"path_deviation_mm":0.3},)"
    R"( "loop":{"overruns":0,"tick_us_max":12.5,"log_dropped":0}})";

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? s : s.replace(at, from.size(), to);
}

TEST(PcnlStepJson, ReadsValuesEscapesAndNumbers) {
  const JsonResult r = parse_json(R"( {"a":[1,-0.5e3,0,true,false,null],"s":"q\"\\\/\b\f\n\r\t\u00e9\ud83d\ude00","o":{}} )");
  ASSERT_TRUE(r.ok) << r.error;
  const JsonValue* a = r.value.get("a");
  ASSERT_TRUE(a && a->is(JsonValue::Kind::array));
  ASSERT_EQ(a->items.size(), 6u);
  EXPECT_EQ(a->items[1].number, -500.0);
  EXPECT_TRUE(a->items[3].boolean);
  EXPECT_TRUE(a->items[5].is(JsonValue::Kind::null));
  EXPECT_EQ(r.value.get("s")->text, "q\"\\/\b\f\n\r\t\xC3\xA9\xF0\x9F\x98\x80");
  EXPECT_TRUE(r.value.get("o")->is(JsonValue::Kind::object));
  EXPECT_EQ(r.value.get("missing"), nullptr);
}

TEST(PcnlStepJson, EveryBadDocumentIsRefusedNamingTheColumnAndWhatWasExpected) {
  const std::pair<std::string, const char*> bad[] = {
      {"", "column 1: expected a value"},
      {"{\"a\":1,}", "column 8: expected a key (a string), found '}'"},
      {"[1,2,]", "column 6: expected a value"},
      {"{\"a\":01}", "column 7: expected no leading zero"},
      {"{\"a\":NaN}", "column 6: expected a value"},
      {"{'a':1}", "column 2: expected a key (a string), found '''"},
      {"{\"a\":1,\"a\":2}", "column 8: expected each key once, the key \"a\" is there twice"},
      {"{\"a\":\"x\ny\"}", "expected no raw control character in a string"},
      {"\"\\ud800x\"", "expected a low surrogate"},
      {"\"\\udc00\"", "expected a high surrogate"},
      {"\"\\q\"", "expected one of \\\" \\\\"},
      {"\"\xC3(\"", "expected UTF-8 text in a string"},
      {"{\"a\":1} x", "column 9: expected the end of the text after the value, found 'x'"},
      {"{\"a\":\"open", "expected '\"' to end the string, found the end of the text"},
      {"{\"a\" 1}", "expected ':' after the key \"a\""},
      {"{\"a\":1 \"b\":2}", "expected ',' or '}' after the value of \"a\""},
      {"1e999", "expected a number within the range of a double"},
      {"-", "expected a digit"},
      {"1.", "expected a digit after the decimal point"},
      {"tru", "expected 'true'"},
      {std::string(40, '[') + std::string(40, ']'), "expected at most 32 levels of nesting"},
  };
  for (const auto& [text, expect] : bad) {
    const JsonResult r = parse_json(text);
    EXPECT_FALSE(r.ok) << text;
    EXPECT_TRUE(has(r.error, expect)) << text << "\n  got: " << r.error;
  }
  const JsonResult cut = parse_json(R"({"state":"Procedure/Navigation/Teleop","mode" "teleop"})");
  EXPECT_TRUE(has(cut.error, "near '...tion/Teleop\",\"mode\" \"teleop\"}'")) << "an excerpt around the error: " << cut.error;
}

TEST(PcnlStepStatus, ReadsTheDocumentedReply) {
  const StatusResult r = parse_status_reply("ok " + kExample);
  ASSERT_TRUE(r.ok) << r.error;
  const Status& s = r.status;
  EXPECT_EQ(s.state, "Procedure/Navigation/Teleop");
  EXPECT_EQ(s.mode, "teleop");
  EXPECT_EQ(s.why_not, "");
  EXPECT_EQ(s.latched, std::vector<std::string>{"pedal_enable"});
  EXPECT_EQ(s.ticks, 12345);
  EXPECT_EQ(s.selected_path, 68);
  ASSERT_EQ(s.devices.size(), 3u);
  EXPECT_EQ(s.devices[1].name, "arm");
  EXPECT_EQ(s.devices[1].age_ms, 4.1);
  ASSERT_EQ(s.devices[2].flags.size(), 2u);
  EXPECT_EQ(s.devices[2].flags[1], (std::pair<std::string, bool>("pedal", true)));
  EXPECT_EQ(s.live.depth_mm, 40.1);
  EXPECT_EQ(s.loop.tick_us_max, 12.5);
}

TEST(PcnlStepStatus, NullNumbersAreUnknownAndAddedMembersAreIgnored) {
  std::string j = replace(kExample, "\"depth_mm\":40.1", "\"depth_mm\":null");
  j = replace(j, "\"selected_path\":68", "\"selected_path\":null,\"future\":{\"x\":[1]}");
  const StatusResult r = parse_status_json(j);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_FALSE(r.status.live.depth_mm.has_value());
  EXPECT_TRUE(has(format_status(r.status, {}), "depth - mm"));
  EXPECT_TRUE(has(format_status(r.status, {}), "none selected"));
}

TEST(PcnlStepStatus, OffTheRouteDepthAndPathDeviationAreNotShown) {
  std::string j = replace(kExample, "\"depth_mm\":40.1", "\"depth_mm\":null");
  j = replace(j, "\"path_deviation_mm\":0.3", "\"path_deviation_mm\":null");
  const StatusResult r = parse_status_json(j);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_FALSE(has(format_status(r.status, {}), "depth")) << format_status(r.status, {});
  EXPECT_FALSE(has(format_live_line(r.status), "depth")) << format_live_line(r.status);
  EXPECT_TRUE(has(format_live_line(parse_status_json(kExample).status), "depth 40.1 mm  path dev 0.30 mm"));
}

TEST(PcnlStepStatus, AMalformedReplyNamesTheField) {
  const std::pair<std::string, const char*> bad[] = {
      {replace(kExample, "\"why_not\":\"\",", ""), "malformed status reply: field 'why_not': missing; expected a string"},
      {replace(kExample, "\"age_ms\":4.1", "\"age_ms\":\"4.1\""),
       "field 'devices.arm.age_ms': expected a number or null, found a string"},
      {replace(kExample, "\"ticks\":12345", "\"ticks\":12.5"),
       "field 'ticks': expected an integer or null, found the number 12.5"},
      {replace(kExample, "[\"pedal_enable\"]", "[\"pedal_enable\",3]"), "field 'latched[1]': expected a string, found a number"},
      {replace(kExample, "\"recording\":false", "\"recording\":null"), "field 'recording': expected true or false, found null"},
      {replace(kExample, "\"tip_error_mm\":0.12,", ""), "field 'live.tip_error_mm': missing"},
      {replace(kExample, "\"arm\":{", "\"arm\":[{"), "malformed status reply: JSON column"},
      {"[1,2]", "expected a JSON object, found an array"},
  };
  for (const auto& [json, expect] : bad) {
    const StatusResult r = parse_status_json(json);
    EXPECT_FALSE(r.ok);
    EXPECT_FALSE(r.refused);
    EXPECT_TRUE(has(r.error, expect)) << "got: " << r.error;
  }
  const StatusResult refused = parse_status_reply("error: not authorised: uid 7");
  EXPECT_TRUE(refused.refused);
  EXPECT_EQ(refused.error, "error: not authorised: uid 7");
  EXPECT_TRUE(
      has(parse_status_reply("hello there").error, "expected 'ok {...}', 'refused: ...' or 'error: ...', found 'hello there'"));
}

TEST(PcnlStepStatus, TheViewShowsWhatBlocksTheNextStepAndTheDevices) {
  StatusResult r = parse_status_json(kExample);
  ASSERT_TRUE(r.ok) << r.error;
  const std::string ready = format_status(r.status, {});
  EXPECT_TRUE(has(ready, "state      Procedure/Navigation/Teleop\n")) << ready;
  EXPECT_TRUE(has(ready, "next step  ready (retraction: the robot withdraws the tool along the route)\n")) << ready;
  EXPECT_TRUE(has(ready, "latched    pedal_enable\n"));
  EXPECT_TRUE(has(ready, "tip error 0.12 mm, RCM deviation 0.01 mm, guidance force 1.20 N"));
  EXPECT_TRUE(has(ready, "  device       lifecycle  read  age [ms]  error\n"));
  EXPECT_TRUE(has(ready, "  haptic       active     ok         0.9  -      clutch released\n"));
  EXPECT_TRUE(has(ready, "  safety_node  active     ok         2.0  -      e-stop ok, pedal pressed\n"));
  EXPECT_FALSE(has(ready, "\033")) << "no escape codes unless asked";

  r.status.why_not = "the enable pedal is not pressed";
  r.status.devices[1].error = "lost\033[2Jsync";
  const std::string blocked = format_status(r.status, {});
  EXPECT_TRUE(has(blocked,
                  "next step  >>> BLOCKED: the enable pedal is not pressed <<< (retraction: the robot withdraws the tool "
                  "along the route)\n"))
      << blocked;
  EXPECT_TRUE(has(blocked, "lost?[2Jsync")) << "the daemon's text cannot drive the terminal";
  EXPECT_TRUE(has(format_status(r.status, {true}), "\033[1;31m>>> BLOCKED"));
  EXPECT_EQ(format_live_line(r.status),
            "t 12.345 s  Procedure/Navigation/Teleop  tip 0.12 mm  RCM 0.01 mm  force 1.20 N  depth 40.1 mm  path dev 0.30 mm"
            "  | blocked: the enable pedal is not pressed");
}

/// A link that answers from a script and records what it was asked.
class ScriptedLink : public Transport {
 public:
  std::deque<std::string> replies;
  std::vector<std::string> asked;
  Exchange request(const std::string& line) override {
    asked.push_back(line);
    Exchange x;
    if (replies.empty()) return x.problem = "script ran out", x;
    x.delivery = Delivery::replied;
    x.reply = replies.front();
    if (replies.size() > 1) replies.pop_front();
    return x;
  }
};

/// Runs one console line; returns the outcome and what it printed (out and err).
std::pair<Outcome, std::string> run(ScriptedLink& link, const std::string& line) {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  Console c(link, {}, f, f);
  const Outcome o = c.run(line);
  std::fclose(f);
  std::string text(buf, len);
  std::free(buf);
  return {o, text};
}

TEST(PcnlStepConsole, ATypoIsRejectedWithoutARoundTrip) {
  ScriptedLink link;
  link.replies = {"ok step"};
  const auto [o, text] = run(link, "stpe");
  EXPECT_EQ(o, Outcome::failed);
  EXPECT_TRUE(has(text, "error: unknown command 'stpe'; expected one of:")) << text;
  EXPECT_TRUE(link.asked.empty());
  EXPECT_EQ(run(link, "select-path 3 4").first, Outcome::failed);
  EXPECT_TRUE(link.asked.empty());
  EXPECT_EQ(run(link, "  select-path   3 ").first, Outcome::ok);
  EXPECT_EQ(link.asked, std::vector<std::string>{"select-path 3"});
}

TEST(PcnlStepConsole, WaitPollsUntilTheStateComes) {
  ScriptedLink link;
  const std::string approach = replace(kExample, "Procedure/Navigation/Teleop", "Procedure/Incision/Approach");
  link.replies = {"ok " + approach, "ok " + approach, "ok " + kExample};
  const auto [o, text] = run(link, "wait Teleop 30");
  EXPECT_EQ(o, Outcome::ok) << text;
  EXPECT_TRUE(has(text, "ok wait: Procedure/Navigation/Teleop after ")) << text;
  EXPECT_EQ(link.asked.size(), 3u);
  const auto [o2, text2] = run(link, "wait Teleop soon");
  EXPECT_EQ(o2, Outcome::failed);
  EXPECT_TRUE(has(text2, "error: wait: expected a state (or part of its path) and an optional timeout in seconds")) << text2;
}

TEST(PcnlStepConsole, AnUnexpectedReplyIsAFailure) {
  ScriptedLink link;
  link.replies = {"maybe later"};
  const auto [o, text] = run(link, "step");
  EXPECT_EQ(o, Outcome::failed);
  EXPECT_TRUE(has(text, "maybe later\npcnl-step: unexpected reply; expected 'ok ...', 'refused: ...' or 'error: ...'")) << text;
  const auto [o2, text2] = run(link, "hold");
  EXPECT_EQ(o2, Outcome::failed);
  ScriptedLink gone;
  EXPECT_EQ(run(gone, "status").first, Outcome::unreachable);
}

TEST(PcnlStepConsole, HelpAndCompletionOfferTheWorldsSimActions) {
  // GIVEN the simulated world's list of actions (hal::kWorldActions), THEN help shows it and
  // completion offers its first words, then the alternatives of the second
  EXPECT_TRUE(has(console_help(), "sim ACTION")) << console_help();
  EXPECT_TRUE(has(console_help(), pcnl::hal::kWorldActions)) << console_help();
  const auto& cmds = console_commands();
  EXPECT_NE(std::find(cmds.begin(), cmds.end(), "sim"), cmds.end());
  const std::vector<std::string> first = sim_completions({"sim"});
  for (const char* w : {"pedal", "estop", "clutch", "drop-arm", "unplug-haptic", "can-silence"})
    EXPECT_NE(std::find(first.begin(), first.end(), w), first.end()) << w;
  EXPECT_EQ(sim_completions({"sim", "pedal"}), (std::vector<std::string>{"press", "release"}));
  EXPECT_EQ(sim_completions({"sim", "can-silence"}), (std::vector<std::string>{"on", "off"}));
  EXPECT_TRUE(sim_completions({"sim", "drop-arm"}).empty());
}

}  // namespace
