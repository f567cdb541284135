#include "tools/pcnl-step/status.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tools/pcnl-step/json.hpp"

namespace pcnl::step {

namespace {

using Kind = JsonValue::Kind;

/// Reads the documented members of one object; the first problem is kept, naming the field.
class Fields {
 public:
  Fields(const JsonValue& obj, std::string prefix, std::string& error) : obj_(obj), prefix_(std::move(prefix)), error_(error) {}

  bool str(const char* key, std::string& out) {
    const JsonValue* v = need(key, "a string");
    if (!v || !check(key, *v, v->is(Kind::string), "a string")) return false;
    out = v->text;
    return true;
  }
  bool boolean(const char* key, bool& out) {
    const JsonValue* v = need(key, "true or false");
    if (!v || !check(key, *v, v->is(Kind::boolean), "true or false")) return false;
    out = v->boolean;
    return true;
  }
  bool real(const char* key, std::optional<double>& out) {
    const JsonValue* v = need(key, "a number or null");
    if (!v || !check(key, *v, v->is(Kind::number) || v->is(Kind::null), "a number or null")) return false;
    out = v->is(Kind::null) ? std::nullopt : std::optional<double>(v->number);
    return true;
  }
  bool integer(const char* key, std::optional<std::int64_t>& out) {
    const JsonValue* v = need(key, "an integer or null");
    if (!v) return false;
    if (v->is(Kind::null)) return out.reset(), true;
    const bool whole = v->is(Kind::number) && std::floor(v->number) == v->number && std::fabs(v->number) <= 9007199254740992.0;
    if (!whole) {
      const std::string found = v->is(Kind::number) ? "the number " + std::to_string(v->number) : describe(v->kind);
      return fail(key, "expected an integer or null, found " + found);
    }
    out = static_cast<std::int64_t>(v->number);
    return true;
  }
  bool strings(const char* key, std::vector<std::string>& out) {
    const JsonValue* v = need(key, "an array of strings");
    if (!v || !check(key, *v, v->is(Kind::array), "an array of strings")) return false;
    for (std::size_t i = 0; i < v->items.size(); ++i) {
      if (!v->items[i].is(Kind::string)) {
        return fail(std::string(key) + "[" + std::to_string(i) + "]",
                    std::string("expected a string, found ") + describe(v->items[i].kind));
      }
      out.push_back(v->items[i].text);
    }
    return true;
  }
  const JsonValue* object(const char* key) {
    const JsonValue* v = need(key, "an object");
    return v && check(key, *v, v->is(Kind::object), "an object") ? v : nullptr;
  }
  std::string path(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }

 private:
  const JsonValue* need(const char* key, const char* expected) {
    const JsonValue* v = obj_.get(key);
    if (!v) fail(key, std::string("missing; expected ") + expected);
    return v;
  }
  bool check(const char* key, const JsonValue& v, bool good, const char* expected) {
    return good || fail(key, std::string("expected ") + expected + ", found " + describe(v.kind));
  }
  bool fail(const std::string& key, const std::string& what) {
    if (error_.empty()) error_ = "field '" + path(key) + "': " + what;
    return false;
  }

  const JsonValue& obj_;
  std::string prefix_;
  std::string& error_;
};

bool read_device(const std::string& name, const JsonValue& v, DeviceStatus& d, std::string& error) {
  if (!v.is(Kind::object)) return error = "field 'devices." + name + "': expected an object, found " + describe(v.kind), false;
  Fields f(v, "devices." + name, error);
  d.name = name;
  if (!(f.str("lifecycle", d.lifecycle) && f.str("read", d.read) && f.real("age_ms", d.age_ms) && f.str("error", d.error)))
    return false;
  for (std::size_t i = 0; i < v.keys.size(); ++i) {
    if (v.items[i].is(Kind::boolean)) d.flags.emplace_back(v.keys[i], v.items[i].boolean);
    if (v.keys[i] == "recovery" && v.items[i].is(Kind::string)) d.recovery = v.items[i].text;
  }
  return true;
}

bool read_status(const JsonValue& root, Status& s, std::string& error) {
  if (!root.is(Kind::object)) return error = std::string("expected a JSON object, found ") + describe(root.kind), false;
  Fields f(root, "", error);
  if (!(f.str("state", s.state) && f.str("mode", s.mode) && f.str("phase", s.phase) && f.str("why_not", s.why_not) &&
        f.str("next_step", s.next_step) && f.strings("latched", s.latched) && f.integer("trips", s.trips) &&
        f.real("t_s", s.t_s) && f.integer("ticks", s.ticks) && f.str("puncture_mode", s.puncture_mode) &&
        f.integer("selected_path", s.selected_path) && f.boolean("recording", s.recording) &&
        f.integer("completed", s.completed))) {
    return false;
  }
  if (const JsonValue* d = root.get("latched_detail"); d && d->is(Kind::array)) {  // optional: an older pcnld has none
    for (const JsonValue& item : d->items) {
      const JsonValue* text = item.is(Kind::object) ? item.get("text") : nullptr;
      if (text && text->is(Kind::string)) s.latched_detail.push_back(text->text);
    }
  }
  const JsonValue* devices = f.object("devices");
  if (!devices) return false;
  for (std::size_t i = 0; i < devices->keys.size(); ++i) {
    s.devices.emplace_back();
    if (!read_device(devices->keys[i], devices->items[i], s.devices.back(), error)) return false;
  }
  const JsonValue* live = f.object("live");
  if (!live) return false;
  Fields l(*live, "live", error);
  if (!(l.real("tip_error_mm", s.live.tip_error_mm) && l.real("rcm_deviation_mm", s.live.rcm_deviation_mm) &&
        l.real("guidance_force_n", s.live.guidance_force_n) && l.real("depth_mm", s.live.depth_mm) &&
        l.real("path_deviation_mm", s.live.path_deviation_mm))) {
    return false;
  }
  if (const JsonValue* su = root.get("setup"); su && su->is(Kind::object)) {  // optional: an older pcnld has none
    Fields g(*su, "setup", error);
    s.setup.present = g.integer("poses", s.setup.poses) && g.boolean("calibrated", s.setup.calibrated) &&
                      g.real("residual_rms_mm", s.setup.residual_rms_mm) && g.integer("fit_touched", s.setup.fit_touched) &&
                      g.boolean("solved", s.setup.solved) && g.real("fre_rms_mm", s.setup.fre_rms_mm) &&
                      g.real("predicted_tre_mm", s.setup.predicted_tre_mm) && g.boolean("verified", s.setup.verified) &&
                      g.real("check_error_mm", s.setup.check_error_mm) && g.boolean("still", s.setup.still);
    if (!s.setup.present) return false;
  }
  const JsonValue* loop = f.object("loop");
  if (!loop) return false;
  Fields p(*loop, "loop", error);
  return p.integer("overruns", s.loop.overruns) && p.real("tick_us_max", s.loop.tick_us_max) &&
         p.integer("log_dropped", s.loop.log_dropped);
}

/// The daemon's text as the terminal will show it: control characters (an escape sequence in a
/// device's error text, say) become '?'.
std::string printable(const std::string& s) {
  std::string out = s;
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) c = '?';
  }
  return out;
}

std::string integer(const std::optional<std::int64_t>& v) { return v ? std::to_string(*v) : "-"; }

std::string pad(const std::string& s, std::size_t w) { return s.size() >= w ? s : s + std::string(w - s.size(), ' '); }
std::string pad_left(const std::string& s, std::size_t w) { return s.size() >= w ? s : std::string(w - s.size(), ' ') + s; }

struct Style {
  bool on;
  std::string alarm(const std::string& s) const { return on ? "\033[1;31m" + s + "\033[0m" : s; }
  std::string good(const std::string& s) const { return on ? "\033[32m" + s + "\033[0m" : s; }
  std::string bold(const std::string& s) const { return on ? "\033[1m" + s + "\033[0m" : s; }
};

std::string flag_text(const std::string& name, bool v, const Style& st) {
  if (name == "clutch") return v ? "clutch pressed" : "clutch released";
  if (name == "pedal") return v ? "pedal pressed" : "pedal released";
  if (name == "estop_ok") return v ? "e-stop ok" : st.alarm("E-STOP TRIPPED");
  return printable(name) + (v ? " yes" : " no");
}

std::string device_table(const std::vector<DeviceStatus>& devices, const Style& st) {
  const std::vector<std::string> head = {"device", "lifecycle", "read", "age [ms]", "error"};
  std::vector<std::vector<std::string>> rows;
  for (const DeviceStatus& d : devices) {
    rows.push_back({printable(d.name), printable(d.lifecycle), printable(d.read), figure(d.age_ms, 1),
                    d.error.empty() ? "-" : printable(d.error)});
  }
  std::vector<std::size_t> w(head.size());
  for (std::size_t c = 0; c < head.size(); ++c) {
    w[c] = head[c].size();
    for (const auto& r : rows) w[c] = std::max(w[c], r[c].size());
  }
  auto line = [&](const std::vector<std::string>& r) {
    return "  " + pad(r[0], w[0]) + "  " + pad(r[1], w[1]) + "  " + pad(r[2], w[2]) + "  " + pad_left(r[3], w[3]) + "  " +
           pad(r[4], w[4]);
  };
  std::string out = st.bold(line(head)) + "\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const DeviceStatus& d = devices[i];
    std::string text = line(rows[i]);
    if (d.read != "ok" || !d.error.empty()) text = st.alarm(text);
    std::string notes;
    for (const auto& [name, v] : d.flags) notes += (notes.empty() ? "" : ", ") + flag_text(name, v, st);
    if (!d.recovery.empty()) notes += (notes.empty() ? "" : ", ") + printable(d.recovery);
    out += text + (notes.empty() ? "" : "  " + notes);
    while (!out.empty() && out.back() == ' ') out.pop_back();
    out += "\n";
  }
  return out;
}

}  // namespace

std::string figure(const std::optional<double>& v, int decimals) {
  if (!v) return "-";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, *v);
  return buf;
}

StatusResult parse_status_json(std::string_view json) {
  StatusResult r;
  const JsonResult j = parse_json(json);
  if (!j.ok) {
    r.error = "malformed status reply: JSON " + j.error;
    return r;
  }
  std::string error;
  if (!read_status(j.value, r.status, error)) {
    r.error = "malformed status reply: " + error;
    r.status = Status{};
    return r;
  }
  r.ok = true;
  return r;
}

StatusResult parse_status_reply(std::string_view reply) {
  if (reply.rfind("refused:", 0) == 0 || reply.rfind("error:", 0) == 0) {
    StatusResult r;
    r.refused = true;
    r.error = std::string(reply);
    return r;
  }
  if (reply.rfind("ok ", 0) != 0) {
    StatusResult r;
    const std::string start(reply.substr(0, 40));
    r.error = "malformed status reply: expected 'ok {...}', 'refused: ...' or 'error: ...', found '" + printable(start) +
              (reply.size() > 40 ? "...'" : "'");
    return r;
  }
  return parse_status_json(reply.substr(3));
}

std::string format_status(const Status& s, const FormatOptions& opt) {
  const Style st{opt.color};
  std::string out;
  auto row = [&](const char* label, const std::string& text) { out += pad(label, 11) + text + "\n"; };
  row("state", st.bold(printable(s.state)));
  row("mode", printable(s.mode) + " (phase " + printable(s.phase) + ", puncture " + printable(s.puncture_mode) + ")");
  const std::string does = s.next_step.empty() ? "" : " (" + printable(s.next_step) + ")";
  row("next step",
      s.why_not.empty() ? st.good("ready") + does : st.alarm(">>> BLOCKED: " + printable(s.why_not) + " <<<") + does);
  std::string latched;
  for (const std::string& l : s.latched) latched += (latched.empty() ? "" : ", ") + printable(l);
  row("latched", latched.empty() ? "none" : st.alarm(latched));
  for (const std::string& d : s.latched_detail) row("", st.alarm(printable(d)));  // what tripped each, and its limit
  row("path", (s.selected_path ? std::to_string(*s.selected_path) : std::string("none")) + " selected, " + integer(s.completed) +
                  " completed, recording " + (s.recording ? "on" : "off"));
  row("controller", "t " + figure(s.t_s, 3) + " s, tick " + integer(s.ticks) + ", trips " + integer(s.trips) + ", overruns " +
                        integer(s.loop.overruns) + ", longest tick " + figure(s.loop.tick_us_max, 1) + " us, log dropped " +
                        integer(s.loop.log_dropped));
  row("live", "tip error " + figure(s.live.tip_error_mm, 2) + " mm, RCM deviation " + figure(s.live.rcm_deviation_mm, 2) +
                  " mm, guidance force " + figure(s.live.guidance_force_n, 2) + " N");
  if (s.setup.present && (s.state.rfind("Setup", 0) == 0 || s.setup.calibrated)) {
    const Status::Setup& g = s.setup;
    row("setup", integer(g.poses) + " poses" + (g.calibrated ? ", calibrated " + figure(g.residual_rms_mm, 3) + " mm RMS" : "") +
                     "; " + integer(g.fit_touched) + " fit touched" +
                     (g.solved ? ", FRE " + figure(g.fre_rms_mm, 3) + " mm, predicted TRE " + figure(g.predicted_tre_mm, 2) + " mm"
                               : "") +
                     (g.verified ? "; verified, check " + figure(g.check_error_mm, 3) + " mm" : "") +
                     (g.still ? "; still: may record" : "; moving or not yet still"));
  }
  if (s.live.depth_mm || s.live.path_deviation_mm)  // null off the route: nothing to say
    row("", "depth " + figure(s.live.depth_mm, 1) + " mm, path deviation " + figure(s.live.path_deviation_mm, 2) + " mm");
  if (s.devices.empty()) return out + "devices    none reported\n";
  return out + device_table(s.devices, st);
}

std::string format_live_line(const Status& s) {
  std::string out =
      "t " + figure(s.t_s, 3) + " s  " + printable(s.state) + "  tip " + figure(s.live.tip_error_mm, 2) + " mm  RCM " +
      figure(s.live.rcm_deviation_mm, 2) + " mm  force " + figure(s.live.guidance_force_n, 2) + " N" +
      (s.live.depth_mm ? "  depth " + figure(s.live.depth_mm, 1) + " mm  path dev " + figure(s.live.path_deviation_mm, 2) + " mm"
                       : "");
  return out + (s.why_not.empty() ? "  | step ready" : "  | blocked: " + printable(s.why_not));
}

}  // namespace pcnl::step
